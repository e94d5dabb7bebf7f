//! The splatting baseline (`--gather splat`, docs/ARCHITECTURE.md "Gatherers"): every photon arrival after a
//! scattering event is rasterised as a screen-space quad over its kernel disc and added (additive blending) to the
//! irradiance of the surfaces the pixels see (glsl/splat.vert, glsl/splat.frag). Its cost grows with photons x
//! covered pixels, which is what the poster says explodes with the photon count.

use super::gbuffer::GBuffer;
use super::photons::PhotonTracer;
use crate::scene::{Camera, Scene};
use crate::vk::{
    begin_rendering, image_barrier, vk, Access, Binding, Context, DescriptorWrites, GpuTimer,
    GraphicsPipeline, GraphicsPipelineDesc, Image, ImageDesc,
};
use anyhow::{ensure, Result};
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    view_projection: [[f32; 4]; 4],
    eye_radius: [f32; 4],
}

/// The default kernel radius: the disc that holds about `PHOTONS_PER_DISC` of `photons` arrivals if they spread
/// evenly over the scene's surface area.
pub fn default_radius(scene: &Scene, photons: u32) -> f32 {
    const PHOTONS_PER_DISC: f64 = 64.0;
    let area = scene.surface_area().max(1e-6);
    (PHOTONS_PER_DISC * area / (std::f64::consts::PI * photons.max(1) as f64)).sqrt() as f32
}

pub struct Splat {
    ctx: Arc<Context>,
    pipeline: GraphicsPipeline,
    /// Kernel radius (m).
    radius: f32,
    /// Irradiance (W/m2) of non-caustic arrivals after a scattering event, RGBA32F.
    pub indirect: Image,
    /// Irradiance of caustic arrivals (only delta events since the light).
    pub caustic: Image,
}

impl Splat {
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32, radius: f32) -> Result<Self> {
        ensure!(
            radius.is_finite() && radius > 0.0,
            "splat radius {radius} must be positive"
        );
        let rgba = vk::Format::R32G32B32A32_SFLOAT;
        let target = |name: &str| {
            Image::new(
                ctx,
                ImageDesc {
                    name: name.into(),
                    format: rgba,
                    width,
                    height,
                    layers: 1,
                    usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::STORAGE,
                },
            )
        };
        let pipeline = GraphicsPipeline::new(
            ctx,
            &GraphicsPipelineDesc {
                name: "splat",
                vertex_shader: "splat.vert",
                fragment_shader: "splat.frag",
                vertex_stride: 0,
                attributes: &[],
                color_formats: &[rgba; 2],
                depth_format: None,
                bindings: &[
                    Binding::storage_buffer(0),
                    Binding::storage_image(1),
                    Binding::storage_image(2),
                ],
                push_bytes: std::mem::size_of::<Push>() as u32,
                spec: &[],
                additive: true,
            },
        )?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            radius,
            indirect: target("splat indirect irradiance")?,
            caustic: target("splat caustic irradiance")?,
        })
    }

    /// Splats the records of batch `batch` of `photons` (readable by vertex shaders) onto the surfaces of
    /// `gbuffer` (readable by fragment shaders) seen from `camera`; the first batch clears the targets, later
    /// ones add to them. Leaves both targets ColorAttachmentWrite.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        gbuffer: &GBuffer,
        photons: &PhotonTracer,
        camera: &Camera,
        batch: u32,
    ) {
        timer.begin(cmd, "splat");
        let ctx = &self.ctx;
        let before = match batch {
            0 => Access::Undefined,
            _ => Access::ColorAttachmentWrite,
        };
        for image in [&self.indirect, &self.caustic] {
            image_barrier(ctx, cmd, image, before, Access::ColorAttachmentWrite);
        }
        let extent = vk::Extent2D {
            width: self.indirect.desc.width,
            height: self.indirect.desc.height,
        };
        let projection = camera.projection(extent.width as f32 / extent.height as f32);
        let push = Push {
            view_projection: (projection * camera.view()).to_cols_array_2d(),
            eye_radius: camera.eye.extend(self.radius).into(),
        };
        let writes = DescriptorWrites::new()
            .storage_buffer(0, photons.records())
            .storage_image(1, gbuffer.position_depth.view)
            .storage_image(2, gbuffer.normal_roughness.view);
        let clear = (batch == 0).then_some([0.0; 4]);
        let colors = [(self.indirect.view, clear), (self.caustic.view, clear)];
        unsafe {
            begin_rendering(ctx, cmd, extent, &colors, None);
            self.pipeline
                .bind(cmd, &writes, bytemuck::bytes_of(&push), extent);
            ctx.device.cmd_draw(cmd, 6 * photons.slots(batch), 1, 0, 0);
            ctx.device.cmd_end_rendering(cmd);
        }
        timer.end(cmd);
    }
}
