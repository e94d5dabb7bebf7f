//! Every texture of a scene resampled to one size in two 2D-array images, sRGB (base colour, emissive) and
//! linear (metallic-roughness). Compute passes pick a texture per hit by array layer: indexing arrays of
//! samplers dynamically is an optional Vulkan feature that lavapipe lacks. Wrap modes are applied in the shader
//! (`glsl/common/textures.glsl`), which filters by hand (bilinear or nearest, at full resolution: ray passes
//! average many rays, so they need no mip levels).

use super::Texture;
use crate::vk::{vk, Context, Image, ImageDesc, Sampler};
use anyhow::{bail, Result};
use image::imageops::FilterType;
use std::sync::Arc;

/// Largest side of the arrays' layers: bigger textures are downsampled to it.
const MAX_SIDE: u32 = 1024;

pub struct TextureArrays {
    pub srgb: Image,
    pub linear: Image,
    /// 2D-array views of all layers (for `sampler2DArray`, also when there is one layer).
    pub srgb_view: vk::ImageView,
    pub linear_view: vk::ImageView,
    /// For `textureSize`/`texelFetch`: the shader filters and wraps each texture itself.
    pub sampler: Sampler,
    /// For each scene texture, its layer in the array of its colour space.
    pub layer_of: Vec<u32>,
}

/// The layer side for these textures: the largest side among them, at most MAX_SIDE, at least 1.
fn layer_side(textures: &[Texture]) -> u32 {
    textures
        .iter()
        .map(|t| t.width.max(t.height))
        .max()
        .unwrap_or(1)
        .clamp(1, MAX_SIDE)
}

/// Each texture's layer within the array of its colour space.
fn layers(textures: &[Texture]) -> Vec<u32> {
    let mut next = [0u32; 2];
    textures
        .iter()
        .map(|t| {
            let slot = &mut next[usize::from(t.srgb)];
            *slot += 1;
            *slot - 1
        })
        .collect()
}

impl TextureArrays {
    pub fn upload(ctx: &Arc<Context>, source: &str, textures: &[Texture]) -> Result<Self> {
        let side = layer_side(textures);
        let layer_of = layers(textures);
        let make = |srgb: bool| -> Result<Image> {
            let members: Vec<&Texture> = textures.iter().filter(|t| t.srgb == srgb).collect();
            let count = members.len().max(1) as u32;
            if count > ctx.limits.max_image_array_layers {
                bail!(
                    "{source}: {count} textures, more than the device's {} array layers",
                    ctx.limits.max_image_array_layers
                );
            }
            let (format, name) = if srgb {
                (vk::Format::R8G8B8A8_SRGB, "textures (sRGB)")
            } else {
                (vk::Format::R8G8B8A8_UNORM, "textures (linear)")
            };
            let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
            let image = Image::new(
                ctx,
                ImageDesc {
                    name: name.into(),
                    format,
                    width: side,
                    height: side,
                    layers: count,
                    usage,
                },
            )?;
            let mut texels = Vec::with_capacity((side * side * 4 * count) as usize);
            for t in &members {
                let rgba = image::RgbaImage::from_raw(t.width, t.height, t.rgba8.to_vec())
                    .expect("decoded texture has width x height texels");
                // A nearest-sampled texture keeps its texels' edges (an alpha cut-out's, a pixel-art's).
                let filter = match t.sampler.nearest {
                    true => FilterType::Nearest,
                    false => FilterType::Triangle,
                };
                texels.extend_from_slice(&image::imageops::resize(&rgba, side, side, filter));
            }
            if members.is_empty() {
                texels.resize((side * side * 4) as usize, 255);
            }
            image.upload(&texels)?;
            Ok(image)
        };
        let (srgb, linear) = (make(true)?, make(false)?);
        Ok(Self {
            srgb_view: srgb.layer_view(0, srgb.desc.layers)?,
            linear_view: linear.layer_view(0, linear.desc.layers)?,
            srgb,
            linear,
            sampler: Sampler::nearest_clamped(ctx, "texture arrays")?,
            layer_of,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SamplerDesc;

    fn texture(w: u32, h: u32, srgb: bool) -> Texture {
        Texture {
            name: "t".into(),
            width: w,
            height: h,
            rgba8: vec![0; (w * h * 4) as usize].into(),
            srgb,
            sampler: SamplerDesc {
                wrap_s: 2,
                wrap_t: 2,
                nearest: false,
            },
        }
    }

    #[test]
    fn layers_count_within_each_colour_space() {
        let t = [
            texture(4, 4, true),
            texture(8, 2, false),
            texture(2, 2, true),
            texture(1, 1, false),
        ];
        assert_eq!(layers(&t), vec![0, 0, 1, 1]);
        assert_eq!(layer_side(&t), 8);
        assert_eq!(layer_side(&[texture(4096, 16, true)]), MAX_SIDE);
        assert_eq!(layer_side(&[]), 1);
    }
}
