#ifndef CULL_GLSL
#define CULL_GLSL
// A pixel's tile list (crates/brume-render/src/cull.rs, `build`): its first entry and its
// length, for the pixel px at distance d. One list per tile and depth bucket (DEPTH_BUCKETS;
// CULL_BUCKET_OF_D counts the bucket depths d lies beyond); `heads` is 0 for the airlight
// lists, CULL_SURFACE_HEADS for the surface lists that follow them. d is f32: a pixel at
// 3.0000001 m rounded to 3 would use the 3 m list; the bounds' 1e-9 slack and the next f32
// above each bound leave room far beyond that. Each entry is the light's index, then the bits
// of the f32 bound of the lights after it.
// Entry `at` of the tile lists. They are a texel buffer of R32UI, not a storage buffer: on
// lavapipe a storage buffer's load is a loop over the group's invocations, and each light of a
// pixel's list costs two of these (docs/culling.md, "The tile lists as a texel buffer").
uint cull_entry(uint at) {
    return texelFetch(tile_lights, int(at)).x;
}

uvec2 cull_list(uvec2 px, float d, uint heads) {
    uint bucket = CULL_BUCKET_OF_D;
    uint list = heads + ((px.y / CULL_TILE) * CULL_TILES_X + px.x / CULL_TILE) * CULL_BUCKETS + bucket;
    return uvec2(cull_entry(2u * list), cull_entry(2u * list + 1u));
}
#endif
