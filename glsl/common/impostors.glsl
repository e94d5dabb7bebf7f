// Distance impostors as the photon tracers read them (src/passes/impostors.rs): cube maps of radial distance
// around probe centres (light cubes first, then scene probes), each texel with the triangle it sees, and the
// orthographic maps of directional lights. Define IMPOSTOR_BINDING (five consecutive bindings: cube distances,
// cube surfaces, cube centres, directional distances, directional surfaces) before including, after
// scene_hits.glsl.
//
// Every search ends in the same acceptance test: the ray must cross the triangle of one of the texels around
// the point found (within a texel of its edges), near that point. The impostor decides which surface is hit;
// the triangle says exactly where. A bracket at a depth discontinuity (the ray passes behind a silhouette as
// the probe sees it) crosses no such triangle and is rejected, so searches go on past it.
#ifndef IMPOSTORS_GLSL
#define IMPOSTORS_GLSL
#include "distance_map.glsl"

layout(binding = IMPOSTOR_BINDING) uniform sampler2DArray impostor_distances;
layout(binding = IMPOSTOR_BINDING + 1) uniform sampler2DArray impostor_surfaces;
layout(std430, binding = IMPOSTOR_BINDING + 2) readonly buffer ImpostorCentres {
    uvec4 impostor_header;   // x: number of cubes; y: 1 where the scene has MASK or BLEND surfaces
    vec4 impostor_centres[];
};
layout(binding = IMPOSTOR_BINDING + 3) uniform sampler2DArray ortho_distances;
layout(binding = IMPOSTOR_BINDING + 4) uniform sampler2DArray ortho_surfaces;

// Stored where a texel sees nothing (impostors.rs EMPTY_DISTANCE); anything beyond this half is empty.
const float IMPOSTOR_EMPTY = 5e29;

// Texel fetches of this invocation (distances and surfaces), for the tracers' cost figures.
uint impostor_fetches = 0u;

uint impostor_count() { return impostor_header.x; }
vec3 impostor_centre(uint k) { return impostor_centres[k].xyz; }
float impostor_resolution() { return float(textureSize(impostor_distances, 0).x); }

// World size of one texel seen from a probe at distance `dist` (a face spans 2 units of tangent at distance 1).
float impostor_footprint(float dist) { return 2.0 * dist / impostor_resolution(); }

// The texel of a face that face coordinates fc (cube_face_coords, fc.z > 0) fall in.
ivec2 impostor_face_texel(vec3 fc) {
    int res = textureSize(impostor_distances, 0).x;
    vec2 uv = 0.5 * (fc.xy / fc.z + 1.0);
    return clamp(ivec2(floor(uv * float(res))), ivec2(0), ivec2(res - 1));
}

// The unit direction from a cube's centre through the centre of `texel`.
vec3 impostor_texel_direction(ivec3 texel) {
    return cube_face_direction(uint(texel.z) % 6u, (vec2(texel.xy) + 0.5) * (2.0 / impostor_resolution()) - 1.0);
}

// The texel of cube k that direction d (from its centre) falls in.
ivec3 impostor_texel(uint k, vec3 d) {
    uint face = cube_face_of(d);
    return ivec3(impostor_face_texel(cube_face_coords(face, d)), int(k * 6u + face));
}

float impostor_distance(ivec3 texel) {
    ++impostor_fetches;
    return texelFetch(impostor_distances, texel, 0).r;
}

// The triangle a texel's surface (normal, triangle) names: BVH_MISS where the texel sees nothing (w < 0).
uint surface_triangle(vec4 surface) {
    return surface.w < 0.0 ? BVH_MISS : uint(surface.w + 0.5);
}

uint impostor_triangle(sampler2DArray surfaces, ivec3 texel) {
    ++impostor_fetches;
    return surface_triangle(texelFetch(surfaces, texel, 0));
}

