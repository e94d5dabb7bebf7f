//! Every texture of a scene resampled to one size in two 2D-array images, sRGB (base colour, emissive) and
//! linear (metallic-roughness). Compute passes pick a texture per hit by array layer: indexing arrays of
//! samplers dynamically is an optional Vulkan feature that lavapipe lacks. Wrap modes are applied in the shader
//! (`glsl/common/textures.glsl`), which filters by hand (bilinear or nearest, no mip levels: ray passes average
//! many rays). The one size is the largest texture's side, at most [`MAX_SIDE`]: a larger texture is read at that
//! resolution, a smaller one upsampled to it ([`resampled`]).

use super::mipmaps::{linear_to_srgb, srgb_to_linear};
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

/// `t`'s RGBA8 texels resampled to `side` x `side`: a nearest-sampled texture keeps its texels' edges (an alpha
/// cut-out's, a pixel-art's); a filtered sRGB one is resampled in linear light (averaging encoded values darkens:
/// a black and a white texel upsampled gave 0.21 between them, where the G-buffer's filtering gives 0.5).
fn resampled(t: &Texture, side: u32) -> Vec<u8> {
    let rgba = image::RgbaImage::from_raw(t.width, t.height, t.rgba8.to_vec())
        .expect("decoded texture has width x height texels");
    let same = t.width == side && t.height == side;
    if t.sampler.nearest || !t.srgb || same {
        let filter = match t.sampler.nearest {
            true => FilterType::Nearest,
            false => FilterType::Triangle,
        };
        return image::imageops::resize(&rgba, side, side, filter).into_raw();
    }
    let linear: Vec<f32> = rgba
        .pixels()
        .flat_map(|p| {
            [
                srgb_to_linear(p[0]),
                srgb_to_linear(p[1]),
                srgb_to_linear(p[2]),
                f32::from(p[3]) / 255.0,
            ]
        })
        .collect();
    let linear = image::Rgba32FImage::from_raw(t.width, t.height, linear)
        .expect("width x height texels of 4 channels");
    image::imageops::resize(&linear, side, side, FilterType::Triangle)
        .pixels()
        .flat_map(|p| {
            [
                linear_to_srgb(p[0]),
                linear_to_srgb(p[1]),
                linear_to_srgb(p[2]),
                (p[3].clamp(0.0, 1.0) * 255.0).round() as u8,
            ]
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
            let mut texels = Vec::with_capacity(side as usize * side as usize * 4 * count as usize);
            for t in &members {
                texels.extend_from_slice(&resampled(t, side));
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

    /// A black and a white texel of an sRGB texture upsampled: the texels between them are their average in
    /// linear light (the G-buffer's filtering), not in encoded values (0.21 at the middle).
    #[test]
    fn srgb_textures_are_resampled_in_linear_light() {
        let mut t = texture(2, 1, true);
        t.rgba8 = vec![0, 0, 0, 255, 255, 255, 255, 255].into();
        let texels = resampled(&t, 8);
        let row: Vec<f32> = texels[..8 * 4]
            .chunks_exact(4)
            .map(|p| srgb_to_linear(p[0]))
            .collect();
        let mean = row.iter().sum::<f32>() / row.len() as f32;
        assert!((mean - 0.5).abs() < 0.02, "row {row:?}, mean {mean}");
        assert!(row.windows(2).all(|w| w[0] <= w[1]), "row {row:?}");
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
