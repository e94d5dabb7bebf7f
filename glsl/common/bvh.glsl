// Exact ray tracing against the scene BVH of src/scene/bvh.rs (whose Bvh::intersect is this traversal on the
// CPU). Define BVH_NODES_BINDING and BVH_TRIANGLES_BINDING before including; this declares both buffers.
//
//   bool trace_closest(vec3 origin, vec3 dir, float t_max, out RayHit hit); // nearest hit with t in (0, t_max)
//   bool trace_any(vec3 origin, vec3 dir, float t_max);                      // any hit in (0, t_max)
//
// dir need not be unit length (t is in units of dir). hit.triangle indexes the triangle list the BVH was built
// from (SceneGpu.indices[3 t .. 3 t + 3]); the hit point is v0 + u (v1 - v0) + v (v2 - v0).
//
// Alpha (glTF MASK and BLEND): define BVH_ALPHA_BINDING (the alpha triangles of src/scene/alpha.rs) and the
// texture bindings of textures.glsl; rays pass straight through where such a surface is not there.
#ifndef BVH_GLSL
#define BVH_GLSL

#if !defined(BVH_NODES_BINDING) || !defined(BVH_TRIANGLES_BINDING)
#error "define BVH_NODES_BINDING and BVH_TRIANGLES_BINDING before including bvh.glsl"
#endif
#if !defined(BVH_ALPHA_BINDING)
#error "define BVH_ALPHA_BINDING before including bvh.glsl"
#endif

// Inner node: count 0, children left_or_first and left_or_first + 1. Leaf: triangles left_or_first ..
// left_or_first + count. count 0 with left_or_first 0 is the empty leaf of a scene without triangles.
struct BvhNode {
    vec3 box_min;
    uint left_or_first;
    vec3 box_max;
    uint count;
};

layout(std430, binding = BVH_NODES_BINDING) readonly buffer BvhNodes { BvhNode bvh_nodes[]; };
// Three per triangle: (v0, triangle index as uint bits), (v1 - v0, its alpha triangle + 1 as uint bits, 0 where
// it is opaque), (v2 - v0, 0).
layout(std430, binding = BVH_TRIANGLES_BINDING) readonly buffer BvhTriangles { vec4 bvh_triangles[]; };

struct RayHit {
    float t;
    float u;
    float v;
    uint triangle;
};

const uint BVH_MISS = 0xffffffffu;
// Leaves sit at most MAX_DEPTH (bvh.rs) levels deep and traversal pushes at most one node per level.
const uint BVH_STACK_SIZE = 64u;
// Below this |determinant| the ray is parallel to the triangle; 1/det stays finite.
const float BVH_MIN_DET = 1e-30;
// Smaller direction components (the least normal float) are replaced by it before inverting: no NaN from
// 0 * inf, and a zero component still gives a slab of practically infinite reach.
const float BVH_MIN_DIR = 1.1754944e-38;
// Slab exits pushed out by 1 + 2 gamma(3) (Ize): rounding cannot miss the flat box of an axis-aligned triangle.
const float BVH_SLAB_EXIT_SCALE = 1.0000004;

bool bvh_is_leaf(BvhNode node) {
    return node.count > 0u || node.left_or_first == 0u;
}

// Where the ray enters the box of node i (clamped to 0), if it does so before t_max.
bool bvh_box_entry(uint i, vec3 origin, vec3 inv_dir, float t_max, out float t_entry) {
    vec3 t0 = (bvh_nodes[i].box_min - origin) * inv_dir;
    vec3 t1 = (bvh_nodes[i].box_max - origin) * inv_dir;
    vec3 lo = min(t0, t1);
    vec3 hi = max(t0, t1);
    t_entry = max(max(max(lo.x, lo.y), lo.z), 0.0);
    float t_exit = min(min(hi.x, hi.y), hi.z) * BVH_SLAB_EXIT_SCALE;
    return t_entry <= t_exit && t_entry < t_max;
}

