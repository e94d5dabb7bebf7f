//! Emissive triangles as light sources: chosen in proportion to their power (area x luminance of emission), for
//! photons ([`emitter_table`]) and for direct light: the triangles themselves for its unshadowed irradiance
//! ([`emitter_triangles`]) and virtual point lights on them for its shadows ([`emitter_lights`]).

use super::{Material, Vertex};
use glam::Vec3;

/// One emissive triangle and the cumulative share of power up to and including it (std430, GLSL `Emitter`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Emitter {
    pub triangle: u32,
    pub cdf: f32,
}

/// Rec.709 luminance, the weight of a colour in power sampling.
pub fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Triangle `t`'s emitted radiance without its texture: its material's, times its vertex colours' mean where the
/// material is unlit (COLOR_0 multiplies an unlit surface's colour). What its share of the emitters' power and its
/// lights are made from; glsl/common/scene_hits.glsl `triangle_emission` is the same on the GPU.
pub fn triangle_emission(vertices: &[Vertex], t: [u32; 3], materials: &[Material]) -> [f32; 3] {
    let material = &materials[vertices[t[0] as usize].material as usize];
    if !material.unlit {
        return material.emissive;
    }
    let mean = t
        .map(|k| Vec3::from_slice(&vertices[k as usize].color[..3]))
        .iter()
        .sum::<Vec3>()
        / 3.0;
    (Vec3::from(material.emissive) * mean).into()
}

/// The emitters of a triangle list and the total area x luminance that normalises their choice.
pub fn emitter_table(
    vertices: &[Vertex],
    triangles: &[[u32; 3]],
    materials: &[Material],
) -> (Vec<Emitter>, f32) {
    let weights: Vec<(u32, f64)> = triangles
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let emission = triangle_emission(vertices, *t, materials);
            let p = t.map(|k| Vec3::from(vertices[k as usize].position));
            let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
            let w = area as f64 * luminance(emission) as f64;
            (w > 0.0).then_some((i as u32, w))
        })
        .collect();
    let total: f64 = weights.iter().map(|w| w.1).sum();
    let mut running = 0.0;
    let mut table: Vec<Emitter> = weights
        .iter()
        .map(|&(triangle, w)| {
            running += w;
            Emitter {
                triangle,
                cdf: (running / total) as f32,
            }
        })
        .collect();
    // Guard the search against rounding: the last entry must catch every u < 1.
    if let Some(last) = table.last_mut() {
        last.cdf = 1.0;
    }
    (table, total as f32)
}

/// A virtual point light standing for a patch of emissive surface in the direct pass (glsl/direct.comp
/// `EmitterLight`): intensity I(w) = `intensity` max(0, <n, w>) W/sr, from `position` just in front of the
/// surface. `patch_radius2` is the squared radius of a disc of the patch's area: the direct pass divides by
/// d^2 + patch_radius2 instead of d^2, which is exact on the axis of a Lambertian disc and keeps the light finite
/// next to the emitter.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EmitterLight {
    pub position: [f32; 3],
    pub patch_radius2: f32,
    /// Unit front normal (counter-clockwise winding: emission is from the front face only).
    pub normal: [f32; 3],
    /// [`varying_surface`] of the triangle it stands on, as f32 bits.
    pub surface: f32,
    /// Radiance x patch area (W/sr along the normal), per channel; w: the light's barycentrics (b1, b2) on its
    /// triangle as GLSL's packUnorm2x16 bits, for the direct pass to read the emission there.
    pub intensity: [f32; 4],
}

/// An emissive triangle for the direct pass's exact unshadowed irradiance (Lambert's formula) and its shadow
/// rays (glsl/common/emitter_lights.glsl `EmitterTriangle`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EmitterTriangle {
    /// Counter-clockwise seen from the emitting side; `corners[0][3]`: the cumulative share of power up to and
    /// including this triangle (as [`Emitter::cdf`]).
    pub corners: [[f32; 4]; 3],
    /// Emitted radiance, per channel; w: [`varying_surface`] as f32 bits.
    pub radiance: [f32; 4],
}

