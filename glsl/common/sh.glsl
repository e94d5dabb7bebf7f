// L1 real spherical harmonics (4 coefficients), in the order and signs of the LPV literature (Kaplanyan &
// Dachsbacher 2010): Y = (Y00, Y1-1, Y10, Y11) = (0.282094792, -0.488602512 y, 0.488602512 z, -0.488602512 x).
// Mirrored by src/sh.rs, whose unit tests check the projections.
#ifndef SH_GLSL
#define SH_GLSL

const float SH_Y0 = 0.282094792;
const float SH_Y1 = 0.488602512;
// Projection of the clamped cosine max(0, <n, w>): pi Y00 and 2 pi / 3 Y1m.
const float SH_C0 = 0.886226925;
const float SH_C1 = 1.02332671;

vec4 sh_basis(vec3 w) { return vec4(SH_Y0, -SH_Y1 * w.y, SH_Y1 * w.z, -SH_Y1 * w.x); }

vec4 sh_clamped_cosine(vec3 n) { return vec4(SH_C0, -SH_C1 * n.y, SH_C1 * n.z, -SH_C1 * n.x); }

#endif
