//! Scene probes: the points that distance impostors (cube maps of radial distance) are centred on. Besides the
//! probes at point and spot lights, the scene needs probes from which (nearly) every surface point is visible,
//! or an impostor tracer has nothing to hit there.
//!
//! Visibility is measured on area-weighted surface samples with exact BVH ray casts ([`coverage`]); automatic
//! placement is a greedy set cover over a grid of candidate points in open space ([`place_probes`]).

use super::gpu::{triangles_by_material, SceneGpu};
use super::{Bounds, Scene};
use crate::passes::raycast::{Query, Ray, RayCast};
use crate::random::SplitMix64;
use crate::vk::Context;
use anyhow::Result;
use glam::Vec3;
use std::sync::Arc;

/// Surface samples that [`place_probes`] measures coverage on: 1/4096 of the surface area per sample.
pub const PLACEMENT_SAMPLES: usize = 4096;

/// About as many candidate points as [`place_probes`] starts from (before those not in open space are dropped).
pub const GRID_CANDIDATES: usize = 512;

/// Rays in random directions, besides the 6 axis directions, that test whether a candidate is in open space.
const RANDOM_RAYS: usize = 10;

/// A candidate whose nearest surface is closer than this fraction of the scene radius is rejected: its cube map
/// would spend most texels on one nearby wall.
const MIN_CLEARANCE: f32 = 0.02;

/// Below this |cosine| between a sample's normal and the direction to a probe, the probe sees the surface edge-on
/// and its impostor holds no texel of it.
const MIN_COSINE: f32 = 1e-3;

const PLACEMENT_SEED: u64 = 0x5eed_9b0e;

/// The share of the surface samples that some probe sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coverage {
    /// Covered samples / samples, in [0, 1]; 1 without samples.
    pub fraction: f64,
    pub samples: usize,
}

impl Coverage {
    fn of(covered: &[bool]) -> Self {
        let count = covered.iter().filter(|&&c| c).count();
        Self {
            fraction: Self::fraction_of(count, covered.len()),
            samples: covered.len(),
        }
    }

    fn fraction_of(covered: usize, samples: usize) -> f64 {
        if samples == 0 {
            1.0
        } else {
            covered as f64 / samples as f64
        }
    }
}

/// Probes of [`place_probes`]: the fixed ones first, then the placed ones in the order they were chosen.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    pub probes: Vec<Vec3>,
    /// Coverage of all `probes` on [`PLACEMENT_SAMPLES`] samples.
    pub coverage: Coverage,
    /// GPU time of its rays, ms (0 on a device without timestamps).
    pub gpu_ms: f64,
}

