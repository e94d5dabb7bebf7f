// The `pyramid` tracer (docs/TRACERS.md): the ray walked through the min pyramid of one probe's distance cube
// (src/passes/impostor_pyramid.rs), as quadtree relief mapping walks a height field (Tevs, Ihrke and Seidel 2008,
// "Maximum mipmaps"). Seen from the probe's centre c, the ray x(s) = o + s r - c crosses the cube's texels along
// a line on each face; a block of texels at level l is the pyramid of directions bounded by four planes through c,
// so the ray's stretch in it ends where it first leaves one of those half-spaces (closed form). |x(s)| is convex
// in s, so its largest value over the stretch is at an end: a block whose nearest stored distance lies beyond
// both ends has no surface in front of the ray there and is skipped whole, and the walk climbs a level; otherwise
// it descends. At a texel that the ray reaches or passes behind, the acceptance test of impostors.glsl decides
// with the triangles of that texel and the one before it. So no crossing is stepped over (the search visits every
// texel the ray passes, O(log n) fetches for a stretch no surface comes near), and no energy or step count is
// tuned. The probe and the fallbacks are the fan's (fan_probe): an origin no probe sees or sees edge-on, a ray that
// passes behind a surface, and an escape go to the BVH.
// Define IMPOSTOR_PYRAMID_BINDING; include from tracers.glsl after tracer_fan.glsl.
#ifndef TRACER_PYRAMID_GLSL
#define TRACER_PYRAMID_GLSL

#ifndef IMPOSTOR_PYRAMID_BINDING
#error "define IMPOSTOR_PYRAMID_BINDING before including tracers.glsl"
#endif

layout(std430, binding = IMPOSTOR_PYRAMID_BINDING) readonly buffer ImpostorPyramid {
    uvec4 pyramid_header;       // x: levels above the texels, y: entries per face
    uvec4 pyramid_offsets[4];   // where level l starts within a face: component l % 4 of entry l / 4
    vec4 pyramid_children[];    // per block of level l >= 1: the nearest distances of its four children
};

// The two entries the walk read last, the newer first (key: level, block, layer): a block's siblings, and the
// block just climbed to or descended from, cost no fetch.
struct PyramidCache {
    vec4 entry0, entry1;
    ivec4 key0, key1;
};

PyramidCache pyramid_cache_empty() { return PyramidCache(vec4(0.0), vec4(0.0), ivec4(-1), ivec4(-1)); }

// Blocks visited at most per ray (a ray crosses a few hundred texels of a 128^2 face at most).
const uint PYRAMID_MAX_STEPS = 512u;
// A stretch's end is moved on by this share of the distance to the probe (and of the scene's radius), into the
// next block.
const float PYRAMID_NUDGE = 1e-5;

float pyramid_next(float s_exit, vec3 q) {
    return s_exit + PYRAMID_NUDGE * (s_exit + length(q) + 0.01 * trace_scene_radius);
}

// Whether the ray point x (relative to the centre) lies behind the surface `surface` (normal, triangle) that
// `texel` stores at distance d, by more than `slack`: on the far side of the texel's plane from the probe.
bool pyramid_behind(ivec3 texel, vec4 surface, float d, vec3 x, float slack) {
    vec3 n = surface.xyz;
    if (dot(n, n) == 0.0) return false;
    n = normalize(n);
    vec3 seen = d * impostor_texel_direction(texel);
    // The probe's side of the plane (a plane seen edge-on says nothing).
    float probe_side = -dot(n, seen);
    if (abs(probe_side) < 1e-6 * d) return false;
    return sign(probe_side) * dot(n, x - seen) < -slack;
}

// Entry p of `level` (>= 1) on cube layer `layer`, through the cache.
vec4 pyramid_entry(inout PyramidCache cache, int layer, ivec2 p, uint level) {
    ivec4 key = ivec4(int(level), p, layer);
    if (cache.key0 == key) return cache.entry0;
    if (cache.key1 == key) {
        cache.key1 = cache.key0;
        cache.key0 = key;
        vec4 e = cache.entry1;
        cache.entry1 = cache.entry0;
        cache.entry0 = e;
        return e;
    }
    ++impostor_fetches;
    int n = (textureSize(impostor_distances, 0).x + (1 << level) - 1) >> level;
    vec4 e = pyramid_children[uint(layer) * pyramid_header.y + pyramid_offsets[level / 4u][level % 4u]
                              + uint(p.y * n + p.x)];
    cache.key1 = cache.key0;
    cache.entry1 = cache.entry0;
    cache.key0 = key;
    cache.entry0 = e;
    return e;
}

