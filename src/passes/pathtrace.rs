//! The reference: a GPU path tracer over the BVH with the estimators' materials, lights and units
//! (glsl/pathtrace.comp). Progressive: many short dispatches add samples to per-pixel sums, so no dispatch runs
//! long and a progress callback can follow along. Seeded and deterministic.

use crate::output::{Image as OutImage, Layer};
use crate::scene::gpu::SceneGpu;
use crate::scene::Camera;
use crate::vk::{
    buffer_barrier, vk, Access, Buffer, ComputePipeline, Context, DescriptorWrites, GpuTimer,
    MemoryLocation,
};
use anyhow::{bail, Result};
use std::sync::Arc;

#[derive(Clone, Debug)]
pub struct PathTraceSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Longest path in segments, camera to light (Mitsuba's max_depth): 1 = emitters only, 2 = direct light.
    pub max_depth: u32,
    pub seed: u32,
}

impl Default for PathTraceSettings {
    fn default() -> Self {
        Self {
            spp: 64,
            max_depth: 12,
            seed: 0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    eye_epsilon: [f32; 4],
    forward_tan: [f32; 4],
    up_aspect: [f32; 4],
    size_sample: [u32; 4],
    counts: [u32; 4],
    emitter_total: f32,
    _pad: [f32; 3],
}

/// Per-pixel sums: radiance, direct (paths of at most 2 segments), albedo, normal + depth, caustics (RGBA f32
/// each).
const FLOATS_PER_PIXEL: usize = 20;
/// Path samples one submission may take, summed over its pixels (one sample per pixel per dispatch): keeps
/// every submission short while amortising its overhead on small images.
const SAMPLES_PER_SUBMIT: u64 = 1 << 19;

pub struct PathTracer {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    sums: Buffer,
    readback: Buffer,
    /// One u64: rays traced, read back with the sums.
    ray_count: Buffer,
    timer: GpuTimer,
    width: u32,
    height: u32,
}

/// What one reference render produced.
pub struct Reference {
    pub image: OutImage,
    /// GPU time of all path-tracing dispatches, milliseconds (None without timestamps).
    pub gpu_ms: Option<f64>,
    /// Rays traced: camera and bounce rays plus shadow rays.
    pub rays: u64,
}

impl PathTracer {
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32) -> Result<Self> {
        let bytes = width as u64 * height as u64 * FLOATS_PER_PIXEL as u64 * 4;
        let bindings = SceneGpu::bindings(&[7, 8]);
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::TRANSFER_DST;
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                "pathtrace.comp",
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &[],
            )?,
            sums: Buffer::new(
                ctx,
                "path tracer sums",
                bytes,
                usage,
                MemoryLocation::GpuOnly,
            )?,
            readback: Buffer::new(
                ctx,
                "path tracer readback",
                bytes + 8,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            ray_count: Buffer::new(
                ctx,
                "path tracer ray count",
                8,
                usage,
                MemoryLocation::GpuOnly,
            )?,
            timer: GpuTimer::new(ctx, 1)?,
            ctx: ctx.clone(),
            width,
            height,
        })
    }

    /// Samples per pixel of one submission at this image size.
    fn samples_per_submit(&self) -> u32 {
        (SAMPLES_PER_SUBMIT / (self.width as u64 * self.height as u64)).clamp(1, 64) as u32
    }

    /// Renders `settings.spp` samples per pixel; `progress(done)` is called after every dispatch.
    pub fn render(
        &mut self,
        scene: &SceneGpu,
        camera: &Camera,
        settings: &PathTraceSettings,
        mut progress: impl FnMut(u32),
    ) -> Result<Reference> {
        if settings.spp == 0 || settings.max_depth == 0 {
            bail!("the reference needs at least 1 sample per pixel and a max depth of at least 1");
        }
        let ctx = self.ctx.clone();
        let writes = scene.bind(
            DescriptorWrites::new()
                .storage_buffer(7, &self.sums)
                .storage_buffer(8, &self.ray_count),
        );
        let (w, h) = (self.width, self.height);
        let mut push = Push {
            eye_epsilon: camera
                .eye
                .extend(1e-5 * scene.bounds.radius().max(1e-3))
                .into(),
            forward_tan: camera.forward.extend((camera.yfov * 0.5).tan()).into(),
            up_aspect: camera.up.extend(w as f32 / h as f32).into(),
            size_sample: [w, h, 0, 0],
            counts: [
                scene.light_count,
                scene.emitter_count,
                settings.max_depth,
                settings.seed,
            ],
            emitter_total: scene.emitter_total,
            _pad: [0.0; 3],
        };
        let per_submit = self.samples_per_submit();
        let mut gpu_ms = Some(0.0);
        let mut done = 0;
        while done < settings.spp {
            let count = per_submit.min(settings.spp - done);
            let (sums, rays, pipeline, timer) =
                (&self.sums, &self.ray_count, &self.pipeline, &mut self.timer);
            ctx.submit_and_wait("path tracing", |cmd| {
                timer.begin(cmd, "pathtrace");
                for sample in done..done + count {
                    for buffer in [sums, rays] {
                        if sample == 0 {
                            buffer.record_zero(cmd, Access::ComputeReadWrite);
                        } else {
                            buffer_barrier(
                                &ctx,
                                cmd,
                                buffer,
                                Access::ComputeReadWrite,
                                Access::ComputeReadWrite,
                            );
                        }
                    }
                    push.size_sample[2] = sample;
                    pipeline.dispatch(
                        cmd,
                        &writes,
                        bytemuck::bytes_of(&push),
                        [w, h, 1],
                        [8, 8, 1],
                    );
                }
                timer.end(cmd);
                Ok(())
            })?;
            let ms = self.timer.results()?.first().and_then(|t| t.ms);
            gpu_ms = gpu_ms.zip(ms).map(|(a, b)| a + b);
            done += count;
            progress(done);
        }
        ctx.submit_and_wait("path tracer readback", |cmd| {
            buffer_barrier(
                &ctx,
                cmd,
                &self.sums,
                Access::ComputeReadWrite,
                Access::TransferSrc,
            );
            buffer_barrier(
                &ctx,
                cmd,
                &self.ray_count,
                Access::ComputeReadWrite,
                Access::TransferSrc,
            );
            let region = [vk::BufferCopy::default().size(self.sums.size)];
            let count_region = [vk::BufferCopy::default().dst_offset(self.sums.size).size(8)];
            unsafe {
                ctx.device
                    .cmd_copy_buffer(cmd, self.sums.raw, self.readback.raw, &region);
                ctx.device.cmd_copy_buffer(
                    cmd,
                    self.ray_count.raw,
                    self.readback.raw,
                    &count_region,
                );
            }
            buffer_barrier(
                &ctx,
                cmd,
                &self.readback,
                Access::TransferDst,
                Access::HostRead,
            );
            Ok(())
        })?;
        let bytes = self.readback.mapped()?;
        let rays = u64::from_le_bytes(
            bytes[self.sums.size as usize..self.sums.size as usize + 8].try_into()?,
        );
        Ok(Reference {
            image: self.read(settings.spp)?,
            gpu_ms,
            rays,
        })
    }

    /// Per-pixel means of the sums: radiance, direct, indirect (= radiance - direct - caustics), caustics (paths
    /// E D S+ L: a non-delta event where the camera ray lands, delta events from there to the emitter), albedo,
    /// normal, depth.
    fn read(&self, spp: u32) -> Result<OutImage> {
        let pixels = self.width as usize * self.height as usize;
        let sums: &[f32] =
            bytemuck::cast_slice(&self.readback.mapped()?[..pixels * FLOATS_PER_PIXEL * 4]);
        let scale = 1.0 / spp as f32;
        let layer = |name: &str, channels: &[&str], value: &dyn Fn(&[f32]) -> Vec<f32>| Layer {
            name: name.into(),
            channels: channels.iter().map(|c| c.to_string()).collect(),
            data: sums
                .chunks_exact(FLOATS_PER_PIXEL)
                .flat_map(|p| value(p).into_iter().map(|v| v * scale))
                .collect(),
        };
        let rgb = ["R", "G", "B"];
        Ok(OutImage {
            width: self.width,
            height: self.height,
            layers: vec![
                layer("", &rgb, &|p| p[0..3].to_vec()),
                layer("direct", &rgb, &|p| p[4..7].to_vec()),
                layer("indirect", &rgb, &|p| {
                    (0..3)
                        .map(|i| (p[i] - p[4 + i] - p[16 + i]).max(0.0))
                        .collect()
                }),
                layer("caustics", &rgb, &|p| p[16..19].to_vec()),
                layer("albedo", &rgb, &|p| p[8..11].to_vec()),
                layer("normal", &["X", "Y", "Z"], &|p| p[12..15].to_vec()),
                layer("depth", &["Z"], &|p| vec![p[15]]),
            ],
        })
    }
}