/// One probe inside every solid refracting object (KHR_materials_transmission with KHR_materials_volume): the
/// centre of the bounding box of each connected set of such triangles (sharing vertices, or vertices at the same
/// position: a flat-shaded body's faces have vertices of their own, and each face was a body, its probe on it). From outside, no probe
/// sees the inside of a glass body, where refracted photons travel; from its centre, a convex body's whole
/// inner surface is seen (the refractor's own distance map of Szirmay-Kalos et al.).
pub fn refractor_probes(scene: &Scene) -> Vec<Vec3> {
    let refracts = |t: usize| {
        let m = &scene.materials[scene.vertices[scene.indices[3 * t] as usize].material as usize];
        m.transmission > 0.0 && m.volume
    };
    // Union-find over vertex indices of refracting triangles.
    let mut parent: Vec<usize> = (0..scene.vertices.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let triangles: Vec<usize> = (0..scene.triangle_count())
        .filter(|&t| refracts(t))
        .collect();
    let mut at_position: std::collections::HashMap<[u32; 3], usize> = Default::default();
    for &t in &triangles {
        let [a, b, c] = [0, 1, 2].map(|k| scene.indices[3 * t + k] as usize);
        let welded = [a, b, c].map(|v| {
            let bits = scene.vertices[v].position.map(f32::to_bits);
            *at_position.entry(bits).or_insert(v)
        });
        for other in [b, c].into_iter().chain(welded) {
            let (ra, ro) = (root(&mut parent, a), root(&mut parent, other));
            parent[ro] = ra;
        }
    }
    let mut boxes: std::collections::BTreeMap<usize, Bounds> = Default::default();
    for &t in &triangles {
        let first = scene.indices[3 * t] as usize;
        let bounds = boxes
            .entry(root(&mut parent, first))
            .or_insert_with(Bounds::empty);
        for k in 0..3 {
            bounds.grow(Vec3::from(
                scene.vertices[scene.indices[3 * t + k] as usize].position,
            ));
        }
    }
    boxes.values().map(|b| b.center()).collect()
}

/// `count` points on the scene's triangles with their unit geometric normals, distributed by area: the triangle of
/// sample i is stratified (the i-th of `count` equal slices of the total area, jittered), its point inside the
/// triangle uniform. The same scene, count and seed give the same samples. Empty when the scene has no area.
pub fn surface_samples(scene: &Scene, count: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    // Degenerate triangles have no normal and no area: they are never sampled.
    let mut triangles = Vec::new();
    let mut cumulative_area = Vec::new();
    let mut total = 0.0f64;
    for t in scene.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(scene.vertices[t[k] as usize].position));
        let cross = (b - a).cross(c - a);
        if let Some(normal) = cross.try_normalize() {
            total += 0.5 * f64::from(cross.length());
            triangles.push(([a, b, c], normal));
            cumulative_area.push(total);
        }
    }
    if triangles.is_empty() {
        return Vec::new();
    }
    let mut rng = SplitMix64(seed);
    (0..count)
        .map(|i| {
            let area = (i as f64 + f64::from(rng.next_f32())) / count as f64 * total;
            // Rounding can put `area` at the very end of the table.
            let index = cumulative_area
                .partition_point(|&c| c <= area)
                .min(triangles.len() - 1);
            let ([a, b, c], normal) = triangles[index];
            // Uniform on the triangle (Osada et al.): sqrt warps the first coordinate to the triangle's density.
            let (r1, r2) = (rng.next_f32().sqrt(), rng.next_f32());
            let point = a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2);
            (point, normal)
        })
        .collect()
}

/// How far from a sample a ray's hit may be and still be at the sample.
fn tolerance(bounds: &Bounds) -> f32 {
    1e-4 * bounds.radius() + 1e-6
}

/// The ray that tells whether `probe` sees the sample at `point`: from the probe towards it (the sample at t = 1),
/// ending `tolerance` short of it, so that any hit is something in between.
fn sight_line(probe: Vec3, point: Vec3, tolerance: f32) -> Ray {
    Ray::new(
        probe,
        point - probe,
        1.0 - tolerance / probe.distance(point),
    )
}

/// Whether `probe` sees `sample`, given whether anything blocks its [`sight_line`]: nothing does, and the surface
/// does not lie edge-on to the probe (either side faces it: surfaces reflect on both sides).
fn sees(probe: Vec3, (point, normal): (Vec3, Vec3), blocked: bool) -> bool {
    let to_probe = probe - point;
    !blocked && normal.dot(to_probe).abs() > MIN_COSINE * to_probe.length()
}

