//! Emissive triangles as light sources: chosen in proportion to their power (area x luminance of emission).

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
            let emission = materials[vertices[t[0] as usize].material as usize].emissive;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn vertex(p: [f32; 3], material: u32) -> Vertex {
        Vertex {
            position: p,
            normal: [0.0, 0.0, 1.0],
            uv: [0.0; 2],
            material,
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
}