// Möller-Trumbore with inclusive edge tests (no gaps along shared edges); a hit needs t in (0, t_max).
bool bvh_hit_triangle(uint i, vec3 origin, vec3 dir, float t_max, out RayHit hit) {
    vec4 a = bvh_triangles[3u * i];
    vec3 e1 = bvh_triangles[3u * i + 1u].xyz;
    vec3 e2 = bvh_triangles[3u * i + 2u].xyz;
    hit = RayHit(0.0, 0.0, 0.0, floatBitsToUint(a.w));
    vec3 p = cross(dir, e2);
    float det = dot(e1, p);
    if (abs(det) < BVH_MIN_DET) return false;
    float inv_det = 1.0 / det;
    vec3 s = origin - a.xyz;
    hit.u = dot(s, p) * inv_det;
    vec3 q = cross(s, e1);
    hit.v = dot(dir, q) * inv_det;
    hit.t = dot(e2, q) * inv_det;
    return hit.u >= 0.0 && hit.v >= 0.0 && hit.u + hit.v <= 1.0 && hit.t > 0.0 && hit.t < t_max;
}

#include "textures.glsl"

// What the alpha test needs of a MASK or BLEND triangle: its base-colour texture coordinates (the set the
// material names, KHR_texture_transform applied: affine, so per vertex), alpha factor x COLOR_0 alpha per vertex.
struct AlphaTriangle {
    vec4 uv01;          // texture coordinates of vertices 0 and 1
    vec4 uv2_texture;   // of vertex 2; z: texture layer (int bits, -1: none), w: sampler bits (textures.w's)
    vec4 alpha_cutoff;  // xyz: alpha at the vertices; w: MASK's cutoff, or -1 for BLEND
};
layout(std430, binding = BVH_ALPHA_BINDING) readonly buffer AlphaTriangles { AlphaTriangle alpha_triangles[]; };

// A uniform number in [0, 1) from the ray and the triangle: a BLEND surface is there for a fraction alpha of the
// rays that reach a point, the same answer for a shadow ray and a closest-hit ray along one line.
float bvh_coverage_sample(vec3 origin, vec3 dir, uint triangle) {
    uvec3 o = floatBitsToUint(origin), d = floatBitsToUint(dir);
    uint h = triangle * 0x9e3779b9u;
    for (int k = 0; k < 3; ++k) {
        h = (h ^ o[k]) * 0x85ebca6bu;
        h ^= h >> 13u;
        h = (h ^ d[k]) * 0xc2b2ae35u;
        h ^= h >> 16u;
    }
    return float(h >> 8u) / 16777216.0;
}

// Whether alpha triangle `a`'s surface is there at barycentrics (h.u, h.v).
bool bvh_alpha_covers(uint a, RayHit h, vec3 origin, vec3 dir) {
    AlphaTriangle t = alpha_triangles[a];
    float w = 1.0 - h.u - h.v;
    float alpha = dot(vec3(w, h.u, h.v), t.alpha_cutoff.xyz);
    int layer = floatBitsToInt(t.uv2_texture.z);
    if (layer >= 0) {
        vec2 uv = w * t.uv01.xy + h.u * t.uv01.zw + h.v * t.uv2_texture.xy;
        uint bits = floatBitsToUint(t.uv2_texture.w);
        alpha *= filtered_texel(textures_srgb, layer, uv, bits & 3u, (bits >> 2u) & 3u, (bits & 16u) != 0u).a;
    }
    float cutoff = t.alpha_cutoff.w;
    return cutoff >= 0.0 ? alpha >= cutoff : bvh_coverage_sample(origin, dir, h.triangle) < alpha;
}

