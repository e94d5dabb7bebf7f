// The light gathering volume's grid (src/passes/lgv.rs): cells of size `cell` from `origin` (the minimum corner
// of cell 0), `dims` cells per axis. Each cell holds, per colour channel, the L1 SH (sh.glsl) of the intensity
// (W/sr) leaving it; cell c's channel k is vec4 index 3 c + k.
#ifndef LGV_GLSL
#define LGV_GLSL

struct LgvGrid {
    vec4 origin_cell;  // xyz: minimum corner of cell (0, 0, 0); w: cell size (m)
    uvec4 dims;        // xyz: cells per axis; w: cell count
};

uint lgv_index(LgvGrid g, ivec3 c) { return (uint(c.z) * g.dims.y + uint(c.y)) * g.dims.x + uint(c.x); }

bool lgv_inside(LgvGrid g, ivec3 c) { return all(greaterThanEqual(c, ivec3(0))) && all(lessThan(c, ivec3(g.dims.xyz))); }

// Position in cell units, cell centres at integers.
vec3 lgv_cell_coords(LgvGrid g, vec3 p) { return (p - g.origin_cell.xyz) / g.origin_cell.w - 0.5; }

#endif