/// Which probes see which samples: row-major, one row of `samples.len()` per probe. One ray per pair, cast in as
/// few batches as the device's storage buffer range allows.
fn visibility(
    ctx: &Context,
    raycast: &RayCast,
    scene_gpu: &SceneGpu,
    probes: &[Vec3],
    samples: &[(Vec3, Vec3)],
) -> Result<Vec<bool>> {
    // Batches fit the storage buffer range; 2^21 rays (64 MiB) also bound the host memory of one.
    let batch = (ctx.limits.max_storage_buffer_range as usize / std::mem::size_of::<Ray>())
        .clamp(1, 1 << 21);
    let tolerance = tolerance(&scene_gpu.bounds);
    let pair = |i: usize| (probes[i / samples.len()], samples[i % samples.len()]);
    let pairs = probes.len() * samples.len();
    let mut seen = Vec::with_capacity(pairs);
    for start in (0..pairs).step_by(batch) {
        let range = start..(start + batch).min(pairs);
        let rays: Vec<Ray> = range
            .clone()
            .map(|i| {
                let (probe, (point, _)) = pair(i);
                sight_line(probe, point, tolerance)
            })
            .collect();
        // Any hit blocks: cheaper than the closest one, and the same answer.
        let hits = raycast.trace(scene_gpu, &rays, Query::Any)?.hits;
        seen.extend(range.zip(&hits).map(|(i, hit)| {
            let (probe, sample) = pair(i);
            sees(probe, sample, hit.is_hit())
        }));
    }
    Ok(seen)
}

/// Row `index` of a [`visibility`] matrix of `samples` columns.
fn row(seen: &[bool], samples: usize, index: usize) -> &[bool] {
    &seen[index * samples..(index + 1) * samples]
}

/// Marks the samples that row `index` sees as covered.
fn cover_with(covered: &mut [bool], seen: &[bool], index: usize) {
    let samples = covered.len();
    for (c, &s) in covered.iter_mut().zip(row(seen, samples, index)) {
        *c |= s;
    }
}

/// The samples that any of `rows` of a [`visibility`] matrix sees.
fn union(seen: &[bool], samples: usize, rows: impl IntoIterator<Item = usize>) -> Vec<bool> {
    let mut covered = vec![false; samples];
    for index in rows {
        cover_with(&mut covered, seen, index);
    }
    covered
}

/// Coverage of `samples` (points with normals, e.g. from [`surface_samples`]) by `probes`, and which samples are
/// covered. A sample is covered when the ray from some probe to it hits the surface at the sample (within
/// 1e-4 x scene radius) and the probe does not see that surface edge-on. Casts probes x samples rays.
pub fn coverage(
    ctx: &Arc<Context>,
    scene_gpu: &SceneGpu,
    probes: &[Vec3],
    samples: &[(Vec3, Vec3)],
) -> Result<(Coverage, Vec<bool>)> {
    let seen = visibility(ctx, &RayCast::new(ctx)?, scene_gpu, probes, samples)?;
    let covered = union(&seen, samples.len(), 0..probes.len());
    Ok((Coverage::of(&covered), covered))
}

/// Cell centres of a grid of about [`GRID_CANDIDATES`] cells of about equal size over `bounds`; the centres keep
/// half a cell from the bounds. An axis shorter than a cell (a flat scene) gets one layer of cells.
fn candidate_grid(bounds: &Bounds) -> Vec<Vec3> {
    let size = bounds.max - bounds.min;
    // In f64: the product of three tiny sides must not underflow to a cell of 0 (and infinitely many cells).
    let mut sorted = size.as_dvec3().to_array();
    sorted.sort_by(f64::total_cmp);
    let n = GRID_CANDIDATES as f64;
    // Cubic cells, unless the shortest axes are thinner than such a cell: then they hold a single cell each and
    // the others share the count.
    let cube = (sorted[0] * sorted[1] * sorted[2] / n).cbrt();
    let square = (sorted[1] * sorted[2] / n).sqrt();
    let cell = if sorted[0] > cube {
        cube
    } else if sorted[1] > square {
        square
    } else {
        sorted[2] / n
    };
    let cells = size
        .to_array()
        .map(|s| ((s as f64 / cell).round() as usize).max(1));
    let step = size / Vec3::new(cells[0] as f32, cells[1] as f32, cells[2] as f32);
    let mut grid = Vec::with_capacity(cells.iter().product());
    for z in 0..cells[2] {
        for y in 0..cells[1] {
            for x in 0..cells[0] {
                let centre = Vec3::new(x as f32, y as f32, z as f32) + 0.5;
                grid.push(bounds.min + centre * step);
            }
        }
    }
    grid
}

