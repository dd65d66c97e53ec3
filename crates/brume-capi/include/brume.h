/* brume: light in fog, as a C library (libbrume.so, libbrume.a). Written by hand; the test
 * crates/brume-capi/tests/c_client.rs fails when it and src/lib.rs disagree on the functions.
 *
 * Every function returns 0 (BRUME_OK) on success or an error code; brume_last_error() then
 * returns a message naming the bad argument, valid until the next call on the same thread. A
 * failed call leaves the renderer as it was. Nothing unwinds into C.
 *
 * Thread safety: one renderer per thread, or external synchronisation. Different renderers may
 * be used on different threads at once.
 *
 * Units: metres, degrees, candela; radiance in cd/m^2, linear. Images are width*height*4 floats,
 * top row first. */
#ifndef BRUME_H
#define BRUME_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define BRUME_OK 0
#define BRUME_INVALID_ARGUMENT 1 /* a NULL pointer, a value out of range, a buffer too small */
#define BRUME_FAILED 2           /* the scene, the device or the frame failed */
#define BRUME_INTERNAL 3         /* a bug inside brume (please report) */

typedef struct BrumeRenderer BrumeRenderer;

/* Versioned option structs: set struct_size to sizeof(the struct) of the header you compiled
 * against. A library reads the fields it knows and refuses a struct smaller than its own. */

#define BRUME_MODE_STANDALONE 0 /* brume's own raster pass from the scene's meshes */
#define BRUME_MODE_COMPOSITOR 1 /* the host's surfaces and depth: the composite functions */

typedef struct BrumeOpenOptions {
    uint32_t struct_size;      /* sizeof(BrumeOpenOptions) */
    uint32_t mode;             /* which pipeline to build at open; the other is built on its first frame */
    uint32_t frames_in_flight; /* 1 to 4; 0 for the default, 2 */
    uint32_t light_capacity;   /* since version 2: the most lights a frame may have (at most
                                * 1021); 0 for the default: 256, or the scene's lights if more.
                                * A version 1 struct (12 bytes) is still accepted and gets the
                                * default. */
    uint32_t pixel_records;    /* since version 3: 1 for pixel records of profile lamps fixed to
                                * the camera (the ego car's headlamps): a lamp found at the pose
                                * relative to the camera that it held in the frame before gets a
                                * record per pixel, built once on the host in the background
                                * (seconds per lamp; brume_wait_pixel_records waits), and is
                                * read from it after at about a point light's cost; grey
                                * fog only. 0 (the default, and for a version 2 struct of 16
                                * bytes): none. */
} BrumeOpenOptions;

/* Loads the scene and builds the device, tables and pipelines (standalone mode). *out is NULL
 * on failure. */
int32_t brume_open(const char *scene_toml_path, BrumeRenderer **out);
/* As brume_open, with options (NULL: the defaults). */
int32_t brume_open_with(const char *scene_toml_path, const BrumeOpenOptions *options, BrumeRenderer **out);
/* NULL is a no-op. */
void brume_close(BrumeRenderer *r);
const char *brume_last_error(void);
int32_t brume_size(const BrumeRenderer *r, uint32_t *width, uint32_t *height);
/* up: NULL for [0, 1, 0]; vfov_deg in (0, 180). */
int32_t brume_set_camera(BrumeRenderer *r, const float position[3], const float look_at[3], const float up[3], float vfov_deg);
/* The camera as the host's matrices, column-major (m[4*column + row]), right-handed, looking
 * down -z, clip w = -z_view: what glm's lookAt and perspective make. The projection must be
 * symmetric (on-axis) with the image's aspect ratio; its depth terms are not used here (see
 * BrumeDepthProjection). Images stay top row first, whatever the sign of projection[5]. */
int32_t brume_set_camera_matrices(BrumeRenderer *r, const float view[16], const float projection[16]);
/* Lights of the next frames, by index (the scene's lights first; no rebuild). aim: NULL keeps
 * it; ignored for point lights. intensity_scale multiplies the intensity of the scene light it
 * was made from; 0 = off. */
int32_t brume_set_light(BrumeRenderer *r, uint32_t index, const float position[3], const float aim[3], float intensity_scale);
/* Adds a copy of scene light `like` (its kind, profile, aim and intensity), placed as
 * brume_set_light does; *index (NULL: not written) = its index, the last. At most the
 * capacity (BrumeOpenOptions::light_capacity) at once. */
int32_t brume_add_light(BrumeRenderer *r, uint32_t like, const float position[3], const float aim[3], float intensity_scale,
                        uint32_t *index);
/* Removes light `index`; the last light takes its index. */
int32_t brume_remove_light(BrumeRenderer *r, uint32_t index);
int32_t brume_light_count(const BrumeRenderer *r, uint32_t *count);
/* Per frame, no rebuild; at least 3 m. */
int32_t brume_set_visibility(BrumeRenderer *r, float visibility_m);
/* Standalone: brume's own raster pass. rgba: width*height*4 floats, top row first; R, G, B equal
 * to the R, G, B that `brume render` writes for the same state; A = 1. */
