// Indirect light from an LGV: the propagated one (Kaplanyan's LPV, 3 vec4 per cell: lgv.glsl) or the density
// one (LGV_DENSITY_SLOTS vec4 per cell: lgv_modes.glsl), as `mode` (LGV_*) says. Declare `lgv_cells` (vec4[])
// before including.
#ifndef LGV_LOOKUP_GLSL
#define LGV_LOOKUP_GLSL
#include "lgv.glsl"
#include "lgv_modes.glsl"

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

// Propagated LGV: indirect light reflected toward v at p (shading normal n facing v) on surface s: the
// Lambertian part from the irradiance, and a rough specular lobe as its directional albedo at v times the
// radiance arriving from the mirror direction (the LGV's radiance is as blurry as L1 SH, about as wide as rough
// lobes; smooth ones are the specular pass's).
vec3 lgv_propagated_indirect(LgvGrid grid, Surface s, vec3 p, vec3 n, vec3 v) {
    vec3 reflected = diffuse_albedo(s) / PI * lgv_irradiance(grid, p, n);
    if (!(s.roughness * s.roughness < MIN_ALPHA)) {
        reflected += rough_specular_albedo(s, max(dot(n, v), 0.0)) * lgv_radiance(grid, p, n, reflect(-v, n));
    }
    return reflected;
}

// Density LGV: the irradiance (W/m2) at p with normal n, sum_c t_c F_c(n) / sum_c t_c A_c(n) over the 8 cells
// around p (trilinear weights t_c): the flux and the area of the cells' bins that n belongs to (weights n_axis^2),
// or for the SH reading the cells' SH of incident flux against the clamped cosine about n over their area.
// `arrival`: the mean direction the light arrived from (luminance-weighted, from the same bins; 0 when unknown, as
// in the SH reading).
vec3 lgv_density_irradiance(LgvGrid grid, uint mode, vec3 p, vec3 n, out vec3 arrival) {
    vec3 c = clamp(lgv_cell_coords(grid, p), vec3(0.0), vec3(grid.dims.xyz) - 1.0);
    ivec3 c0 = clamp(ivec3(floor(c)), ivec3(0), ivec3(grid.dims.xyz) - 2);
    vec3 f = c - vec3(c0);
    vec3 flux = vec3(0.0);
    vec3 direction = vec3(0.0);
    float area = 0.0;
    // <Y(w), C(n)> = 1/4 + <w, n> / 2 per unit flux: the injection's normaliser.
    vec4 cosine = sh_clamped_cosine(n);
    for (int i = 0; i < 8; ++i) {
        ivec3 o = ivec3(i & 1, (i >> 1) & 1, i >> 2);
        vec3 w3 = mix(1.0 - f, f, vec3(o));
        float t = w3.x * w3.y * w3.z;
        uint base = LGV_DENSITY_SLOTS * lgv_index(grid, c0 + o);
        if (mode == LGV_DENSITY_NORMAL) {
            for (int axis = 0; axis < 3; ++axis) {
                uint bin = base + lgv_orientation_bin(axis, n[axis]);
                float w = t * n[axis] * n[axis];
                flux += w * lgv_cells[bin].rgb;
                direction += w * lgv_cells[bin + LGV_DIRECTION_SLOTS].xyz;
                area += w * lgv_cells[bin].a;
            }
        } else {
            flux += t * max(vec3(dot(lgv_cells[base], cosine), dot(lgv_cells[base + 1u], cosine),
                                 dot(lgv_cells[base + 2u], cosine)), vec3(0.0));
            area += t * lgv_cells[base + 3u].x;
        }
    }
    // Below a thousandth of a cell face of surface nothing here was sampled reliably.
    float s = grid.origin_cell.w;
    // Luminance is linear: the bins' flux luminance is the sum the directions were weighted by.
    float lum = luminance(flux);
    arrival = lum > 0.0 ? direction / lum : vec3(0.0);
    return area > 1e-3 * s * s ? flux / area : vec3(0.0);
}

// A rough specular lobe's reflection of irradiance e whose light arrived from the mean direction `arrival`: the
// light modelled as radiance linear in the direction, L(l) = c (1 + 3 <b, l>) over the hemisphere, b from the
// mean (the cosine-weighted mean of l under it is ((2/3 + 3/2 b_n) n + 3/4 b_t) / (1 + 2 b_n)), limited to
// |b| <= 1/3 so that L stays positive; reflected by the lobe's albedo A and first moments M_n, M_t
// (src/brdf_albedo.rs): c (A + 3 (b_n M_n + <b_t, t> M_t)), c = e / (pi (1 + 2 b_n)). Evenly arriving light
// (mean (2/3) n) gives b = 0 and the albedo alone: A e / pi.
vec3 lgv_lobe_reflection(Surface s, vec3 n, vec3 v, vec3 e, vec3 arrival) {
    float nv = max(dot(n, v), 0.0);
    vec3 albedo = rough_specular_moment(s, nv, 0);
    if (dot(arrival, arrival) == 0.0) return albedo * e / PI;
    float m_n = clamp(dot(arrival, n), 0.0, 1.0);
    vec3 m_t = arrival - dot(arrival, n) * n;
    // m_n = (2/3 + 3/2 b_n) / (1 + 2 b_n) solved for b_n (m_n = 0.7 at the limit b_n = 1/3, 0.5 at -1/3), and
    // m_t = 3/4 b_t / (1 + 2 b_n) for b_t.
    float b_n = m_n >= 0.7 ? 1.0 / 3.0 : max((2.0 / 3.0 - m_n) / (2.0 * m_n - 1.5), -1.0 / 3.0);
    vec3 b_t = m_t * (1.0 + 2.0 * b_n) / 0.75;
    vec3 b = b_n * n + b_t;
    float len = length(b);
    if (len > 1.0 / 3.0) b *= (1.0 / 3.0) / len;
    vec3 r = reflect(-v, n);
    vec3 t = r - dot(r, n) * n;
    float tl = length(t);
    t = tl > 1e-6 ? t / tl : vec3(0.0);
    vec3 moments = 3.0 * (dot(b, n) * rough_specular_moment(s, nv, 1) + dot(b, t) * rough_specular_moment(s, nv, 2));
    return max(albedo + moments, vec3(0.0)) * e / (PI * (1.0 + 2.0 * dot(b, n)));
}

// Indirect light reflected toward v at p (shading normal n facing v) on surface s, from the LGV in `mode`. The
// density LGV's irradiance is reflected by the diffuse albedo over pi and, unless the surface is a mirror, by the
// rough specular lobe from the light's mean arrival direction (lgv_lobe_reflection; the SH reading has none, so
// its lobe reflects by the directional albedo alone, as the splats' does).
vec3 lgv_indirect(LgvGrid grid, uint mode, Surface s, vec3 p, vec3 n, vec3 v) {
    if (mode == LGV_PROPAGATED) return lgv_propagated_indirect(grid, s, p, n, v);
    vec3 arrival;
    vec3 e = lgv_density_irradiance(grid, mode, p, n, arrival);
    bool mirror = s.roughness * s.roughness < MIN_ALPHA;
    return diffuse_albedo(s) * e / PI + (mirror ? vec3(0.0) : lgv_lobe_reflection(s, n, v, e, arrival));
}

#endif