/// The points of `grid` in open space: from each, 6 axis rays and [`RANDOM_RAYS`] random ones must hit front faces
/// (counter-clockwise seen from the point) at least as often as back faces, which all rays from inside a closed
/// object hit, and no nearer than [`MIN_CLEARANCE`] x scene radius.
fn open_candidates(
    raycast: &RayCast,
    scene_gpu: &SceneGpu,
    scene: &Scene,
    grid: &[Vec3],
) -> Result<Vec<Vec3>> {
    let mut rng = SplitMix64(PLACEMENT_SEED);
    let directions: Vec<Vec3> = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z]
        .into_iter()
        .chain((0..RANDOM_RAYS).map(|_| rng.direction()))
        .collect();
    let rays: Vec<Ray> = grid
        .iter()
        .flat_map(|&p| {
            directions
                .iter()
                .map(move |&d| Ray::new(p, d, f32::INFINITY))
        })
        .collect();
    let hits = raycast.trace(scene_gpu, &rays, Query::Closest)?.hits;
    // BVH hits index the triangles in the GPU order.
    let triangles = triangles_by_material(scene);
    let winding_normal = |triangle: u32| {
        let [a, b, c] =
            triangles[triangle as usize].map(|i| Vec3::from(scene.vertices[i as usize].position));
        (b - a).cross(c - a)
    };
    let clearance = MIN_CLEARANCE * scene.bounds.radius();
    Ok(grid
        .iter()
        .zip(hits.chunks_exact(directions.len()))
        .filter(|(_, hits)| {
            let mut back_minus_front = 0i32;
            for (hit, &d) in hits.iter().zip(&directions) {
                if !hit.is_hit() {
                    continue;
                }
                if hit.t < clearance {
                    return false;
                }
                back_minus_front += if winding_normal(hit.triangle).dot(d) > 0.0 {
                    1
                } else {
                    -1
                };
            }
            back_minus_front <= 0
        })
        .map(|(&p, _)| p)
        .collect())
}

/// Greedy set cover on a [`visibility`] matrix of the `samples` samples that `already` others (covered before, of
/// `total` in all) leave: adds the row that sees the most still uncovered samples (the first of equals) until the
/// covered fraction of all `total` reaches `target`, `max_added` rows were added or no row adds anything. Returns
/// the added rows and which of the `samples` are covered in the end.
fn greedy_cover(
    seen: &[bool],
    samples: usize,
    already: usize,
    total: usize,
    max_added: usize,
    target: f64,
) -> (Vec<usize>, Vec<bool>) {
    let rows = seen.len().checked_div(samples).unwrap_or(0);
    let mut covered = vec![false; samples];
    let mut count = already;
    let mut added = Vec::new();
    while added.len() < max_added && Coverage::fraction_of(count, total) < target {
        let gain = |index: usize| {
            row(seen, samples, index)
                .iter()
                .zip(&covered)
                .filter(|&(&s, &c)| s && !c)
                .count()
        };
        let Some((best, best_gain)) = (0..rows)
            .map(|index| (index, gain(index)))
            .reduce(|best, next| if next.1 > best.1 { next } else { best })
        else {
            break;
        };
        if best_gain == 0 {
            break;
        }
        added.push(best);
        count += best_gain;
        cover_with(&mut covered, seen, best);
    }
    (added, covered)
}

