// Airlight of a point light by the method the renderer compiled in: AIRLIGHT_METHOD 0 table
// (method_table.glsl), 1 march (method_march.glsl), 2 quad (method_quad.glsl), 3 the seed
// paper's polynomial (method_paper.glsl). Each defines
//   vec3 method_airlight(tp, h, r0, d, s, r1, I, sigma_t, sigma_s)
// from the ray-light geometry: tp (along the ray to the foot of the perpendicular), h (light to
// the ray's line), r0 (light to the eye), the end point d (INF for the sky), s = d - tp and r1
// (light to the end point). The probe passes geometry computed in f64; s and r1 come apart
// from d and tp so that a light within a hair of the surface keeps its digits.
#ifdef GREY_MEDIUM
const int channels = 1;  // the geometric part depends on sigma_t alone: once for a grey medium
#else
const int channels = 3;
#endif

#if AIRLIGHT_METHOD == 0
#include "method_table.glsl"
#elif AIRLIGHT_METHOD == 1
#include "method_march.glsl"
#elif AIRLIGHT_METHOD == 2
#include "method_quad.glsl"
#elif AIRLIGHT_METHOD == 3
#include "method_paper.glsl"
#endif

vec3 point_airlight_geometry(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    // A ray through the light itself (h = 0) has infinite airlight if the light is inside
    // [0, d]; keep h positive so that the result stays finite.
    h = max(h, max(1e-12 * r0, 1e-30));
    return method_airlight(tp, h, r0, d, s, r1, I, sigma_t, sigma_s);
}

// Airlight (rgb) of one point light at P along the ray eye + u v (v unit), u in [0, d].
vec3 point_airlight(vec3 eye, vec3 v, float d, vec3 P, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    vec3 delta = P - eye;
    float tp = dot(delta, v);
    float h = length(cross(delta, v));
    float s = d - tp;  // INF for the sky, unused there
    return point_airlight_geometry(tp, h, length(delta), d, s, length(vec2(s, h)), I, sigma_t, sigma_s);
}
