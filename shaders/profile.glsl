// Luminous intensity distributions (profile lights), packed by brume-render/src/profiles.rs:
// profile_dir.data[i] (a ProfileEntry) gives where profile i lies in profile_data (profile_f): at offset,
// nh horizontal (or C) angles, nv vertical (or gamma) angles, both radians, ascending, then
// nh * nv candela (horizontal-major). The web is already completed by the file's symmetry, so
// sampling is plain bilinear, and zero outside the measured angles: the same as
// Profile::at_angles. Directions are in the light's frame: x right, y up, z aim (see
// brume-photometry's profile.rs). Both buffers are declared in the generated interface.glsl.

// Float i of the webs. They are a texel buffer of R32F, not a storage buffer: on lavapipe a
// storage buffer's load is a loop over the group's invocations (docs/method.md, "The slice
// tables as texel buffers").
float profile_f(int i) {
    return texelFetch(profile_data, i).x;
}

// Cell of x in the ascending grid data[base .. base + n): its index (0 .. n-2) and fraction.
int profile_cell(int base, int n, float x, out float f) {
    int lo = 0;
    int hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (profile_f(base + mid) <= x) lo = mid; else hi = mid;
    }
    float a = profile_f(base + lo);
    float b = profile_f(base + lo + 1);
    f = clamp((x - a) / (b - a), 0.0, 1.0);
    return lo;
}

// atan(y, x) to about 2 f32 ulps, and 0 (not undefined) at the origin. The built-in's
// precision is loose (Vulkan allows 4096 ulps) and Mesa's asin is a short polynomial, 2e-4 rad
// off: enough to move a crossing of a headlamp's cut-off, so profiles use this instead.
float safe_atan(float y, float x) {
    float ax = abs(x), ay = abs(y);
    float big = max(ax, ay);
    if (big == 0.0) return 0.0;
    float t = min(ax, ay) / big;                     // in [0, 1]
    bool shifted = t > 0.414213562;                  // tan(pi/8): atan(t) = pi/4 + atan((t-1)/(t+1))
    float s = shifted ? (t - 1.0) / (t + 1.0) : t;   // |s| <= tan(pi/8)
    float s2 = s * s;
    // Taylor series to s^17: the first term left out is below 2e-8 for |s| <= tan(pi/8).
    float r = s * (1.0 + s2 * (-1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (-1.0 / 7.0 + s2 * (1.0 / 9.0 + s2 * (-1.0 / 11.0
              + s2 * (1.0 / 13.0 + s2 * (-1.0 / 15.0 + s2 * (1.0 / 17.0)))))))));
    if (shifted) r += 0.25 * PI;
    if (ay > ax) r = 0.5 * PI - r;
    if (x < 0.0) r = PI - r;
    return y < 0.0 ? -r : r;
}

// The web systems compiled in: PROFILE_WEB_A, _B, _C, defined by the renderer for the systems of
// the scene's profiles (variant.rs, web_systems); all three where none is defined.
#if !defined(PROFILE_WEB_A) && !defined(PROFILE_WEB_B) && !defined(PROFILE_WEB_C)
#define PROFILE_WEB_A 1
#define PROFILE_WEB_B 1
#define PROFILE_WEB_C 1
#endif

// The web system of a profile (0: type A, 1: B, 2: C): a constant where the scene's profiles
// share one, so that the other systems' code folds away (llvmpipe runs both sides of every
// `if`, masked, whichever side the lanes take).
int profile_system(ProfileEntry e) {
#if defined(PROFILE_WEB_A) && !defined(PROFILE_WEB_B) && !defined(PROFILE_WEB_C)
    return 0;
#elif !defined(PROFILE_WEB_A) && defined(PROFILE_WEB_B) && !defined(PROFILE_WEB_C)
    return 1;
#elif !defined(PROFILE_WEB_A) && !defined(PROFILE_WEB_B) && defined(PROFILE_WEB_C)
    return 2;
#else
    return int(e.system);
#endif
}

// The profile's angles (h, v) of a direction w in the light's frame, radians (as Profile::angles_of).
// Only the systems compiled in are tested for (the last one compiled in needs no test).
vec2 profile_angles(int system, vec3 w) {
#if defined(PROFILE_WEB_A) && (defined(PROFILE_WEB_B) || defined(PROFILE_WEB_C))
    if (system == 0)
#endif
#ifdef PROFILE_WEB_A
        return vec2(safe_atan(w.x, w.z), safe_atan(w.y, length(w.xz)));  // type A: H about up, V elevation
#endif
#if defined(PROFILE_WEB_B) && defined(PROFILE_WEB_C)
    if (system == 1)
#endif
#ifdef PROFILE_WEB_B
        return vec2(safe_atan(w.x, length(w.yz)), safe_atan(w.y, w.z));  // type B: V about right
#endif
#ifdef PROFILE_WEB_C
    float c = safe_atan(w.x, w.y);                                         // type C: C from up towards right,
    return vec2(c < 0.0 ? c + 2.0 * PI : c, safe_atan(length(w.xy), w.z));  // gamma from the aim
#endif
}

