// How an LGV's cells are read (LgvMode of src/passes/lgv.rs) and the density LGV's layout
// (src/passes/lgv_density.rs).
#ifndef LGV_MODES_GLSL
#define LGV_MODES_GLSL

const uint LGV_PROPAGATED = 1u;
const uint LGV_DENSITY_NORMAL = 2u;
const uint LGV_DENSITY_SH = 3u;

// Fixed-point sums per cell (6 bins x RGB, then 6 bins x the luminance-weighted incident direction xyz; or 4 SH x
// RGB), areas per cell (one per bin), and resolved vec4 per cell: six bins of (flux RGB, area), then six of
// (direction sum xyz, 0), whose ratio to the bin's flux luminance is the mean direction its light arrived from;
// or the SH of R, G, B and (area, 0, 0, 0).
const uint LGV_DENSITY_SUMS = 36u;
const uint LGV_DENSITY_AREAS = 6u;
const uint LGV_DENSITY_SLOTS = 12u;
const uint LGV_DIRECTION_SUMS = 18u;
const uint LGV_DIRECTION_SLOTS = 6u;

// The orientation bin of a normal's component along `axis`: +x, -x, +y, -y, +z, -z.
uint lgv_orientation_bin(int axis, float component) { return 2u * uint(axis) + (component < 0.0 ? 1u : 0u); }

#endif
