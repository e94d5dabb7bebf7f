#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
// Fixed point to float: the injected intensities (12 per cell) and the geometry volume's occlusion (4 per corner).
// The injected grid starts both the propagation (with its send normalisers) and the accumulated result.
#include "brdf.glsl"
#include "sh.glsl"
#include "lgv.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Injected { int64_t injected[]; };
layout(std430, binding = 1) writeonly buffer Current { vec4 current[]; };
layout(std430, binding = 2) writeonly buffer Accumulated { vec4 accumulated[]; };
layout(std430, binding = 3) readonly buffer Blocking { int64_t blocking_fixed[]; };
layout(std430, binding = 4) writeonly buffer Geometry { vec4 geometry[]; };

layout(push_constant) uniform Push {
    uint cells;
    uint corners;    // geometry volume cells
    float inv_light_scale;
    float inv_geometry_scale;
} pc;

vec4 fixed_to_float(uint i, float inv_scale) {
    return vec4(injected[4u * i], injected[4u * i + 1u], injected[4u * i + 2u], injected[4u * i + 3u]) * inv_scale;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i < pc.cells) {
        vec4 light[3];
        for (uint k = 0u; k < 3u; ++k) {
            light[k] = fixed_to_float(3u * i + k, pc.inv_light_scale);
            current[LGV_STEP_VECTORS * i + k] = light[k];
            accumulated[3u * i + k] = light[k];
        }
        current[LGV_STEP_VECTORS * i + 3u] = vec4(send_normaliser(light), 0.0);
    }
    if (i < pc.corners) {
        geometry[i] = vec4(blocking_fixed[4u * i], blocking_fixed[4u * i + 1u], blocking_fixed[4u * i + 2u],
                           blocking_fixed[4u * i + 3u]) * pc.inv_geometry_scale;
    }
}
