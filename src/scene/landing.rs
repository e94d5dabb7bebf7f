//! Where the gathered light lands: a small photon pass on the CPU for the scene analysis, which sizes the
//! density LGV's cells by the surface the photons it gathers land on rather than by the whole surface
//! ([`super::analysis::lgv_grid`]). On a sunlit level most of the surface is dark (rooms under roofs, the
//! outsides of the level's hull: the light lands on half of zdm2's surface); in a closed box it spreads over most
//! of it.
//!
//! The pilot asks where light arrives after a scattering, not how much (the GPU's photons carry the light), so it
//! simplifies: photons leave each source evenly (a spot over its outer cone without its falloff, the environment
//! by its sampling density with equal weights, emitters by their emission factor without its texture), and every
//! surface is a Lambertian reflector of its base colour's luminance (metals too, whose lobe reflects less: zdm2's
//! white roughness-1 metal about 0.3), except that glass passes photons on and smooth metals mirror them.

use super::bvh::Bvh;
use super::emitters::{emitter_table, luminance, Emitter};
use super::light_power::ScenePower;
use super::{LightKind, Scene};
use crate::passes::lgv::LgvGrid;
use crate::passes::lgv_density::{cell_areas, holding_cell, Orientation};
use crate::passes::photons::photon_counts;
use crate::random::SplitMix64;
use glam::Vec3;

/// Photons the pilot traces at most, and the arrivals after a scattering it stops at (a closed box gives them
/// within 2000 photons; a sunlit level, whose photons mostly leave it after their first hit, takes all of them).
const PILOT_PHOTONS: u32 = 1 << 16;
const PILOT_ARRIVALS: usize = 4096;
/// Bounces a pilot photon takes at most, whatever the GPU's take (`--max-bounces`): later ones add little to
/// where light lands, and each is a ray on one CPU core.
const PILOT_BOUNCES: u32 = 8;

/// Transmission above this passes a photon on unchanged; metals smoother than [`MIRROR_ROUGHNESS`] reflect it.
const GLASS_TRANSMISSION: f32 = 0.5;
const MIRROR_ROUGHNESS: f32 = 0.2;

/// The photon-weighted area A_eff = 1 / sum_c p_c^2 / A_c of the surface the light lands on after a scattering
/// (m2), over the cells of the LGV grid of `resolution` cells along the scene's longest side: p_c is the share
/// of the arrivals' light in cell c and A_c the surface area the cell holds (`cell_areas`, as the LGV counts it).
/// For light spread evenly over a share f of the surface it is f times the surface's area; N photons put on
/// average N s^2 / A_eff of them on a cell face of side s where they land. `None` without two photons' arrivals
/// in one cell (no light, or light that leaves the scene at its first hit).
pub fn landing_area(scene: &Scene, resolution: u32, max_bounces: u32) -> Option<f64> {
    let grid = LgvGrid::over(&scene.bounds, resolution).ok()?;
    let triangles = scene.triangles();
    let bvh = Bvh::build(&scene.vertices, &triangles);
    let area = cell_areas(scene, &grid, Orientation::IncidentSh);
    // Per cell the light of every photon's arrivals (S_c) and the sum of each photon's share squared (Q_c), and
    // the same over all cells: (S_c^2 - Q_c) / (S^2 - Q) counts pairs of arrivals of different photons only, a
    // consistent estimate of p_c^2 (one photon's arrivals, in a corner, would add pairs that are not independent).
    let mut sums = vec![(0.0f64, 0.0f64); area.len()];
    let (mut total, mut total_squares) = (0.0f64, 0.0f64);
    let mut of_photon: Vec<(usize, f64)> = Vec::new();
    for arrivals in pilot_photons(scene, &triangles, &bvh, max_bounces) {
        of_photon.clear();
        for (position, weight) in arrivals {
            let Some(cell) = holding_cell(&grid, position) else {
                continue;
            };
            match of_photon.iter_mut().find(|(c, _)| *c == cell) {
                Some((_, w)) => *w += weight,
                None => of_photon.push((cell, weight)),
            }
        }
        let photon: f64 = of_photon.iter().map(|(_, w)| w).sum();
        total += photon;
        total_squares += photon * photon;
        for &(cell, w) in &of_photon {
            sums[cell].0 += w;
            sums[cell].1 += w * w;
        }
    }
    let pairs = total * total - total_squares;
    if pairs.is_nan() || pairs <= 0.0 {
        return None;
    }
    let density: f64 = sums
        .iter()
        .zip(&area)
        .filter(|(_, a)| a[0] > 0.0)
        .map(|((s, q), a)| (s * s - q) / pairs / f64::from(a[0]))
        .sum();
    (density > 0.0).then(|| (1.0 / density).min(scene.surface_area()))
}

