// The `fan` tracer (the poster; docs/ARCHITECTURE.md "Tracers").
// In the probe nearest the ray origin that sees it, the
// directions from the centre c that see the ray sweep the fan u(a) = cos a q^ + sin a w^, a in [0, Theta)
// (q = o - c, Theta = angle(q^, r)); the ray point seen along u(a) is at s(a) = |q| sin a / sin(Theta - a)
// (src/tracing/fan.rs has the same geometry on the CPU). The fan is cut into FAN_INTERVALS intervals; the
// impostor points p_i = c + D(u(a_i)) u(a_i) at their boundaries give each interval the energy
// E_i = f(p_i) + f(p_i+1), f(p) = d(p) (1 + |p - o| / |q|), d(p) = |p - o| - <p - o, r>: zero for a point on the
// ray, growing off it, and nearer points preferred. The first interval whose ends change from undershoot to
// overshoot is kept (the energy picks one when none does) and cut again, until the best energy changes by
// less than FAN_TOLERANCE (relative) or FAN_LEVELS levels or a texel's angle. The kept point is the initial
// test point X*; the Szirmay-Kalos search (linear + regula falsi, in the fan angle of that probe) then runs in
// the probe nearest X*, falling back on the first probe's bracket. A bracket rejected by the acceptance test
// (a silhouette) restarts the cascade behind it. Degenerate fans are closed-form lookups.
// Include from tracers.glsl.
#ifndef TRACER_FAN_GLSL
#define TRACER_FAN_GLSL
#extension GL_EXT_control_flow_attributes : require

// Probes tried, nearest first, for one that sees the ray origin.
const uint FAN_PROBE_TRIES = 4u;
// Cascades run again behind a rejected bracket at most this often.
const uint FAN_LAYERS = 4u;
// Below this sine of Theta the ray runs along the line through the centre.
const float FAN_MIN_SIN = 1e-4;

struct Fan { vec3 q_hat; vec3 w_hat; float q_len; float theta; };

// The fan angle of the ray point at s (inverse of s(a)).
float fan_angle_of(Fan f, float s) {
    return s >= 1e30 ? f.theta : atan(s * sin(f.theta), f.q_len + s * cos(f.theta));
}

SearchParam fan_param(Fan f) { return SearchParam(SEARCH_FAN, f.q_len, f.theta, f.theta); }

// Whether an origin this far from a centre counts as at it.
bool fan_at_centre(float q_len) { return q_len <= 1e-4 * impostor_footprint(1.0) * trace_scene_radius; }

// The fan of ray (o, r) around c; false when it degenerates (o at c, or the ray on the line through c).
bool make_fan(vec3 o, vec3 r, vec3 c, out Fan f) {
    vec3 q = o - c;
    f.q_len = length(q);
    f.q_hat = f.q_len > 0.0 ? q / f.q_len : r;
    vec3 along = r - dot(f.q_hat, r) * f.q_hat;
    f.w_hat = along / max(length(along), 1e-30);
    f.theta = acos(clamp(dot(f.q_hat, r), -1.0, 1.0));
    return !fan_at_centre(f.q_len) && length(along) >= FAN_MIN_SIN;
}

// The poster's energy of the impostor point seen at fan angle a, with g - 1 there (impostor_g: the texel's
// plane near the surface) and the texel fetched. The impostor point is where that surface is along the
// direction the ray point is seen in.
float fan_energy(uint k, vec3 o, vec3 r, Fan f, float a, out float g, out ivec3 texel) {
    vec3 c = impostor_centre(k);
    vec3 seen;
    if (a >= f.theta) {
        // The ray point at infinity, seen along r.
        texel = impostor_texel(k, r);
        float dist = impostor_distance(texel);
        g = dist > IMPOSTOR_EMPTY ? -1.0 : G_INFINITE;
        seen = dist * r;
    } else {
        float s = search_s(fan_param(f), a);
        g = impostor_g(k, o, r, s, texel);
        seen = (o + s * r - c) / max(g + 1.0, 1e-30);
    }
    if (g <= -1.0) return 1e30;
    vec3 p = c + seen - o;
    float len = length(p);
    return max(len - dot(p, r), 0.0) * (1.0 + len / f.q_len);
}

// Closed forms for a degenerate fan around cube k: the origin at the centre (the ray is seen along r), or the
// ray on the line through the centre (seen along q^ while it moves away, along r beyond the centre).
bool fan_degenerate(uint k, vec3 o, vec3 r, float s_min, out RayHit hit) {
    vec3 q = o - impostor_centre(k);
    float q_len = length(q);
    bool away = !fan_at_centre(q_len) && dot(q, r) > 0.0;
    vec3 seen = away ? q : r;
    float d = impostor_distance(impostor_texel(k, seen));
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    if (d > IMPOSTOR_EMPTY) return false;
    float s = away ? d - q_len : (fan_at_centre(q_len) ? d : q_len + d);
    return impostor_lookup(k, seen, o, r, s, s_min, false, hit);
}

