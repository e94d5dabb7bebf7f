#version 460
#extension GL_GOOGLE_include_directive : require
// One LGV propagation step (Kaplanyan & Dachsbacher 2010), as a gather: every cell takes
// light from its 6 neighbours. A neighbour at -d sends, through each of the 5 faces of this cell it sees (the
// face opposite it, solid angle 0.4006696846 sr from its centre, and the 4 side faces, 0.4234313544 sr each, in
// directions (2 d + side) / sqrt 5), the flux dw I(w_f), w_f toward the face's centre; each is re-emitted into
// this cell as a clamped-cosine lobe (Phi_f / pi) C(w_f) about w_f. (Kaplanyan re-emits about the face's
// normal, which turns a fifth of the light sideways every step; about w_f light keeps heading outward: on the
// Cornell boxes the indirect light's relMSE drops from 1.07 to 0.69 (Point) and 0.18 to 0.12 (Bevy), docs/GI.md.)
// The 30 faces of the 6
// neighbours tile the neighbour's sphere. Negative evaluations are clamped to 0 (no negative light), which alone
// would add 12-14% per step (a fresh VPL lobe's SH is negative behind it: src/sh.rs), so each sender's face
// fluxes are scaled to sum to the flux it holds (send_normaliser of src/sh.rs): the step conserves flux exactly.
// With occlusion on, the geometry volume at the face between the two cells (the mean of its four corners) blocks
// the fraction clamp(B(-w_f), 0, 1) of what crosses it.
#include "brdf.glsl"
#include "sh.glsl"
#include "lgv.glsl"
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// Per cell: the SH of R, G, B and their send normalisers (lgv.glsl LGV_STEP_VECTORS).
layout(std430, binding = 0) readonly buffer Source { vec4 source[]; };
layout(std430, binding = 1) writeonly buffer Target { vec4 target[]; };
layout(std430, binding = 2) buffer Accumulated { vec4 accumulated[]; };
layout(std430, binding = 3) readonly buffer Geometry { vec4 geometry[]; };

layout(push_constant) uniform Push {
    LgvGrid grid;
    uint occlusion;  // 1: the geometry volume blocks (not on the first step: VPLs sit on their own surfels)
} pc;

// The geometry volume's occlusion SH on the face between cell c and its neighbour c + d (d a unit axis).
vec4 face_blocking(ivec3 c, ivec3 d) {
    // Corner (i, j, k) of the corner grid is the minimum corner of cell (i, j, k); the face's corners are those of
    // the farther cell's near face.
    ivec3 base = c + max(d, ivec3(0));
    ivec3 a = d.x != 0 ? ivec3(0, 1, 0) : ivec3(1, 0, 0);
    ivec3 b = d.z != 0 ? ivec3(0, 1, 0) : ivec3(0, 0, 1);
    uvec3 corners = pc.grid.dims.xyz + 1u;
    vec4 sum = vec4(0.0);
    for (int i = 0; i < 4; ++i) {
        ivec3 p = base + (i & 1) * a + (i >> 1) * b;
        sum += geometry[(uint(p.z) * corners.y + uint(p.y)) * corners.x + uint(p.x)];
    }
    return 0.25 * sum;
}

void main() {
    ivec3 cell = ivec3(gl_GlobalInvocationID);
    if (!lgv_inside(pc.grid, cell)) return;
    vec4 sum[3] = vec4[3](vec4(0.0), vec4(0.0), vec4(0.0));
    for (int axis = 0; axis < 6; ++axis) {
        // d: the direction light travels from the neighbour into this cell.
        ivec3 d = ivec3(0);
        d[axis >> 1] = (axis & 1) == 0 ? 1 : -1;
        ivec3 from = cell - d;
        if (!lgv_inside(pc.grid, from)) continue;
        uint src = LGV_STEP_VECTORS * lgv_index(pc.grid, from);
        vec4 light[3] = vec4[3](source[src], source[src + 1u], source[src + 2u]);
        vec3 normaliser = source[src + 3u].xyz;
        vec4 blocking = pc.occlusion != 0u ? face_blocking(from, d) : vec4(0.0);
        for (int face = 0; face < 5; ++face) {
            vec3 w;
            float solid_angle;
            propagation_face(axis, face, w, solid_angle);
            vec4 y = sh_basis(w);
            float open = 1.0 - clamp(dot(blocking, sh_basis(-w)), 0.0, 1.0);
            vec4 lobe = sh_clamped_cosine(w) * (solid_angle * open / PI);
            for (int k = 0; k < 3; ++k) sum[k] += normaliser[k] * max(dot(light[k], y), 0.0) * lobe;
        }
    }
    uint cell_index = lgv_index(pc.grid, cell);
    uint dst = LGV_STEP_VECTORS * cell_index;
    for (int k = 0; k < 3; ++k) {
        target[dst + uint(k)] = sum[k];
        accumulated[3u * cell_index + uint(k)] += sum[k];
    }
    target[dst + 3u] = vec4(send_normaliser(sum), 0.0);
}
