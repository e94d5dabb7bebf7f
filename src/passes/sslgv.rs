//! The screen-space light gathering volume for caustics (docs/ARCHITECTURE.md "Gatherers"): caustic photon arrivals
//! (L S+ D) the camera sees are injected into their pixels (glsl/sslgv_inject.comp, 64-bit fixed point), then
//! spread over the surface they landed on by iterated 4-neighbour gathering that stops at depth and normal edges
//! and passes each pixel's flux on whole (glsl/sslgv_gather.comp), and finally divided by the world area each pixel
//! sees: caustic irradiance, which the composite turns into radiance with the diffuse albedo.
//!
//! The poster keeps an SH vector of the photons' directions per pixel, to project it "along the surface
//! normal" at the end. A photon that has landed on a diffuse surface lights it by its flux over the area,
//! whatever its direction (the cosine is already in where photons land), so the grid keeps flux only.

use super::gbuffer::GBuffer;
use super::lgv::fixed_point_scale;
use super::photons::PhotonTracer;
use super::raycast::dispatch_rows;
use super::screen_image;
use crate::scene::{Camera, Scene};
use crate::vk::{
    buffer_barrier, image_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context,
    DescriptorWrites, GpuTimer, Image, MemoryLocation,
};
use anyhow::{ensure, Result};
use std::sync::Arc;

/// What the SSLGV does.
#[derive(Clone, Copy, Debug)]
pub struct SslgvSettings {
    /// Gathering steps: flux spreads about sqrt(steps / 2) pixels.
    pub iterations: u32,
    /// Neighbouring pixels farther apart than this in world space are different surfaces, as a share of the
    /// scene's bounding radius.
    pub radius: f32,
}

impl Default for SslgvSettings {
    fn default() -> Self {
        Self {
            iterations: 16,
            radius: 0.02,
        }
    }
}

/// `ScreenCamera` of glsl/common/screen.glsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ScreenCamera {
    view_projection: [[f32; 4]; 4],
    eye_tan: [f32; 4],
    forward: [f32; 4],
}

