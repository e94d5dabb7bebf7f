//! Directional albedo of the rough specular lobe of glsl/common/brdf.glsl: how much of the light arriving evenly
//! over the hemisphere the GGX lobe reflects towards a viewer at cos(theta_v) (equivalently, by reciprocity, how
//! much of a beam from that direction it reflects in all). The gatherers reflect the light of the grids through
//! the lobe as through a Lambertian surface of this albedo, and the environment's split sum scales its
//! prefiltered radiance by it.
//!
//! The table is our own BRDF integrated numerically (GGX with alpha = roughness^2, separable Smith, the exact
//! dielectric Fresnel of the IOR, Schlick's for metals), not an analytic fit of another BRDF: Karis' EnvBRDFApprox
//! (used before) was, for an IOR 1.5 dielectric, 17-24% low at roughness 0.5 (but 18% high at cos 0.2) and at
//! roughness 1 24% high face-on and 2.5x low at cos 0.1.
//!
//! build.rs includes this file (it has no dependencies), writes the table to OUT_DIR for `SceneGpu` to upload
//! and gives the shaders its sizes as the generated `brdf_albedo_table.glsl`; the unit tests below check it
//! against an independent integration.

/// Samples of cos(theta_v): `i / (ALBEDO_NV - 1)` (the first at [`MIN_NV`]).
pub const ALBEDO_NV: usize = 32;
/// Samples of the perceptual roughness: `j / (ALBEDO_ROUGHNESS - 1)`.
pub const ALBEDO_ROUGHNESS: usize = 16;
/// Samples of a dielectric's r = (ior - 1) / (ior + 1): `k * ALBEDO_R_STEP`, interpolated linearly in r^2 (the
/// reflectance face-on, to which the albedo is close to proportional). r = 0.6 is an IOR of 4.
pub const ALBEDO_R_COUNT: usize = 13;
pub const ALBEDO_R_STEP: f64 = 0.05;
/// Grazing view: the albedo's limit is finite, its integrand's 1 / cos(theta_v) is not.
const MIN_NV: f64 = 1e-3;
/// Below this alpha brdf.glsl treats a lobe as a mirror; the table's mirror end uses it.
const MIN_ALPHA: f64 = 1e-3;
/// Channels of the table: the metal's Schlick terms A and B (albedo = F0 A + B) and one dielectric channel per
/// sample of r.
pub const ALBEDO_CHANNELS: usize = 2 + ALBEDO_R_COUNT;
/// Moments of the table, each [`ALBEDO_CHANNELS`] channels: the albedo (int f cos dl), then the lobe's first
/// moments int (n.l) f cos dl and int (t.l) f cos dl, t the unit tangent towards the mirror direction (none
/// face-on). A receiver told the mean direction its light arrived from (the density LGV's direction sums) models
/// the light as linear in l and reflects it by these (lgv_lookup.glsl `lgv_indirect`).
pub const ALBEDO_MOMENTS: usize = 3;
/// Half-vector samples per table entry, a stratified grid of this many per side.
const STRATA: usize = 64;

/// Unpolarised Fresnel reflectance of a dielectric of relative IOR `eta` at cos(incident) `c` (brdf.glsl's).
pub fn fresnel_dielectric(c: f64, eta: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    let g2 = eta * eta - 1.0 + c * c;
    if g2 < 0.0 {
        return 1.0;
    }
    let g = g2.sqrt();
    let a = (g - c) / (g + c);
    let b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    0.5 * a * a * (1.0 + b * b)
}

/// Smith shadowing of one direction for GGX (brdf.glsl's).
pub fn ggx_g1(nx: f64, alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    2.0 * nx / (nx + (a2 + (1.0 - a2) * nx * nx).sqrt())
}

/// The IOR of a table sample of r.
pub fn ior_of_r(r: f64) -> f64 {
    (1.0 + r) / (1.0 - r)
}

