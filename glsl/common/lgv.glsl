// The light gathering volume's grid (src/passes/lgv.rs): cells of size `cell` from `origin` (the minimum corner
// of cell 0), `dims` cells per axis. Each cell holds, per colour channel, the L1 SH (sh.glsl) of the intensity
// (W/sr) leaving it; in the accumulated grid cell c's channel k is vec4 index 3 c + k. The propagation steps
// keep a fourth vec4 per cell, the channels' send normalisers.
#ifndef LGV_GLSL
#define LGV_GLSL
#include "brdf.glsl"
#include "sh.glsl"

const uint LGV_STEP_VECTORS = 4u;
const float FRONT_SOLID_ANGLE = 0.4006696846;
const float SIDE_SOLID_ANGLE = 0.4234313544;

struct LgvGrid {
    vec4 origin_cell;  // xyz: minimum corner of cell (0, 0, 0); w: cell size (m)
    uvec4 dims;        // xyz: cells per axis; w: cell count
};

uint lgv_index(LgvGrid g, ivec3 c) { return (uint(c.z) * g.dims.y + uint(c.y)) * g.dims.x + uint(c.x); }

bool lgv_inside(LgvGrid g, ivec3 c) { return all(greaterThanEqual(c, ivec3(0))) && all(lessThan(c, ivec3(g.dims.xyz))); }

// Position in cell units, cell centres at integers.
vec3 lgv_cell_coords(LgvGrid g, vec3 p) { return (p - g.origin_cell.xyz) / g.origin_cell.w - 0.5; }

// Face `face` (0: the far one, 1-4: the sides) of the neighbour along `axis` (+x, -x, +y, -y, +z, -z): the unit
// direction w from the sender's centre to the face's centre and its solid angle from there.
void propagation_face(int axis, int face, out vec3 w, out float solid_angle) {
    ivec3 d = ivec3(0);
    d[axis >> 1] = (axis & 1) == 0 ? 1 : -1;
    w = vec3(d);
    solid_angle = FRONT_SOLID_ANGLE;
    if (face > 0) {
        ivec3 side = ivec3(0);
        side[((axis >> 1) + 1 + ((face - 1) >> 1)) % 3] = (face & 1) == 0 ? 1 : -1;
        w = (2.0 * vec3(d) + vec3(side)) / sqrt(5.0);
        solid_angle = SIDE_SOLID_ANGLE;
    }
}

// Per channel, the factor that makes the clamped face fluxes of a cell holding `light` sum to its flux.
vec3 send_normaliser(vec4 light[3]) {
    vec3 sent = vec3(0.0);
    for (int axis = 0; axis < 6; ++axis) {
        for (int face = 0; face < 5; ++face) {
            vec3 w;
            float solid_angle;
            propagation_face(axis, face, w, solid_angle);
            vec4 y = sh_basis(w);
            for (int k = 0; k < 3; ++k) sent[k] += solid_angle * max(dot(light[k], y), 0.0);
        }
    }
    vec3 held = 4.0 * PI * SH_Y0 * vec3(light[0].x, light[1].x, light[2].x);
    vec3 normaliser;
    for (int k = 0; k < 3; ++k) normaliser[k] = held[k] > 0.0 && sent[k] > 0.0 ? held[k] / sent[k] : 0.0;
    return normaliser;
}

#endif
