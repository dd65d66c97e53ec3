// The dn method for profile lights: the seed paper's great-circle running integrals
// D_n(psi) (brume-tables/src/great_circle.rs; docs/method.md, "Profile lights") combined with
// the exact angular weights of the medium. The ray's arc [theta0, theta1] is cut into
// PROFILE_SEGMENTS equal pieces; on each, the mean intensity is exact along the circle,
//   mean I = (D(psi_b) - D(psi_a)) / width   (D trilinear in the circle's normal and psi),
// and it multiplies the integral of e^{-sigma_t h (T - T0)} p(theta + pi/2) over the piece (4-point
// Gauss-Legendre). DN_NN, DN_NPSI, PROFILE_SEGMENTS and GL4_X/W are defined by the renderer
// (methods/circles.rs); circle_data is declared in the generated interface.glsl.

// Duff et al. 2017: e1 x e2 = n, continuous for n.z > -1 (the table holds n.z >= 0).
void circle_basis(vec3 n, out vec3 e1, out vec3 e2) {
    float a = -1.0 / (1.0 + n.z);
    float b = n.x * n.y * a;
    e1 = vec3(1.0 + n.x * n.x * a, b, -n.x);
    e2 = vec3(b, 1.0 + n.y * n.y * a, -n.y);
}

// D at psi (any real: D(psi + 2 pi) = D(psi) + D(2 pi)), bilinear over the four normals.
float circle_D(ivec4 bases, vec4 weights, float psi) {
    float turns = floor(psi / (2.0 * PI));
    float p = (psi - turns * 2.0 * PI) / (2.0 * PI) * float(DN_NPSI);
    int j = clamp(int(floor(p)), 0, DN_NPSI - 1);
    float wp = p - float(j);
    float sum = 0.0;
    for (int k = 0; k < 4; ++k) {
        int b = bases[k];
        float at_j = texelFetch(circle_data, b + j).x, after_j = texelFetch(circle_data, b + j + 1).x;
        sum += weights[k] * (mix(at_j, after_j, wp) + turns * texelFetch(circle_data, b + DN_NPSI).x);
    }
    return sum;
}

const float GL4_XS[4] = GL4_X;
const float GL4_WS[4] = GL4_W;

vec3 method_profile_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 vl, vec3 hl, int profile,
                             vec3 scale, vec3 sigma_t, vec3 sigma_s) {
    float theta0 = atan(-tp, h);
    float theta1 = d < INF ? atan(s, h) : 0.5 * PI;
    float T0 = eye_T(tp, h, r0);
    // Beyond a (T - T0) = 30 nothing counts (e^{-30}): the pieces go where the light is.
    float a_min = min(sigma_t.r, min(sigma_t.g, sigma_t.b)) * h;
    if (a_min > 0.0) theta1 = min(theta1, 2.0 * atan(T0 + 30.0 / a_min) - 0.5 * PI);
    // The circle omega(theta) = sin(theta) vl - cos(theta) hl runs on turns about vl x hl.
    vec3 n = cross(vl, hl);
    float sense = 1.0;
    if (n.z < 0.0) { n = -n; sense = -1.0; }
    vec3 e1, e2;
    circle_basis(n, e1, e2);
    vec3 w0 = sin(theta0) * vl - cos(theta0) * hl;
    float psi0 = atan(dot(w0, e2), dot(w0, e1));
    // The four table normals around n (octahedral map of the hemisphere z >= 0).
    vec2 oct = n.xy / (abs(n.x) + abs(n.y) + n.z);
    vec2 f = clamp((vec2(oct.x + oct.y, oct.x - oct.y) + 1.0) * 0.5 * float(DN_NN - 1), 0.0, float(DN_NN - 1));
    ivec2 c = min(ivec2(floor(f)), ivec2(DN_NN - 2));
    vec2 wf = f - vec2(c);
    const int row = DN_NPSI + 1;
    int table = profile * DN_NN * DN_NN * row;
    int b00 = table + (c.x * DN_NN + c.y) * row;
    ivec4 bases = ivec4(b00, b00 + row, b00 + DN_NN * row, b00 + (DN_NN + 1) * row);
    vec4 weights = vec4((1.0 - wf.x) * (1.0 - wf.y), (1.0 - wf.x) * wf.y, wf.x * (1.0 - wf.y), wf.x * wf.y);

    float width = (theta1 - theta0) / float(PROFILE_SEGMENTS);
    float D_prev = circle_D(bases, weights, psi0);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < PROFILE_SEGMENTS; ++k) {
        float D_next = circle_D(bases, weights, psi0 + sense * float(k + 1) * width);
        float mean_I = max(sense * (D_next - D_prev) / width, 0.0);
        D_prev = D_next;
        float start = theta0 + float(k) * width;
        // The medium's weight over the piece (profile -1: without I), times the mean I.
        vec3 weight = vec3(0.0);
        for (int q = 0; q < 4; ++q) weight += GL4_WS[q] * angular_integrand(start + width * GL4_XS[q], h, T0, sigma_t, vl, hl, -1, ivec2(-1));
        sum += mean_I * weight;
    }
#ifdef GREY_MEDIUM
    sum = vec3(sum[0]);
#endif
    return sigma_s * scale / h * exp(-sigma_t * r0) * sum * width;
}
