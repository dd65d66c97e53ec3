// The list of cell walks that the scatter pass leaves to the walk pass (walk.comp; WALK_LIST:
// slice tables with profile lights; docs/method.md, "The walks in a pass of their own"). On
// lavapipe the scatter pass ran the walk's code once, masked, in every group of pixels for every
// slice lamp, even where no pixel walked; the walk pass runs it for the listed pixels only.
// walk_pixels.data: [0, 3) the walk pass's dispatch (groups), [3] the pixels listed, [4]
// the items asked for (past the list's length where it filled up: the host then grows it for
// the next frames, Renderer::walk_room), then WALK_PIXEL_UINTS per listed pixel: x |
// y << 16, its last item (or WALK_NONE), and the light position from which the walk pass walks
// every profile light whole (WALK_NONE: none). walk_items.data: one walk each, (light position,
// bits of theta from, bits of theta to, the pixel's item before it). A light position is the
// light's index in a pass without culling and its place in the tile list in a culled one.
const uint WALK_NONE = 0xffffffffu;
const uint WALK_HEADER = 8u;
const uint WALK_PIXEL_UINTS = 3u;

uint walk_head = WALK_NONE;
uint walk_overflow = WALK_NONE;
uint walk_position = 0u;  // of the light the scatter pass is evaluating

// The walk of theta in [from, to] for the light at walk_position. Where the item list is full,
// that light and every profile light after it at this pixel are walked whole by the walk pass
// instead (walk_overflow; method_profile_ray then adds nothing of theirs): exact, only slower.
void walk_push(float from, float to) {
    if (walk_overflow != WALK_NONE) return;
    uint k = atomicAdd(walk_pixels.data[4], 1u);
    if (k >= uint(walk_items.data.length())) {
        walk_overflow = walk_position;
        return;
    }
    walk_items.data[k] = uvec4(walk_position, floatBitsToUint(from), floatBitsToUint(to), walk_head);
    walk_head = k;
}

// Lists pixel px for the walk pass if it has walks (once per pixel and dispatch, so the list
// holds at most one entry per pixel).
void walk_list_pixel(uvec2 px) {
    if (walk_head == WALK_NONE && walk_overflow == WALK_NONE) return;
    uint k = atomicAdd(walk_pixels.data[3], 1u);
    // The walk pass's groups: a row of up to WALK_MAX_GROUPS, then more rows (walk.comp).
    uint group = k / WALK_GROUP;
    if (k % WALK_GROUP == 0u && group < WALK_MAX_GROUPS) atomicAdd(walk_pixels.data[0], 1u);
    if (k % WALK_GROUP == 0u && group % WALK_MAX_GROUPS == 0u && group > 0u) atomicAdd(walk_pixels.data[1], 1u);
    uint at = WALK_HEADER + WALK_PIXEL_UINTS * k;
    walk_pixels.data[at] = px.x | (px.y << 16);
    walk_pixels.data[at + 1u] = walk_head;
    walk_pixels.data[at + 2u] = walk_overflow;
}
