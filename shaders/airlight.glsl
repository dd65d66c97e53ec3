// Airlight of a light by the method the renderer compiled in: the generated method.glsl includes
// the method's file for each light kind (brume-render/src/methods/: point_table.glsl,
// profile_cells.glsl, profile_circles.glsl, method_quad.glsl, method_march.glsl,
// method_paper.glsl). They define
//   vec3 method_airlight(tp, h, r0, d, s, r1, I, sigma_t, sigma_s)
// (and, for profile lights (PROFILE_LIGHTS), method_profile_airlight with the ray's v and h_hat
// in the light's frame, the profile's index and the scale on its candela)
// from the ray-light geometry: tp (along the ray to the foot of the perpendicular), h (light to
// the ray's line), r0 (light to the eye), the end point d (INF for the sky), s = d - tp and r1
// (light to the end point). The probe passes geometry computed in f64; s and r1 come apart
// from d and tp so that a light within a hair of the surface keeps its digits.
#ifdef GREY_MEDIUM
const int channels = 1;  // the geometric part depends on sigma_t alone: once for a grey medium
#else
const int channels = 3;
#endif

// The angular form's integrand at theta, per channel: e^{-sigma_t h (T - T0)} p(theta + pi/2) I(omega),
// with the exponent taken relative to its value at the eye (sigma_t r0, factored out by the
// caller), so that nothing underflows before the final scaling. I is the profile's candela
// towards omega(theta) = sin(theta) v - cos(theta) h_hat (vl, hl: in the light's frame), or 1
// when profile < 0 (a point light); `cell` is the direction's cell of the web when the caller
// knows it (x < 0: search for it).
vec3 angular_integrand(float theta, float h, float T0, vec3 sigma_t, vec3 vl, vec3 hl, int profile, ivec2 cell) {
    float sn = sin(theta);
    float cs = cos(theta);
    // f32 pi/2 is above pi/2: a node of a hair-thin piece at the sky's end can have cos < 0,
    // where the optical path T would turn negative; the integrand is 0 there (T = infinity).
    if (!(cs > 0.0)) return vec3(0.0);
    // cos(alpha) = -sin(theta); 1 + sin and 1 - sin without cancellation near -pi/2, pi/2.
    float one_plus = sn >= 0.0 ? 1.0 + sn : cs * cs / (1.0 - sn);
    float one_minus = sn <= 0.0 ? 1.0 - sn : cs * cs / (1.0 + sn);
    float T = one_plus / cs;
    float w = phase(-sn, one_plus, one_minus);
#ifdef PROFILE_LIGHTS
    if (profile >= 0) w *= profile_in_cell(profile, cell, sn * vl - cs * hl);
#endif
    vec3 out_value = vec3(0.0);
    for (int c = 0; c < channels; ++c) out_value[c] = exp(-sigma_t[c] * h * (T - T0)) * w;
    return out_value;
}

// T at the eye, (r0 - tp) / h, in the form that does not cancel.
float eye_T(float tp, float h, float r0) {
    return tp > 0.0 ? h / (r0 + tp) : (r0 - tp) / h;
}

#ifdef PROFILE_LIGHTS
// The ray eye + u v (v unit), u in [0, d], against profile light i: tp, h, r0, s = d - tp, r1,
// and v and h_hat (from the foot of the perpendicular towards the light) in the light's frame.
struct ProfileRay {
    float tp, h, r0, d, s, r1;
    vec3 vl, hl;
};
#endif

// The method's files for the light kinds compiled in (generated from its module in
// brume-render/src/methods/).
#include "method.glsl"

#ifdef POINT_LIGHTS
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

#endif

#ifdef PROFILE_LIGHTS
ProfileRay profile_ray(int i, vec3 eye, vec3 v, float d) {
    ProfileRay g;
    vec3 delta = frame.lights[i].position - eye;
    g.tp = dot(delta, v);
    vec3 c = cross(delta, v);
    float h = length(c);
    g.r0 = length(delta);
    g.d = d;
    g.s = d - g.tp;
    // h_hat = v x (delta x v) / h.
    vec3 h_hat = h > 0.0 ? cross(v, c) / h : normalize(abs(v.x) < 0.9 ? cross(v, vec3(1.0, 0.0, 0.0)) : cross(v, vec3(0.0, 1.0, 0.0)));
    g.r1 = length(vec2(g.s, h));
    g.h = max(h, max(1e-12 * g.r0, 1e-30));
    g.vl = light_local(i, v);
    g.hl = light_local(i, h_hat);
    return g;
}

// Airlight of profile light i along the ray eye + u v (v unit), u in [0, d].
vec3 profile_airlight(int i, vec3 eye, vec3 v, float d, vec3 sigma_t, vec3 sigma_s) {
#ifdef PIXEL_RECORDS_ONLY
    // The variant of the scatter pass without the slice tables' code, for a frame whose profile
    // lamps are all read from pixel records, apart from this loop (pixel_records.glsl), or
    // culled: none reaches here.
    return vec3(0.0);
#else
    ProfileRay g = profile_ray(i, eye, v, d);
#ifdef PROFILE_RAY_METHOD
    return method_profile_ray(i, eye, v, g, sigma_t, sigma_s);
#else
    return method_profile_airlight(g.tp, g.h, g.r0, g.d, g.s, g.r1, g.vl, g.hl, int(frame.lights[i].profile),
                                   frame.lights[i].intensity, sigma_t, sigma_s);
#endif
#endif
}
#endif

// The light loop's light at `position` without culling, and the lamps that the frame reads from
// pixel records outside that loop and the tile lists (pixel_records.glsl).
#ifdef PIXEL_RECORDS
#define UNCULLED_LIGHT(position) unrecorded_light(uint(position))
#define RECORDED_LAMPS recorded_lamp_count()
#else
#define UNCULLED_LIGHT(position) int(position)
#define RECORDED_LAMPS 0u
#endif
