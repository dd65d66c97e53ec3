#version 450
// Walk pass (WALK_LIST: slice tables with profile lights): the cell walks that the scatter pass
// listed (walk_list.glsl), one invocation per listed pixel, added to what the scatter pass wrote
// for it. Each walk is scaled as method_profile_ray scales its light's integral
// (profile_light_scale). It runs after each dispatch of the scatter pass, as an indirect
// dispatch of the groups that pass listed; its bindings are the scatter pass's (interface.glsl).
#include "interface.glsl"
#include "frame.glsl"
#include "phase.glsl"
#include "profile.glsl"
#include "walk_list.glsl"
#include "airlight.glsl"
#include "pixel.glsl"
#ifdef CULL
#include "cull.glsl"
#endif

layout(local_size_x = WALK_GROUP) in;

#ifndef CULL
// The scatter dispatch's lights [first, end) (scatter.comp).
layout(push_constant) uniform LightBatch {
    uint first;
    uint end;
} batch;
#endif

// The airlight of profile light i from the web walked over theta in [from, to] along the ray g.
vec3 walk_light(int i, ProfileRay g, float from, float to) {
    float T0 = eye_T(g.tp, g.h, g.r0);
    vec3 sigma_t = frame.sigma_t.rgb;
    vec3 walked = cell_walk(from, to, g.tp, g.h, T0, sigma_t, g.vl, g.hl, int(frame.lights[i].profile));
    return profile_light_scale(frame.lights[i].intensity, g.h, g.r0, sigma_t, frame.sigma_s.rgb) * walked;
}

// The walks of listed pixel k, added to its images (marked where lavapipe's loop budget ran out).
void walk_pixel(uint k) {
    uint at = WALK_HEADER + WALK_PIXEL_UINTS * k;
    uint packed = walk_pixels.data[at];
    uvec2 px = uvec2(packed & 0xffffu, packed >> 16);
    uint item = walk_pixels.data[at + 1u];
    uint overflow = walk_pixels.data[at + 2u];
    vec3 dir = pixel_ray(px);
    float len = length(dir);
    vec3 v = dir / len;
    float d = pixel_distance(px, len);
    vec4 air = imageLoad(out_airlight, ivec2(px));
#ifdef CULL
    // A position is a place in the pixel's tile list; the scatter pass evaluated air.a of them,
    // and the lamps read from pixel records before them.
    uint list = cull_list(px, d, 0u).x;
    uint end = uint(air.a) - RECORDED_LAMPS;
#define WALK_LIGHT_AT(position) int(cull_entry(list + 2u * (position)))
#else
    uint end = min(batch.end, frame.light_count - RECORDED_LAMPS);
#define WALK_LIGHT_AT(position) UNCULLED_LIGHT(position)
#endif
    vec3 sum = vec3(0.0);
    // (Both loops test their condition at the end, as the scatter pass's light loops do.)
    if (item != WALK_NONE) do {
        uvec4 w = walk_items.data[item];
        // An item of a light that the list filled up on: that light is walked whole below.
        if (w.x < overflow) {
            int i = WALK_LIGHT_AT(w.x);
            sum += walk_light(i, profile_ray(i, frame.eye.xyz, v, d), uintBitsToFloat(w.y), uintBitsToFloat(w.z));
        }
        item = w.w;
    } while (item != WALK_NONE);
    // The list was full: every profile light from that position on is walked whole, as `cells`
    // walks it (method_profile_ray added nothing of theirs).
    uint position = overflow;
    if (position < end) do {
        int i = WALK_LIGHT_AT(position);
#ifdef POINT_LIGHTS
        if (frame.lights[i].kind == LIGHT_PROFILE)
#endif
        {
            ProfileRay g = profile_ray(i, frame.eye.xyz, v, d);
            vec2 arc = cell_walk_arc(g.tp, g.h, g.d, g.s);
            sum += walk_light(i, g, arc.x, arc.y);
        }
        ++position;
    } while (position < end);
    // Marked where lavapipe's loop budget ran out (pixel.glsl) or a walk was cut short by its
    // own cap, as in scatter.comp.
    bool complete = loop_budget_left() && !cell_walk_cut_short;
    vec4 final_value = imageLoad(out_final, ivec2(px));
    vec3 add = complete ? sum : vec3(-INF);
    imageStore(out_final, ivec2(px), vec4(final_value.rgb + add, final_value.a));
    imageStore(out_airlight, ivec2(px), vec4(air.rgb + add, air.a));
}

void main() {
    // The groups are rows of WALK_MAX_GROUPS (walk_list_pixel).
    uint k = (gl_WorkGroupID.y * WALK_MAX_GROUPS + gl_WorkGroupID.x) * WALK_GROUP + gl_LocalInvocationID.x;
    if (k < walk_pixels.data[3]) walk_pixel(k);
}