/// Probes that cover the scene's surfaces: `fixed` (light positions and user probes, always kept and counted
/// first), then up to `max_probes` points chosen by greedy set cover until the coverage of
/// [`PLACEMENT_SAMPLES`] surface samples reaches `target`. Candidates are the cell centres of a grid of about
/// [`GRID_CANDIDATES`] equal cells over the scene bounds, less those inside closed objects or close to a surface.
/// Deterministic: the same scene and arguments give the same probes.
///
/// Cost: fixed x [`PLACEMENT_SAMPLES`] any-hit rays; then, unless the fixed probes reach `target`, grid x 16 rays
/// (6 axis and 10 random directions) to find the open candidates and open candidates x the samples still uncovered
/// any-hit rays for the visibility matrix, e.g. 512 x 16 + 512 x 4096 = 2.1 M rays for a cube-shaped scene without
/// lights (a quarter of that where a light sees 3/4 of it); the set cover itself is CPU work of at most
/// max_probes x candidates x samples steps.
pub fn place_probes(
    ctx: &Arc<Context>,
    scene_gpu: &SceneGpu,
    scene: &Scene,
    fixed: &[Vec3],
    max_probes: usize,
    target: f64,
) -> Result<Placement> {
    let raycast = RayCast::new(ctx)?;
    let samples = surface_samples(scene, PLACEMENT_SAMPLES, PLACEMENT_SEED);
    let fixed_seen = visibility(ctx, &raycast, scene_gpu, fixed, &samples)?;
    let mut covered = union(&fixed_seen, samples.len(), 0..fixed.len());
    let already = covered.iter().filter(|&&c| c).count();
    let placing = max_probes > 0 && Coverage::fraction_of(already, samples.len()) < target;
    // The candidates are asked only about the samples the fixed probes leave, the only ones the cover counts:
    // the same probes for a fraction of the rays (a quarter in the default scene, whose light sees 76%).
    let left: Vec<usize> = (0..samples.len()).filter(|&i| !covered[i]).collect();
    let candidates = match placing {
        true => open_candidates(&raycast, scene_gpu, scene, &candidate_grid(&scene.bounds))?,
        false => Vec::new(),
    };
    let left_samples: Vec<(Vec3, Vec3)> = left.iter().map(|&i| samples[i]).collect();
    let seen = visibility(ctx, &raycast, scene_gpu, &candidates, &left_samples)?;
    let (added, left_covered) = greedy_cover(
        &seen,
        left.len(),
        already,
        samples.len(),
        max_probes,
        target,
    );
    for (&i, &c) in left.iter().zip(&left_covered) {
        covered[i] = c;
    }
    Ok(Placement {
        probes: fixed
            .iter()
            .copied()
            .chain(added.iter().map(|&row| candidates[row]))
            .collect(),
        coverage: Coverage::of(&covered),
        gpu_ms: raycast.gpu_ms(),
    })
}

/// The scene probes of the impostors (besides the light cubes) and how they came about.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenePlacement {
    /// Refractor probes, then the given ones, then the placed ones.
    pub probes: Vec<Vec3>,
    pub refractors: usize,
    pub given: usize,
    pub placed: usize,
    /// Coverage of the light cubes and all `probes`.
    pub coverage: Coverage,
    /// [`Placement::gpu_ms`].
    pub gpu_ms: f64,
}

