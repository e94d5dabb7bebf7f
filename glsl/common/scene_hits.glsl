// The uploaded scene as compute passes read it (src/scene/gpu.rs), at fixed bindings 0-4: vertices, indices
// (triangles grouped by material), materials, lights, emitters; and what a ray hit means there: position,
// normals, uv, and the material as a BSDF Surface. Include after bvh.glsl (RayHit) and textures.glsl.
#ifndef SCENE_HITS_GLSL
#define SCENE_HITS_GLSL
#include "scene.glsl"
#include "brdf.glsl"

struct Vertex { float px, py, pz, nx, ny, nz, u, v; uint material; float r, g, b, a; float tx, ty, tz, tw; float u1, v1; };
// An emissive triangle and the cumulative share of emitted power (area x luminance) up to and including it.
struct Emitter { uint triangle; float cdf; };

layout(std430, binding = 0) readonly buffer Vertices { Vertex vertices[]; };
layout(std430, binding = 1) readonly buffer Indices { uint indices[]; };
layout(std430, binding = 2) readonly buffer Materials { Material materials[]; };
layout(std430, binding = 3) readonly buffer Lights { Light lights[]; };
layout(std430, binding = 4) readonly buffer Emitters { Emitter emitters[]; };

vec3 vertex_position(uint i) { return vec3(vertices[i].px, vertices[i].py, vertices[i].pz); }
vec2 vertex_uv(uint i) { return vec2(vertices[i].u, vertices[i].v); }
vec2 vertex_uv1(uint i) { return vec2(vertices[i].u1, vertices[i].v1); }
vec3 vertex_color(uint i) { return vec3(vertices[i].r, vertices[i].g, vertices[i].b); }
vec4 vertex_tangent(uint i) { return vec4(vertices[i].tx, vertices[i].ty, vertices[i].tz, vertices[i].tw); }

// The emitter whose cumulative share first reaches u, of `count` emitters.
uint pick_emitter(float u, uint count) {
    uint lo = 0u, hi = count - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (emitters[mid].cdf < u) lo = mid + 1u; else hi = mid;
    }
    return lo;
}

// Emitted radiance of triangle `t`'s material at barycentrics (b1, b2), with its emissive texture (and vertex
// colour, where unlit).
vec3 emission_at(uint t, float b1, float b2) {
    uint i0 = indices[3u * t], i1 = indices[3u * t + 1u], i2 = indices[3u * t + 2u];
    Material m = materials[vertices[i0].material];
    float b0 = 1.0 - b1 - b2;
    vec2 uv0 = b0 * vertex_uv(i0) + b1 * vertex_uv(i1) + b2 * vertex_uv(i2);
    vec2 uv1 = b0 * vertex_uv1(i0) + b1 * vertex_uv1(i1) + b2 * vertex_uv1(i2);
    vec3 color = b0 * vertex_color(i0) + b1 * vertex_color(i1) + b2 * vertex_color(i2);
    return m.emission_transmission.rgb * material_texture(m, 2u, uv0, uv1).rgb * emission_tint(m, color);
}

// Triangle t's emission without its texture, the vertex colours (where unlit) averaged: what its share of the
// emitters' power is chosen by (src/scene/emitters.rs triangle_emission).
vec3 triangle_emission(uint t) {
    uint i0 = indices[3u * t], i1 = indices[3u * t + 1u], i2 = indices[3u * t + 2u];
    Material m = materials[vertices[i0].material];
    vec3 color = (vertex_color(i0) + vertex_color(i1) + vertex_color(i2)) / 3.0;
    return m.emission_transmission.rgb * emission_tint(m, color);
}

// Whether triangle t's surface is there at barycentrics (b1, b2) for the ray (o, dir): its material's alpha
// (factor x COLOR_0 alpha x base-colour texture) as the BVH's alpha test reads it (bvh.glsl bvh_alpha_covers,
// from src/scene/alpha.rs's records of the same numbers).
bool triangle_covers(uint t, float b1, float b2, vec3 o, vec3 dir) {
    uint i0 = indices[3u * t], i1 = indices[3u * t + 1u], i2 = indices[3u * t + 2u];
    Material m = materials[vertices[i0].material];
    uint mode = uint(m.alpha.x + 0.5);
    if (mode == ALPHA_OPAQUE) return true;
    float b0 = 1.0 - b1 - b2;
    vec2 uv0 = b0 * vertex_uv(i0) + b1 * vertex_uv(i1) + b2 * vertex_uv(i2);
    vec2 uv1 = b0 * vertex_uv1(i0) + b1 * vertex_uv1(i1) + b2 * vertex_uv1(i2);
    float alpha = m.base_color.a * (b0 * vertices[i0].a + b1 * vertices[i1].a + b2 * vertices[i2].a)
                * material_texture(m, 0u, uv0, uv1).a;
    return mode == ALPHA_MASK ? alpha >= m.alpha.y : bvh_coverage_sample(o, dir, t) < alpha;
}

