// Irradiance from the accumulated LGV. Declare `lgv_cells` (vec4[], 3 per cell: lgv.glsl) before including.
#ifndef LGV_LOOKUP_GLSL
#define LGV_LOOKUP_GLSL
#include "lgv.glsl"

// Irradiance (W/m2, per channel) at p with normal n from the LGV `grid`: cell intensity / s^2 is radiance (see
// src/passes/lgv.rs), E = max(0, <L, C(-n)>), looked up trilinearly half a cell off the surface along n (where
// the injection put the surface's own light).
// The accumulated SH of R, G and B at p, trilinear over cell centres.
void lgv_sample(LgvGrid grid, vec3 p, out vec4 sh[3]) {
    vec3 c = clamp(lgv_cell_coords(grid, p), vec3(0.0), vec3(grid.dims.xyz) - 1.0);
    // The grid has at least 3 cells per axis (a cell of margin on each side).
    ivec3 c0 = clamp(ivec3(floor(c)), ivec3(0), ivec3(grid.dims.xyz) - 2);
    vec3 f = c - vec3(c0);
    for (int k = 0; k < 3; ++k) sh[k] = vec4(0.0);
    for (int i = 0; i < 8; ++i) {
        ivec3 o = ivec3(i & 1, (i >> 1) & 1, i >> 2);
        vec3 w3 = mix(1.0 - f, f, vec3(o));
        uint base = 3u * lgv_index(grid, c0 + o);
        for (int k = 0; k < 3; ++k) sh[k] += w3.x * w3.y * w3.z * lgv_cells[base + uint(k)];
    }
}

vec3 lgv_irradiance(LgvGrid grid, vec3 p, vec3 n) {
    float s = grid.origin_cell.w;
    vec4 sh[3];
    lgv_sample(grid, p + 0.5 * s * n, sh);
    vec4 cosine = sh_clamped_cosine(-n);
    vec3 e = vec3(dot(sh[0], cosine), dot(sh[1], cosine), dot(sh[2], cosine));
    return max(e, vec3(0.0)) / (s * s);
}

// Radiance (W/(m2 sr)) arriving at p (normal n) from direction `from`: the light travelling along -from, at the
// same place as the irradiance lookup.
vec3 lgv_radiance(LgvGrid grid, vec3 p, vec3 n, vec3 from) {
    float s = grid.origin_cell.w;
    vec4 sh[3];
    lgv_sample(grid, p + 0.5 * s * n, sh);
    vec4 y = sh_basis(-from);
    return max(vec3(dot(sh[0], y), dot(sh[1], y), dot(sh[2], y)), vec3(0.0)) / (s * s);
}

// Indirect light reflected toward v at p (shading normal n facing v) on surface s: the Lambertian part from the
// irradiance, and a rough specular lobe as its directional albedo at v times the radiance arriving from the
// mirror direction (the LGV's radiance is as blurry as L1 SH, about as wide as rough lobes; smooth ones are the
// specular pass's).
vec3 lgv_indirect(LgvGrid grid, Surface s, vec3 p, vec3 n, vec3 v) {
    vec3 reflected = diffuse_albedo(s) / PI * lgv_irradiance(grid, p, n);
    if (!(s.roughness * s.roughness < MIN_ALPHA)) {
        reflected += rough_specular_albedo(s, max(dot(n, v), 0.0)) * lgv_radiance(grid, p, n, reflect(-v, n));
    }
    return reflected;
}

#endif
