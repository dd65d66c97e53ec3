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

/* Loads the scene and builds the device, tables and pipelines. *out is NULL on failure. */
int32_t brume_open(const char *scene_toml_path, BrumeRenderer **out);
/* NULL is a no-op. */
void brume_close(BrumeRenderer *r);
const char *brume_last_error(void);
int32_t brume_size(const BrumeRenderer *r, uint32_t *width, uint32_t *height);
/* up: NULL for [0, 1, 0]; vfov_deg in (0, 180). */
int32_t brume_set_camera(BrumeRenderer *r, const float position[3], const float look_at[3], const float up[3], float vfov_deg);
/* aim: NULL keeps it; ignored for point lights. intensity_scale multiplies the scene's
 * intensity; 0 = off. */
int32_t brume_set_light(BrumeRenderer *r, uint32_t index, const float position[3], const float aim[3], float intensity_scale);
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

#ifdef __cplusplus
}
#endif

#endif