/// Each pilot photon's arrivals after at least one scattering (position, share of the light), photon after
/// photon until [`PILOT_ARRIVALS`] or [`PILOT_PHOTONS`]. Photons per source in proportion to its power, as the
/// GPU's ([`photon_counts`]), in an order that keeps those proportions wherever the pilot stops: source s's
/// photon k at (k + 1/2) / count_s.
fn pilot_photons(
    scene: &Scene,
    triangles: &[[u32; 3]],
    bvh: &Bvh,
    max_bounces: u32,
) -> Vec<Vec<(Vec3, f64)>> {
    let power = ScenePower::of(scene);
    let Ok(counts) = photon_counts(&power, PILOT_PHOTONS) else {
        return Vec::new();
    };
    let powers: Vec<Vec3> = power
        .punctual
        .iter()
        .copied()
        .chain([power.emissive, power.environment])
        .collect();
    let mut photons: Vec<(f64, usize)> = counts
        .iter()
        .enumerate()
        .flat_map(|(source, &count)| {
            (0..count).map(move |k| ((k as f64 + 0.5) / f64::from(count), source))
        })
        .collect();
    photons.sort_by(|a, b| a.0.total_cmp(&b.0));
    let source = Source::new(scene, triangles);
    let offset = source.offset;
    let mut rng = SplitMix64(0x5eed);
    let (mut paths, mut arrivals) = (Vec::new(), 0);
    for (_, s) in photons {
        if arrivals >= PILOT_ARRIVALS {
            break;
        }
        let Some((mut origin, mut dir)) = source.emit(s, &mut rng) else {
            continue;
        };
        let share = f64::from(luminance(powers[s].into())) / f64::from(counts[s]);
        let mut path = Vec::new();
        let mut scattered = false;
        for _ in 0..max_bounces.min(PILOT_BOUNCES) {
            let Some(hit) = bvh.intersect(origin, dir, f32::INFINITY) else {
                break;
            };
            let t = triangles[hit.triangle as usize];
            let [a, b, c] = t.map(|i| Vec3::from(scene.vertices[i as usize].position));
            let material = &scene.materials[scene.vertices[t[0] as usize].material as usize];
            // Barycentric, as the cell areas' pieces: a hit on an axis-aligned wall lies exactly on its plane.
            let p = a + hit.u * (b - a) + hit.v * (c - a);
            let mut n = (b - a).cross(c - a).normalize_or_zero();
            if n.dot(dir) > 0.0 {
                n = -n;
            }
            if material.transmission > GLASS_TRANSMISSION {
                origin = p - offset * n;
                continue;
            }
            let mirror = material.metallic > 0.5 && material.roughness < MIRROR_ROUGHNESS;
            if scattered && !mirror {
                path.push((p, share));
            }
            let albedo = luminance([0, 1, 2].map(|k| material.base_color[k].clamp(0.0, 1.0)));
            if rng.next_f32() >= albedo {
                break;
            }
            dir = if mirror {
                dir - 2.0 * dir.dot(n) * n
            } else {
                scattered = true;
                about(n, rng.next_f32().sqrt(), &mut rng)
            };
            origin = p + offset * n;
        }
        arrivals += path.len();
        paths.push(path);
    }
    paths
}

/// What the pilot's photons leave from: the punctual lights in order, then the emissive triangles, then the
/// environment (the sources of [`ScenePower`]).
struct Source<'a> {
    scene: &'a Scene,
    triangles: &'a [[u32; 3]],
    emitters: Vec<Emitter>,
    /// Of the disc that directional light and the environment cross the scene through (the GPU's footprint).
    radius: f32,
    /// Rays leave a surface this far along its normal.
    offset: f32,
}

