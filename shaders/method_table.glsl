// Airlight of a point light from the baked tail table; the maths and its derivation are in
// crates/brume-tables/src/tail.rs and docs/method.md. With T = tan(alpha/2) and a = sigma_t h:
//   A = sigma_s I / h [ e^{-sigma_t r0} R(a, T0) - e^{-sigma_t (d + r1)} R(a, T1) ]
//   R(a, T) = S(a, T) q(T) / (a + k(T)),  q = 2 p / (1 + T^2),  k = 1 / ((1 + T^2) atan(1/T))
// S is the table, bilinear in (a smooth function of ln T, ln(a (1 + T))). TAIL_* are defined by the renderer;
// TAIL_LAYER is the layer of the scene's phase function in the table array (0 when pruned).

layout(set = 0, binding = TABLE_BINDING) uniform sampler2DArray tail_table;

float tail_q(float T) {
    float t2 = T * T;
    float inv = 1.0 / (1.0 + t2);
    return 2.0 * phase((1.0 - t2) * inv, 2.0 * t2 * inv, 2.0 * inv) * inv;
}

float tail_k(float T) {
    return 1.0 / ((1.0 + T * T) * atan(1.0 / T));
}

// Column of T: piecewise linear in ln T, denser inside [TAIL_LN_T_LO, TAIL_LN_T_HI] (see
// TailLayout in brume-tables/src/tail.rs).
float tail_column(float ln_t) {
    return TAIL_RHO_OUT * (ln_t - TAIL_LN_T_MIN) + (TAIL_RHO_IN - TAIL_RHO_OUT) * clamp(ln_t - TAIL_LN_T_LO, 0.0, TAIL_LN_T_HI - TAIL_LN_T_LO);
}

float tail_scaled(float a, float T) {
    float x = tail_column(log(T));
    float y = (log(a * (1.0 + T)) - TAIL_LN_A_MIN) / (TAIL_LN_A_MAX - TAIL_LN_A_MIN) * float(TAIL_NA - 1);
    // NaN (from log 0 - log 0) and -inf go to the first texel, +inf to the last.
    x = isnan(x) ? 0.0 : clamp(x, 0.0, float(TAIL_NT - 1));
    y = isnan(y) ? 0.0 : clamp(y, 0.0, float(TAIL_NA - 1));
    ivec2 i = min(ivec2(floor(vec2(x, y))), ivec2(TAIL_NT - 2, TAIL_NA - 2));
    vec2 f = vec2(x, y) - vec2(i);
    ivec3 t = ivec3(i, TAIL_LAYER);
    float s00 = texelFetch(tail_table, t, 0).r;
    float s10 = texelFetch(tail_table, t + ivec3(1, 0, 0), 0).r;
    float s01 = texelFetch(tail_table, t + ivec3(0, 1, 0), 0).r;
    float s11 = texelFetch(tail_table, t + ivec3(1, 1, 0), 0).r;
    return mix(mix(s00, s10, f.x), mix(s01, s11, f.x), f.y);
}

float tail_R(float a, float T) {
    return tail_scaled(a, T) * tail_q(T) / (a + tail_k(T));
}

// Integral of e^{-a (T - T0)} q(T) over [T0, T1] by 16-point Gauss-Legendre, for segments so
// short that the difference of two tails would lose digits.
const float GL_X[8] = float[8](0.0950125098, 0.281603551, 0.458016778, 0.617876244,
                               0.755404408, 0.865631202, 0.944575023, 0.989400935);
const float GL_W[8] = float[8](0.18945061, 0.182603415, 0.169156519, 0.149595989,
                               0.124628971, 0.0951585117, 0.0622535239, 0.0271524594);

float segment_integral(float a, float T0, float dT) {
    float half_width = 0.5 * dT;
    float sum = 0.0;
    for (int k = 0; k < 8; ++k) {
        float lo = half_width * (1.0 - GL_X[k]);  // T - T0 at the node left of the centre
        float hi = half_width * (1.0 + GL_X[k]);
        sum += GL_W[k] * (exp(-a * lo) * tail_q(T0 + lo) + exp(-a * hi) * tail_q(T0 + hi));
    }
    return sum * half_width;
}

// The table method (see airlight.glsl for the arguments).
vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    // T = (r + u - tp)/h at the two ends, each in the form that does not cancel.
    float T0 = tp > 0.0 ? h / (r0 + tp) : (r0 - tp) / h;
    bool finite_end = d < INF;
    float T1 = INF, dT = INF;
    if (finite_end) {
        r1 = max(r1, h);
        T1 = s >= 0.0 ? (r1 + s) / h : h / (r1 - s);
        // T1 - T0 = (r1 - r0 + d)/h = d (T0 + T1) / (r0 + r1), since r1 - r0 = d (d - 2 tp)/(r0 + r1):
        // no difference of near-equal numbers, even when the segment is a hair of a long ray.
        dT = d * (T0 + T1) / (r0 + r1);
    }
    // The geometric part depends on sigma_t alone: once for a grey medium (GREY_MEDIUM, set
    // when the three extinctions are equal), else per channel.
    vec3 per_h = vec3(0.0);  // (first - second) / h, per channel
    for (int c = 0; c < channels; ++c) {
        float st = sigma_t[c];
        float a = st * h;
        float e0 = exp(-st * r0);
        float first = e0 * tail_R(a, T0);
        float second = finite_end ? exp(-st * (d + r1)) * tail_R(a, T1) : 0.0;
        float seg = first - second;
        if (second > 0.5 * first) {
            seg = e0 * segment_integral(a, T0, dT);
        }
        per_h[c] = seg / h;
    }
#ifdef GREY_MEDIUM
    per_h = vec3(per_h[0]);
#endif
    return sigma_s * I * per_h;
}


#ifdef PROFILE_LIGHTS
#if AIRLIGHT_METHOD == 4
#include "method_circle.glsl"
#else
#include "method_cells.glsl"
#endif
#endif
