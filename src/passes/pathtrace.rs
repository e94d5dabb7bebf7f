//! The reference: a GPU path tracer over the BVH with the estimators' materials, lights and units
//! (glsl/pathtrace.comp), and for the paths it cannot find (from punctual lights through mirrors or glass) a
//! light tracer (glsl/lighttrace.comp) that splats them into the same image. Progressive: many short dispatches
//! add samples to per-pixel sums, so no dispatch runs long and a progress callback can follow along. Seeded and
//! deterministic.

use crate::output::{Image as OutImage, Layer};
use crate::scene::gpu::SceneGpu;
use crate::scene::{Camera, Scene};
use crate::vk::{
    buffer_barrier, image_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context,
    DescriptorWrites, GpuTimer, Image, ImageDesc, MemoryLocation,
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

/// Which light paths the reference traces, and from where.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Integrator {
    /// Path tracing alone: paths from punctual lights through mirrors or glass (point-light caustics) are missing.
    Path,
    /// Path tracing plus light tracing of exactly the paths it misses: those from a punctual light whose first
    /// event is a delta one, connected to the camera at every later non-delta vertex (Mitsuba's ptracer for
    /// them only). Each path is counted once; the light tracer adds nothing to scenes without punctual lights.
    Hybrid,
}

impl Integrator {
    /// The one `scene` needs: hybrid where punctual lights meet mirrors or glass, else plain path tracing.
    pub fn for_scene(scene: &Scene) -> Self {
        if crate::scene::analysis::delta_lights_meet_delta_materials(scene) {
            Integrator::Hybrid
        } else {
            Integrator::Path
        }
    }
}

/// glsl/common/reference.glsl's push constants, shared by both passes.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    eye_epsilon: [f32; 4],
    forward_tan: [f32; 4],
    up_aspect: [f32; 4],
    size_sample: [u32; 4],
    counts: [u32; 4],
    bounds: [f32; 4],
    emitter_total: f32,
    _pad: [f32; 3],
}

/// Per-pixel sums, a layer each of [`PathTracer::sums`] (RGBA32F): radiance, direct (paths of at most 2
/// segments), albedo, normal + depth, caustics.
const SUM_LAYERS: usize = 5;
const FLOATS_PER_PIXEL: usize = 4 * SUM_LAYERS;
/// The light tracer's per-pixel sums: caustic paths' RGB, then the other light-traced paths' RGB, in fixed point
/// (u64, glsl/lighttrace.comp SPLAT_SCALE).
const SPLATS_PER_PIXEL: usize = 6;
const SPLAT_SCALE: f64 = 1048576.0;
/// Light paths per pass at least (else one per pixel): most end at their first hit, so a small image needs more
/// of them than it has pixels for its caustics to converge with its camera paths.
const MIN_LIGHT_PATHS: u32 = 1 << 16;
/// Paths one submission may trace, camera paths (one per pixel per pass) and light paths summed: keeps every
/// submission short while amortising its overhead on small images.
const SAMPLES_PER_SUBMIT: u64 = 1 << 19;

/// The path tracer's shaders and the light tracer's: what a cached reference was made by (src/bench.rs).
pub const SHADERS: [&str; 2] = ["pathtrace.comp", "lighttrace.comp"];

/// Light paths a dispatch traces in rows of this many (glsl/lighttrace.comp): a dispatch's x is limited (to 65535
/// workgroups on some devices), and as many paths as pixels exceed it from 4.2 M pixels.
const LIGHT_PATHS_PER_ROW: u32 = 1 << 16;

/// The invocations (x, y) of a dispatch of `paths` light paths in rows.
fn light_path_rows(paths: u32) -> [u32; 3] {
    [
        paths.min(LIGHT_PATHS_PER_ROW),
        paths.div_ceil(LIGHT_PATHS_PER_ROW),
        1,
    ]
}

