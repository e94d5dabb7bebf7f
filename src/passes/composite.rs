//! Composite (compute): final radiance (emission + direct + indirect + caustics) and AOVs, one layer each of an
//! image array, then copied to a host-visible buffer for readback.

use super::gbuffer::GBuffer;
use super::lgv::{LgvGrid, LgvLookup};
use super::specular::Specular;
use super::SubPixelSample;
use crate::output::{Image as OutImage, Layer};
use crate::scene::gpu::{SceneGpu, BRDF_ALBEDO_BINDING};
use crate::vk::{
    buffer_barrier, image_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context,
    DescriptorWrites, GpuTimer, Image, ImageDesc, MemoryLocation,
};
use anyhow::Result;
use bytemuck::Zeroable;
use std::sync::Arc;

/// Layers of [`Composite::aovs`] (RGBA32F each): radiance, direct, indirect, caustics, albedo, normal + depth.
/// An image rather than a buffer: a storage buffer binding is limited (128 MiB on lavapipe, 24 floats a pixel
/// of a 1920x1080 frame are 199 MB), an image only by its sides.
const AOV_LAYERS: u32 = 6;

/// Bits of `Push::sources` (composite.comp).
const FROM_LGV: u32 = 1;
const FROM_INDIRECT_IMAGE: u32 = 2;
const FROM_CAUSTIC_IMAGE: u32 = 4;
const FROM_SPECULAR_IMAGE: u32 = 8;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    grid: LgvGrid,
    eye: [f32; 4],
    sources: u32,
    lgv_mode: u32,
    sample_index: u32,
    samples: u32,
    /// 1: every pixel takes every sample (BLEND coverage differs from sample to sample).
    refine_all: u32,
}

/// What the composite shades with besides the G-buffer and direct light: the camera position, and where
/// indirect light, caustics and what mirrors and glass show come from (each `None` is black).
#[derive(Clone, Copy, Default)]
pub struct Shading<'a> {
    pub eye: glam::Vec3,
    pub lgv: Option<LgvLookup<'a>>,
    /// Screen-space irradiance of the indirect light (the splatting baseline), ComputeRead.
    pub indirect_irradiance: Option<&'a Image>,
    /// Screen-space irradiance of the caustics, ComputeRead.
    pub caustic_irradiance: Option<&'a Image>,
    /// What mirrors and glass show (its radiance and seen emission), ComputeRead.
    pub specular: Option<&'a Specular>,
}

pub struct Composite {
    pipeline: ComputePipeline,
    /// Bound in place of an LGV and of irradiance images when there are none.
    no_lgv: Buffer,
    no_image: Image,
    ctx: Arc<Context>,
    aovs: Image,
    /// The pixels that take the samples after the first, one u32 each (composite.comp `needs_samples`).
    pub refined: Buffer,
    /// The same as a list with its indirect dispatch (glsl/common/refined_pixels.glsl).
    pub refined_list: Buffer,
    readback: Buffer,
    width: u32,
    height: u32,
}

