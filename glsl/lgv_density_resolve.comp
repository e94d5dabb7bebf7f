#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
// Density LGV resolve (src/passes/lgv_density.rs): the fixed-point flux sums as floats beside each bin's area,
// LGV_DENSITY_SLOTS vec4 per cell (lgv_modes.glsl).
#include "lgv_modes.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Flux { int64_t flux[]; };
layout(std430, binding = 1) readonly buffer Area { float area[]; };
layout(std430, binding = 2) writeonly buffer Cells { vec4 cells[]; };

layout(push_constant) uniform Push {
    uint cells;
    uint mode;
    float inv_scale;
} pc;

void main() {
    uint c = gl_GlobalInvocationID.x;
    if (c >= pc.cells) return;
    uint sums = LGV_DENSITY_SUMS * c, areas = LGV_DENSITY_AREAS * c, slots = LGV_DENSITY_SLOTS * c;
    for (uint s = 0u; s < LGV_DENSITY_SLOTS; ++s) {
        vec4 v = vec4(0.0);
        if (pc.mode == LGV_DENSITY_NORMAL && s < LGV_DIRECTION_SLOTS) {
            for (uint ch = 0u; ch < 3u; ++ch) v[ch] = float(flux[sums + 3u * s + ch]) * pc.inv_scale;
            v.w = area[areas + s];
        } else if (pc.mode == LGV_DENSITY_NORMAL) {
            uint d = sums + LGV_DIRECTION_SUMS + 3u * (s - LGV_DIRECTION_SLOTS);
            for (uint j = 0u; j < 3u; ++j) v[j] = float(flux[d + j]) * pc.inv_scale;
        } else if (s < 3u) {
            for (uint j = 0u; j < 4u; ++j) v[j] = float(flux[sums + 4u * s + j]) * pc.inv_scale;
        } else if (s == 3u) {
            v.x = area[areas];
        }
        cells[slots + s] = v;
    }
}
