#version 450
// Fogged colour: Lambertian surface lit by each point light through the medium
// (E = I cos(beta) / r^2 e^{-sigma_t r}), then attenuated towards the eye by e^{-sigma_t d}.
// No shadows. Surfaces are two-sided: the normal is turned to face the eye.
// The shaded point is rebuilt from the pixel's ray and the fragment's depth (depth = near / view
// distance) rather than interpolated: on long triangles clipped by the near plane an f32
// interpolated position is off by centimetres, and this way it lies on the very ray that the
// scatter pass and the CPU reference use.
#include "frame.glsl"

layout(location = 1) flat in vec3 normal;
layout(location = 2) flat in vec3 albedo;

layout(location = 0) out vec4 out_colour;

void main() {
    vec3 world_position = frame.eye.xyz + ray_through(gl_FragCoord.xy) * (frame.params.z / gl_FragCoord.z);
    vec3 to_eye = frame.eye.xyz - world_position;
    vec3 n = normalize(normal);
    if (dot(n, to_eye) < 0.0) n = -n;
    vec3 radiance = vec3(0.0);
    int count = int(frame.params.w);
    for (int i = 0; i < count; ++i) {
        vec3 l = frame.lights[i].position.xyz - world_position;
        float r = length(l);
        float cos_beta = max(dot(n, l) / r, 0.0);
        radiance += frame.lights[i].intensity.rgb * (cos_beta / (r * r)) * exp(-frame.sigma_t.rgb * r);
    }
    radiance *= albedo / PI;
    out_colour = vec4(radiance * exp(-frame.sigma_t.rgb * length(to_eye)), 1.0);
}