float pyramid_least(vec4 e) { return min(min(e.x, e.y), min(e.z, e.w)); }

// The nearest distance that block p of `level` on cube layer `layer` stores (level 0: the texel itself): a
// component of its parent's entry, or the least of its own where that is at hand (and at the top).
float pyramid_block(inout PyramidCache cache, int layer, ivec2 p, uint level) {
    uint top = pyramid_header.x;
    if (top == 0u) {
        // A face of one texel has no levels.
        ++impostor_fetches;
        return texelFetch(impostor_distances, ivec3(p, layer), 0).r;
    }
    ivec4 parent = ivec4(int(level) + 1, p >> 1, layer);
    if (level == 0u || (level < top && (cache.key0 == parent || cache.key1 == parent))) {
        return pyramid_entry(cache, layer, p >> 1, level + 1u)[(p.x & 1) | ((p.y & 1) << 1)];
    }
    return pyramid_least(pyramid_entry(cache, layer, p, level));
}

// Where the ray leaves the block of texels lo..hi (exclusive, level 0 texel indices) of a face, after s: the
// least s past which it is outside one of the block's four half-spaces through the centre (1e30: it stays inside
// to infinity). The ray in that face's coordinates (cube_face_coords, linear in the direction): fq + s fr.
float pyramid_block_exit(vec3 fq, vec3 fr, ivec2 lo, ivec2 hi, float s) {
    float res = impostor_resolution();
    vec2 st_lo = 2.0 * vec2(lo) / res - 1.0, st_hi = 2.0 * vec2(hi) / res - 1.0;
    // Inside: sc >= st_lo.x ma, sc <= st_hi.x ma, and the same for tc; each side's value at s = 0 and its rate.
    vec4 at = vec4(fq.x - st_lo.x * fq.z, st_hi.x * fq.z - fq.x, fq.y - st_lo.y * fq.z, st_hi.y * fq.z - fq.y);
    vec4 rate = vec4(fr.x - st_lo.x * fr.z, st_hi.x * fr.z - fr.x, fr.y - st_lo.y * fr.z, st_hi.y * fr.z - fr.y);
    float exit = 1e30;
    for (int i = 0; i < 4; ++i) {
        if (rate[i] < 0.0) exit = min(exit, -at[i] / rate[i]);
    }
    return max(exit, s);
}

