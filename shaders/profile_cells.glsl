#ifndef PROFILE_CELLS_GLSL
#define PROFILE_CELLS_GLSL
// The default (table) method for profile lights: the arc [theta0, theta1] walked cell by cell
// through the profile's web, with 3-point Gauss-Legendre inside each piece.
//
// A web is bilinear between its nodes, so along the arc omega(theta) = sin(theta) v - cos(theta) h_hat
// I is smooth inside a cell and has kinks (a headlamp's cut-off: steep ones) on the cell
// edges. Every edge is a plane through the web's axis (H for type A, V for B, C for C) or a
// cone about it (V, H, gamma), and omega . m = sin(theta) (v . m) - cos(theta) (h_hat . m) is a
// sinusoid in theta, so the next edge crossing has a closed form. The cell is looked up again
// at the piece's midpoint (cheaply: only if the midpoint left it is it searched for again), so
// that f32 rounding of a crossing cannot leave a piece in the cell just left. The pieces are also cut where
// the medium's weight has its scales, as the reference integrator cuts the distance form:
// - u - tp = +-h 10^k (k = -1..3), i.e. theta = +-atan(10^k): the 1/r^2 peak and its tails;
// - u = c / sigma_t (c = 1/4, 1, 4, 16): where the attenuation has fallen.
// Pieces outside the measured web (I = 0) cost nothing. No table of the profile is used: none
// follows a 1 degree cut-off along every great circle (see docs/method.md, "Profile lights").

// CELL_MAX_PIECES (defined by methods/table.rs for the scene's finest web) bounds the loop; a
// working walk never reaches it.
#ifndef CELL_MAX_PIECES
#error "CELL_MAX_PIECES must be defined for the scene's webs (methods/table.rs, cell_max_pieces)"
#endif
// Set when a walk ended before theta1 (its cap, or lavapipe's loop budget: scatter.comp).
bool cell_walk_cut_short = false;
const float CELL_MAX_STEP = 0.1;  // radians
const float CELL_X[3] = CELL_GL_X;  // 3-point Gauss-Legendre on [0, 1] (methods/table.rs)
const float CELL_W[3] = CELL_GL_W;

// The smallest member of root + period n above `after`.
float next_member(float root, float period, float after) {
    float r = root + period * ceil((after - root) / period);
    return r <= after ? r + period : r;
}

// The two smallest roots of A sin(theta) - B cos(theta) = R sin(theta - phi) = c above `after`,
// ascending, given R and phi (INF where there is none; a tangent, whose two families meet, is
// one root).
vec2 next_roots(float R, float phi, float c, float after) {
    if (!(R > 0.0) || abs(c) > R) return vec2(INF);
    float q = clamp(c / R, -1.0, 1.0);
    float s = safe_atan(q, sqrt(max(1.0 - q * q, 0.0)));  // asin(q)
    float m1 = next_member(phi + s, 2.0 * PI, after), m2 = next_member(phi + PI - s, 2.0 * PI, after);
    return m1 == m2 ? vec2(m1, INF) : vec2(min(m1, m2), max(m1, m2));
}

// The smallest of them (INF if none).
float next_root(float R, float phi, float c, float after) {
    return next_roots(R, phi, c, after).x;
}

// The same for c = 0 (a plane through the axis): roots phi + pi n.
float next_plane_root(vec3 m, vec3 vl, vec3 hl, float after) {
    float A = dot(vl, m), B = dot(hl, m);
    if (A == 0.0 && B == 0.0) return INF;
    return next_member(safe_atan(B, A), PI, after);
}

// Web of profile `index`: the axis and which list (0: h, 1: v) holds the planes.
void web_geometry(int system, out vec3 axis, out int plane_list) {
    if (system == 0) { axis = vec3(0.0, 1.0, 0.0); plane_list = 0; }       // A: H planes about up, V cones
    else if (system == 1) { axis = vec3(1.0, 0.0, 0.0); plane_list = 1; }  // B: V planes about right, H cones
    else { axis = vec3(0.0, 0.0, 1.0); plane_list = 0; }                   // C: C planes about aim, gamma cones
}

// Normal of the plane at angle x (radians) of the plane family of `system`.
vec3 plane_normal(int system, float x) {
    float c = cos(x), s = sin(x);
    if (system == 0) return vec3(c, 0.0, -s);   // contains (sin H, 0, cos H)
    if (system == 1) return vec3(0.0, c, -s);   // contains (0, sin V, cos V)
    return vec3(c, -s, 0.0);                    // contains (sin C, cos C, 0)
}