/// Triangle `triangle` (of `t`) + 1 where its emission varies over its surface, so that the direct pass reads it at
/// each shadow ray's point (glsl/common/direct_light.glsl `emitter_tint`): an emissive texture, vertex colours
/// where unlit, MASK or BLEND alpha; 0 where [`triangle_emission`] is the same everywhere on it.
pub fn varying_surface(
    vertices: &[Vertex],
    triangle: u32,
    t: [u32; 3],
    materials: &[Material],
) -> u32 {
    let m = &materials[vertices[t[0] as usize].material as usize];
    let varies =
        m.emissive_texture.is_some() || m.unlit || m.alpha_mode != super::AlphaMode::Opaque;
    if varies {
        triangle + 1
    } else {
        0
    }
}

/// GLSL's packUnorm2x16 of (x, y) in [0, 1].
fn pack_unorm_2x16(x: f32, y: f32) -> u32 {
    let unorm = |v: f32| (v.clamp(0.0, 1.0) * 65535.0).round() as u32;
    unorm(x) | unorm(y) << 16
}

/// Most emissive triangles whose irradiance the direct pass sums at every pixel; a scene with more (a tessellated
/// sphere light) is lit by its virtual point lights alone.
pub const MAX_EMITTER_TRIANGLES: usize = 64;

/// The emissive triangles of a triangle list, or none when there are more than [`MAX_EMITTER_TRIANGLES`].
pub fn emitter_triangles(
    vertices: &[Vertex],
    triangles: &[[u32; 3]],
    materials: &[Material],
) -> Vec<EmitterTriangle> {
    let (table, _) = emitter_table(vertices, triangles, materials);
    if table.len() > MAX_EMITTER_TRIANGLES {
        return Vec::new();
    }
    table
        .iter()
        .map(|e| {
            let t = triangles[e.triangle as usize];
            let [r, g, b] = triangle_emission(vertices, t, materials);
            let mut corners = t.map(|k| {
                let [x, y, z] = vertices[k as usize].position;
                [x, y, z, 0.0]
            });
            corners[0][3] = e.cdf;
            let surface = varying_surface(vertices, e.triangle, t, materials);
            EmitterTriangle {
                corners,
                radiance: [r, g, b, f32::from_bits(surface)],
            }
        })
        .collect()
}

/// Most emitter lights a scene gets: each costs a shadow ray per pixel.
pub const MAX_EMITTER_LIGHTS: usize = 16;

/// Fewest emitter lights a scene with emitters gets: they are also the shadow rays of a batch (direct_light.glsl),
/// and a batch of one ray finds an emitter all blocked or all not, so a small lamp's penumbrae went unseen (its
/// first batch never partly blocked, no further batches, no noise flagged).
pub const MIN_EMITTER_LIGHTS: usize = 4;