// The walk in cube k from the ray point at s_from (which the probe sees). `behind`: the ray passed behind a
// stored surface without crossing a triangle there (a silhouette: what it meets behind, this probe cannot see),
// or, with the fallback, starts behind one (the probe does not see it leave s_from), at s_behind, the start of
// that texel's stretch; unless `go_on` the walk stops there. No hit and not behind: it left through texels that
// store nothing.
bool pyramid_walk(uint k, vec3 o, vec3 r, float s_from, float s_min, bool go_on, out RayHit hit, out bool behind,
                  out float s_behind) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    behind = false;
    s_behind = s_from;
    vec3 q = o - impostor_centre(k);
    int res = textureSize(impostor_distances, 0).x;
    uint top = pyramid_header.x;
    uint level = 0u;
    PyramidCache cache = pyramid_cache_empty();
    // From two footprints on, where the ray has left the surface it starts on.
    float s = s_from + 2.0 * impostor_footprint(length(q + s_from * r));
    float s_start = s;
    // The triangle the texel of the previous stretch saw, and where that stretch began (the crossing may lie
    // there).
    uint prev_triangle = BVH_MISS;
    float s_prev = 0.0;
    // The face the walk is on, and the ray in its coordinates (changed only where the ray leaves it).
    uint face = 6u;
    vec3 fq = vec3(0.0), fr = vec3(0.0);
    for (uint step = 0u; step < PYRAMID_MAX_STEPS; ++step) {
        vec3 x = q + s * r;
        vec3 fc = fq + s * fr;
        if (!(fc.z > 0.0 && abs(fc.x) <= fc.z && abs(fc.y) <= fc.z)) {
            // From the centre itself the ray is seen along r.
            face = cube_face_of(dot(x, x) > 0.0 ? x : r);
            fq = cube_face_coords(face, q);
            fr = cube_face_coords(face, r);
            fc = dot(x, x) > 0.0 ? fq + s * fr : fr;
        }
        ivec2 texel = impostor_face_texel(fc);
        int layer = int(k * 6u + face);
        ivec2 block = texel >> level;
        ivec2 lo = block << level, hi = min((block + 1) << level, ivec2(res));
        float s_exit = pyramid_block_exit(fq, fr, lo, hi, s);
        float d = pyramid_block(cache, layer, block, level);
        float reach = s_exit >= 1e30 ? 1e38 : max(length(x), length(q + s_exit * r));
        if (d > reach) {
            // Nothing stored in front of the ray anywhere in this block: on to the next, a level up (where the
            // ray is still in the same parent, its entry is at hand).
            s = pyramid_next(s_exit, q);
            level = min(level + 1u, top);
            continue;
        }
        if (level > 0u) {
            --level;
            continue;
        }
        ivec3 here = ivec3(texel, layer);
        // The ray goes to infinity inside a texel that sees nothing.
        if (d > IMPOSTOR_EMPTY) return false;
        // The ray reaches the stored distance d in this texel: where |x(s)| = d, or here if it is past it already.
        float along = dot(q, r);
        float root = -along + sqrt(max(along * along - dot(q, q) + d * d, 0.0));
        float s_guess = length(x) >= d ? s : clamp(root, s, s_exit);
        float start = prev_triangle == BVH_MISS ? s : s_prev;
        float foot = impostor_footprint(d);
        float slack = max(s_guess - start, s_exit >= 1e30 ? 0.0 : s_exit - s_guess) + 4.0 * foot;
        ++impostor_fetches;
        vec4 surface = texelFetch(impostor_surfaces, here, 0);
        if (BVH_FALLBACK != 0u && s == s_start && pyramid_behind(here, surface, d, x, 0.0)) {
            // The probe does not see the ray leave its start (the check impostor_g makes when the probe is
            // chosen, trace_pyramid): what it meets, this probe may not see.
            behind = true;
            return false;
        }
        uint tris[4] = uint[4](surface_triangle(surface), prev_triangle, 0u, 0u);
        if (impostor_accept_triangles(tris, prev_triangle == BVH_MISS ? 1u : 2u, o, r, s_guess, slack, foot, s_min,
                                      hit)) {
            return true;
        }
        if (s_exit >= 1e30 || pyramid_behind(here, surface, d, q + s_exit * r, 2.0 * foot)) {
            // Past the surface this texel stores, and on none of its triangles: behind a silhouette.
            if (!behind) s_behind = s;
            behind = true;
            if (!go_on || s_exit >= 1e30) return false;
        }
        prev_triangle = tris[0];
        s_prev = s;
        s = pyramid_next(s_exit, q);
    }
    // Out of steps: as good as behind (the fallback decides).
    behind = true;
    return false;
}

// A TRACE_* answer (tracers.glsl).
uint trace_pyramid(vec3 o, vec3 r, float s_min, vec3 n, out RayHit hit) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    bool origin_seen;
    // With the fallback, the probe that sees the origin: whether it sees the ray leave, the walk's first texel
    // tells (and the BVH takes the ray if not: a fetch or two fewer than asking each probe first). Alone, the
    // nearest probe that sees both, as the fan's.
    uint k = fan_probe(o, BVH_FALLBACK != 0u ? vec3(0.0) : r, n, origin_seen);
    if (k == impostor_count()) return trace_unanswered();
    Fan f;
    if (!make_fan(o, r, impostor_centre(k), f) && !fan_at_centre(f.q_len)) {
        // The ray runs along the line through the centre: its texels are one direction, then the other (no hit:
        // the BVH's, as the fan's).
        return fan_degenerate(k, o, r, s_min, hit) ? TRACE_HIT : trace_unanswered();
    }
    bool behind;
    float s_behind;
    if (BVH_FALLBACK != 0u) {
        // A hidden stretch or an escape is the one answer no triangle confirms: the BVH decides.
        return pyramid_walk(k, o, r, 0.0, s_min, false, hit, behind, s_behind) ? TRACE_HIT : TRACE_BVH;
    }
    // The impostors alone: behind a silhouette, the walk goes on from there in another probe that sees the ray
    // leave that point (as the fan's cascade restarts); where none does, on behind it in the same probe.
    float s_from = 0.0;
    for (uint attempt = 0u; attempt < FAN_PROBE_TRIES; ++attempt) {
        if (pyramid_walk(k, o, r, s_from, s_min, false, hit, behind, s_behind)) return TRACE_HIT;
        if (!behind) return TRACE_MISS;
        uint next = impostor_nearest_seeing(o + s_behind * r, r, FAN_PROBE_TRIES, k);
        if (next == impostor_count()) break;
        k = next;
        s_from = s_behind;
    }
    return trace_answer(pyramid_walk(k, o, r, s_from, s_min, true, hit, behind, s_behind));
}

#endif
