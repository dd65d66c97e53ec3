#version 450
// Fogged colour: Lambertian surface lit by each light through the medium
// (E = I cos(beta) / r^2 e^{-sigma_t r}, I sampled from the profile for profile lights), then attenuated towards the eye by e^{-sigma_t d}.
// No shadows. Surfaces are two-sided: the normal is turned to face the eye.
// The shaded point is where the pixel's ray meets the triangle's exact plane (face normal and a
// vertex, flat inputs), and that distance is written as the fragment's depth (near / view
// distance), which the scatter pass reads. An interpolated position, or the rasteriser's own
// depth, comes from vertices snapped to 1/256 pixel: at grazing incidence far away that moves
// the hit by centimetres along the ray (1e-2 errors seen 200 m out); the plane does not.
#include "interface.glsl"
#include "frame.glsl"
#ifdef PROFILE_LIGHTS
#include "profile.glsl"
#endif
#ifdef CULL
#include "cull.glsl"
#endif

layout(location = 0) flat in vec3 plane_point;
layout(location = 1) flat in vec3 normal;
layout(location = 2) flat in vec3 albedo;

layout(location = 0) out vec4 out_colour;

// The light that light i brings to the point p of normal n (I cos(beta) / r^2 e^{-sigma_t r}).
vec3 surface_light(int i, vec3 p, vec3 n) {
    vec3 l = frame.lights[i].position - p;
    float r = length(l);
    float cos_beta = max(dot(n, l) / r, 0.0);
    vec3 I = frame.lights[i].intensity;
#ifdef PROFILE_LIGHTS
    // A profile light's candela towards this point (light to point: -l).
#ifdef POINT_LIGHTS
    if (frame.lights[i].kind == LIGHT_PROFILE)
#endif
        I *= profile_at(int(frame.lights[i].profile), light_local(i, -l));
#endif
    return I * (cos_beta / (r * r)) * exp(-frame.sigma_t.rgb * r);
}

void main() {
    vec3 dir = ray_through(gl_FragCoord.xy);
    float facing = dot(normal, dir);
    float view_distance = dot(normal, plane_point - frame.eye.xyz) / facing;
    // Edge-on or behind: keep the rasteriser's depth.
    if (!(abs(facing) > 1e-12 && view_distance >= frame.near)) view_distance = frame.near / gl_FragCoord.z;
    gl_FragDepth = frame.near / view_distance;
    vec3 world_position = frame.eye.xyz + dir * view_distance;
    vec3 to_eye = frame.eye.xyz - world_position;
    vec3 n = normalize(normal);
    if (dot(n, to_eye) < 0.0) n = -n;
    vec3 radiance = vec3(0.0);
    vec3 to_eye_attenuation = exp(-frame.sigma_t.rgb * length(to_eye));
#ifdef CULL
    // The tile's lights, the largest bound on the light they bring to a surface first; stop once
    // the bound of what is left is at most CULL_SURFACE_EPSILON of what this point sends to the
    // eye so far (cull.glsl). Its depth bucket is the scatter pass's.
    uvec2 list = cull_list(uvec2(gl_FragCoord.xy), view_distance, CULL_SURFACE_HEADS);
    uint base = list.x;
    int count = int(list.y);
    int evaluated = count;
    for (int j = 0; j < count; ++j) {
        uint entry = base + 2u * uint(j);
        radiance += surface_light(int(cull_entry(entry)), world_position, n);
        vec3 seen = radiance * to_eye_attenuation;
        if (uintBitsToFloat(cull_entry(entry + 1u)) <= CULL_SURFACE_EPSILON * min(seen.r, min(seen.g, seen.b))) {
            evaluated = j + 1;
            break;
        }
    }
#else
    int evaluated = int(frame.light_count);
    for (int i = 0; i < evaluated; ++i) radiance += surface_light(i, world_position, n);
#endif
    radiance *= albedo / PI;
    // Alpha: how many lights lit this point (the scatter pass reads only the colour).
    out_colour = vec4(radiance * to_eye_attenuation, float(evaluated));
}