/// Virtual point lights on the emissive triangles for direct light, in `sets` sets (one per sub-pixel sample of
/// a frame, so the samples of a pixel see different points of each emitter): each set has one light per patch
/// of (0.1 x `scene_radius`)^2 of emitting area, [`MIN_EMITTER_LIGHTS`] to [`MAX_EMITTER_LIGHTS`], and carries all of the emitters'
/// power. Light i of set s takes the triangle at the cumulative power share (i + (s + 1/2) / sets) / count
/// (stratified within a set, and the sets interleaved), its point inside by the R2 sequence's point
/// s x count + i (so each set is a run of R2 points, well spread on its own, and all sets together are the first
/// sets x count). Each light gets the power share 1 / count, so a set's intensities sum to the emitters' total
/// radiance x area. Offset `offset` along the normal, off the surface they stand for. Returned set after set:
/// set s is `[s * count, (s + 1) * count)`.
pub fn emitter_lights(
    vertices: &[Vertex],
    triangles: &[[u32; 3]],
    materials: &[Material],
    scene_radius: f32,
    offset: f32,
    sets: usize,
) -> Vec<EmitterLight> {
    let (table, total) = emitter_table(vertices, triangles, materials);
    if table.is_empty() {
        return Vec::new();
    }
    let corners = |t: u32| triangles[t as usize].map(|k| Vec3::from(vertices[k as usize].position));
    let area: f32 = table
        .iter()
        .map(|e| {
            let [a, b, c] = corners(e.triangle);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    let patch = (0.1 * scene_radius).max(1e-6);
    let count =
        ((area / (patch * patch)).ceil() as usize).clamp(MIN_EMITTER_LIGHTS, MAX_EMITTER_LIGHTS);
    let sets = sets.max(1);
    let all = sets * count;
    // Roberts' R2 sequence.
    const G: f32 = 1.324_718;
    (0..all)
        .map(|j| {
            let (set, i) = (j / count, j % count);
            let u = (i as f32 + (set as f32 + 0.5) / sets as f32) / count as f32;
            let e = table[table.partition_point(|e| e.cdf < u).min(table.len() - 1)];
            let [a, b, c] = corners(e.triangle);
            let t = triangles[e.triangle as usize];
            let emission = triangle_emission(vertices, t, materials);
            let cross = (b - a).cross(c - a);
            let normal = cross.normalize_or_zero();
            let (r1, r2) = (
                (0.5 + (j + 1) as f32 / G).fract().sqrt(),
                (0.5 + (j + 1) as f32 / (G * G)).fract(),
            );
            let (b1, b2) = (r1 * (1.0 - r2), r1 * r2);
            let p = a * (1.0 - r1) + b * b1 + c * b2 + normal * offset;
            // This light carries 1/count of the power; its radiance is the triangle's.
            let patch_area = total / (count as f32 * luminance(emission));
            EmitterLight {
                position: p.into(),
                patch_radius2: patch_area / std::f32::consts::PI,
                normal: normal.into(),
                surface: f32::from_bits(varying_surface(vertices, e.triangle, t, materials)),
                intensity: [
                    emission[0] * patch_area,
                    emission[1] * patch_area,
                    emission[2] * patch_area,
                    f32::from_bits(pack_unorm_2x16(b1, b2)),
                ],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vertex(p: [f32; 3], material: u32) -> Vertex {
        Vertex {
            position: p,
            normal: [0.0, 0.0, 1.0],
            uv: [0.0; 2],
            material,
            color: [1.0; 4],
            tangent: [1.0, 0.0, 0.0, 1.0],
            uv1: [0.0; 2],
        }
    }

    #[test]
    fn emitters_are_weighted_by_area_times_luminance() {
        let dark = Material::default();
        let bright = Material {
            emissive: [2.0; 3],
            ..Material::default()
        };
        let dim = Material {
            emissive: [1.0; 3],
            ..Material::default()
        };
        let vertices = vec![
            vertex([0.0, 0.0, 0.0], 0),
            vertex([1.0, 0.0, 0.0], 0),
            vertex([0.0, 1.0, 0.0], 0),
            vertex([0.0, 0.0, 0.0], 1),
            vertex([2.0, 0.0, 0.0], 1),
            vertex([0.0, 2.0, 0.0], 1),
            vertex([0.0, 0.0, 0.0], 2),
            vertex([1.0, 0.0, 0.0], 2),
            vertex([0.0, 1.0, 0.0], 2),
        ];
        let (table, total) = emitter_table(
            &vertices,
            &[[0, 1, 2], [3, 4, 5], [6, 7, 8]],
            &[dark, bright, dim],
        );
        // Areas 0.5, 2, 0.5; luminances 0, 2, 1: weights 0, 4, 0.5.
        assert!((total - 4.5).abs() < 1e-6);
        assert_eq!(table.len(), 2);
        assert_eq!((table[0].triangle, table[1].triangle), (1, 2));
        assert!((table[0].cdf - 4.0 / 4.5).abs() < 1e-6 && table[1].cdf == 1.0);
    }

    #[test]
    fn no_emitters_gives_an_empty_table() {
        let vertices = vec![
            vertex([0.0; 3], 0),
            vertex([1.0, 0.0, 0.0], 0),
            vertex([0.0, 1.0, 0.0], 0),
        ];
        let (table, total) = emitter_table(&vertices, &[[0, 1, 2]], &[Material::default()]);
        assert!(table.is_empty() && total == 0.0);
    }

    #[test]
    fn emitter_triangles_are_the_emissive_ones_up_to_the_limit() {
        let bright = Material {
            emissive: [2.0, 1.0, 0.5],
            ..Material::default()
        };
        let materials = [Material::default(), bright];
        let strip = |n: usize| -> (Vec<Vertex>, Vec<[u32; 3]>) {
            let vertices = (0..n + 2)
                .map(|i| vertex([i as f32, (i % 2) as f32, 0.0], (i >= 1) as u32))
                .collect();
            let triangles = (0..n as u32).map(|i| [i, i + 1, i + 2]).collect();
            (vertices, triangles)
        };
        // The first triangle's material is the dark one (its first vertex's); the rest emit.
        let (vertices, triangles) = strip(5);
        let lit = emitter_triangles(&vertices, &triangles, &materials);
        assert_eq!(lit.len(), 4);
        assert_eq!(lit[0].corners[0][..3], [1.0, 1.0, 0.0]);
        // Four of the same power: cumulative shares 1/4, 1/2, 3/4, 1.
        let shares: Vec<f32> = lit.iter().map(|t| t.corners[0][3]).collect();
        assert_eq!(shares, [0.25, 0.5, 0.75, 1.0]);
        assert_eq!(lit[0].radiance, [2.0, 1.0, 0.5, 0.0]);
        let (vertices, triangles) = strip(MAX_EMITTER_TRIANGLES + 1);
        assert_eq!(
            emitter_triangles(&vertices, &triangles, &materials).len(),
            MAX_EMITTER_TRIANGLES
        );
        let (vertices, triangles) = strip(MAX_EMITTER_TRIANGLES + 2);
        assert!(emitter_triangles(&vertices, &triangles, &materials).is_empty());
    }

    #[test]
    fn emitter_lights_carry_the_emitters_radiance_times_area() {
        // Two 1 x 1 squares facing +Z (counter-clockwise seen from +Z), one twice as bright.
        let square = |z: f32, material: u32| {
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
                .map(|[x, y]| vertex([x, y, z], material))
        };
        let bright = Material {
            emissive: [2.0, 1.0, 0.5],
            ..Material::default()
        };
        let dim = Material {
            emissive: [1.0; 3],
            ..Material::default()
        };
        let vertices: Vec<Vertex> = square(0.0, 0).into_iter().chain(square(1.0, 1)).collect();
        let triangles = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        for (radius, sets) in [(1.0, 1), (100.0, 1), (1.0, 4)] {
            let materials = [bright.clone(), dim.clone()];
            let lights = emitter_lights(&vertices, &triangles, &materials, radius, 1e-3, sets);
            // Patches of (0.1 radius)^2 over 2 m2: 16 (the most) for a 1 m scene; 1 for a 100 m one, raised to
            // the fewest, 4 (a batch's shadow rays: one ray cannot see a penumbra); per set.
            let count = if radius == 1.0 {
                16
            } else {
                MIN_EMITTER_LIGHTS
            };
            assert_eq!(lights.len(), count * sets);
            for l in &lights {
                assert_eq!(l.normal, [0.0, 0.0, 1.0]);
                assert!(
                    (l.position[2] - 1e-3).abs() < 1e-6 || (l.position[2] - 1.001).abs() < 1e-6
                );
            }
            if radius == 1.0 {
                // Radiance x area summed over each set's lights: exact in luminance, the split by power.
                for set in lights.chunks(count) {
                    let total: f32 = set
                        .iter()
                        .map(|l| luminance([l.intensity[0], l.intensity[1], l.intensity[2]]))
                        .sum();
                    let want = luminance(bright.emissive) + luminance(dim.emissive);
                    assert!((total / want - 1.0).abs() < 1e-5, "{total} vs {want}");
                }
            }
            // Every light of every set at its own point.
            for (a, la) in lights.iter().enumerate() {
                for lb in &lights[a + 1..] {
                    assert_ne!(la.position, lb.position);
                }
            }
        }
    }
}
