// What the scatter and walk passes read of a pixel: its distance along the ray.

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