impl<'a> Source<'a> {
    fn new(scene: &'a Scene, triangles: &'a [[u32; 3]]) -> Self {
        let radius = super::light_power::footprint_radius(&scene.bounds);
        Self {
            scene,
            triangles,
            emitters: emitter_table(&scene.vertices, triangles, &scene.materials).0,
            radius,
            offset: 1e-4 * radius,
        }
    }

    /// A photon of source `s`: its origin and unit direction, or `None` for a source with nothing to emit.
    fn emit(&self, s: usize, rng: &mut SplitMix64) -> Option<(Vec3, Vec3)> {
        let scene = self.scene;
        if let Some(light) = scene.lights.get(s) {
            return Some(match light.kind {
                LightKind::Point => (light.position, rng.direction()),
                LightKind::Spot { outer_cone, .. } => {
                    let cos = 1.0 - rng.next_f32() * (1.0 - outer_cone.cos());
                    (light.position, about(light.direction, cos, rng))
                }
                LightKind::Directional => {
                    (self.outside_point(light.direction, rng), light.direction)
                }
            });
        }
        if s == scene.lights.len() {
            let x = rng.next_f32();
            let k = self.emitters.partition_point(|e| e.cdf < x);
            let e = self.emitters.get(k).or(self.emitters.last())?;
            let [a, b, c] = self.triangles[e.triangle as usize]
                .map(|i| Vec3::from(scene.vertices[i as usize].position));
            let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let n = (b - a).cross(c - a).normalize_or_zero();
            let p = a + u * (b - a) + v * (c - a) + self.offset * n;
            return Some((p, about(n, rng.next_f32().sqrt(), rng)));
        }
        let env = scene.environment.as_ref()?;
        let (towards, _) = env.sample([rng.next_f32(), rng.next_f32(), rng.next_f32()]);
        Some((self.outside_point(-towards, rng), -towards))
    }

    /// A point of the disc across `dir` covering the scene, outside it.
    fn outside_point(&self, dir: Vec3, rng: &mut SplitMix64) -> Vec3 {
        let (t, b) = dir.any_orthonormal_pair();
        let r = self.radius * rng.next_f32().sqrt();
        let phi = std::f32::consts::TAU * rng.next_f32();
        self.scene.bounds.center() - 2.0 * self.radius * dir + r * (phi.cos() * t + phi.sin() * b)
    }
}

/// A direction at cosine `cos` from the unit `axis`, uniform in azimuth.
fn about(axis: Vec3, cos: f32, rng: &mut SplitMix64) -> Vec3 {
    let (t, b) = axis.any_orthonormal_pair();
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * rng.next_f32();
    (cos * axis + sin * (phi.cos() * t + phi.sin() * b)).normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::test_scenes::{cube, light, scene_of};

    #[test]
    fn light_in_one_of_two_closed_boxes_lands_on_half_the_surface() {
        let mut one = scene_of(&cube(Vec3::ZERO, 1.0));
        one.lights
            .push(light(LightKind::Point, Vec3::splat(0.5), Vec3::NEG_Y));
        let mut two =
            scene_of(&[cube(Vec3::ZERO, 1.0), cube(Vec3::new(3.0, 0.0, 0.0), 1.0)].concat());
        two.lights = one.lights.clone();
        let share = |s: &Scene| landing_area(s, 8, 8).unwrap() / s.surface_area();
        let (alone, beside) = (share(&one), share(&two));
        eprintln!("landing share: one box {alone:.3}, two boxes {beside:.3}");
        // Measured 0.989 and 0.500: light reflected about a closed box covers it nearly evenly, and the dark
        // box beside it doubles the surface, not the surface the light lands on.
        assert!((0.9..=1.0).contains(&alone), "one box: {alone}");
        assert!((0.45..=0.55).contains(&beside), "two boxes: {beside}");
    }

    #[test]
    fn light_that_leaves_at_its_first_hit_lands_nowhere() {
        let mut floor = scene_of(&[(Vec3::ZERO, Vec3::Z, Vec3::X)]);
        floor
            .lights
            .push(light(LightKind::Directional, Vec3::ZERO, Vec3::NEG_Y));
        assert_eq!(landing_area(&floor, 4, 8), None);
        floor.lights.clear();
        assert_eq!(landing_area(&floor, 4, 8), None);
    }
}