// Below this cosine between the probe's view and the surface it sees at the origin, the surface is seen edge-on:
// a texel spans a long stretch of it, and what lies just off it (a gap under a close surface) is not resolved.
const float FAN_MIN_VIEW_COS = 0.1;

// Whether cube k sees the surface at x edge-on: by `n`, that surface's normal where the caller knows it (a path
// leaving a surface), else (vec3(0)) by the normal the cube stores for it, a fetch.
bool fan_sees_edge_on(uint k, vec3 x, vec3 n) {
    vec3 d = x - impostor_centre(k);
    float len = length(d);
    if (len == 0.0) return false;
    if (n == vec3(0.0)) {
        ++impostor_fetches;
        n = texelFetch(impostor_surfaces, impostor_texel(k, d), 0).xyz;
    }
    return abs(dot(n, d / len)) < FAN_MIN_VIEW_COS;
}

// The probe the fan (and the pyramid) searches in: the nearest of FAN_PROBE_TRIES that sees the origin and the
// ray leave it along `leaving` (vec3(0): the origin alone), else (`origin_seen` false) the nearest.
// impostor_count(): none, or with the fallback an origin no probe sees or sees only edge-on (the BVH's to trace;
// `n`: the normal of the surface at o, or vec3(0), fan_sees_edge_on's).
uint fan_probe(vec3 o, vec3 leaving, vec3 n, out bool origin_seen) {
    uint k = impostor_nearest_seeing(o, leaving, FAN_PROBE_TRIES, impostor_count());
    origin_seen = k != impostor_count();
    if (BVH_FALLBACK != 0u && (!origin_seen || fan_sees_edge_on(k, o, n))) return impostor_count();
    return origin_seen ? k : impostor_nearest(o, -1.0, 0u);
}

