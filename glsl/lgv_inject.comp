#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
// LGV injection: every photon hit on a surface with a diffuse albedo rho is a virtual point light of intensity
// I(w) = rho Phi / pi max(0, <n, w>) (W/sr), whose L1 SH rho Phi / pi C(n) is added to the cell of the hit
// shifted half a cell along n (the VPL lights the side it faces, not the surface it lies on). The sums are
// 64-bit fixed point (value x scale): integer addition is associative, so the result does not depend on the
// order the atomics land in.
#include "brdf.glsl"
#include "lgv.glsl"
#include "photon_records.glsl"
#include "sh.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Records { PhotonRecord records[]; };
layout(std430, binding = 1) buffer Injected { int64_t injected[]; };

layout(push_constant) uniform Push {
    LgvGrid grid;
    uint slots;
    float scale;  // fixed-point units per W/sr, a power of two (src/passes/lgv.rs FixedPoint)
} pc;

void main() {
    // Rows of groups, as raycast.rs dispatch_rows lays them out.
    uint i = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x + gl_GlobalInvocationID.x;
    if (i >= pc.slots) return;
    PhotonRecord r = records[i];
    if (r.flags == PHOTON_UNUSED) return;
    vec3 reflected = unpack_albedo(r.albedo) * r.flux;
    if (all(equal(reflected, vec3(0.0)))) return;
    ivec3 cell = ivec3(floor(lgv_cell_coords(pc.grid, r.position) + 0.5 + 0.5 * r.normal));
    // The grid has a cell of margin around the scene: only a hit outside the scene's bounds lands outside.
    cell = clamp(cell, ivec3(0), ivec3(pc.grid.dims.xyz) - 1);
    vec4 lobe = sh_clamped_cosine(r.normal) / PI;
    uint base = 12u * lgv_index(pc.grid, cell);
    for (uint k = 0u; k < 3u; ++k) {
        vec4 v = lobe * reflected[k] * pc.scale;
        for (uint j = 0u; j < 4u; ++j) {
            if (v[j] != 0.0) atomicAdd(injected[base + 4u * k + j], int64_t(round(v[j])));
        }
    }
}
