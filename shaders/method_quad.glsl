// quad:N, the smart brute force: N-point Gauss-Legendre in the angle theta seen from the light
// (equi-angular sampling) of the angular form
//   A = sigma_s I / h  int e^{-sigma_t (tp + h T(theta))} p(theta + pi/2) dtheta.
// QUAD_X and QUAD_W (nodes and weights on [-1, 1]) and QUAD_N are defined by the renderer.
vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    const float xs[QUAD_N] = QUAD_X;
    const float ws[QUAD_N] = QUAD_W;
    float theta0 = atan(-tp, h);
    float theta1 = d < INF ? atan(s, h) : 0.5 * PI;
    float half_width = 0.5 * (theta1 - theta0);
    float mid = 0.5 * (theta1 + theta0);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < QUAD_N; ++k) {
        float theta = mid + half_width * xs[k];
        float sn = sin(theta);
        float cs = cos(theta);
        float T = (1.0 + sn) / cs;
        // cos(alpha) = -sin(theta); 1 + sin and 1 - sin without cancellation near -pi/2, pi/2.
        float one_plus = sn >= 0.0 ? 1.0 + sn : cs * cs / (1.0 - sn);
        float one_minus = sn <= 0.0 ? 1.0 - sn : cs * cs / (1.0 + sn);
        float w = ws[k] * phase(-sn, one_plus, one_minus);
        for (int c = 0; c < channels; ++c) sum[c] += exp(-sigma_t[c] * (tp + h * T)) * w;
    }
#ifdef GREY_MEDIUM
    sum = vec3(sum[0]);
#endif
    return sigma_s * I / h * sum * half_width;
}