impl ScreenCamera {
    fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let projection = camera.projection(width as f32 / height as f32);
        Self {
            view_projection: (projection * camera.view()).to_cols_array_2d(),
            eye_tan: camera.eye.extend((0.5 * camera.yfov).tan()).into(),
            forward: camera.forward.extend(0.0).into(),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct InjectPush {
    camera: ScreenCamera,
    slots: u32,
    scale: f32,
    tolerance: f32,
    _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GatherPush {
    camera: ScreenCamera,
    mode: u32,
    inv_scale: f32,
    radius: f32,
    _pad: u32,
}

/// Modes of sslgv_gather.comp.
const START: u32 = 0;
const STEP: u32 = 1;
const FINISH: u32 = 2;

pub struct Sslgv {
    ctx: Arc<Context>,
    settings: SslgvSettings,
    scene_radius: f32,
    inject: ComputePipeline,
    gather: ComputePipeline,
    flux_fixed: Buffer,
    steps: [Buffer; 2],
    /// Caustic irradiance (W/m2), RGBA32F.
    pub irradiance: Image,
    scale: f32,
}

impl Sslgv {
    /// `flux_bound` bounds the flux of all photon records together (W, any channel: `lgv::flux_bound`).
    pub fn new(
        ctx: &Arc<Context>,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &SslgvSettings,
        flux_bound: f64,
    ) -> Result<Self> {
        ensure!(
            settings.radius.is_finite() && settings.radius > 0.0,
            "SSLGV radius {} must be positive",
            settings.radius
        );
        let pixels = width as u64 * height as u64;
        ctx.ensure_bindable(
            &format!("the SSLGV of a {width}x{height} frame (its flux)"),
            pixels * 3 * 8,
        )?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let buffer = |name: &str, bytes: u64, usage: vk::BufferUsageFlags| {
            Buffer::new(ctx, name, bytes, storage | usage, MemoryLocation::GpuOnly)
        };
        let pipeline = |shader: &str, bindings: &[Binding], push: usize| {
            ComputePipeline::new(ctx, shader, bindings, push as u32, &[])
        };
        let images = |from: u32, to: u32| (from..to).map(Binding::storage_image);
        let inject_bindings: Vec<Binding> = (0..2)
            .map(Binding::storage_buffer)
            .chain(images(2, 4))
            .collect();
        let gather_bindings: Vec<Binding> = (0..3)
            .map(Binding::storage_buffer)
            .chain(images(3, 6))
            .collect();
        Ok(Self {
            inject: pipeline(
                "sslgv_inject.comp",
                &inject_bindings,
                std::mem::size_of::<InjectPush>(),
            )?,
            gather: pipeline(
                "sslgv_gather.comp",
                &gather_bindings,
                std::mem::size_of::<GatherPush>(),
            )?,
            flux_fixed: buffer(
                "sslgv flux (fixed point)",
                pixels * 3 * 8,
                vk::BufferUsageFlags::TRANSFER_DST,
            )?,
            steps: [
                buffer("sslgv step A", pixels * 16, vk::BufferUsageFlags::empty())?,
                buffer("sslgv step B", pixels * 16, vk::BufferUsageFlags::empty())?,
            ],
            irradiance: screen_image(ctx, "sslgv caustic irradiance", width, height)?,
            scale: fixed_point_scale(flux_bound),
            scene_radius: scene.bounds.radius().max(1e-3),
            settings: *settings,
            ctx: ctx.clone(),
        })
    }

    /// Injects the caustic records of batch `batch` of `photons` (ComputeRead-ready) seen in `gbuffer`
    /// (ComputeRead) from `camera`; the first batch starts from an empty grid, later ones add to it. Call
    /// [`Sslgv::gather`] after the last.
    pub fn inject(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        gbuffer: &GBuffer,
        photons: &PhotonTracer,
        camera: &Camera,
        batch: u32,
    ) {
        let ctx = &self.ctx;
        let screen = ScreenCamera::new(
            camera,
            self.irradiance.desc.width,
            self.irradiance.desc.height,
        );
        timer.begin(cmd, "sslgv inject");
        let fixed = &self.flux_fixed;
        fixed.record_batch_sum(cmd, batch);
        let push = InjectPush {
            camera: screen,
            slots: photons.slots(batch),
            scale: self.scale,
            // Within a few pixels' footprint of where the camera sees the surface.
            tolerance: 1e-3 * self.scene_radius,
            _pad: 0,
        };
        let writes = DescriptorWrites::new()
            .storage_buffer(0, photons.records())
            .storage_buffer(1, fixed)
            .storage_image(2, gbuffer.position_depth.view)
            .storage_image(3, gbuffer.normal_roughness.view);
        dispatch_rows(
            ctx,
            &self.inject,
            cmd,
            &writes,
            bytemuck::bytes_of(&push),
            push.slots,
        );
        timer.end(cmd);
    }

    /// Gathers what [`Sslgv::inject`] put in the grid over the surfaces of `gbuffer` (ComputeRead) seen from
    /// `camera`; leaves `irradiance` ComputeWrite.
    pub fn gather(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        gbuffer: &GBuffer,
        camera: &Camera,
    ) {
        let ctx = &self.ctx;
        let (width, height) = (self.irradiance.desc.width, self.irradiance.desc.height);
        let screen = ScreenCamera::new(camera, width, height);
        let fixed = &self.flux_fixed;
        timer.begin(cmd, "sslgv gather");
        buffer_barrier(
            ctx,
            cmd,
            fixed,
            Access::ComputeReadWrite,
            Access::ComputeRead,
        );
        image_barrier(
            ctx,
            cmd,
            &self.irradiance,
            Access::Undefined,
            Access::ComputeWrite,
        );
        let steps = self.settings.iterations as usize;
        for i in 0..steps + 2 {
            let mode = match i {
                0 => START,
                _ if i == steps + 1 => FINISH,
                _ => STEP,
            };
            // Step i reads what step i - 1 wrote.
            let (from, to) = (&self.steps[(i + 1) % 2], &self.steps[i % 2]);
            if i > 0 {
                buffer_barrier(ctx, cmd, from, Access::ComputeWrite, Access::ComputeRead);
            }
            buffer_barrier(ctx, cmd, to, Access::ComputeRead, Access::ComputeWrite);
            let push = GatherPush {
                camera: screen,
                mode,
                inv_scale: 1.0 / self.scale,
                radius: self.settings.radius * self.scene_radius,
                _pad: 0,
            };
            let writes = DescriptorWrites::new()
                .storage_buffer(0, fixed)
                .storage_buffer(1, from)
                .storage_buffer(2, to)
                .storage_image(3, gbuffer.position_depth.view)
                .storage_image(4, gbuffer.normal_roughness.view)
                .storage_image(5, self.irradiance.view);
            self.gather
                .dispatch_pixels(cmd, &writes, bytemuck::bytes_of(&push), width, height);
        }
        timer.end(cmd);
    }
}