/// Probes for the impostor tracers: the `refractors`' (where the analysis wants cubes inside refracting bodies,
/// `scene::analysis::refractor_cubes`), the `given` ones, and up to `extra` more placed by [`place_probes`] until
/// `target` coverage, counting what the light cubes see.
pub fn scene_probes(
    ctx: &Arc<Context>,
    scene_gpu: &SceneGpu,
    scene: &Scene,
    refractors: &[Vec3],
    given: &[Vec3],
    extra: usize,
    target: f64,
) -> Result<ScenePlacement> {
    let lights = scene_gpu.light_cube_centres();
    let fixed: Vec<Vec3> = lights
        .iter()
        .chain(refractors)
        .chain(given)
        .copied()
        .collect();
    let placement = place_probes(ctx, scene_gpu, scene, &fixed, extra, target)?;
    Ok(ScenePlacement {
        refractors: refractors.len(),
        given: given.len(),
        placed: placement.probes.len() - fixed.len(),
        probes: placement.probes[lights.len()..].to_vec(),
        coverage: placement.coverage,
        gpu_ms: placement.gpu_ms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, Vertex};

    fn scene(triangles: &[[Vec3; 3]]) -> Scene {
        let mut bounds = Bounds::empty();
        let vertices = triangles
            .iter()
            .flatten()
            .map(|&p| {
                bounds.grow(p);
                Vertex {
                    position: p.into(),
                    normal: [0.0, 0.0, 1.0],
                    uv: [0.0; 2],
                    material: 0,
                    color: [1.0; 4],
                    tangent: [1.0, 0.0, 0.0, 1.0],
                    uv1: [0.0; 2],
                }
            })
            .collect();
        Scene {
            source: "test".into(),
            vertices,
            indices: (0..3 * triangles.len() as u32).collect(),
            materials: vec![Material::default()],
            textures: Vec::new(),
            lights: Vec::new(),
            environment: None,
            cameras: Vec::new(),
            bounds,
            extensions_used: Vec::new(),
            warnings: Vec::new(),
            animations: Vec::new(),
        }
    }

    /// Area 0.5 facing +Z, area 1.5 facing +X, and one without area.
    const SMALL: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];
    const LARGE: [Vec3; 3] = [
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(5.0, 1.0, 0.0),
        Vec3::new(5.0, 0.0, 3.0),
    ];
    const DEGENERATE: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0)];

    /// A refracting body whose faces have vertices of their own is one body: two closed tetrahedra of unshared
    /// vertices get a probe each, at their boxes' centres (one per triangle, on the glass, before).
    #[test]
    fn a_refracting_body_of_unwelded_faces_gets_one_probe() {
        let tetrahedron = |o: Vec3| {
            let [a, b, c, d] = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z].map(|p| p + o);
            [[a, c, b], [a, b, d], [a, d, c], [b, c, d]]
        };
        let triangles: Vec<[Vec3; 3]> = [Vec3::ZERO, Vec3::new(5.0, 0.0, 0.0)]
            .into_iter()
            .flat_map(tetrahedron)
            .collect();
        let mut scene = scene(&triangles);
        scene.materials[0].transmission = 1.0;
        scene.materials[0].volume = true;
        let probes = refractor_probes(&scene);
        assert_eq!(
            probes,
            vec![Vec3::splat(0.5), Vec3::new(5.5, 0.5, 0.5)],
            "{probes:?}"
        );
    }

    /// Whether `p` lies on triangle `t` (in its plane, inside its edges).
    fn on_triangle(p: Vec3, [a, b, c]: [Vec3; 3]) -> bool {
        let n = (b - a).cross(c - a);
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| (v - u).cross(p - u).dot(n) >= -1e-6);
        (p - a).dot(n.normalize()).abs() < 1e-5 && inside
    }

    #[test]
    fn surface_samples_are_area_weighted_points_on_the_triangles() {
        let samples = surface_samples(&scene(&[SMALL, DEGENERATE, LARGE]), 4000, 3);
        assert_eq!(samples.len(), 4000);
        let on_small = samples
            .iter()
            .filter(|&&(p, n)| {
                if on_triangle(p, SMALL) {
                    assert_eq!(n, Vec3::Z);
                    true
                } else {
                    assert!(on_triangle(p, LARGE), "{p} is on no triangle");
                    assert_eq!(n, Vec3::X);
                    false
                }
            })
            .count();
        // Stratified by area: exactly a quarter, up to the sample straddling the boundary.
        assert!((999..=1001).contains(&on_small), "{on_small} of 4000");
    }

    #[test]
    fn surface_samples_are_reproducible() {
        let scene = scene(&[SMALL, LARGE]);
        assert_eq!(
            surface_samples(&scene, 100, 7),
            surface_samples(&scene, 100, 7)
        );
        assert_ne!(
            surface_samples(&scene, 100, 7),
            surface_samples(&scene, 100, 8)
        );
        assert!(surface_samples(&scene, 0, 7).is_empty());
        assert!(surface_samples(&self::scene(&[DEGENERATE]), 100, 7).is_empty());
    }

    #[test]
    fn a_probe_sees_a_sample_when_nothing_blocks_it_and_not_edge_on() {
        let sample = (Vec3::new(0.0, 0.0, 0.0), Vec3::Z);
        let above = Vec3::new(1.0, 0.0, 2.0);
        assert!(sees(above, sample, false));
        assert!(sees(-above, sample, false), "the back side");
        assert!(!sees(above, sample, true), "occluded");
        assert!(!sees(Vec3::X, sample, false), "edge-on");
        // The sight line stops short of the sample, so the sample's own surface never blocks it.
        let ray = sight_line(above, sample.0, 1e-4);
        let end = Vec3::from(ray.origin) + ray.t_max * Vec3::from(ray.dir);
        assert!(end.distance(sample.0) > 0.9e-4 && end.distance(sample.0) < 1.1e-4);
    }

    #[test]
    fn candidate_grids_have_about_equal_cells_inside_the_bounds() {
        let bounds = |max: Vec3| Bounds {
            min: Vec3::splat(-1.0),
            max,
        };
        let cube = candidate_grid(&bounds(Vec3::ONE));
        assert_eq!(cube.len(), 512);
        let margin = 2.0 / 8.0 / 2.0;
        assert!(cube
            .iter()
            .all(|p| p.abs().max_element() <= 1.0 - margin + 1e-6));
        // A 4 x 1 x 2 box: cells of 2 / 8 = 0.25 give 16 x 4 x 8.
        let long = candidate_grid(&bounds(Vec3::new(3.0, 0.0, 1.0)));
        assert_eq!(long.len(), 16 * 4 * 8);
        // Flat: one layer of 23 x 23 (cells of sqrt(4 / 512)).
        let flat = candidate_grid(&bounds(Vec3::new(1.0, -1.0, 1.0)));
        assert_eq!(flat.len(), 23 * 23);
        assert!(flat.iter().all(|p| p.y == -1.0));
        // Sides whose product underflows f32 (a mutation test's scene) still give the cube's 512 cells.
        let tiny = candidate_grid(&Bounds {
            min: Vec3::ZERO,
            max: Vec3::splat(1e-20),
        });
        assert_eq!(tiny.len(), 512);
    }

    #[test]
    fn greedy_cover_adds_the_largest_gain_first_until_a_limit() {
        let rows = [
            [true, false, false, false, false], // fixed
            [true, true, false, false, false],
            [false, true, true, false, false],
            [false, false, true, true, false], // ties with the one above at first, then adds one
        ];
        // The candidates' rows over samples 1..5, those the fixed row leaves.
        let seen: Vec<bool> = rows[1..].iter().flat_map(|r| &r[1..]).copied().collect();
        // Sample 4 is seen by no row: coverage stops at 0.8 when nothing adds anything.
        let (added, covered) = greedy_cover(&seen, 4, 1, 5, 8, 1.0);
        assert_eq!(added, vec![1, 2]);
        assert_eq!(covered, vec![true, true, true, false]);
        assert_eq!(greedy_cover(&seen, 4, 1, 5, 1, 1.0).0, vec![1]);
        assert_eq!(greedy_cover(&seen, 4, 1, 5, 8, 0.6).0, vec![1]);
        let (added, covered) = greedy_cover(&seen, 4, 1, 5, 8, 0.2);
        assert!(added.is_empty());
        assert_eq!(covered, vec![false; 4]);
        assert_eq!(greedy_cover(&[], 0, 0, 0, 8, 1.0), (Vec::new(), Vec::new()));
    }
}
