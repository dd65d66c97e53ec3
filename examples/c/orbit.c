/* A small brume client: opens a scene, moves the camera and light 0 over three frames, renders
 * each, and writes it as a PFM image (PREFIX_N.pfm). Then checks that bad calls fail cleanly and
 * leave the renderer usable. Exit 0 when all went as expected. */
#include "brume.h"
#include "expect.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: orbit SCENE.toml PREFIX\n");
        return 2;
    }
    BrumeRenderer *r = NULL;
    if (brume_open(argv[1], &r) != BRUME_OK) {
        fprintf(stderr, "brume_open: %s\n", brume_last_error());
        return 1;
    }
    uint32_t w = 0, h = 0;
    brume_size(r, &w, &h);
    size_t n = (size_t)w * h * 4;
    float *rgba = malloc(n * sizeof(float));
    for (int frame = 0; frame < 3; ++frame) {
        float eye[3] = {0.0f, 1.2f, -2.0f * frame};
        float look[3] = {0.0f, 1.0f, -50.0f - 2.0f * frame};
        float lamp[3] = {3.0f, 5.0f, -30.0f + 4.0f * frame};
        if (brume_set_camera(r, eye, look, NULL, 45.0f) || brume_set_light(r, 0, lamp, NULL, 1.0f + frame) ||
            brume_set_visibility(r, 100.0f - 20.0f * frame) || brume_render(r, rgba, n)) {
            fprintf(stderr, "frame %d: %s\n", frame, brume_last_error());
            return 1;
        }
        char name[4096];
        snprintf(name, sizeof name, "%s_%d.pfm", argv[2], frame);
        FILE *f = fopen(name, "wb");
        if (!f) return 1;
        fprintf(f, "PF\n%u %u\n-1.0\n", w, h);
        /* PFM rows run bottom to top. */
        for (uint32_t y = 0; y < h; ++y)
            for (uint32_t x = 0; x < w; ++x) fwrite(&rgba[((size_t)(h - 1 - y) * w + x) * 4], sizeof(float), 3, f);
        fclose(f);
        printf("frame %d written\n", frame);
    }
    int bad = 0;
    float ok3[3] = {0.0f, 1.0f, 0.0f}, nan3[3] = {NAN, 1.0f, 0.0f}, ahead[3] = {0.0f, 1.0f, -10.0f};
    bad += expect_error(brume_render(NULL, rgba, n), "NULL renderer");
    bad += expect_error(brume_render(r, NULL, n), "NULL buffer");
    bad += expect_error(brume_render(r, rgba, n - 1), "buffer too small");
    bad += expect_error(brume_set_light(r, 99, ok3, NULL, 1.0f), "light index out of range");
    bad += expect_error(brume_set_camera(r, nan3, ahead, NULL, 45.0f), "NaN camera");
    bad += expect_error(brume_set_light(r, 0, nan3, NULL, 1.0f), "NaN light");
    bad += expect_error(brume_set_camera(r, ok3, ahead, NULL, 180.0f), "field of view of 180");
    bad += expect_error(brume_set_camera(r, ok3, ahead, NULL, 0.0f), "field of view of 0");
    bad += expect_error(brume_set_visibility(r, 0.0f), "visibility 0");
    bad += expect_error(brume_set_visibility(r, -5.0f), "negative visibility");
    bad += expect_error(brume_set_camera(r, ok3, NULL, NULL, 45.0f), "NULL look_at");
    bad += expect_error(brume_size(NULL, &w, &h), "NULL renderer for size");
    BrumeRenderer *none = NULL;
    bad += expect_error(brume_open("/nonexistent/scene.toml", &none), "missing scene");
    bad += expect_error(brume_open(NULL, &none), "NULL path");
    /* Still usable after the failed calls: the state of frame 2. */
    if (brume_render(r, rgba, n) != BRUME_OK) {
        fprintf(stderr, "render after errors: %s\n", brume_last_error());
        return 1;
    }
    /* Asynchronous: two frames in flight (frame 2's state, then frame 1's), read in order; each
     * equals its synchronous render. */
    float *sync1 = malloc(n * sizeof(float)), *async2 = malloc(n * sizeof(float)), *async1 = malloc(n * sizeof(float));
    float eye1[3] = {0.0f, 1.2f, -2.0f}, look1[3] = {0.0f, 1.0f, -52.0f}, lamp1[3] = {3.0f, 5.0f, -26.0f};
    uint64_t t2 = 0, t1 = 0;
    if (brume_submit_render(r, &t2)) return fprintf(stderr, "submit: %s\n", brume_last_error()), 1;
    brume_set_camera(r, eye1, look1, NULL, 45.0f);
    brume_set_light(r, 0, lamp1, NULL, 2.0f);
    brume_set_visibility(r, 80.0f);
    if (brume_submit_render(r, &t1)) return fprintf(stderr, "submit: %s\n", brume_last_error()), 1;
    bad += expect_error(brume_read(r, t2, async2, n - 1), "read into a buffer too small");
    if (brume_read(r, t2, async2, n) || brume_read(r, t1, async1, n)) return fprintf(stderr, "read: %s\n", brume_last_error()), 1;
    bad += expect_error(brume_read(r, t1, async1, n), "read a frame twice");
    if (brume_render(r, sync1, n)) return fprintf(stderr, "render: %s\n", brume_last_error()), 1;
    if (memcmp(sync1, async1, n * sizeof(float)) != 0 || memcmp(rgba, async2, n * sizeof(float)) != 0) {
        fprintf(stderr, "asynchronous frames differ from synchronous ones\n");
        return 1;
    }
    printf("asynchronous frames equal synchronous ones\n");
    free(sync1);
    free(async1);
    free(async2);
    brume_close(r);
    brume_close(NULL);
    free(rgba);
    return bad ? 1 : 0;
}