// The ray o + s r (unit r) against the plane of triangle t: the hit when the plane point lies within `margin` of
// the triangle (barycentrics clamped for the attributes) and within `slack` of the ray parameter `s_guess`.
bool impostor_triangle_hit(uint t, vec3 o, vec3 r, float s_guess, float slack, float margin, float s_min,
                           out RayHit hit) {
    vec3 p0 = vertex_position(indices[3u * t]);
    vec3 e1 = vertex_position(indices[3u * t + 1u]) - p0, e2 = vertex_position(indices[3u * t + 2u]) - p0;
    vec3 n = cross(e1, e2);
    float denom = dot(n, r), n_len = length(n);
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    if (!(abs(denom) > 1e-7 * n_len)) return false;
    float s = dot(n, p0 - o) / denom;
    if (!(s > s_min) || abs(s - s_guess) > slack) return false;
    vec3 x = o + s * r - p0;
    float d00 = dot(e1, e1), d01 = dot(e1, e2), d11 = dot(e2, e2), d20 = dot(x, e1), d21 = dot(x, e2);
    float det = d00 * d11 - d01 * d01;
    if (!(det > 0.0)) return false;
    float u = (d11 * d20 - d01 * d21) / det, v = (d00 * d21 - d01 * d20) / det;
    float cu = max(u, 0.0), cv = max(v, 0.0);
    float sum = cu + cv;
    if (sum > 1.0) { cu /= sum; cv /= sum; }
    if (length(x - cu * e1 - cv * e2) > margin) return false;
    hit = RayHit(s, cu, cv, t);
    return true;
}

// The acceptance test for the ray point at s_guess against the first `count` (<= 4) of triangles `tris` (BVH_MISS:
// none): the nearest crossing strictly inside one of them, else the nearest within `margin` of one (as geometry:
// tracers.glsl asks whether a MASK or BLEND surface is there).
bool impostor_accept_triangles(uint tris[4], uint count, vec3 o, vec3 r, float s_guess, float slack, float margin,
                               float s_min, out RayHit hit) {
    hit = RayHit(1e30, 0.0, 0.0, BVH_MISS);
    for (uint pass = 0u; pass < 2u && hit.triangle == BVH_MISS; ++pass) {
        for (uint i = 0u; i < count; ++i) {
            bool repeated = tris[i] == BVH_MISS;
            for (uint j = 0u; j < i; ++j) repeated = repeated || tris[j] == tris[i];
            RayHit h;
            if (!repeated && impostor_triangle_hit(tris[i], o, r, s_guess, slack, pass == 0u ? 0.0 : margin, s_min, h)
                && h.t < hit.t) {
                hit = h;
            }
        }
    }
    return hit.triangle != BVH_MISS;
}

// impostor_accept_triangles with the triangles that `count` (<= 4) texels of `surfaces` see.
bool impostor_accept(sampler2DArray surfaces, ivec3 texels[4], uint count, vec3 o, vec3 r, float s_guess,
                     float slack, float margin, float s_min, out RayHit hit) {
    uint tris[4];
    for (uint i = 0u; i < count; ++i) tris[i] = impostor_triangle(surfaces, texels[i]);
    return impostor_accept_triangles(tris, count, o, r, s_guess, slack, margin, s_min, hit);
}

// Within this many footprints of the stored distance, a texel's surface is reconstructed as its plane.
const float IMPOSTOR_PLANE_BAND = 4.0;

// g(s) - 1 of cube k for the ray point at s: |x - c| / D(x - c) - 1; < 0 in front of the stored surface
// (free space), > 0 behind it; -1 where the cube sees nothing. D is the texel's distance, which holds at its
// centre only: near it (a point leaving the surface, a crossing), a surface seen obliquely would look nearer or
// farther by up to a footprint x the tangent of its slope. There the texel's plane (its normal through its centre
// point) gives the distance along x instead, at the cost of a surface fetch.
float impostor_g(uint k, vec3 o, vec3 r, float s, out ivec3 texel) {
    vec3 x = o + s * r - impostor_centre(k);
    texel = impostor_texel(k, x);
    float d = impostor_distance(texel);
    if (d > IMPOSTOR_EMPTY) return -1.0;
    float len = length(x);
    if (abs(len - d) < IMPOSTOR_PLANE_BAND * impostor_footprint(d)) {
        ++impostor_fetches;
        vec3 n = texelFetch(impostor_surfaces, texel, 0).xyz;
        vec3 centre_dir = impostor_texel_direction(texel);
        float along = dot(n, x / len);
        // Planes seen nearly edge-on say little: keep the texel's distance.
        if (abs(along) > 0.05) d = d * dot(n, centre_dir) / along;
    }
    return len / d - 1.0;
}