// omega . axis on the cone at angle x of the cone family.
float cone_value(int system, float x) {
    return system == 2 ? cos(x) : sin(x);
}

// The integral of angular_integrand over [theta0, theta1] (relative to the eye's e^{-sigma_t r0}),
// walking the web cell by cell.
vec3 cell_walk(float theta0, float theta1, float tp, float h, float T0, vec3 sigma_t, vec3 vl, vec3 hl, int profile) {
    // The medium's breaks: theta = +-atan(10^k), k = -1..3, and where u = c / sigma_t. Each piece
    // ends by the first of them past its start, found with fixed indices (a sorted array read at
    // a running index was a sort and loads lane by lane on llvmpipe).
    const float geometric[10] = float[10](-1.56979633, -1.56079666, -1.47112767, -0.785398163, -0.0996686525,
                                          0.0996686525, 0.785398163, 1.47112767, 1.56079666, 1.56979633);
    float st_min = min(sigma_t.r, min(sigma_t.g, sigma_t.b));
    const float decay_lengths[4] = float[4](0.25, 1.0, 4.0, 16.0);
    vec4 decay = vec4(INF);
    for (int k = 0; k < 4; ++k) decay[k] = st_min > 0.0 ? safe_atan(decay_lengths[k] / st_min - tp, h) : INF;
    // The probe that finds a piece's cell is eps past its start: far enough that f32 rounding
    // of a crossing (about 1e-7 rad) rarely puts it back in the cell just left.

    ProfileEntry entry = profile_dir.data[profile];
    int base = int(entry.offset);
    int nh = int(entry.nh);
    int nv = int(entry.nv);
    int system = profile_system(entry);
    vec3 axis;
    int plane_list;
    web_geometry(system, axis, plane_list);
    int plane_base = plane_list == 0 ? base : base + nh;
    int plane_n = plane_list == 0 ? nh : nv;
    int cone_base = plane_list == 0 ? base + nh : base;
    int cone_n = plane_list == 0 ? nv : nh;
    // omega . axis = R_axis sin(theta - phi_axis): the same sinusoid for every cone.
    float A_axis = dot(vl, axis), B_axis = dot(hl, axis);
    float R_axis = length(vec2(A_axis, B_axis));
    float phi_axis = safe_atan(B_axis, A_axis);

    // The web's range in each family, read once for the walk.
    float p_lo = profile_f(plane_base), p_hi = profile_f(plane_base + plane_n - 1);
    float c_lo = profile_f(cone_base), c_hi = profile_f(cone_base + cone_n - 1);

    float eps = 2e-5 * max(theta1 - theta0, 1e-30);
    // The least width of a piece: eps, doubled after each piece that was cut to it. An arc that
    // runs along an edge of the web (a lamp's 90° cone seen by a sky ray at the horizon, 2.6 km
    // down the city's road) finds that edge again within f32 rounding at every step, and pieces
    // of width eps would need 1/2e-5 steps.
    float least = eps;
    vec3 sum = vec3(0.0);
    float a = theta0;
    // (This loop and the two looks below test their condition at the end: llvmpipe leaves a
    // loop only at its end, so a for loop runs its body once more with every lane masked off;
    // scatter.comp, the light loops.)
    int piece = 0;
    if (a < theta1) do {
        float b = theta1;
        for (int k = 0; k < 10; ++k) b = geometric[k] > a + eps ? min(b, geometric[k]) : b;
        for (int k = 0; k < 4; ++k) b = decay[k] > a + eps ? min(b, decay[k]) : b;
        // No piece spans more than one attenuation length 1/sigma_t along the ray (up to 32 of
        // them): 3-point Gauss-Legendre cannot follow e^{-sigma_t u} over more, and in dense fog a
        // coarse web's cell is many lengths long (0.42 off at sigma_t = 1: issue 15).
        // Nor more than CELL_MAX_STEP in theta: a coarse web's cell (45 degree planes, one cone)
        // is one long piece on which the profile's angles are far from linear in theta (2.4e-3
        // off: issue 15).
        b = min(b, a + CELL_MAX_STEP);
        if (st_min > 0.0) {
            float ua = tp + h * tan(a);
            // (+0.01: a piece that starts at a break, up to f32 rounding, goes on to the next.)
            float k = floor(st_min * max(ua, 0.0) + 0.01) + 1.0;
            if (k <= 32.0) b = min(b, safe_atan(k / st_min - tp, h));
        }
        // The piece ends at the first edge of the cell just after a; the cell is found again at
        // the piece's midpoint, in case f32 rounding put the first probe back in the cell left.
        bool inside = true;
        ivec2 cell = ivec2(0);  // (h, v) indices of the piece's cell
        vec2 planes, cones;     // the cell's edges (or the web's, from outside)
        bvec2 in_family;        // inside the web in the plane and cone families
        float probe = min(a + eps, theta1);
        int pass = 0;
        do {
            vec2 hv = profile_angles(system, sin(probe) * vl - cos(probe) * hl);
            float x_plane = hv[plane_list], x_cone = hv[1 - plane_list];
            if (pass == 1) {
                // The second look, at the piece's midpoint: done if it is in the same cell.
                bool same_plane = in_family.x ? (x_plane >= planes.x && x_plane <= planes.y) : (x_plane < planes.x || x_plane > planes.y);
                bool same_cone = in_family.y ? (x_cone >= cones.x && x_cone <= cones.y) : (x_cone < cones.x || x_cone > cones.y);
                if (same_plane && same_cone) break;
            }
            in_family = bvec2(x_plane >= p_lo && x_plane <= p_hi, x_cone >= c_lo && x_cone <= c_hi);
            inside = all(in_family);
            planes = vec2(p_lo, p_hi);
            cones = vec2(c_lo, c_hi);
            float f;
            int i = 0, j = 0;
            if (in_family.x) { i = profile_cell(plane_base, plane_n, x_plane, f); planes = vec2(profile_f(plane_base + i), profile_f(plane_base + i + 1)); }
            if (in_family.y) { j = profile_cell(cone_base, cone_n, x_cone, f); cones = vec2(profile_f(cone_base + j), profile_f(cone_base + j + 1)); }
            cell = plane_list == 0 ? ivec2(i, j) : ivec2(j, i);
            for (int k = 0; k < 2; ++k) {
                b = min(b, next_plane_root(plane_normal(system, planes[k]), vl, hl, a + eps));
                b = min(b, next_root(R_axis, phi_axis, cone_value(system, cones[k]), a + eps));
            }
            b = clamp(b, a + least, theta1);
            probe = 0.5 * (a + b);
            ++pass;
        } while (pass < 2);
        if (inside) {
            float width = b - a;
            vec3 piece_sum = vec3(0.0);
            for (int q = 0; q < 3; ++q) piece_sum += CELL_W[q] * angular_integrand(a + width * CELL_X[q], h, T0, sigma_t, vl, hl, profile, cell);
            sum += piece_sum * width;
        }
        least = b - a <= least ? 2.0 * least : eps;
        a = b;
        ++piece;
    } while (piece < CELL_MAX_PIECES && a < theta1);
    if (a < theta1) cell_walk_cut_short = true;
#ifdef GREY_MEDIUM
    sum = vec3(sum[0]);
#endif
    return sum;
}

// The arc of a whole ray, (theta at the eye, theta at its end point d; the sky's is pi/2).
vec2 cell_walk_arc(float tp, float h, float d, float s) {
    return vec2(safe_atan(-tp, h), d < INF ? safe_atan(s, h) : 0.5 * PI);
}

// What turns a light's integral of w I over its arc into airlight: sigma_s I / h e^{-sigma_t r0}
// (docs/method.md, "Profile lights"; `scale` the light's intensity). The walk, the slice tables
// and the walk pass all scale by it.
vec3 profile_light_scale(vec3 scale, float h, float r0, vec3 sigma_t, vec3 sigma_s) {
    return sigma_s * scale / h * exp(-sigma_t * r0);
}

#ifndef PROFILE_RAY_METHOD
vec3 method_profile_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 vl, vec3 hl, int profile,
                             vec3 scale, vec3 sigma_t, vec3 sigma_s) {
    vec2 arc = cell_walk_arc(tp, h, d, s);
    float T0 = eye_T(tp, h, r0);
    return profile_light_scale(scale, h, r0, sigma_t, sigma_s) * cell_walk(arc.x, arc.y, tp, h, T0, sigma_t, vl, hl, profile);
}
#endif
#endif