/// cos(theta_v) and roughness of table entry (i, j).
pub fn entry_angles(i: usize, j: usize) -> (f64, f64) {
    let nv = (i as f64 / (ALBEDO_NV - 1) as f64).max(MIN_NV);
    (nv, j as f64 / (ALBEDO_ROUGHNESS - 1) as f64)
}

/// Every channel's albedo and first moments ([`ALBEDO_MOMENTS`]) at cos(theta_v) `nv` and roughness
/// `roughness`: half vectors drawn from the GGX distribution on a stratified grid, each weighted
/// F G1(l) G1(v) (v.h) / ((n.v) (n.h)).
pub fn integrate(nv: f64, roughness: f64) -> [[f64; ALBEDO_CHANNELS]; ALBEDO_MOMENTS] {
    let alpha = (roughness * roughness).max(MIN_ALPHA);
    let a2 = alpha * alpha;
    let v = [(1.0 - nv * nv).max(0.0).sqrt(), 0.0, nv];
    let mut sums = [[0.0; ALBEDO_CHANNELS]; ALBEDO_MOMENTS];
    for y in 0..STRATA {
        for x in 0..STRATA {
            let u1 = (y as f64 + 0.5) / STRATA as f64;
            let u2 = (x as f64 + 0.5) / STRATA as f64;
            let nh = ((1.0 - u1) / (1.0 + (a2 - 1.0) * u1)).sqrt();
            let sh = (1.0 - nh * nh).max(0.0).sqrt();
            let phi = 2.0 * std::f64::consts::PI * u2;
            let h = [sh * phi.cos(), sh * phi.sin(), nh];
            let vh = v[0] * h[0] + v[1] * h[1] + v[2] * h[2];
            let nl = 2.0 * vh * h[2] - v[2];
            if nl <= 0.0 || vh <= 0.0 {
                continue;
            }
            let weight = ggx_g1(nl, alpha) * ggx_g1(nv, alpha) * vh / (nv * nh);
            let schlick = (1.0 - vh).powi(5);
            let mut channels = [0.0; ALBEDO_CHANNELS];
            channels[0] = (1.0 - schlick) * weight;
            channels[1] = schlick * weight;
            for (k, value) in channels[2..].iter_mut().enumerate() {
                *value = fresnel_dielectric(vh, ior_of_r(k as f64 * ALBEDO_R_STEP)) * weight;
            }
            // l = 2 (v.h) h - v; the mirror direction's tangent is -x (v leans towards +x).
            let tangent = -(2.0 * vh * h[0] - v[0]);
            for (moment, factor) in sums.iter_mut().zip([1.0, nl, tangent]) {
                for (sum, value) in moment.iter_mut().zip(channels) {
                    *sum += value * factor;
                }
            }
        }
    }
    sums.map(|moment| moment.map(|s| s / (STRATA * STRATA) as f64))
}

/// The whole table, by moment, channel, roughness, then cos(theta_v) (channel c of moment k is numbered
/// `k * ALBEDO_CHANNELS + c`).
pub fn table() -> Vec<f32> {
    let mut values = vec![0.0; ALBEDO_MOMENTS * ALBEDO_CHANNELS * ALBEDO_ROUGHNESS * ALBEDO_NV];
    for j in 0..ALBEDO_ROUGHNESS {
        for i in 0..ALBEDO_NV {
            let (nv, roughness) = entry_angles(i, j);
            let moments = integrate(nv, roughness);
            for (c, value) in moments.iter().flatten().enumerate() {
                values[(c * ALBEDO_ROUGHNESS + j) * ALBEDO_NV + i] = *value as f32;
            }
        }
    }
    values
}