// Whether cube k sees the point x (no stored surface in front of it, within `texels` texels' footprint).
bool impostor_sees(uint k, vec3 x, float texels) {
    vec3 d = x - impostor_centre(k);
    float dist = length(d);
    if (dist == 0.0) return true;
    return dist <= impostor_distance(impostor_texel(k, d)) + texels * impostor_footprint(dist);
}

// The cube whose centre is nearest x among those farther than `after` (ties broken by index above `after_k`);
// impostor_count() when none is left. Call with after = -1 for the nearest.
uint impostor_nearest(vec3 x, float after, uint after_k) {
    uint best = impostor_count();
    float best_dist = 1e38;
    for (uint k = 0u; k < impostor_count(); ++k) {
        float dist = distance(x, impostor_centre(k));
        bool later = dist > after || (dist == after && k > after_k);
        if (later && dist < best_dist) {
            best = k;
            best_dist = dist;
        }
    }
    return best;
}

// The nearest cube other than `exclude` that sees x (trying at most `tries` cubes by distance) and, unless
// `leaving` is 0, sees a ray leave x along `leaving` into free space (a point on a surface is seen, within
// texels, from both sides of it: from the probe inside a glass body too); impostor_count() when none does.
uint impostor_nearest_seeing(vec3 x, vec3 leaving, uint tries, uint exclude) {
    float after = -1.0;
    uint after_k = 0u;
    for (uint i = 0u; i < tries; ++i) {
        uint k = impostor_nearest(x, after, after_k);
        if (k == impostor_count()) break;
        after = distance(x, impostor_centre(k));
        after_k = k;
        ivec3 texel;
        if (k != exclude && impostor_sees(k, x, 3.0)
            && (leaving == vec3(0.0) || impostor_g(k, x, leaving, 2.0 * impostor_footprint(after), texel) < 0.0)) {
            return k;
        }
    }
    return impostor_count();
}

// The texel of cube k that direction d falls in and the three next to it toward d (the 2x2 texels around d, as
// bilinear filtering would take them; clamped to the face).
void impostor_quad(uint k, vec3 d, out ivec3 texels[4]) {
    uint face = cube_face_of(d);
    vec3 fc = cube_face_coords(face, d);
    int res = textureSize(impostor_distances, 0).x;
    vec2 t = 0.5 * (fc.xy / fc.z + 1.0) * float(res) - 0.5;
    ivec2 base = ivec2(floor(t));
    for (int i = 0; i < 4; ++i) {
        texels[i] = ivec3(clamp(base + ivec2(i & 1, i >> 1), ivec2(0), ivec2(res - 1)), int(k * 6u + face));
    }
    // Nearest first: the texel d falls in.
    ivec2 own = clamp(ivec2(floor(t + 0.5)), ivec2(0), ivec2(res - 1));
    for (int i = 1; i < 4; ++i) {
        if (texels[i].xy == own) {
            texels[i] = texels[0];
            texels[0].xy = own;
        }
    }
}

// The margin a lookup in `texels` of `distances` accepts: `foot` where their stored distances agree within
// `slack` (one surface: a crossing just beside a texel's triangle is on its neighbour in that surface); across a
// depth step (an edge) none when `exact_edges` (the plane beside an edge is a guess: on the zdm2 level 2-16 m off
// for 2.4% of the sun's photons; the caller's BVH decides), else `foot` too.
float impostor_lookup_margin(sampler2DArray distances, ivec3 texels[4], float slack, float foot, bool exact_edges) {
    if (!exact_edges) return foot;
    float near = 1e38, far = 0.0;
    for (uint i = 0u; i < 4u; ++i) {
        ++impostor_fetches;
        float d = texelFetch(distances, texels[i], 0).r;
        near = min(near, d);
        far = max(far, d);
    }
    return far - near <= slack ? foot : 0.0;
}

