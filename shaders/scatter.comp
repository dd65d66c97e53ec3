#version 450
// Scatter pass: for each pixel, the distance d along its ray from the depth attachment
// (infinite reversed-z: view distance = near / depth; d = INF where depth = 0, the sky), and the
// airlight of every light added to the fogged colour.
#define TABLE_BINDING 3
#define PROFILE_BINDING 6
#define CIRCLE_BINDING 7
#include "frame.glsl"
#include "phase.glsl"
#ifdef PROFILE_LIGHTS
#include "profile.glsl"
#endif
#include "airlight.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 1) uniform sampler2D depth_image;
layout(set = 0, binding = 2) uniform sampler2D surface_image;
layout(set = 0, binding = 4, rgba32f) uniform writeonly image2D out_final;   // rgb, a = d
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D out_airlight;

void main() {
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x >= uint(frame.params.x) || px.y >= uint(frame.params.y)) return;
    vec3 dir = pixel_ray(px);
    float len = length(dir);
    vec3 v = dir / len;
    float depth = texelFetch(depth_image, ivec2(px), 0).r;
    float d = depth > 0.0 ? frame.params.z / depth * len : INF;
    vec3 surface = texelFetch(surface_image, ivec2(px), 0).rgb;
    vec3 air = vec3(0.0);
    int count = int(frame.params.w);
    // Only the light kinds the scene has are compiled (POINT_LIGHTS, PROFILE_LIGHTS).
    for (int i = 0; i < count; ++i) {
#ifdef PROFILE_LIGHTS
#ifdef POINT_LIGHTS
        if (frame.lights[i].position.w > 0.5)
#endif
        {
            air += profile_airlight(i, frame.eye.xyz, v, d, frame.sigma_t.rgb, frame.sigma_s.rgb);
            continue;
        }
#endif
#ifdef POINT_LIGHTS
        air += point_airlight(frame.eye.xyz, v, d, frame.lights[i].position.xyz,
                              frame.lights[i].intensity.rgb, frame.sigma_t.rgb, frame.sigma_s.rgb);
#endif
    }
    imageStore(out_final, ivec2(px), vec4(surface + air, d));
    imageStore(out_airlight, ivec2(px), vec4(air, 0.0));
}
