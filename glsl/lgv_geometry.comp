#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
// The LGV's geometry volume, from impostor texels: every texel of every cube is a surfel of the surface it sees,
// of area dist^2 dw / |<n, view>| (dw the texel's solid angle). Its blocking of light travelling in direction w
// is (A / s^2) max(0, -<n, w>) (Kaplanyan & Dachsbacher 2010), whose SH (A / s^2) C(n) goes to the nearest cell
// corner (the volume's cells sit between the light grid's, so occluders lie on the faces light crosses). A
// surface seen by several cubes counts once: only the nearest cube that sees the surfel adds it. 64-bit fixed
// point, as the injection.
#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "scene.glsl"
#include "bvh.glsl"
#include "textures.glsl"
#include "scene_hits.glsl"
#define IMPOSTOR_BINDING 12
#include "impostors.glsl"
#include "lgv.glsl"
#include "sh.glsl"
layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 7) buffer Blocking { int64_t blocking[]; };

layout(push_constant) uniform Push {
    LgvGrid grid;
    float scale;  // fixed-point units per unit of blocking
    uint stride;  // every stride-th texel per axis stands for the stride^2 texels around it
} pc;

// Grazing views stand for large areas; this bounds the weight of one texel.
const float MIN_VIEW_COSINE = 0.05;

void main() {
    int res = int(impostor_resolution());
    int stride = int(pc.stride);
    ivec3 texel = ivec3(ivec2(gl_GlobalInvocationID.xy) * stride + stride / 2, gl_GlobalInvocationID.z);
    if (texel.x >= res || texel.y >= res || uint(texel.z) >= 6u * impostor_count()) return;
    uint k = uint(texel.z) / 6u;
    float dist = impostor_distance(texel);
    if (dist > IMPOSTOR_EMPTY) return;
    vec2 st = (vec2(texel.xy) + 0.5) / float(res) * 2.0 - 1.0;
    vec3 view = cube_face_direction(uint(texel.z) % 6u, st);
    vec3 p = impostor_centre(k) + dist * view;
    // Counted once, by the nearest cube that sees it: every cube nearer than k is asked (k sees it, so the search
    // ends there at the latest); trying only the 4 nearest dropped surfels whose 4 nearest cubes, across a wall,
    // do not see them, and blocking is one-sided: light leaked through that wall's unseen side (review).
    if (impostor_nearest_seeing(p, vec3(0.0), impostor_count(), impostor_count()) != k) return;
    vec3 n = texelFetch(impostor_surfaces, texel, 0).xyz;
    // The side the cube sees (texels keep the authored normal).
    if (dot(n, view) > 0.0) n = -n;
    float solid_angle = 4.0 * float(stride * stride) / float(res * res) / pow(1.0 + dot(st, st), 1.5);
    float area = dist * dist * solid_angle / max(abs(dot(n, view)), MIN_VIEW_COSINE);
    float s = pc.grid.origin_cell.w;
    ivec3 corner = clamp(ivec3(round((p - pc.grid.origin_cell.xyz) / s)), ivec3(0), ivec3(pc.grid.dims.xyz));
    uvec3 corners = pc.grid.dims.xyz + 1u;
    uint base = 4u * ((uint(corner.z) * corners.y + uint(corner.y)) * corners.x + uint(corner.x));
    vec4 b = sh_clamped_cosine(n) * (area / (s * s) * pc.scale);
    for (uint j = 0u; j < 4u; ++j) atomicAdd(blocking[base + j], int64_t(round(b[j])));
}
