/* A host compositing onto its own image: brume adds the fog to the host's surfaces.
 *
 * usage: composite SCENE.toml DIR
 *
 * DIR holds the host's frame as raw little-endian floats, top row first: surface.f32 (RGBA:
 * radiance leaving each surface towards the eye, before any attenuation), distance.f32
 * (metres along each ray, +inf for sky) and depth_K.f32, the same depths as a depth buffer in
 * each convention K of CONVENTIONS below. The program opens the scene in compositor mode,
 * composites the frame from metres, from each depth buffer, with the camera given as matrices,
 * and asynchronously, writing each result to DIR as RGBA floats; then checks that bad calls
 * fail cleanly and leave the renderer usable. Exit 0 when all went as expected. */
#include "brume.h"
#include "expect.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The depth conventions of depth_K.f32: range, reversed, near, far. */
static const BrumeDepthProjection CONVENTIONS[] = {
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_ZERO_TO_ONE, 0, 0.05f, 400.0f},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_ZERO_TO_ONE, 0, 0.05f, INFINITY},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_ZERO_TO_ONE, 1, 0.05f, 400.0f},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_ZERO_TO_ONE, 1, 0.05f, INFINITY},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_MINUS_ONE_TO_ONE, 0, 0.05f, 400.0f},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_MINUS_ONE_TO_ONE, 0, 0.05f, INFINITY},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_MINUS_ONE_TO_ONE, 1, 0.05f, 400.0f},
    {sizeof(BrumeDepthProjection), BRUME_DEPTH_MINUS_ONE_TO_ONE, 1, 0.05f, INFINITY},
};
#define N_CONVENTIONS (sizeof CONVENTIONS / sizeof CONVENTIONS[0])

static float *read_floats(const char *dir, const char *name, size_t count) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    float *v = malloc(count * sizeof(float));
    if (!f || fread(v, sizeof(float), count, f) != count) {
        fprintf(stderr, "cannot read %zu floats from %s\n", count, path);
        exit(1);
    }
    fclose(f);
    return v;
}

static void write_floats(const char *dir, const char *name, const float *v, size_t count) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(v, sizeof(float), count, f) != count) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(1);
    }
    fclose(f);
}