// A TRACE_* answer (tracers.glsl).
uint trace_fan(vec3 o, vec3 r, float s_min, vec3 n, out RayHit hit) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    bool origin_seen;
    uint k = fan_probe(o, r, n, origin_seen);
    if (k == impostor_count()) return trace_unanswered();
    Fan f;
    // A degenerate fan's closed form confirms a hit on its triangle; its "no hit" is an escape no triangle
    // confirms, the BVH's to decide with the fallback (as every other).
    if (!make_fan(o, r, impostor_centre(k), f)) return fan_degenerate(k, o, r, s_min, hit) ? TRACE_HIT : trace_unanswered();
    if (!origin_seen) {
        // No probe sees the origin: the whole ray in the nearest probe, as the baseline would.
        return trace_answer(impostor_search(k, o, r, fan_param(f), 0.0, f.theta, FAN_INTERVALS * FAN_LEVELS,
                                            SECANT_STEPS, s_min, hit));
    }
    float texel_angle = 1.0 / impostor_resolution();
    float start = 0.0;
    bool start_seen = true;
    for (uint layer = 0u; layer < FAN_LAYERS; ++layer) {
        float lo = start, hi = f.theta, g_lo, g_hi;
        ivec3 tex_lo, tex_hi;
        float e_lo = fan_energy(k, o, r, f, lo, g_lo, tex_lo);
        float e_hi = fan_energy(k, o, r, f, hi, g_hi, tex_hi);
        // The origin is seen (within a few texels): free space, whatever the texel's rounding says.
        if (start_seen) g_lo = min(g_lo, -1e-6);
        bool bracket = false;
        float best_e = 1e38;
        // The lowest-energy interval before a level's first sign change, with its neighbours (the crossing may lie
        // just beside it): a thin crossing between two samples. `pre_*` is the best such interval of all levels,
        // `cand_*` the current level's.
        float pre_lo = 0.0, pre_hi = 0.0, pre_e = 1e38;
        for (uint level = 0u; level < FAN_LEVELS; ++level) {
            float p_prev = lo, g_prev = g_lo, e_prev = e_lo;
            ivec3 tex_prev = tex_lo;
            float n_lo = lo, n_hi = hi, n_g_lo = g_lo, n_g_hi = g_hi, n_e_lo = e_lo, n_e_hi = e_hi;
            ivec3 n_tex_lo = tex_lo, n_tex_hi = tex_hi;
            bool found = false;
            float level_e = 1e38;
            float cand_lo = 0.0, cand_hi = 0.0, cand_e = 1e38;
            float width = (hi - lo) / float(FAN_INTERVALS);
            for (uint i = 1u; i <= FAN_INTERVALS; ++i) {
                float p = i == FAN_INTERVALS ? hi : lo + (hi - lo) * float(i) / float(FAN_INTERVALS);
                float g = g_hi, e = e_hi;
                ivec3 tex = tex_hi;
                if (i < FAN_INTERVALS) e = fan_energy(k, o, r, f, p, g, tex);
                bool change = g_prev < 0.0 && g >= 0.0;
                if (!found && !change && e_prev + e < cand_e) {
                    cand_lo = max(p_prev - width, lo); cand_hi = p + width; cand_e = e_prev + e;
                }
                // The first sign change wins; the energy chooses among intervals while there is none.
                if ((change && !found) || (!found && e_prev + e < level_e)) {
                    n_lo = p_prev; n_g_lo = g_prev; n_e_lo = e_prev; n_tex_lo = tex_prev;
                    n_hi = p; n_g_hi = g; n_e_hi = e; n_tex_hi = tex;
                    level_e = e_prev + e;
                    found = change;
                }
                p_prev = p; g_prev = g; e_prev = e; tex_prev = tex;
            }
            lo = n_lo; hi = n_hi; g_lo = n_g_lo; g_hi = n_g_hi; e_lo = n_e_lo; e_hi = n_e_hi;
            tex_lo = n_tex_lo; tex_hi = n_tex_hi;
            bracket = found;
            if (found && cand_e < level_e && cand_e < pre_e) {
                pre_lo = cand_lo; pre_hi = min(cand_hi, lo); pre_e = cand_e;
            }
            bool settled = abs(level_e - best_e) <= FAN_TOLERANCE * best_e;
            best_e = level_e;
            if (settled || hi - lo < texel_angle) break;
        }
        // The searches that follow, each in a stretch of one cube, from one call site in a loop (drivers inline
        // every call; five copies of the search made the fan's the slowest pipeline to create). 0: before the
        // first crossing, where the energy says the ray comes closer to a surface than at it; 1: the bracket's
        // stretch in the probe nearest its initial test point; without a bracket (no sign change anywhere:
        // something thin between samples, if anything) 2: where the energy points, 3: densely over the whole fan.
        [[dont_unroll]] for (uint step = 0u; step < 4u; ++step) {
            uint k_search = k;
            SearchParam sp = fan_param(f);
            float a = lo, b = hi;
            uint steps = SEARCH_STEPS;
            if (step == 0u) {
                if (!(bracket && pre_e < 1e38)) continue;
                a = pre_lo;
                b = pre_hi;
            } else if (step == 1u) {
                // The initial test point: where the bracket's chord crosses g = 1, or the interval's lower-energy end.
                float a_star = e_lo <= e_hi || hi >= f.theta ? lo : hi;
                if (bracket && g_hi < G_INFINITE) a_star = lo + (hi - lo) * (-g_lo) / (g_hi - g_lo);
                vec3 x_star = o + search_s(fan_param(f), a_star) * r;
                uint k2 = impostor_nearest_seeing(x_star, vec3(0.0), 1u, impostor_count());
                Fan f2;
                if (k2 == impostor_count() || k2 == k || !make_fan(o, r, impostor_centre(k2), f2)) continue;
                // The same stretch of ray, widened by half its length each way, in the fan of the nearer probe.
                float s_lo = search_s(fan_param(f), lo), s_hi = hi >= f.theta ? 1e30 : search_s(fan_param(f), hi);
                float a2_lo = fan_angle_of(f2, s_lo), a2_hi = fan_angle_of(f2, s_hi);
                float widen = 0.5 * (a2_hi - a2_lo);
                k_search = k2;
                sp = fan_param(f2);
                a = max(a2_lo - widen, 0.0);
                b = min(a2_hi + widen, f2.theta);
            } else if (bracket) {
                break;
            } else if (step == 3u) {
                a = start;
                b = f.theta;
                steps = FAN_INTERVALS * FAN_LEVELS;
            }
            if (impostor_search(k_search, o, r, sp, a, b, steps, SECANT_STEPS, s_min, hit)) return TRACE_HIT;
        }
        // Finding nothing without a bracket, the fan would say the ray escapes, the one answer no triangle confirms
        // (a body thin or small between samples: on the zdm2 level 7% of the bounces' hits were lost so): with the
        // fallback the BVH decides.
        if (!bracket) return trace_unanswered();
        if (search_refine(k, o, r, fan_param(f), lo, g_lo, tex_lo, hi, g_hi, tex_hi, SECANT_STEPS, s_min, hit)) {
            return TRACE_HIT;
        }
        // Rejected: the ray passed behind a silhouette, and what it hits there this probe cannot see. Another
        // probe that sees the last free point before it goes on from there; else this one, behind the bracket.
        if (hi >= f.theta) break;
        float s_free = search_s(fan_param(f), lo);
        uint k_next = impostor_nearest_seeing(o + s_free * r, vec3(0.0), FAN_PROBE_TRIES, k);
        Fan f_next;
        if (k_next != impostor_count() && make_fan(o, r, impostor_centre(k_next), f_next)) {
            k = k_next;
            f = f_next;
            start = fan_angle_of(f, s_free);
            start_seen = true;
        } else if (BVH_FALLBACK != 0u) {
            // No cube sees where the ray went: a surface there would be hidden, and a hit behind it false.
            return TRACE_BVH;
        } else {
            start = hi;
            start_seen = false;
        }
    }
    // Every seeing probe lost the ray behind a silhouette: what it hits there, no cube knows.
    return trace_unanswered();
}

#endif