pub struct PathTracer {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    light_pipeline: ComputePipeline,
    integrator: Integrator,
    /// An image, not a buffer: a storage buffer binding is limited (128 MiB on lavapipe, 80 bytes a pixel of a
    /// 1920x1080 frame are 166 MB), an image only by its sides.
    sums: Image,
    splats: Buffer,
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
        let pixels = width as u64 * height as u64;
        let bytes = pixels * FLOATS_PER_PIXEL as u64 * 4;
        let splat_bytes = pixels * SPLATS_PER_PIXEL as u64 * 8;
        let light_bindings = SceneGpu::bindings(&[7, 8]);
        let mut bindings = SceneGpu::bindings(&[8]);
        bindings.push(Binding::storage_image(7));
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::TRANSFER_DST;
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                SHADERS[0],
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &[],
            )?,
            light_pipeline: ComputePipeline::new(
                ctx,
                SHADERS[1],
                &light_bindings,
                std::mem::size_of::<Push>() as u32,
                &[],
            )?,
            integrator: Integrator::Path,
            sums: Image::new(
                ctx,
                ImageDesc {
                    name: "path tracer sums".into(),
                    format: vk::Format::R32G32B32A32_SFLOAT,
                    width,
                    height,
                    layers: SUM_LAYERS as u32,
                    usage: vk::ImageUsageFlags::STORAGE
                        | vk::ImageUsageFlags::TRANSFER_SRC
                        | vk::ImageUsageFlags::TRANSFER_DST,
                },
            )?,
            splats: Buffer::new(
                ctx,
                "light tracer splats",
                splat_bytes,
                usage,
                MemoryLocation::GpuOnly,
            )?,
            readback: Buffer::new(
                ctx,
                "path tracer readback",
                bytes + splat_bytes + 8,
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

    /// Bytes of the sums read back (every layer's pixels).
    fn sums_bytes(&self) -> u64 {
        self.width as u64 * self.height as u64 * FLOATS_PER_PIXEL as u64 * 4
    }

    /// Traces with `integrator` (default: [`Integrator::Path`]; [`Integrator::for_scene`] picks the right one).
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// Light paths per pass of the hybrid integrator.
    fn light_paths(&self) -> u32 {
        (self.width * self.height).max(MIN_LIGHT_PATHS)
    }

    /// Passes (samples per pixel) of one submission at this image size.
    fn samples_per_submit(&self, light_tracing: bool) -> u32 {
        let light_paths = if light_tracing { self.light_paths() } else { 0 };
        let paths = self.width as u64 * self.height as u64 + light_paths as u64;
        (SAMPLES_PER_SUBMIT / paths).clamp(1, 64) as u32
    }

    /// Renders `settings.spp` samples per pixel (with the hybrid integrator, each pass also traces max(pixels, 2^16)
    /// light paths); `progress(done)` is called after every submission.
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
                .storage_image(7, self.sums.view)
                .storage_buffer(8, &self.ray_count),
        );
        let light_writes = scene.bind(
            DescriptorWrites::new()
                .storage_buffer(7, &self.splats)
                .storage_buffer(8, &self.ray_count),
        );
        let light_tracing = self.integrator == Integrator::Hybrid && scene.light_count > 0;
        if light_tracing {
            ctx.ensure_bindable(
                &format!(
                    "the light tracer's sums of a {}x{} reference",
                    self.width, self.height
                ),
                self.splats.size,
            )?;
        }
        let (w, h) = (self.width, self.height);
        let mut push = Push {
            eye_epsilon: camera
                .eye
                .extend(1e-5 * scene.bounds.radius().max(1e-3))
                .into(),
            forward_tan: camera.forward.extend((camera.yfov * 0.5).tan()).into(),
            up_aspect: camera.up.extend(w as f32 / h as f32).into(),
            size_sample: [w, h, 0, self.light_paths()],
            counts: [
                scene.light_count,
                scene.emitter_count,
                settings.max_depth,
                settings.seed,
            ],
            bounds: scene
                .bounds
                .center()
                .extend(scene.bounds.radius().max(1e-3))
                .into(),
            emitter_total: scene.emitter_total,
            _pad: [0.0; 3],
        };
        let per_submit = self.samples_per_submit(light_tracing);
        let mut gpu_ms = Some(0.0);
        let mut done = 0;
        while done < settings.spp {
            let count = per_submit.min(settings.spp - done);
            let (sums, splats, rays, timer) =
                (&self.sums, &self.splats, &self.ray_count, &mut self.timer);
            let (pipeline, light_pipeline) = (&self.pipeline, &self.light_pipeline);
            ctx.submit_and_wait("path tracing", |cmd| {
                timer.begin(cmd, "pathtrace");
                // Zeroed before the first pass, ordered after the last dispatch that added to it otherwise.
                let ready = |buffer: &Buffer, first: bool| {
                    if first {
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
                };
                for sample in done..done + count {
                    for buffer in [splats, rays] {
                        ready(buffer, sample == 0);
                    }
                    if sample == 0 {
                        sums.record_zero(cmd, Access::ComputeReadWrite);
                    } else {
                        let next = Access::ComputeReadWrite;
                        image_barrier(&ctx, cmd, sums, next, next);
                    }
                    push.size_sample[2] = sample;
                    pipeline.dispatch(
                        cmd,
                        &writes,
                        bytemuck::bytes_of(&push),
                        [w, h, 1],
                        [8, 8, 1],
                    );
                    if light_tracing {
                        ready(rays, false);
                        light_pipeline.dispatch(
                            cmd,
                            &light_writes,
                            bytemuck::bytes_of(&push),
                            light_path_rows(push.size_sample[3]),
                            [64, 1, 1],
                        );
                    }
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
            let sums = &self.sums;
            image_barrier(
                &ctx,
                cmd,
                sums,
                Access::ComputeReadWrite,
                Access::TransferSrc,
            );
            for buffer in [&self.splats, &self.ray_count] {
                buffer_barrier(
                    &ctx,
                    cmd,
                    buffer,
                    Access::ComputeReadWrite,
                    Access::TransferSrc,
                );
            }
            let splat_region = [vk::BufferCopy::default()
                .dst_offset(self.sums_bytes())
                .size(self.splats.size)];
            let counted = self.sums_bytes() + self.splats.size;
            let count_region = [vk::BufferCopy::default().dst_offset(counted).size(8)];
            // Layer after layer: each sum's pixels in rows.
            sums.record_copy_to_buffer(cmd, 0..SUM_LAYERS as u32, &self.readback, 0);
            unsafe {
                ctx.device
                    .cmd_copy_buffer(cmd, self.splats.raw, self.readback.raw, &splat_region);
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
        let counted = (self.sums_bytes() + self.splats.size) as usize;
        let rays = u64::from_le_bytes(bytes[counted..counted + 8].try_into()?);
        Ok(Reference {
            image: self.read(settings.spp)?,
            gpu_ms,
            rays,
        })
    }

    /// Per-pixel means of the sums: radiance, direct, indirect (= radiance - direct - caustics), caustics (paths
    /// E D S+ L: a non-delta event where the camera ray lands, delta events from there to the emitter, whichever
    /// side traced them), albedo, normal, depth.
    fn read(&self, spp: u32) -> Result<OutImage> {
        let pixels = self.width as usize * self.height as usize;
        let bytes = self.readback.mapped()?;
        let sums: &[[f32; 4]] = bytemuck::cast_slice(&bytes[..pixels * FLOATS_PER_PIXEL * 4]);
        let splat_bytes = &bytes[pixels * FLOATS_PER_PIXEL * 4..][..pixels * SPLATS_PER_PIXEL * 8];
        let splats: &[u64] = bytemuck::cast_slice(splat_bytes);
        let splat_scale = 1.0 / (SPLAT_SCALE * self.light_paths() as f64);
        let scale = 1.0 / spp as f32;
        // Per pixel: the path tracer's sums, then the light tracer's caustic and other RGB.
        let per_pixel: Vec<[f32; FLOATS_PER_PIXEL + SPLATS_PER_PIXEL]> = splats
            .chunks_exact(SPLATS_PER_PIXEL)
            .enumerate()
            .map(|(p, l)| {
                let mut v = [0.0; FLOATS_PER_PIXEL + SPLATS_PER_PIXEL];
                for (k, sum) in v[..FLOATS_PER_PIXEL].chunks_exact_mut(4).enumerate() {
                    sum.copy_from_slice(&sums[k * pixels + p]);
                }
                for (o, &x) in v[FLOATS_PER_PIXEL..].iter_mut().zip(l) {
                    *o = (x as f64 * splat_scale) as f32;
                }
                v
            })
            .collect();
        let layer = |name: &str, channels: &[&str], value: &dyn Fn(&[f32]) -> Vec<f32>| Layer {
            name: name.into(),
            channels: channels.iter().map(|c| c.to_string()).collect(),
            data: per_pixel
                .iter()
                .flat_map(|p| value(p).into_iter().map(|v| v * scale))
                .collect(),
        };
        let radiance = |p: &[f32], i: usize| p[i] + p[20 + i] + p[23 + i];
        let caustics = |p: &[f32], i: usize| p[16 + i] + p[20 + i];
        let rgb = ["R", "G", "B"];
        Ok(OutImage {
            width: self.width,
            height: self.height,
            layers: vec![
                layer("", &rgb, &|p| (0..3).map(|i| radiance(p, i)).collect()),
                layer("direct", &rgb, &|p| p[4..7].to_vec()),
                layer("indirect", &rgb, &|p| {
                    (0..3)
                        .map(|i| (radiance(p, i) - p[4 + i] - caustics(p, i)).max(0.0))
                        .collect()
                }),
                layer("caustics", &rgb, &|p| {
                    (0..3).map(|i| caustics(p, i)).collect()
                }),
                layer("albedo", &rgb, &|p| p[8..11].to_vec()),
                layer("normal", &["X", "Y", "Z"], &|p| p[12..15].to_vec()),
                layer("depth", &["Z"], &|p| vec![p[15]]),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_paths_are_dispatched_in_rows_that_cover_them() {
        assert_eq!(light_path_rows(100), [100, 1, 1]);
        assert_eq!(
            light_path_rows(LIGHT_PATHS_PER_ROW),
            [LIGHT_PATHS_PER_ROW, 1, 1]
        );
        // A 3840x2160 reference: as many paths as pixels.
        let paths = 3840 * 2160;
        let [x, y, _] = light_path_rows(paths);
        assert!(x * y >= paths && x * (y - 1) < paths);
        // Workgroups of 64 across a row: within the 65535 every device allows.
        assert!(x.div_ceil(64) <= 65535 && y <= 65535);
    }
}
