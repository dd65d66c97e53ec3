// Per-frame data shared by the raster and scatter passes (std430, see brume-render/src/gpu_frame.rs).
#include "constants.glsl"
struct Light {
    vec4 position;   // xyz, metres; w: 0 point, 1 profile
    vec4 intensity;  // rgb: candela (point) or the scale on the profile's candela; w: profile index
    vec4 aim;        // profile lights: the photometric axis (unit)
    vec4 up;         // profile lights: up, orthogonal to aim (unit)
};

layout(std430, set = 0, binding = 0) readonly buffer FrameData {
    mat4 view_proj;      // world -> clip, infinite reversed-z (depth = near / view distance)
    vec4 eye;            // xyz
    vec4 right;          // camera right * tan(horizontal half-fov)
    vec4 up;             // camera up * tan(vertical half-fov)
    vec4 forward;        // unit view direction
    vec4 sigma_t;        // rgb extinction, 1/m
    vec4 sigma_s;        // rgb scattering, 1/m
    vec4 params;         // width, height, near plane, light count
    vec4 phase;          // model id (read only by the all-features variant), HG g, table layer
    Light lights[];
} frame;


// Direction through a point of the image in pixels (a pixel's centre is (i + 0.5, j + 0.5),
// j downwards); its forward component is 1, so view distance times it is the point.
vec3 ray_through(vec2 pixel_point) {
    vec2 ndc = pixel_point / frame.params.xy * 2.0 - 1.0;
    return frame.forward.xyz + ndc.x * frame.right.xyz - ndc.y * frame.up.xyz;
}

vec3 pixel_ray(uvec2 px) {
    return ray_through(vec2(px) + 0.5);
}