// The exact hit of the ray from o along r whose point at s_guess the centre of cube k sees along `seen`: the
// triangles of the 2x2 texels around that direction decide (a crossing beside them by impostor_lookup_margin).
bool impostor_lookup(uint k, vec3 seen, vec3 o, vec3 r, float s_guess, float s_min, bool exact_edges,
                     out RayHit hit) {
    ivec3 texels[4];
    impostor_quad(k, seen, texels);
    float foot = impostor_footprint(distance(o + s_guess * r, impostor_centre(k)));
    float margin = impostor_lookup_margin(impostor_distances, texels, 4.0 * foot, foot, exact_edges);
    return impostor_accept(impostor_surfaces, texels, 4u, o, r, s_guess, 4.0 * foot, margin, s_min, hit);
}

// Whether none of `texels` (of `distances`) stores a surface: a ray seen there leaves the scene.
bool impostor_all_empty(sampler2DArray distances, ivec3 texels[4]) {
    bool empty = true;
    for (uint i = 0u; i < 4u && empty; ++i) {
        ++impostor_fetches;
        empty = texelFetch(distances, texels[i], 0).r > IMPOSTOR_EMPTY;
    }
    return empty;
}

// The exact first hit of a ray leaving cube k's centre: the surface stored along r, made exact by its triangle.
// `empty`: no hit, and none of the 2x2 texels around r stores a surface (the ray leaves the scene).
bool impostor_lookup_from_centre(uint k, vec3 o, vec3 r, float s_min, bool exact_edges, out RayHit hit,
                                 out bool empty) {
    float d = impostor_distance(impostor_texel(k, r));
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    empty = false;
    if (d > IMPOSTOR_EMPTY) {
        ivec3 texels[4];
        impostor_quad(k, r, texels);
        empty = impostor_all_empty(impostor_distances, texels);
        return false;
    }
    return impostor_lookup(k, r, o, r, d, s_min, exact_edges, hit);
}

// The exact first hit of a directional light's photon from the entry plane of its map `layer` (direction `dir`,
// square of half size `half_size` around `centre`). `empty`: as for impostor_lookup_from_centre.
bool impostor_lookup_ortho(uint layer, vec3 dir, vec3 centre, float half_size, vec3 o, float s_min,
                           bool exact_edges, out RayHit hit, out bool empty) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    empty = false;
    vec3 u, v;
    ortho_basis(dir, u, v);
    vec3 q = o - centre;
    vec2 uv = 0.5 * (vec2(dot(q, u), dot(q, v)) / half_size + 1.0);
    int res = textureSize(ortho_distances, 0).x;
    ivec3 texels[4];
    vec2 t = uv * float(res) - 0.5;
    ivec2 base = ivec2(floor(t)), own = clamp(ivec2(floor(t + 0.5)), ivec2(0), ivec2(res - 1));
    texels[0] = ivec3(own, int(layer));
    for (int i = 1; i < 4; ++i) {
        // The other three of the 2x2 around uv (own is one of them; its slot takes the fourth).
        ivec2 p = clamp(base + ivec2(i & 1, i >> 1), ivec2(0), ivec2(res - 1));
        if (p == own) p = clamp(base, ivec2(0), ivec2(res - 1));
        texels[i] = ivec3(p, int(layer));
    }
    ++impostor_fetches;
    float d = texelFetch(ortho_distances, texels[0], 0).r;
    if (d > IMPOSTOR_EMPTY) {
        // Off the map (the photon disc is wider than the map's square) or over empty texels: it leaves the scene.
        empty = any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))
            || impostor_all_empty(ortho_distances, texels);
        return false;
    }
    float s = d - (dot(q, dir) + half_size);
    float foot = 2.0 * half_size / float(res);
    float margin = impostor_lookup_margin(ortho_distances, texels, 4.0 * foot, foot, exact_edges);
    return impostor_accept(ortho_surfaces, texels, 4u, o, dir, s, 4.0 * foot, margin, s_min, hit);
}

