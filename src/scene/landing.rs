//! Where the gathered light lands: a small photon pass on the CPU for the scene analysis, which sizes the
//! density LGV's cells by the surface the photons it gathers land on rather than by the whole surface
//! ([`super::analysis::lgv_grid`]). On a sunlit level most of the surface is dark (rooms under roofs, the
//! outsides of the level's hull) and its light sits on a third of the area; in a closed box it spreads over most
//! of it.
//!
//! The pilot traces the lights' photons through the BVH as Lambertian reflectors of their base colour's
//! luminance (glass passes them on, mirrors reflect them): it asks where light arrives after a scattering, not
//! how much; the GPU's photons carry the light.

use super::bvh::Bvh;
use super::emitters::{emitter_table, luminance};
use super::light_power::ScenePower;
use super::{LightKind, Scene};
use crate::passes::photons::photon_counts;
use crate::random::SplitMix64;
use glam::Vec3;
use std::collections::HashMap;

/// Photons the pilot traces at most, and the arrivals after a scattering it stops at (a closed box gives them
/// within 2000 photons; a sunlit level, whose photons mostly leave it after their first hit, takes all of them).
const PILOT_PHOTONS: u32 = 1 << 16;
const PILOT_ARRIVALS: usize = 4096;

/// Transmission above this passes a photon on unchanged; metals smoother than [`MIRROR_ROUGHNESS`] reflect it.
const GLASS_TRANSMISSION: f32 = 0.5;
const MIRROR_ROUGHNESS: f32 = 0.2;

/// A photon's arrival after a scattering event: where, and its share of the light.
struct Arrival {
    position: Vec3,
    weight: f64,
}

/// The photon-weighted area A_eff = 1 / sum_b p_b^2 / A_b of the surface the light lands on after a scattering
/// (m2), over bins of size `bin`: p_b is the share of the arrivals' light in bin b and A_b the surface area the
/// bin holds. For light spread evenly over a share f of the surface it is f times the surface's area; N photons
/// put on average N s^2 / A_eff of them on a cell face of side s where they land. `None` without two such
/// arrivals (no light, or light that leaves the scene at its first hit).
pub fn landing_area(scene: &Scene, bin: f32, max_bounces: u32) -> Option<f64> {
    let triangles: Vec<[u32; 3]> = scene
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    if triangles.is_empty() || bin.is_nan() || bin <= 0.0 {
        return None;
    }
    let bvh = Bvh::build(&scene.vertices, &triangles);
    let arrivals = pilot_arrivals(scene, &triangles, &bvh, max_bounces);
    // Bins offset by half a bin from the bounds: walls on the bounds (a box) lie inside one.
    let origin = scene.bounds.min - Vec3::splat(0.5 * bin);
    let bin_of = |p: Vec3| ((p - origin) / bin).floor().as_ivec3();
    let area = bin_areas(scene, &triangles, bin, bin_of);
    let (mut sums, mut total, mut total_squares) = (HashMap::new(), 0.0, 0.0);
    for a in &arrivals {
        let (s, q) = sums.entry(bin_of(a.position)).or_insert((0.0f64, 0.0f64));
        *s += a.weight;
        *q += a.weight * a.weight;
        total += a.weight;
        total_squares += a.weight * a.weight;
    }
    // sum_b p_b^2 / A_b without the arrivals' own squares: (S_b^2 - Q_b) / (S^2 - Q) is unbiased for p_b^2.
    let pairs = total * total - total_squares;
    if pairs.is_nan() || pairs <= 0.0 {
        return None;
    }
    let density: f64 = sums
        .iter()
        .filter_map(|(b, (s, q))| area.get(b).map(|a| (s * s - q) / pairs / a))
        .sum();
    (density > 0.0).then(|| (1.0 / density).min(scene.surface_area()))
}

/// The surface area each bin holds: every triangle's area spread over a stratified grid of points on it, about
/// a quarter of a bin apart.
fn bin_areas(
    scene: &Scene,
    triangles: &[[u32; 3]],
    bin: f32,
    bin_of: impl Fn(Vec3) -> glam::IVec3,
) -> HashMap<glam::IVec3, f64> {
    let mut area = HashMap::new();
    for t in triangles {
        let [a, b, c] = t.map(|i| Vec3::from(scene.vertices[i as usize].position));
        let triangle_area = 0.5 * f64::from((b - a).cross(c - a).length());
        if triangle_area.is_nan() || triangle_area <= 0.0 {
            continue;
        }
        // By area, not by the longest edge: a sliver needs few points, and all of them together stay about 16
        // per bin face of the surface.
        let side = (2.0 * triangle_area).sqrt() as f32;
        let steps = ((4.0 * side / bin).ceil() as usize).clamp(1, 256);
        let share = triangle_area / (steps * steps) as f64;
        for i in 0..steps {
            for j in 0..steps {
                let (mut u, mut v) = (
                    (i as f32 + 0.5) / steps as f32,
                    (j as f32 + 0.5) / steps as f32,
                );
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                *area
                    .entry(bin_of(a + u * (b - a) + v * (c - a)))
                    .or_insert(0.0) += share;
            }
        }
    }
    area
}

