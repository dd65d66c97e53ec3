// What the scatter and walk passes share about a pixel: its distance along the ray, and whether
// its loops ran to the end.

// The distance along pixel px's ray, whose direction pixel_ray(px) has length len: from the
// depth attachment (infinite reversed-z: view distance = near / depth; INF where depth = 0, the
// sky), or in compositor mode (COMPOSITOR) the host's distance itself (docs/compositor.md).
float pixel_distance(uvec2 px, float len) {
#ifdef COMPOSITOR
    return texelFetch(depth_image, ivec2(px), 0).r;
#else
    float depth = texelFetch(depth_image, ivec2(px), 0).r;
    return depth > 0.0 ? frame.near / depth * len : INF;
#endif
}

// lavapipe (llvmpipe) ends every loop of an invocation silently once all its loops together
// have run 65535 iterations (LP_MAX_TGSI_LOOP_ITERATIONS, shared by every loop). A loop whose
// trip count the compiler cannot know, run after all the work, comes up short exactly when that
// budget ran out (two iterations suffice: the first always runs; light_count + 2 cost the point
// lights 25 %). The caller marks such a pixel -INF, which the host turns into an error instead
// of a wrong image (renderer.rs, LOOP_BUDGET_MARK).
bool loop_budget_left() {
    int two = min(int(frame.light_count), 0) + 2;  // 2, but not a constant the compiler could unroll
    int sentinel = 0;
    for (int k = 0; k < two; ++k) ++sentinel;
    return sentinel == two;
}