// Bilinear candela in the cell (ih, iv) of the web at base (fractions clamped to the cell),
// given the cell's edges (h0, h1, v0, v1).
float profile_bilinear_in(int base, int nh, int nv, ivec2 cell, vec2 hv, vec4 edges) {
    int vbase = base + nh;
    float fh = clamp((hv.x - edges.x) / (edges.y - edges.x), 0.0, 1.0);
    float fv = clamp((hv.y - edges.z) / (edges.w - edges.z), 0.0, 1.0);
    int c = vbase + nv + cell.x * nv + cell.y;
    float lo = mix(profile_f(c), profile_f(c + 1), fv);
    float hi = mix(profile_f(c + nv), profile_f(c + nv + 1), fv);
    return mix(lo, hi, fh);
}

// The edges (h0, h1, v0, v1) of the cell (ih, iv) of the web at base.
vec4 profile_cell_edges(int base, int nh, ivec2 cell) {
    int vbase = base + nh;
    return vec4(profile_f(base + cell.x), profile_f(base + cell.x + 1), profile_f(vbase + cell.y), profile_f(vbase + cell.y + 1));
}

// Bilinear candela in the cell (ih, iv) of the web at base (fractions clamped to the cell).
float profile_bilinear(int base, int nh, int nv, ivec2 cell, vec2 hv) {
    return profile_bilinear_in(base, nh, nv, cell, hv, profile_cell_edges(base, nh, cell));
}

// The measured range of the web at base (nh by nv angles): (first h, last h, first v, last v).
vec4 profile_range(int base, int nh, int nv) {
    int vbase = base + nh;
    return vec4(profile_f(base), profile_f(vbase - 1), profile_f(vbase), profile_f(vbase + nv - 1));
}

// Whether the angles hv lie within a web's range, the sides whose bits are set in `open` not
// bounding it (1, 2: first and last h line; 4, 8: first and last v line).
bool profile_range_covers(vec4 range, vec2 hv, uint open) {
    return (hv.x >= range.x || (open & 1u) != 0u) && (hv.x <= range.y || (open & 2u) != 0u) &&
           (hv.y >= range.z || (open & 4u) != 0u) && (hv.y <= range.w || (open & 8u) != 0u);
}

// Whether the angles hv lie within the web at base: its measured range.
bool profile_covers(int base, int nh, int nv, vec2 hv) {
    return profile_range_covers(profile_range(base, nh, nv), hv, 0u);
}

// Candela of the web at base (nh by nv angles) at the angles hv: its cell searched for.
float profile_at_angles(int base, int nh, int nv, vec2 hv) {
    if (!profile_covers(base, nh, nv, hv)) return 0.0;
    float f;
    ivec2 cell = ivec2(profile_cell(base, nh, hv.x, f), profile_cell(base + nh, nv, hv.y, f));
    return profile_bilinear(base, nh, nv, cell, hv);
}

// Candela of profile `index` towards the direction `w` of the light's frame (any length).
float profile_at(int index, vec3 w) {
    ProfileEntry e = profile_dir.data[index];
    return profile_at_angles(int(e.offset), int(e.nh), int(e.nv), profile_angles(profile_system(e), w));
}

// The same where the caller expects the direction in the cell (ih, iv), or knows none (x < 0):
// it checks, and searches when the direction is not there (a crossing that f32 rounding made
// the caller miss). The angles are found once for both (llvmpipe runs the search's side too,
// masked, wherever no lane needs it).
float profile_in_cell(int index, ivec2 cell, vec3 w) {
    ProfileEntry e = profile_dir.data[index];
    int base = int(e.offset);
    int nh = int(e.nh);
    int nv = int(e.nv);
    vec2 hv = profile_angles(profile_system(e), w);
    vec4 edges = cell.x >= 0 ? profile_cell_edges(base, nh, cell) : vec4(0.0);
    bool in_cell = cell.x >= 0 && hv.x >= edges.x && hv.x <= edges.y && hv.y >= edges.z && hv.y <= edges.w;
    return in_cell ? profile_bilinear_in(base, nh, nv, cell, hv, edges) : profile_at_angles(base, nh, nv, hv);
}

// A world direction in the frame of light i (aim and up are orthonormal; right = aim x up).
vec3 light_local(int i, vec3 w) {
    vec3 aim = frame.lights[i].aim;
    vec3 up = frame.lights[i].up;
    return vec3(dot(w, cross(aim, up)), dot(w, up), dot(w, aim));
}