/// The table's sizes as GLSL constants, for brdf.glsl's `rough_specular_albedo`.
pub fn glsl_sizes() -> String {
    format!(
        "// Generated by build.rs from src/brdf_albedo.rs: the rough specular lobe's albedo table's sizes.\n\
         #ifndef BRDF_ALBEDO_TABLE_GLSL\n#define BRDF_ALBEDO_TABLE_GLSL\n\
         const int ALBEDO_NV = {ALBEDO_NV};\nconst int ALBEDO_ROUGHNESS = {ALBEDO_ROUGHNESS};\n\
         const int ALBEDO_R_COUNT = {ALBEDO_R_COUNT};\nconst float ALBEDO_R_STEP = {ALBEDO_R_STEP:?};\n\
         const int ALBEDO_CHANNELS = {ALBEDO_CHANNELS};\n#endif\n"
    )
}

/// Bilinear lookup of channel `c` at cos(theta_v) `nv` and `roughness`, as brdf.glsl does it.
pub fn lookup(values: &[f32], c: usize, nv: f64, roughness: f64) -> f64 {
    let x = nv.clamp(0.0, 1.0) * (ALBEDO_NV - 1) as f64;
    let y = roughness.clamp(0.0, 1.0) * (ALBEDO_ROUGHNESS - 1) as f64;
    let (i, j) = (
        (x as usize).min(ALBEDO_NV - 2),
        (y as usize).min(ALBEDO_ROUGHNESS - 2),
    );
    let (fx, fy) = (x - i as f64, y - j as f64);
    let at = |i: usize, j: usize| values[(c * ALBEDO_ROUGHNESS + j) * ALBEDO_NV + i] as f64;
    let low = at(i, j) * (1.0 - fx) + at(i + 1, j) * fx;
    let high = at(i, j + 1) * (1.0 - fx) + at(i + 1, j + 1) * fx;
    low * (1.0 - fy) + high * fy
}

