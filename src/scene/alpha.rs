//! The alpha test of the ray passes (glsl/common/bvh.glsl `bvh_alpha_covers`): for every triangle whose material
//! is MASK or BLEND, what deciding whether its surface is there at a hit needs, without the vertex and material
//! buffers (the direct pass traces shadow rays without them). The BVH's triangles name their record.

use super::{AlphaMode, Scene, TextureRef, Vertex};

/// One MASK or BLEND triangle, in the layout of bvh.glsl's `AlphaTriangle`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct AlphaTriangle {
    /// The base-colour texture coordinates of vertices 0 and 1 (the material's uv set, its transform applied).
    uv01: [f32; 4],
    /// Those of vertex 2; the texture's layer in the sRGB array (i32 bits, -1 without one) and its sampler bits
    /// (wrap s, wrap t, nearest: as `GpuMaterial::textures.w` has them for a slot).
    uv2_texture: [f32; 4],
    /// Alpha factor x COLOR_0 alpha at each vertex; MASK's cutoff, or -1 for BLEND.
    alpha_cutoff: [f32; 4],
}

/// The texture coordinates of `v` that `t` reads, transformed (KHR_texture_transform is affine, so the
/// interpolated transformed coordinates are the transformed interpolated ones).
fn texture_coords(v: &Vertex, t: &TextureRef) -> [f32; 2] {
    let [u, w] = if t.tex_coord == 1 { v.uv1 } else { v.uv };
    let m = t.transform;
    [
        m[0][0] * u + m[1][0] * w + m[2][0],
        m[0][1] * u + m[1][1] * w + m[2][1],
    ]
}

/// The alpha triangles of `triangles` (in [`super::gpu::triangles_by_material`] order), and for each triangle its
/// record + 1 (0: opaque). `layer_of`: each texture's layer in its texture array.
pub fn alpha_triangles(
    scene: &Scene,
    triangles: &[[u32; 3]],
    layer_of: &[u32],
) -> (Vec<AlphaTriangle>, Vec<u32>) {
    let mut records = Vec::new();
    let slots = triangles
        .iter()
        .map(|t| {
            let v = t.map(|i| &scene.vertices[i as usize]);
            let m = &scene.materials[v[0].material as usize];
            let cutoff = match m.alpha_mode {
                AlphaMode::Opaque => return 0,
                AlphaMode::Mask { cutoff } => cutoff,
                AlphaMode::Blend => -1.0,
            };
            let uv = |k: usize| match &m.base_color_texture {
                Some(t) => texture_coords(v[k], t),
                None => [0.0; 2],
            };
            let (layer, sampler) = match &m.base_color_texture {
                Some(t) => (
                    layer_of[t.texture as usize] as i32,
                    scene.textures[t.texture as usize].sampler.shader_bits(),
                ),
                None => (-1, 0),
            };
            let alpha = |k: usize| m.base_color[3] * v[k].color[3];
            records.push(AlphaTriangle {
                uv01: [uv(0)[0], uv(0)[1], uv(1)[0], uv(1)[1]],
                uv2_texture: [
                    uv(2)[0],
                    uv(2)[1],
                    f32::from_bits(layer as u32),
                    f32::from_bits(sampler),
                ],
                alpha_cutoff: [alpha(0), alpha(1), alpha(2), cutoff],
            });
            records.len() as u32
        })
        .collect();
    (records, slots)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, SamplerDesc, Texture};

    fn vertex(uv: [f32; 2], alpha: f32) -> Vertex {
        Vertex {
            position: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            uv,
            material: 0,
            color: [1.0, 1.0, 1.0, alpha],
            tangent: [1.0, 0.0, 0.0, 1.0],
            uv1: [uv[1], uv[0]],
        }
    }

    fn scene(alpha_mode: AlphaMode, texture: Option<TextureRef>) -> Scene {
        Scene {
            source: "test".into(),
            vertices: vec![
                vertex([0.0, 0.0], 1.0),
                vertex([1.0, 0.0], 0.5),
                vertex([0.0, 1.0], 0.25),
            ],
            indices: vec![0, 1, 2],
            materials: vec![Material {
                base_color: [1.0, 1.0, 1.0, 0.8],
                base_color_texture: texture,
                alpha_mode,
                ..Material::default()
            }],
            textures: vec![Texture {
                name: "t".into(),
                width: 1,
                height: 1,
                rgba8: vec![255; 4].into(),
                srgb: true,
                sampler: SamplerDesc {
                    wrap_s: 1,
                    wrap_t: 2,
                    nearest: true,
                },
            }],
            lights: Vec::new(),
            environment: None,
            cameras: Vec::new(),
            bounds: crate::scene::Bounds::empty(),
            extensions_used: Vec::new(),
            warnings: Vec::new(),
            animations: Vec::new(),
        }
    }

    #[test]
    fn opaque_triangles_have_no_record() {
        let (records, slots) = alpha_triangles(&scene(AlphaMode::Opaque, None), &[[0, 1, 2]], &[0]);
        assert!(records.is_empty());
        assert_eq!(slots, vec![0]);
    }

    #[test]
    fn a_record_holds_the_vertex_alphas_cutoff_and_transformed_coordinates() {
        let texture = TextureRef {
            texture: 0,
            tex_coord: 1,
            // uv' = (2 u + 0.5, v - 1)
            transform: [[2.0, 0.0], [0.0, 1.0], [0.5, -1.0]],
        };
        let s = scene(AlphaMode::Mask { cutoff: 0.3 }, Some(texture));
        let (records, slots) = alpha_triangles(&s, &[[0, 1, 2]], &[7]);
        assert_eq!(slots, vec![1]);
        let r = records[0];
        // TEXCOORD_1 is (v, u) here: vertex 1 reads (0, 1), vertex 2 (1, 0).
        assert_eq!(r.uv01, [0.5, -1.0, 0.5, 0.0]);
        assert_eq!(&r.uv2_texture[..2], &[2.5, -1.0]);
        assert_eq!(r.uv2_texture[2].to_bits() as i32, 7);
        assert_eq!(r.uv2_texture[3].to_bits(), 1 | 2 << 2 | 1 << 4);
        assert_eq!(r.alpha_cutoff, [0.8, 0.4, 0.2, 0.3]);
        let (blend, _) = alpha_triangles(&scene(AlphaMode::Blend, None), &[[0, 1, 2]], &[0]);
        assert_eq!(blend[0].alpha_cutoff[3], -1.0);
        assert_eq!(blend[0].uv2_texture[2].to_bits() as i32, -1);
    }
}
