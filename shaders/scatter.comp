#version 450
// Scatter pass: for each pixel, the distance d along its ray from the depth attachment
// (pixel.glsl), and the airlight of every light added to the fogged colour (with slice tables,
// the cell walks that some rays need are left to the walk pass: walk.comp). In compositor mode
// (COMPOSITOR) d and the unattenuated surface radiance come from the host instead
// (docs/compositor.md).
// Its bindings (frame data, depth_image, surface_image, out_final: rgb and a = d, out_airlight,
// the profile webs and the method's tables) are declared in the generated interface.glsl.
#include "interface.glsl"
#include "frame.glsl"
#include "phase.glsl"
#ifdef PROFILE_LIGHTS
#include "profile.glsl"
#endif
#ifdef WALK_LIST
#include "walk_list.glsl"
#endif
#include "airlight.glsl"
#include "pixel.glsl"
#ifdef CULL
#include "cull.glsl"
#endif

layout(local_size_x = GROUP_SIZE, local_size_y = GROUP_SIZE) in;

#ifndef CULL
// Without culling the lights are evaluated in batches of dispatches (passes/scatter.rs,
// LIGHTS_PER_DISPATCH: lavapipe's loop budget, below): this one's lights are [first, end), and a
// batch after the first starts from what the batches before it wrote to out_airlight.
layout(push_constant) uniform LightBatch {
    uint first;
    uint end;
} batch;
#endif

// The airlight of light i along the unit ray v to distance d. Only the light kinds the scene
// has are compiled (POINT_LIGHTS, PROFILE_LIGHTS).
vec3 airlight_of(int i, vec3 v, float d) {
#ifdef PROFILE_LIGHTS
#ifdef POINT_LIGHTS
    if (frame.lights[i].kind == LIGHT_PROFILE)
#endif
        return profile_airlight(i, frame.eye.xyz, v, d, frame.sigma_t.rgb, frame.sigma_s.rgb);
#endif
#ifdef POINT_LIGHTS
    return point_airlight(frame.eye.xyz, v, d, frame.lights[i].position, frame.lights[i].intensity, frame.sigma_t.rgb,
                          frame.sigma_s.rgb);
#endif
#if !defined(POINT_LIGHTS) && !defined(PROFILE_LIGHTS)
    return vec3(0.0);
#endif
}

void main() {
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x >= frame.width || px.y >= frame.height) return;
    vec3 dir = pixel_ray(px);
    float len = length(dir);
    vec3 v = dir / len;
    float d = pixel_distance(px, len);
#ifdef COMPOSITOR
    // Compositor mode: surface_image holds the host's radiance leaving the surface towards the
    // eye, to be attenuated here. min() keeps a clear channel (sigma_t = 0) from 0 * INF: its sky
    // stays visible.
    vec3 surface = texelFetch(surface_image, ivec2(px), 0).rgb * exp(-frame.sigma_t.rgb * min(d, FLT_MAX));
#else
    vec3 surface = texelFetch(surface_image, ivec2(px), 0).rgb;
#endif
    vec3 air = vec3(0.0);
    int i = 0;
    bool lights_done;
#ifdef CULL
#ifdef PIXEL_RECORDS
    // The lamps read from pixel records, which the tile lists leave out.
    air = recorded_lamps_airlight(frame.eye.xyz, v, d, frame.sigma_s.rgb);
#endif
    // The tile's lights, the largest bound on their airlight first; stop once the bound of what
    // is left is at most CULL_EPSILON of what the pixel has (cull.glsl).
    uvec2 list = cull_list(px, d, 0u);
    uint base = list.x;
    int count = int(list.y);
    bool stopped = false;
    // (Both light loops test their condition at the end, under an if: llvmpipe leaves a loop
    // only at its end, once no lane is left in it, so a for loop runs its body once more with
    // every lane masked off, the cost of one more light: below.)
    if (i < count) {
        do {
            uint entry = base + 2u * uint(i);
#ifdef WALK_LIST
            walk_position = uint(i);
#endif
            air += airlight_of(int(cull_entry(entry)), v, d);
            vec3 total = surface + air;
            if (uintBitsToFloat(cull_entry(entry + 1u)) <= CULL_EPSILON * min(total.r, min(total.g, total.b))) {
                stopped = true;
                break;
            }
            ++i;
        } while (i < count);
    }
    lights_done = stopped || i == count;
    // (The walk pass takes the lamps read from records off again: walk.comp.)
    float evaluated = float(stopped ? i + 1 : i) + float(RECORDED_LAMPS);
#else
    // The lights of the loop (those not read from pixel records) at [first, end).
    int count = int(min(batch.end, frame.light_count - RECORDED_LAMPS));
    i = int(batch.first);
    float evaluated = 0.0;
    if (i > 0) {
        // The same sum, in the same order, as one loop over all the lights.
        vec4 before = imageLoad(out_airlight, ivec2(px));
        air = before.rgb;
        evaluated = before.a;
    }
#ifdef PIXEL_RECORDS
    else {
        // The first batch adds the lamps read from pixel records.
        air = recorded_lamps_airlight(frame.eye.xyz, v, d, frame.sigma_s.rgb);
        evaluated = float(RECORDED_LAMPS);
    }
#endif
    evaluated += float(max(count - i, 0));
    // (Tested at the end, as above: a for loop here cost the street with one point light 71 ms
    // against 55 ms this way, with seven 147 against 127 ms; docs/culling.md, "A loop's last
    // trip".)
    if (i < count) {
        do {
#ifdef WALK_LIST
            walk_position = uint(i);
#endif
            air += airlight_of(UNCULLED_LIGHT(i), v, d);
            ++i;
        } while (i < count);
    }
    lights_done = i >= count;
#endif
    // A pixel whose loops ran out of lavapipe's budget (pixel.glsl), or whose cell walk was cut
    // short by its own cap, is marked -INF: the host turns it into an error, not a wrong image.
    bool complete = lights_done && loop_budget_left();
#ifdef CELL_MAX_PIECES
    complete = complete && !cell_walk_cut_short;
#endif
    if (!complete) {
        surface = vec3(-INF);
        air = vec3(-INF);
    }
    imageStore(out_final, ivec2(px), vec4(surface + air, d));
    imageStore(out_airlight, ivec2(px), vec4(air, evaluated));
#ifdef WALK_LIST
    // The walks this pixel left to the walk pass (a marked pixel stays marked).
    if (complete) walk_list_pixel(px);
#endif
}