// A search parameter p along the ray o + s r, as one probe sees it: the Szirmay-Kalos parameter t in [0, 1) with
// s = a t / (1 - t) (SEARCH_T), or the fan angle a in [0, Theta) of the probe, s = |q| sin a / sin(Theta - a)
// (SEARCH_FAN). Either way p_end (1, or Theta) is the point at infinity, seen along r.
const uint SEARCH_T = 0u;
const uint SEARCH_FAN = 1u;
struct SearchParam { uint kind; float scale; float theta; float p_end; };

float search_s(SearchParam sp, float p) {
    if (sp.kind == SEARCH_T) return sp.scale * p / (1.0 - p);
    return sp.scale * sin(p) / sin(sp.theta - p);
}

// Value of g - 1 taken for the point at infinity when the probe sees a surface along r.
const float G_INFINITE = 1e30;

// g - 1 of cube k at parameter p (the texel it read in `texel`).
float search_g(uint k, vec3 o, vec3 r, SearchParam sp, float p, out ivec3 texel) {
    if (p >= sp.p_end) {
        texel = impostor_texel(k, r);
        return impostor_distance(texel) > IMPOSTOR_EMPTY ? -1.0 : G_INFINITE;
    }
    return impostor_g(k, o, r, search_s(sp, p), texel);
}

// Refines the bracket lo < hi (g_lo < 0 <= g_hi) with `steps` regula falsi iterations (Illinois: the end that
// stays twice halves its weight, against stagnation on point-sampled steps; bisection while hi is at
// infinity), then tests the texels at both ends.
bool search_refine(uint k, vec3 o, vec3 r, SearchParam sp, float lo, float g_lo, ivec3 tex_lo, float hi, float g_hi,
                   ivec3 tex_hi, uint steps, float s_min, out RayHit hit) {
    int side = 0;
    for (uint i = 0u; i < steps; ++i) {
        float p = g_hi >= G_INFINITE ? 0.5 * (lo + hi) : lo + (hi - lo) * (-g_lo) / (g_hi - g_lo);
        if (!(p > lo && p < hi)) break;
        ivec3 tex;
        float g = search_g(k, o, r, sp, p, tex);
        if (g < 0.0) {
            lo = p; g_lo = g; tex_lo = tex;
            if (side == -1 && g_hi < G_INFINITE) g_hi *= 0.5;
            side = -1;
        } else {
            hi = p; g_hi = g; tex_hi = tex;
            if (side == 1) g_lo *= 0.5;
            side = 1;
        }
    }
    float s_lo = search_s(sp, lo);
    float s_hi = hi >= sp.p_end ? 1e30 : search_s(sp, hi);
    float s_guess = g_hi >= G_INFINITE ? s_lo : s_lo + (s_hi - s_lo) * (-g_lo) / max(g_hi - g_lo, 1e-30);
    float foot = impostor_footprint(distance(o + s_guess * r, impostor_centre(k)));
    ivec3 texels[4] = ivec3[4](tex_hi, tex_lo, tex_hi, tex_lo);
    return impostor_accept(impostor_surfaces, texels, 2u, o, r, s_guess, max(4.0 * foot, s_hi - s_lo), foot,
                           s_min, hit);
}

// Szirmay-Kalos search in cube k over [p_lo, p_hi]: `linear` equal steps in p, and at every step from
// undershoot (g < 1) to overshoot a refinement (search_refine); the first accepted hit ends it. A rejected
// bracket (a depth discontinuity) lets the linear search go on behind it.
bool impostor_search(uint k, vec3 o, vec3 r, SearchParam sp, float p_lo, float p_hi, uint linear, uint secant,
                     float s_min, out RayHit hit) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    ivec3 tex_prev;
    float p_prev = p_lo;
    float g_prev = search_g(k, o, r, sp, p_prev, tex_prev);
    for (uint i = 1u; i <= linear; ++i) {
        float p = p_lo + (p_hi - p_lo) * float(i) / float(linear);
        ivec3 tex;
        float g = search_g(k, o, r, sp, p, tex);
        if (g_prev < 0.0 && g >= 0.0
            && search_refine(k, o, r, sp, p_prev, g_prev, tex_prev, p, g, tex, secant, s_min, hit)) {
            return true;
        }
        p_prev = p; g_prev = g; tex_prev = tex;
    }
    return false;
}

#endif
