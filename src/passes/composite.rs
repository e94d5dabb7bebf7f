//! Composite (compute): final radiance and AOVs packed per pixel into one buffer, then copied to a host-visible
//! buffer for readback. Radiance is the direct term for now; indirect and caustics join in later passes.

use super::gbuffer::GBuffer;
use crate::output::{Image as OutImage, Layer};
use crate::vk::{
    buffer_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context, DescriptorWrites,
    GpuTimer, Image, MemoryLocation,
};
use anyhow::Result;
use std::sync::Arc;

/// Floats per pixel in the packed buffer: radiance, direct, albedo (RGBA each), normal + depth.
const FLOATS_PER_PIXEL: usize = 16;

pub struct Composite {
    pipeline: ComputePipeline,
    ctx: Arc<Context>,
    packed: Buffer,
    readback: Buffer,
    width: u32,
    height: u32,
}

impl Composite {
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32) -> Result<Self> {
        let bytes = (width as u64) * (height as u64) * (FLOATS_PER_PIXEL as u64) * 4;
        let bindings: Vec<Binding> = (0..4)
            .map(Binding::storage_image)
            .chain([Binding::storage_buffer(4)])
            .collect();
        Ok(Self {
            pipeline: ComputePipeline::new(ctx, "composite.comp", &bindings, 0, &[])?,
            ctx: ctx.clone(),
            packed: Buffer::new(
                ctx,
                "composite (packed AOVs)",
                bytes,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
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

    /// Expects the G-buffer and `direct` readable by compute; ends with the readback buffer host-readable.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        gbuffer: &GBuffer,
        direct: &Image,
    ) {
        timer.begin(cmd, "composite");
        let writes = DescriptorWrites::new()
            .storage_image(0, gbuffer.position_depth.view)
            .storage_image(1, gbuffer.normal_roughness.view)
            .storage_image(2, gbuffer.base_metallic.view)
            .storage_image(3, direct.view)
            .storage_buffer(4, &self.packed);
        self.pipeline
            .dispatch(cmd, &writes, &[], [self.width, self.height, 1], [8, 8, 1]);
        timer.end(cmd);

        timer.begin(cmd, "readback");
        let ctx = &self.ctx;
        buffer_barrier(
            ctx,
            cmd,
            &self.packed,
            Access::ComputeWrite,
            Access::TransferSrc,
        );
        let region = [vk::BufferCopy::default().size(self.packed.size)];
        unsafe {
            ctx.device
                .cmd_copy_buffer(cmd, self.packed.raw, self.readback.raw, &region)
        };
        buffer_barrier(
            ctx,
            cmd,
            &self.readback,
            Access::TransferDst,
            Access::HostRead,
        );
        timer.end(cmd);
    }

    /// The AOVs of the last completed frame: radiance (layer ""), direct, albedo, normal, depth.
    pub fn read(&self) -> Result<OutImage> {
        let floats: &[f32] = bytemuck::cast_slice(
            &self.readback.mapped()?
                [..self.width as usize * self.height as usize * FLOATS_PER_PIXEL * 4],
        );
        let layer = |name: &str, channels: &[&str], offset: usize| Layer {
            name: name.into(),
            channels: channels.iter().map(|c| c.to_string()).collect(),
            data: floats
                .chunks_exact(FLOATS_PER_PIXEL)
                .flat_map(|p| p[offset..offset + channels.len()].to_vec())
                .collect(),
        };
        Ok(OutImage {
            width: self.width,
            height: self.height,
            layers: vec![
                layer("", &["R", "G", "B"], 0),
                layer("direct", &["R", "G", "B"], 4),
                layer("albedo", &["R", "G", "B"], 8),
                layer("normal", &["X", "Y", "Z"], 12),
                layer("depth", &["Z"], 15),
            ],
        })
    }
}
