#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
// Density LGV injection (src/passes/lgv_density.rs): every photon arrival after at least one scattering event
// adds its flux to the cell that holds the hit, split by orientation:
// - LGV_DENSITY_NORMAL: into the bins (axis, sign of n_axis) of the surface normal n with weights n_axis^2, and
//   its luminance times its incident direction into the bins' direction sums;
// - LGV_DENSITY_SH: as the L1 SH of the incident direction, scaled so that the lookup with the photon's own
//   normal gives back its flux: <Y(w), C(n)> = 1/4 + <w, n> / 2 for a unit flux.
// 64-bit fixed point (value x scale), order-independent like the other injections.
#include "lgv.glsl"
#include "lgv_modes.glsl"
#include "photon_records.glsl"
#include "sh.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Records { PhotonRecord records[]; };
layout(std430, binding = 1) buffer Flux { int64_t flux[]; };

layout(push_constant) uniform Push {
    LgvGrid grid;
    uint slots;
    float scale;  // fixed-point units per W, a power of two
    uint mode;
    uint skip_caustics;
} pc;

void add(uint index, float value) {
    int64_t q = int64_t(round(value * pc.scale));
    if (q != 0) atomicAdd(flux[index], q);
}

void main() {
    // Rows of groups, as raycast.rs dispatch_rows lays them out.
    uint i = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x + gl_GlobalInvocationID.x;
    if (i >= pc.slots) return;
    PhotonRecord r = records[i];
    if (r.flags == PHOTON_UNUSED || (r.flags & PHOTON_BOUNCES_MASK) == 0u) return;
    if (pc.skip_caustics != 0u && (r.flags & PHOTON_SPECULAR_ONLY) != 0u) return;
    if (all(equal(r.flux, vec3(0.0)))) return;
    // The cell that holds the hit (cell centres at integer coordinates).
    ivec3 cell = ivec3(floor(lgv_cell_coords(pc.grid, r.position) + 0.5));
    vec3 n = r.normal;
    vec3 w_in = -r.direction;
    vec4 sh = sh_basis(w_in) / (0.25 + 0.5 * clamp(dot(w_in, n), 0.0, 1.0));
    if (lgv_inside(pc.grid, cell)) {
        vec3 weighted = r.flux;
        uint base = LGV_DENSITY_SUMS * lgv_index(pc.grid, cell);
        if (pc.mode == LGV_DENSITY_NORMAL) {
            for (int axis = 0; axis < 3; ++axis) {
                float share = n[axis] * n[axis];
                if (share == 0.0) continue;
                uint bin = lgv_orientation_bin(axis, n[axis]);
                for (uint ch = 0u; ch < 3u; ++ch) add(base + 3u * bin + ch, share * weighted[ch]);
                vec3 direction = share * luminance(weighted) * w_in;
                for (uint j = 0u; j < 3u; ++j) add(base + LGV_DIRECTION_SUMS + 3u * bin + j, direction[j]);
            }
        } else {
            for (uint ch = 0u; ch < 3u; ++ch) {
                for (uint j = 0u; j < 4u; ++j) add(base + 4u * ch + j, sh[j] * weighted[ch]);
            }
        }
    }
}
