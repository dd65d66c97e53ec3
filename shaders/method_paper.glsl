// paper-taylor:N and paper-fit:N, the seed paper's method as written (Lecocq et al. 3.1):
//   A = sigma_s I / h  e^{-sigma_t tp}  sum_k c_k(a) [theta^{k+1} / (k+1)]_{theta0}^{theta1},
// with c_k(a) (a = sigma_t h) tabulated against ln a (PAPER_*: defined by the renderer) and
// linearly interpolated. The e^{-sigma_t tp} factor is kept as the paper gives it: it overflows
// f32 once -sigma_t tp > 88 (docs/stability.md shows where). paper_table (sampler2DArray) is
// declared in the generated interface.glsl.

vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    float theta0 = atan(-tp, h);
    float theta1 = d < INF ? atan(s, h) : 0.5 * PI;
    vec3 per_h = vec3(0.0);
    for (int c = 0; c < channels; ++c) {
        float a = sigma_t[c] * h;
        float y = (log(a) - PAPER_LN_A_MIN) / (PAPER_LN_A_MAX - PAPER_LN_A_MIN) * float(PAPER_NA - 1);
        y = isnan(y) ? 0.0 : clamp(y, 0.0, float(PAPER_NA - 1));
        int j = min(int(floor(y)), PAPER_NA - 2);
        float f = y - float(j);
        float sum = 0.0;
        float p0 = theta0, p1 = theta1;  // theta^{k+1}
        for (int k = 0; k <= PAPER_N; ++k) {
            float ck = mix(texelFetch(paper_table, ivec3(k, j, 0), 0).r, texelFetch(paper_table, ivec3(k, j + 1, 0), 0).r, f);
            sum += ck * (p1 - p0) / float(k + 1);
            p0 *= theta0;
            p1 *= theta1;
        }
        per_h[c] = exp(-sigma_t[c] * tp) * sum / h;
    }
#ifdef GREY_MEDIUM
    per_h = vec3(per_h[0]);
#endif
    return sigma_s * I * per_h;
}