struct Hit {
    vec3 p;
    vec3 ng;      // geometric normal of the CCW front face
    vec3 ns;      // interpolated shading normal, turned by the material's normal map
    vec3 nv;      // interpolated shading normal before the normal map (what the LGV's cell areas are binned by)
    vec2 uv;
    vec2 uv1;     // TEXCOORD_1
    vec3 color;   // interpolated vertex colour (COLOR_0), multiplying the base colour
    uint material;
};

Hit surface(RayHit h) {
    uint i0 = indices[3u * h.triangle], i1 = indices[3u * h.triangle + 1u], i2 = indices[3u * h.triangle + 2u];
    vec3 p0 = vertex_position(i0), p1 = vertex_position(i1), p2 = vertex_position(i2);
    float w = 1.0 - h.u - h.v;
    Hit o;
    o.p = w * p0 + h.u * p1 + h.v * p2;
    o.ng = normalize(cross(p1 - p0, p2 - p0));
    vec3 n0 = vec3(vertices[i0].nx, vertices[i0].ny, vertices[i0].nz);
    vec3 n1 = vec3(vertices[i1].nx, vertices[i1].ny, vertices[i1].nz);
    vec3 n2 = vec3(vertices[i2].nx, vertices[i2].ny, vertices[i2].nz);
    vec3 ns = w * n0 + h.u * n1 + h.v * n2;
    o.ns = dot(ns, ns) > 0.0 ? normalize(ns) : o.ng;
    o.nv = o.ns;
    o.uv = w * vertex_uv(i0) + h.u * vertex_uv(i1) + h.v * vertex_uv(i2);
    o.uv1 = w * vertex_uv1(i0) + h.u * vertex_uv1(i1) + h.v * vertex_uv1(i2);
    vec4 t0 = vertex_tangent(i0);
    vec4 t = vec4(w * t0.xyz + h.u * vertex_tangent(i1).xyz + h.v * vertex_tangent(i2).xyz, t0.w);
    o.ns = material_normal(materials[vertices[i0].material], o.uv, o.uv1, o.ns, t);
    o.color = w * vertex_color(i0) + h.u * vertex_color(i1) + h.v * vertex_color(i2);
    o.material = vertices[i0].material;
    return o;
}

// A shading normal `s` of hit h turned toward v, as the geometric one is (replaced by the geometric one when it
// points away).
vec3 facing_shading(Hit h, vec3 s, vec3 v) {
    bool front = dot(h.ng, v) > 0.0;
    vec3 n = front ? s : -s;
    return dot(n, v) > 0.0 ? n : (front ? h.ng : -h.ng);
}

// Both sides reflect: the geometric and shading normals turned toward v.
void facing_normals(Hit h, vec3 v, out vec3 ng, out vec3 n) {
    ng = dot(h.ng, v) > 0.0 ? h.ng : -h.ng;
    n = facing_shading(h, h.ns, v);
}

// The BSDF of the hit's material at its uv (textures and vertex colour applied), seen from the front face or not;
// `solid` is whether it refracts into a KHR_materials_volume body. Leaving a solid, the relative IOR inverts
// (Fresnel, refraction, total internal reflection).
Surface material_surface(Hit h, bool front, out bool solid) {
    Material m = materials[h.material];
    vec3 base = m.base_color.rgb * material_texture(m, 0u, h.uv, h.uv1).rgb * h.color;
    vec4 mr = material_texture(m, 1u, h.uv, h.uv1);
    solid = m.specular_color.a > 0.5;
    float ior = solid && !front ? 1.0 / m.params.z : m.params.z;
    return Surface(base, clamp(m.params.x * mr.b, 0.0, 1.0), clamp(m.params.y * mr.g, 0.0, 1.0), ior, m.params.w,
                   m.specular_color.rgb, m.emission_transmission.a);
}

#endif