impl Composite {
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32) -> Result<Self> {
        let bytes = (width as u64) * (height as u64) * (AOV_LAYERS as u64) * 16;
        ctx.ensure_bindable(
            &format!("the refined pixel list of a {width}x{height} frame"),
            16 + (width as u64) * (height as u64) * 4,
        )?;
        let bindings: Vec<Binding> = (0..5)
            .map(Binding::storage_image)
            .chain((5..7).map(Binding::storage_buffer))
            .chain((7..11).map(Binding::storage_image))
            .chain([11, 12, BRDF_ALBEDO_BINDING].map(Binding::storage_buffer))
            .chain([Binding::storage_image(13)])
            .collect();
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                "composite.comp",
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &[],
            )?,
            no_lgv: Buffer::new(
                ctx,
                "composite (no LGV)",
                16,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::GpuOnly,
            )?,
            no_image: Image::new(
                ctx,
                ImageDesc {
                    name: "composite (no irradiance)".into(),
                    format: vk::Format::R32G32B32A32_SFLOAT,
                    width: 1,
                    height: 1,
                    layers: 1,
                    usage: vk::ImageUsageFlags::STORAGE,
                },
            )?,
            ctx: ctx.clone(),
            aovs: Image::new(
                ctx,
                ImageDesc {
                    name: "composite (AOVs)".into(),
                    format: vk::Format::R32G32B32A32_SFLOAT,
                    width,
                    height,
                    layers: AOV_LAYERS,
                    usage: vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC,
                },
            )?,
            refined: Buffer::new(
                ctx,
                "composite (refined pixels)",
                (width as u64) * (height as u64) * 4,
                // Copied into the G-buffer's depth for the later samples.
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuOnly,
            )?,
            refined_list: Buffer::new(
                ctx,
                "composite (refined pixel list)",
                16 + (width as u64) * (height as u64) * 4,
                vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::INDIRECT_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )?,
            readback: Buffer::new(
                ctx,
                "composite readback",
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            width,
            height,
        })
    }

    /// Adds sub-pixel sample `sample` (each weighing 1 / their count: a box filter); with the first, the centre,
    /// decides which pixels take the others ([`Composite::refined`]: the rest keep the centre's value); after the
    /// last, copies the pixels for readback. Expects the G-buffer, `direct` and the `sources` readable by
    /// compute; leaves `refined` readable by the next sample's passes, and the readback buffer host-readable after
    /// the last sample.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        scene: &SceneGpu,
        gbuffer: &GBuffer,
        direct: &Image,
        sources: Shading,
        sample: SubPixelSample,
    ) {
        timer.begin(cmd, "composite");
        // The G-buffer copies `refined` into its depth, the later samples' passes are dispatched over
        // `refined_list` and read it; the first sample's composite rewrites both, and every sample's binds them
        // writable: ordered before and after each.
        let order = |buffer, before, after| buffer_barrier(&self.ctx, cmd, buffer, before, after);
        order(&self.refined, Access::AnyRead, Access::ComputeReadWrite);
        if sample.index == 0 {
            // The list starts empty: no workgroups (y and z 1), no pixels.
            order(&self.refined_list, Access::AnyRead, Access::TransferDst);
            let empty: [u32; 4] = [0, 1, 1, 0];
            unsafe {
                self.ctx.device.cmd_update_buffer(
                    cmd,
                    self.refined_list.raw,
                    0,
                    bytemuck::cast_slice(&empty),
                )
            };
            order(
                &self.refined_list,
                Access::TransferDst,
                Access::ComputeReadWrite,
            );
        } else {
            order(
                &self.refined_list,
                Access::AnyRead,
                Access::ComputeReadWrite,
            );
        }
        if sample.index > 0 {
            // The previous sample's sums are read and added to.
            image_barrier(
                &self.ctx,
                cmd,
                &self.aovs,
                Access::ComputeWrite,
                Access::ComputeReadWrite,
            );
        } else {
            // The first sample writes every pixel.
            image_barrier(
                &self.ctx,
                cmd,
                &self.aovs,
                Access::Undefined,
                Access::ComputeWrite,
            );
            image_barrier(
                &self.ctx,
                cmd,
                &self.no_image,
                Access::Undefined,
                Access::ComputeRead,
            );
        }
        let lgv = sources.lgv;
        let image = |i: Option<&Image>| i.unwrap_or(&self.no_image).view;
        let writes = DescriptorWrites::new()
            .storage_image(0, gbuffer.position_depth.view)
            .storage_image(1, gbuffer.normal_roughness.view)
            .storage_image(2, gbuffer.base_metallic.view)
            .storage_image(3, direct.view)
            .storage_image(4, self.aovs.view)
            .storage_buffer(5, lgv.map_or(&self.no_lgv, |l| l.cells))
            .storage_buffer(6, &scene.materials)
            .storage_image(7, gbuffer.emission_material.view)
            .storage_image(8, image(sources.indirect_irradiance))
            .storage_image(9, image(sources.caustic_irradiance))
            .storage_image(10, image(sources.specular.map(|s| &s.radiance)))
            .storage_image(13, image(sources.specular.map(|s| &s.seen_emission)))
            .storage_buffer(11, &self.refined)
            .storage_buffer(12, &self.refined_list)
            .storage_buffer(BRDF_ALBEDO_BINDING, &scene.brdf_albedo);
        let push = Push {
            grid: lgv.map_or(LgvGrid::zeroed(), |l| l.grid),
            eye: sources.eye.extend(1.0).into(),
            sources: [
                (lgv.is_some(), FROM_LGV),
                (sources.indirect_irradiance.is_some(), FROM_INDIRECT_IMAGE),
                (sources.caustic_irradiance.is_some(), FROM_CAUSTIC_IMAGE),
                (sources.specular.is_some(), FROM_SPECULAR_IMAGE),
            ]
            .iter()
            .filter(|(on, _)| *on)
            .map(|(_, bit)| bit)
            .sum(),
            lgv_mode: lgv.map_or(0, |l| l.mode as u32),
            sample_index: sample.index,
            samples: sample.count,
            refine_all: u32::from(scene.has_blend),
        };
        let size = (self.width, self.height);
        sample.dispatch(&self.pipeline, cmd, &writes, &push, size);
        timer.end(cmd);
        order(&self.refined, Access::ComputeReadWrite, Access::AnyRead);
        order(
            &self.refined_list,
            Access::ComputeReadWrite,
            Access::AnyRead,
        );
        if !sample.is_last() {
            return;
        }

        timer.begin(cmd, "readback");
        let ctx = &self.ctx;
        image_barrier(
            ctx,
            cmd,
            &self.aovs,
            Access::ComputeWrite,
            Access::TransferSrc,
        );
        // Layer after layer: each AOV's pixels in rows.
        self.aovs
            .record_copy_to_buffer(cmd, 0..AOV_LAYERS, &self.readback, 0);
        buffer_barrier(
            ctx,
            cmd,
            &self.readback,
            Access::TransferDst,
            Access::HostRead,
        );
        timer.end(cmd);
    }

    /// The AOVs of the last completed frame: radiance (layer ""), direct, indirect, caustics, albedo, normal,
    /// depth.
    pub fn read(&self) -> Result<OutImage> {
        let pixels = self.width as usize * self.height as usize;
        let floats: &[f32] =
            bytemuck::cast_slice(&self.readback.mapped()?[..pixels * AOV_LAYERS as usize * 16]);
        // Channels `channels` of AOV layer `aov` (RGBA per pixel).
        let layer = |name: &str, channels: &[&str], aov: usize, first: usize| Layer {
            name: name.into(),
            channels: channels.iter().map(|c| c.to_string()).collect(),
            data: floats[aov * pixels * 4..(aov + 1) * pixels * 4]
                .chunks_exact(4)
                .flat_map(|p| p[first..first + channels.len()].to_vec())
                .collect(),
        };
        Ok(OutImage {
            width: self.width,
            height: self.height,
            layers: vec![
                layer("", &["R", "G", "B"], 0, 0),
                layer("direct", &["R", "G", "B"], 1, 0),
                layer("indirect", &["R", "G", "B"], 2, 0),
                layer("caustics", &["R", "G", "B"], 3, 0),
                layer("albedo", &["R", "G", "B"], 4, 0),
                layer("normal", &["X", "Y", "Z"], 5, 0),
                layer("depth", &["Z"], 5, 3),
            ],
        })
    }
}