// Depth-first, near child first, over hits with t in (t_min, t_max) except triangle `skip`. any_hit stops at the
// first hit found, and passes over alpha-tested triangles (`flagged` says whether it met one); otherwise `alpha`
// is the closest hit's alpha triangle + 1 (0: opaque). The alpha test itself runs outside this loop
// (trace_closest): inlined here it made lavapipe's traversal 1.7x slower for every scene.
bool bvh_trace(vec3 origin, vec3 dir, vec2 t_range, uint skip, bool any_hit, out RayHit hit, out uint alpha,
               out bool flagged) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
    alpha = 0u;
    flagged = false;
    vec3 inv_dir = 1.0 / mix(dir, vec3(BVH_MIN_DIR), lessThan(abs(dir), vec3(BVH_MIN_DIR)));
    float t_best = t_range.y;
    uint stack[BVH_STACK_SIZE];
    uint sp = 0u;
    uint index = 0u;
    while (true) {
        BvhNode node = bvh_nodes[index];
        if (bvh_is_leaf(node)) {
            for (uint i = node.left_or_first; i < node.left_or_first + node.count; ++i) {
                RayHit h;
                if (bvh_hit_triangle(i, origin, dir, t_best, h) && h.t > t_range.x && h.triangle != skip) {
                    uint a = floatBitsToUint(bvh_triangles[3u * i + 1u].w);
                    if (any_hit && a != 0u) {
                        flagged = true;
                        continue;
                    }
                    hit = h;
                    alpha = a;
                    t_best = h.t;
                    if (any_hit) return true;
                }
            }
        } else {
            uint left = node.left_or_first;
            float ta, tb;
            bool a = bvh_box_entry(left, origin, inv_dir, t_best, ta);
            bool b = bvh_box_entry(left + 1u, origin, inv_dir, t_best, tb);
            if (a && b) {
                uint near = ta <= tb ? left : left + 1u;
                stack[sp++] = 2u * left + 1u - near;
                index = near;
                continue;
            }
            if (a || b) {
                index = a ? left : left + 1u;
                continue;
            }
        }
        if (sp == 0u) break;
        index = stack[--sp];
    }
    return hit.triangle != BVH_MISS;
}

// Alpha-tested surfaces one behind the other that a ray passes through at most; past them the next is taken as
// there.
const uint BVH_MAX_ALPHA_LAYERS = 16u;

// Whether the closest hit `hit` (alpha triangle + 1 `alpha`) is a surface that is there.
bool bvh_surface_there(RayHit hit, uint alpha, vec3 origin, vec3 dir) {
    return alpha == 0u || bvh_alpha_covers(alpha - 1u, hit, origin, dir);
}

// One traversal call site each (inlined once): past a MASK or BLEND surface that is not there, trace on from it.
bool trace_closest(vec3 origin, vec3 dir, float t_max, out RayHit hit) {
    vec2 range = vec2(0.0, t_max);
    uint skip = BVH_MISS;
    for (uint layer = 0u; layer < BVH_MAX_ALPHA_LAYERS; ++layer) {
        uint alpha;
        bool flagged;
        if (!bvh_trace(origin, dir, range, skip, false, hit, alpha, flagged)) return false;
        if (bvh_surface_there(hit, alpha, origin, dir)) return true;
        range.x = hit.t;
        skip = hit.triangle;
    }
    return true;
}

// Opaque blockers first (the common case, and cheap: any hit will do); only a ray that met alpha-tested triangles
// and no opaque one then looks for the nearest surface that is there.
bool trace_any(vec3 origin, vec3 dir, float t_max) {
    vec2 range = vec2(0.0, t_max);
    uint skip = BVH_MISS;
    bool any_hit = true;
    for (uint layer = 0u; layer <= BVH_MAX_ALPHA_LAYERS; ++layer) {
        RayHit hit;
        uint alpha;
        bool flagged;
        bool found = bvh_trace(origin, dir, range, skip, any_hit, hit, alpha, flagged);
        if (any_hit) {
            if (found || !flagged) return found;
            any_hit = false;
            continue;
        }
        if (!found) return false;
        if (bvh_surface_there(hit, alpha, origin, dir)) return true;
        range.x = hit.t;
        skip = hit.triangle;
    }
    return true;
}

#endif