/// The pilot's arrivals after at least one scattering, photon after photon, until [`PILOT_ARRIVALS`] or
/// [`PILOT_PHOTONS`]; photons per source in proportion to its power, as the GPU's ([`photon_counts`]).
fn pilot_arrivals(
    scene: &Scene,
    triangles: &[[u32; 3]],
    bvh: &Bvh,
    max_bounces: u32,
) -> Vec<Arrival> {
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
    let (emitters, _) = emitter_table(&scene.vertices, triangles, &scene.materials);
    // Photons of every source interleaved, so that stopping early keeps each source's share.
    let mut order: Vec<(usize, f64)> = Vec::new();
    let most = counts.iter().copied().max().unwrap_or(0);
    for k in 0..most {
        for (source, &count) in counts.iter().enumerate() {
            if k < count {
                let share = f64::from(luminance(powers[source].into())) / f64::from(count);
                order.push((source, share));
            }
        }
    }
    let radius = scene.bounds.radius().max(1e-3) * 1.01;
    let centre = scene.bounds.center();
    let offset = 1e-4 * radius;
    let mut rng = SplitMix64(0x5eed);
    let mut arrivals = Vec::new();
    for (source, share) in order {
        if arrivals.len() >= PILOT_ARRIVALS {
            break;
        }
        let from_far = |dir: Vec3, rng: &mut SplitMix64| {
            // A point of the disc across `dir` covering the scene, outside it.
            let (t, b) = dir.any_orthonormal_pair();
            let (r, phi) = (
                radius * rng.next_f32().sqrt(),
                std::f32::consts::TAU * rng.next_f32(),
            );
            centre - 2.0 * radius * dir + r * (phi.cos() * t + phi.sin() * b)
        };
        let (mut origin, mut dir) = if source < scene.lights.len() {
            let light = &scene.lights[source];
            match light.kind {
                LightKind::Point => (light.position, rng.direction()),
                LightKind::Spot { outer_cone, .. } => {
                    let cos = 1.0 - rng.next_f32() * (1.0 - outer_cone.cos());
                    (light.position, about(light.direction, cos, &mut rng))
                }
                LightKind::Directional => (from_far(light.direction, &mut rng), light.direction),
            }
        } else if source == scene.lights.len() {
            if emitters.is_empty() {
                continue;
            }
            let x = rng.next_f32();
            let k = emitters
                .partition_point(|e| e.cdf < x)
                .min(emitters.len() - 1);
            let [a, b, c] = triangles[emitters[k].triangle as usize]
                .map(|i| Vec3::from(scene.vertices[i as usize].position));
            let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let n = (b - a).cross(c - a).normalize_or_zero();
            let cos = rng.next_f32().sqrt();
            let p = a + u * (b - a) + v * (c - a);
            (p + offset * n, about(n, cos, &mut rng))
        } else {
            let Some(env) = &scene.environment else {
                continue;
            };
            let (towards, _) = env.sample([rng.next_f32(), rng.next_f32(), rng.next_f32()]);
            (from_far(-towards, &mut rng), -towards)
        };
        let mut scattered = false;
        for _ in 0..max_bounces {
            let Some(hit) = bvh.intersect(origin, dir, f32::INFINITY) else {
                break;
            };
            let t = triangles[hit.triangle as usize];
            let [a, b, c] = t.map(|i| Vec3::from(scene.vertices[i as usize].position));
            let material = &scene.materials[scene.vertices[t[0] as usize].material as usize];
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
                arrivals.push(Arrival {
                    position: p,
                    weight: share,
                });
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
    }
    arrivals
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
        let share = |s: &Scene| landing_area(s, 0.25, 8).unwrap() / s.surface_area();
        let (alone, beside) = (share(&one), share(&two));
        eprintln!("landing share: one box {alone:.3}, two boxes {beside:.3}");
        // Measured 0.982 and 0.491: light reflected about a closed box covers it nearly evenly, and the dark
        // box beside it doubles the surface, not the surface the light lands on.
        assert!((0.9..=1.0).contains(&alone), "one box: {alone}");
        assert!((0.45..=0.5).contains(&beside), "two boxes: {beside}");
    }

    #[test]
    fn light_that_leaves_at_its_first_hit_lands_nowhere() {
        let mut floor = scene_of(&[(Vec3::ZERO, Vec3::Z, Vec3::X)]);
        floor
            .lights
            .push(light(LightKind::Directional, Vec3::ZERO, Vec3::NEG_Y));
        assert_eq!(landing_area(&floor, 0.25, 8), None);
        floor.lights.clear();
        assert_eq!(landing_area(&floor, 0.25, 8), None);
    }
}