/* glm::lookAt and a Vulkan-style reversed, infinite perspective with y flipped, column-major. */
static void look_at(const float eye[3], const float centre[3], float m[16]) {
    float f[3] = {centre[0] - eye[0], centre[1] - eye[1], centre[2] - eye[2]};
    float fl = sqrtf(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    for (int k = 0; k < 3; ++k) f[k] /= fl;
    float s[3] = {-f[2], 0.0f, f[0]}; /* f x (0, 1, 0) */
    float sl = sqrtf(s[0] * s[0] + s[2] * s[2]);
    s[0] /= sl, s[2] /= sl;
    float u[3] = {s[1] * f[2] - s[2] * f[1], s[2] * f[0] - s[0] * f[2], s[0] * f[1] - s[1] * f[0]};
    float v[16] = {s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0,
                   -(s[0] * eye[0] + s[1] * eye[1] + s[2] * eye[2]), -(u[0] * eye[0] + u[1] * eye[1] + u[2] * eye[2]),
                   f[0] * eye[0] + f[1] * eye[1] + f[2] * eye[2], 1};
    memcpy(m, v, sizeof v);
}

static void reversed_infinite(float vfov_deg, float aspect, float near_m, float m[16]) {
    float t = tanf(vfov_deg * 3.14159265358979f / 360.0f);
    memset(m, 0, 16 * sizeof(float));
    m[0] = 1.0f / (aspect * t);
    m[5] = -1.0f / t; /* Vulkan's y points down */
    m[11] = -1.0f;
    m[14] = near_m;
}

#define CHECK(call)                                                              \
    do {                                                                         \
        if ((call) != BRUME_OK) {                                                \
            fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, #call, brume_last_error()); \
            return 1;                                                            \
        }                                                                        \
    } while (0)

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: composite SCENE.toml DIR\n");
        return 2;
    }
    const char *dir = argv[2];
    BrumeOpenOptions options = {sizeof(BrumeOpenOptions), BRUME_MODE_COMPOSITOR, 2};
    BrumeRenderer *r = NULL;
    CHECK(brume_open_with(argv[1], &options, &r));
    uint32_t w = 0, h = 0;
    CHECK(brume_size(r, &w, &h));
    size_t pixels = (size_t)w * h, n = pixels * 4;
    float *surface = read_floats(dir, "surface.f32", n), *distance = read_floats(dir, "distance.f32", pixels);
    float *rgba = malloc(n * sizeof(float)), *again = malloc(n * sizeof(float));

    CHECK(brume_composite(r, surface, distance, rgba, n));
    write_floats(dir, "composite.f32", rgba, n);
    for (size_t k = 0; k < N_CONVENTIONS; ++k) {
        char name[64];
        snprintf(name, sizeof name, "depth_%zu.f32", k);
        float *depth = read_floats(dir, name, pixels);
        CHECK(brume_composite_depth(r, surface, depth, &CONVENTIONS[k], again, n));
        snprintf(name, sizeof name, "composite_depth_%zu.f32", k);
        write_floats(dir, name, again, n);
        free(depth);
    }
    printf("composited from metres and from %zu depth conventions\n", N_CONVENTIONS);

    /* The projection matrix's own depth convention, read back. */
    float view[16], proj[16];
    const float eye[3] = {0.0f, 1.2f, 0.0f}, centre[3] = {0.0f, 1.0f, -50.0f};
    look_at(eye, centre, view);
    reversed_infinite(45.0f, (float)w / (float)h, 0.05f, proj);
    BrumeDepthProjection from_matrix;
    CHECK(brume_depth_projection_from_matrix(proj, BRUME_DEPTH_ZERO_TO_ONE, &from_matrix));
    if (!from_matrix.reversed || !isinf(from_matrix.far_m) || fabsf(from_matrix.near_m - 0.05f) > 1e-6f) {
        fprintf(stderr, "the matrix's convention read back as reversed %u, near %g, far %g\n", from_matrix.reversed,
                from_matrix.near_m, from_matrix.far_m);
        return 1;
    }
    /* The scene's camera as the host's matrices. */
    CHECK(brume_set_camera_matrices(r, view, proj));
    CHECK(brume_composite(r, surface, distance, again, n));
    write_floats(dir, "composite_matrices.f32", again, n);

    /* Asynchronous: two frames in flight (the second in thicker fog), read in order, each equal
     * to its synchronous composite. */
    float *async1 = malloc(n * sizeof(float)), *async2 = malloc(n * sizeof(float)), *sync2 = malloc(n * sizeof(float));
    float *depth3 = read_floats(dir, "depth_3.f32", pixels);
    uint64_t t1 = 0, t2 = 0;
    CHECK(brume_submit_composite(r, surface, distance, &t1));
    CHECK(brume_set_visibility(r, 60.0f));
    CHECK(brume_submit_composite_depth(r, surface, depth3, &CONVENTIONS[3], &t2));
    CHECK(brume_read(r, t1, async1, n));
    CHECK(brume_read(r, t2, async2, n));
    CHECK(brume_composite_depth(r, surface, depth3, &CONVENTIONS[3], sync2, n));
    if (memcmp(async1, again, n * sizeof(float)) != 0 || memcmp(async2, sync2, n * sizeof(float)) != 0) {
        fprintf(stderr, "asynchronous composites differ from synchronous ones\n");
        return 1;
    }
    printf("asynchronous composites equal synchronous ones\n");

    int bad = 0;
    BrumeRenderer *none = NULL;
    BrumeOpenOptions old = {4, BRUME_MODE_COMPOSITOR, 2}, odd = {sizeof(BrumeOpenOptions), 7, 2},
                     many = {sizeof(BrumeOpenOptions), BRUME_MODE_COMPOSITOR, 9};
    bad += expect_error(brume_open_with(argv[1], &old, &none), "options struct too small");
    bad += expect_error(brume_open_with(argv[1], &odd, &none), "unknown mode");
    bad += expect_error(brume_open_with(argv[1], &many, &none), "9 frames in flight");
    bad += expect_error(brume_composite(r, NULL, distance, rgba, n), "NULL surface");
    bad += expect_error(brume_composite(r, surface, NULL, rgba, n), "NULL distance");
    bad += expect_error(brume_composite(r, surface, distance, rgba, n - 1), "output too small");
    float keep = distance[7];
    distance[7] = NAN;
    bad += expect_error(brume_composite(r, surface, distance, rgba, n), "NaN distance");
    distance[7] = -1.0f;
    bad += expect_error(brume_composite(r, surface, distance, rgba, n), "negative distance");
    distance[7] = keep;
    keep = surface[9];
    surface[9] = INFINITY;
    bad += expect_error(brume_composite(r, surface, distance, rgba, n), "infinite surface radiance");
    surface[9] = keep;
    float *depth = read_floats(dir, "depth_0.f32", pixels);
    BrumeDepthProjection small = CONVENTIONS[0], range = CONVENTIONS[0], near0 = CONVENTIONS[0];
    small.struct_size = 8, range.range = 5, near0.near_m = 0.0f;
    bad += expect_error(brume_composite_depth(r, surface, depth, NULL, rgba, n), "NULL projection");
    bad += expect_error(brume_composite_depth(r, surface, depth, &small, rgba, n), "projection struct too small");
    bad += expect_error(brume_composite_depth(r, surface, depth, &range, rgba, n), "unknown depth range");
    bad += expect_error(brume_composite_depth(r, surface, depth, &near0, rgba, n), "near plane at 0");
    depth[3] = 1.5f;
    bad += expect_error(brume_composite_depth(r, surface, depth, &CONVENTIONS[0], rgba, n), "depth value 1.5");
    float scaled[16];
    memcpy(scaled, view, sizeof scaled);
    scaled[0] *= 2.0f;
    bad += expect_error(brume_set_camera_matrices(r, scaled, proj), "view matrix with scale");
    float off_axis[16];
    memcpy(off_axis, proj, sizeof off_axis);
    off_axis[8] = 0.3f;
    bad += expect_error(brume_set_camera_matrices(r, view, off_axis), "off-axis projection");
    bad += expect_error(brume_depth_projection_from_matrix(proj, BRUME_DEPTH_ZERO_TO_ONE, NULL), "NULL out");
    bad += expect_error(brume_submit_composite(r, surface, distance, NULL), "NULL ticket");
    bad += expect_error(brume_read(r, 12345, rgba, n), "ticket of no frame");
    /* Still usable, and unchanged: the frame of the matrices' camera in 60 m fog, again. */
    CHECK(brume_composite_depth(r, surface, depth3, &CONVENTIONS[3], rgba, n));
    if (memcmp(rgba, sync2, n * sizeof(float)) != 0) {
        fprintf(stderr, "the renderer changed after the failed calls\n");
        return 1;
    }
    printf("usable and unchanged after the refused calls\n");
    /* brume's own raster pass on the same renderer: its pipeline is built on first use. */
    CHECK(brume_render(r, rgba, n));
    printf("standalone frame from a renderer opened as a compositor\n");
    brume_close(r);
    free(surface), free(distance), free(rgba), free(again), free(async1), free(async2), free(sync2), free(depth), free(depth3);
    return bad ? 1 : 0;
}