int32_t brume_render(BrumeRenderer *r, float *rgba, size_t floats);
/* Asynchronous: submit returns at once with a ticket; read waits for that frame and writes it as
 * brume_render does. Up to 2 frames may be submitted before the oldest is read; frames are read
 * in the order submitted. A bad buffer given to brume_read is refused before the frame is taken,
 * so the same ticket can be read again with a good one. */
int32_t brume_submit_render(BrumeRenderer *r, uint64_t *ticket);
int32_t brume_read(BrumeRenderer *r, uint64_t ticket, float *rgba, size_t floats);

/* Compositor: surface = host radiance leaving each surface towards the eye (RGBA, A ignored;
 * linear, finite, >= 0): the host's own lighting before any attenuation between surface and
 * eye. distance_m = distance along each pixel's ray (+inf for sky). Writes
 * surface * transmittance(eye, surface) + airlight of every light. The first compositor frame
 * of a renderer opened in standalone mode builds the compositor's pipeline (once). */
int32_t brume_composite(BrumeRenderer *r, const float *surface_rgba, const float *distance_m, float *rgba, size_t floats);

/* The host's depth buffer instead of distances: window depth values in [0, 1], the clear value
 * (1, or 0 when reversed) taken as sky. */
#define BRUME_DEPTH_ZERO_TO_ONE 0      /* Vulkan, Direct3D, glClipControl(GL_ZERO_TO_ONE) */
#define BRUME_DEPTH_MINUS_ONE_TO_ONE 1 /* OpenGL's default clip range */

typedef struct BrumeDepthProjection {
    uint32_t struct_size; /* sizeof(BrumeDepthProjection) */
    uint32_t range;       /* BRUME_DEPTH_ZERO_TO_ONE or BRUME_DEPTH_MINUS_ONE_TO_ONE */
    uint32_t reversed;    /* 0: near -> 0, far -> 1; 1: near -> 1, far -> 0 */
    float near_m;         /* near plane, metres along the view axis, > 0 */
    float far_m;          /* far plane, > near_m; INFINITY for an infinite far plane */
} BrumeDepthProjection;

/* Fills *out from the host's projection matrix (column-major) in the given range. */
int32_t brume_depth_projection_from_matrix(const float projection[16], uint32_t range, BrumeDepthProjection *out);
int32_t brume_composite_depth(BrumeRenderer *r, const float *surface_rgba, const float *depth,
                              const BrumeDepthProjection *projection, float *rgba, size_t floats);
/* Asynchronous compositor frames, read with brume_read. The inputs are copied before these
 * return: the host may reuse its buffers at once. */
int32_t brume_submit_composite(BrumeRenderer *r, const float *surface_rgba, const float *distance_m, uint64_t *ticket);
int32_t brume_submit_composite_depth(BrumeRenderer *r, const float *surface_rgba, const float *depth,
                                     const BrumeDepthProjection *projection, uint64_t *ticket);

/* Zero-copy compositor frames on the host's own Vulkan memory. The host allocates three
 * buffers' memory on its device with VkExportMemoryAllocateInfo (handle type
 * VK_EXTERNAL_MEMORY_HANDLE_TYPE_OPAQUE_FD_BIT), exports each with vkGetMemoryFdKHR and hands
 * them over; brume imports them on its own device, which must be the same physical device and
 * driver (VkPhysicalDeviceIDProperties). brume owns the descriptors from the import call on,
 * whatever its result. Import one set per frame in flight. */
typedef struct BrumeSharedMemory {
    int32_t fd;                 /* opaque file descriptor of the allocation */
    uint32_t memory_type_index; /* the memory type it was allocated from */
    uint64_t size;              /* the allocation's size in bytes */
} BrumeSharedMemory;

typedef struct BrumeHostMemory {
    uint32_t struct_size; /* sizeof(BrumeHostMemory) */
    uint8_t device_uuid[16];
    uint8_t driver_uuid[16];
    BrumeSharedMemory surface;  /* RGBA32F, width*height*16 bytes, as brume_composite's surface_rgba */
    BrumeSharedMemory distance; /* float metres, width*height*4 bytes */
    BrumeSharedMemory output;   /* RGBA32F result, width*height*16 bytes: R, G, B; A = distance */
} BrumeHostMemory;

int32_t brume_import_host_memory(BrumeRenderer *r, const BrumeHostMemory *memory, uint32_t *id);
/* The host has finished writing surface and distance (its queue's work waited for) and leaves
 * the three allocations alone until brume_wait returns; then output holds the frame. The
 * host's values are not checked (that would read them): a NaN gives a NaN. */
int32_t brume_submit_composite_shared(BrumeRenderer *r, uint32_t id, uint64_t *ticket);
/* Waits for a frame without copying it anywhere. */
int32_t brume_wait(BrumeRenderer *r, uint64_t ticket);

/* Waits for the pixel records being built in the background (BrumeOpenOptions::pixel_records),
 * so that the next frame reads their lamps from them. A frame never waits for them itself: a
 * lamp is read from the slice tables until its record is done (seconds after the second frame
 * that finds it at the same pose against the camera). */
int32_t brume_wait_pixel_records(BrumeRenderer *r);

#ifdef __cplusplus
}
#endif

#endif
