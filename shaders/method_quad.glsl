// quad:N, the smart brute force: N-point Gauss-Legendre in the angle theta seen from the light
// (equi-angular sampling) of the angular form
//   A = sigma_s / h  int e^{-sigma_t (tp + h T(theta))} I(omega(theta)) p(theta + pi/2) dtheta,
// omega(theta) = sin(theta) v - cos(theta) h_hat (the light's direction of travel). For a
// profile light I is sampled at each node; for a point light it is the constant I.
// QUAD_X and QUAD_W (nodes and weights on [-1, 1]) and QUAD_N are defined by the renderer.
// quad_sum's vl, hl (v and h_hat in the light's frame) and profile (< 0: none) serve profiles.
vec3 quad_sum(float tp, float h, float r0, float d, float s, vec3 sigma_t, vec3 vl, vec3 hl, int profile) {
    const float xs[QUAD_N] = QUAD_X;
    const float ws[QUAD_N] = QUAD_W;
    float theta0 = atan(-tp, h);
    float theta1 = d < INF ? atan(s, h) : 0.5 * PI;
    float half_width = 0.5 * (theta1 - theta0);
    float mid = 0.5 * (theta1 + theta0);
    float T0 = eye_T(tp, h, r0);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < QUAD_N; ++k) sum += ws[k] * angular_integrand(mid + half_width * xs[k], h, T0, sigma_t, vl, hl, profile, ivec2(-1));
#ifdef GREY_MEDIUM
    sum = vec3(sum[0]);
#endif
    return exp(-sigma_t * r0) * sum * half_width;
}

vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    return sigma_s * I / h * quad_sum(tp, h, r0, d, s, sigma_t, vec3(0.0), vec3(0.0), -1);
}

#ifdef PROFILE_LIGHTS
vec3 method_profile_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 vl, vec3 hl, int profile,
                             vec3 scale, vec3 sigma_t, vec3 sigma_s) {
    return sigma_s * scale / h * quad_sum(tp, h, r0, d, s, sigma_t, vl, hl, profile);
}
#endif