/// A dielectric's albedo or moment `moment` (Fresnel of `ior`, specular factor 1) from the table, interpolated
/// in r^2.
pub fn dielectric(values: &[f32], moment: usize, nv: f64, roughness: f64, ior: f64) -> f64 {
    let r = ((ior - 1.0) / (ior + 1.0)).clamp(0.0, (ALBEDO_R_COUNT - 1) as f64 * ALBEDO_R_STEP);
    let k = ((r / ALBEDO_R_STEP) as usize).min(ALBEDO_R_COUNT - 2);
    let (r0, r1) = (k as f64 * ALBEDO_R_STEP, (k + 1) as f64 * ALBEDO_R_STEP);
    let t = (r * r - r0 * r0) / (r1 * r1 - r0 * r0);
    let c = moment * ALBEDO_CHANNELS + 2 + k;
    let low = lookup(values, c, nv, roughness);
    low + (lookup(values, c + 1, nv, roughness) - low) * t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lobe integrated the other way: light directions on a uniform (cos theta, phi) grid over the
    /// hemisphere, the BRDF evaluated as brdf.glsl's brdf_cos does (no importance sampling to share a mistake
    /// with). Returns the dielectric's albedo and moments for `ior` and the metal's for `f0`.
    fn brute_force(nv: f64, roughness: f64, ior: f64, f0: f64) -> [(f64, f64); ALBEDO_MOMENTS] {
        let alpha = (roughness * roughness).max(MIN_ALPHA);
        let v = [(1.0 - nv * nv).sqrt(), 0.0, nv];
        let n = 800;
        let mut sums = [(0.0, 0.0); ALBEDO_MOMENTS];
        for a in 0..n {
            for b in 0..n {
                let nl = (a as f64 + 0.5) / n as f64;
                let phi = 2.0 * std::f64::consts::PI * (b as f64 + 0.5) / n as f64;
                let sl = (1.0 - nl * nl).sqrt();
                let l = [sl * phi.cos(), sl * phi.sin(), nl];
                let h = [v[0] + l[0], v[1] + l[1], v[2] + l[2]];
                let len = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
                let (nh, vh) = (h[2] / len, (v[0] * h[0] + v[2] * h[2]) / len);
                let t = nh * nh * (alpha * alpha - 1.0) + 1.0;
                let d = alpha * alpha / (std::f64::consts::PI * t * t);
                let micro = d * ggx_g1(nl, alpha) * ggx_g1(nv, alpha) / (4.0 * nl * nv);
                // d(omega) = d(cos theta) d(phi): the grid's cell is 2 pi / n^2.
                let w = micro * nl * 2.0 * std::f64::consts::PI / (n * n) as f64;
                let (dielectric, metal) = (
                    fresnel_dielectric(vh, ior) * w,
                    (f0 + (1.0 - f0) * (1.0 - vh).powi(5)) * w,
                );
                for (sum, factor) in sums.iter_mut().zip([1.0, nl, -l[0]]) {
                    sum.0 += dielectric * factor;
                    sum.1 += metal * factor;
                }
            }
        }
        sums
    }

    #[test]
    fn the_table_agrees_with_a_brute_force_integration_between_its_samples() {
        let values = table();
        // Off the table's samples in every coordinate, glTF's default IOR and others; rough enough for the
        // uniform grid to resolve the lobe.
        for &(nv, roughness, ior, f0) in &[
            (0.93, 0.5, 1.5, 0.9),
            (0.41, 0.5, 1.5, 0.04),
            (0.17, 0.63, 1.33, 0.5),
            (0.66, 0.87, 1.7, 0.95),
            (0.05, 1.0, 2.4, 0.2),
            (0.8, 0.35, 1.45, 0.6),
        ] {
            let exact = brute_force(nv, roughness, ior, f0);
            for (moment, (dielectric_exact, metal_exact)) in exact.into_iter().enumerate() {
                let d = super::dielectric(&values, moment, nv, roughness, ior);
                let c = moment * ALBEDO_CHANNELS;
                let m =
                    f0 * lookup(&values, c, nv, roughness) + lookup(&values, c + 1, nv, roughness);
                // Relative to the albedo (a tangent moment can be near 0). The dielectric's 3% is the
                // interpolation between IORs (1.5 is a sample: 0.5% there).
                let (scale_d, scale_m) = exact[0];
                assert!(
                    (d - dielectric_exact).abs() < 0.03 * scale_d,
                    "dielectric moment {moment} at nv {nv}, roughness {roughness}, ior {ior}: {d} vs {dielectric_exact}"
                );
                assert!(
                    (m - metal_exact).abs() < 0.01 * scale_m,
                    "metal moment {moment} at nv {nv}, roughness {roughness}, f0 {f0}: {m} vs {metal_exact}"
                );
            }
        }
    }

    #[test]
    fn a_white_metal_reflects_at_most_everything_and_a_smooth_one_all_of_it() {
        let values = table();
        for j in 0..ALBEDO_ROUGHNESS {
            for i in 0..ALBEDO_NV {
                let (nv, roughness) = entry_angles(i, j);
                let white = lookup(&values, 0, nv, roughness) + lookup(&values, 1, nv, roughness);
                assert!(
                    white <= 1.0 + 1e-3,
                    "{white} at nv {nv}, roughness {roughness}"
                );
            }
        }
        // The roughest white metal seen face-on: D = 1 / pi and G1(v) = 1, so the albedo is
        // int_0^1 mu / (1 + mu) d(mu) = 1 - ln 2 (Karis' fit said 0.45).
        let roughest = lookup(&values, 0, 1.0, 1.0) + lookup(&values, 1, 1.0, 1.0);
        assert!((roughest - (1.0 - 2f64.ln())).abs() < 1e-3, "{roughest}");
        // A mirror's albedo is its Fresnel reflectance at the view angle.
        for nv in [0.2, 0.5, 1.0] {
            let white = lookup(&values, 0, nv, 0.0) + lookup(&values, 1, nv, 0.0);
            assert!((white - 1.0).abs() < 1e-3, "{white} at nv {nv}");
            let glass = super::dielectric(&values, 0, nv, 0.0, 1.5);
            let fresnel = fresnel_dielectric(nv, 1.5);
            assert!(
                (glass / fresnel - 1.0).abs() < 0.02,
                "{glass} vs {fresnel} at nv {nv}"
            );
        }
    }
}
