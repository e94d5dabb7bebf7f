//! One frame: the passes in order, with every hand-over between them stated as a barrier, timed per pass.
//!
//! impostors (raster) -> gbuffer (raster) -> direct (compute) -> composite (compute) -> readback (transfer)

use crate::output::Image as OutImage;
use crate::passes::{composite::Composite, direct::Direct, gbuffer::GBuffer, impostors::Impostors};
use crate::scene::gpu::SceneGpu;
use crate::scene::{Camera, Scene};
use crate::vk::{image_barrier, Access, Context, GpuTimer, PassTiming};
use anyhow::{bail, Result};
use std::sync::Arc;

/// Settings of a frame that decide GPU resources.
#[derive(Clone, Debug)]
pub struct FrameSettings {
    pub width: u32,
    pub height: u32,
    /// Texels per side of each distance cube-map face (directional maps get twice as many).
    pub shadow_resolution: u32,
}

impl Default for FrameSettings {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            shadow_resolution: 512,
        }
    }
}

pub struct FrameResult {
    pub image: OutImage,
    pub timings: Vec<PassTiming>,
}

/// Bytes of GPU memory a frame needs: per pixel the G-buffer (4 x RGBA32F + depth), direct radiance, the packed
/// AOVs and their readback copy; the distance maps with their surfaces; the scene's buffers and textures.
fn frame_bytes(scene: &Scene, settings: &FrameSettings) -> u64 {
    const BYTES_PER_PIXEL: u64 = 4 * 16 + 4 + 16 + 64 + 64;
    let pixels = settings.width as u64 * settings.height as u64;
    let cube_texels = (settings.shadow_resolution as u64).pow(2);
    let (orthos, cubes) = scene
        .lights
        .iter()
        .partition::<Vec<_>, _>(|l| l.kind == crate::scene::LightKind::Directional);
    // Distance (4 bytes) and surface (16) per map texel, and one depth buffer (4) per map kind.
    let maps = 20
        * (6 * cube_texels * cubes.len().max(1) as u64
            + 4 * cube_texels * orthos.len().max(1) as u64)
        + 4 * (cube_texels + 4 * cube_texels);
    let scene_bytes = (scene.vertices.len() * std::mem::size_of::<crate::scene::Vertex>()
        + scene.indices.len() * 4) as u64
        + scene
            .textures
            .iter()
            .map(|t| t.rgba8.len() as u64)
            .sum::<u64>();
    pixels * BYTES_PER_PIXEL + maps + scene_bytes
}

/// Everything needed to render a scene repeatedly: uploaded scene data, passes and their resources.
pub struct Renderer {
    ctx: Arc<Context>,
    scene: SceneGpu,
    impostors: Impostors,
    gbuffer: GBuffer,
    direct: Direct,
    composite: Composite,
    timer: GpuTimer,
}

impl Renderer {
    pub fn new(ctx: &Arc<Context>, scene: &Scene, settings: &FrameSettings) -> Result<Self> {
        let limit = ctx.limits.max_image_dimension2_d;
        for (what, v) in [
            ("width", settings.width),
            ("height", settings.height),
            ("shadow resolution", settings.shadow_resolution * 2),
        ] {
            if v == 0 || v > limit {
                bail!("{what} {v} is outside what the device supports (1..={limit})");
            }
        }
        let needed = frame_bytes(scene, settings);
        let available = ctx.device_local_bytes();
        if needed > available {
            bail!(
                "{}x{} with {} shadow texels needs about {:.1} GiB of GPU memory; '{}' has {:.1} GiB",
                settings.width,
                settings.height,
                settings.shadow_resolution,
                needed as f64 / (1u64 << 30) as f64,
                ctx.info.name,
                available as f64 / (1u64 << 30) as f64
            );
        }
        let gpu = SceneGpu::upload(ctx, scene)?;
        Ok(Self {
            impostors: Impostors::new(ctx, &gpu, &[], settings.shadow_resolution)?,
            gbuffer: GBuffer::new(ctx, settings.width, settings.height)?,
            direct: Direct::new(ctx, settings.width, settings.height)?,
            composite: Composite::new(ctx, settings.width, settings.height)?,
            timer: GpuTimer::new(ctx, 8)?,
            scene: gpu,
            ctx: ctx.clone(),
        })
    }

    /// Renders one frame from `camera` and reads back its radiance and AOVs.
    pub fn render(&mut self, camera: &Camera) -> Result<FrameResult> {
        let ctx = self.ctx.clone();
        let Self {
            scene,
            impostors,
            gbuffer,
            direct,
            composite,
            timer,
            ..
        } = self;
        ctx.submit_and_wait("frame", |cmd| {
            impostors.record(cmd, timer, scene);
            gbuffer.record(cmd, timer, scene, camera);
            impostors.make_sampled(cmd);
            for target in gbuffer.targets() {
                image_barrier(
                    &ctx,
                    cmd,
                    target,
                    Access::ColorAttachmentWrite,
                    Access::ComputeRead,
                );
            }
            direct.record(cmd, timer, scene, gbuffer, impostors, camera.eye);
            image_barrier(
                &ctx,
                cmd,
                &direct.radiance,
                Access::ComputeWrite,
                Access::ComputeRead,
            );
            composite.record(cmd, timer, gbuffer, &direct.radiance);
            Ok(())
        })?;
        Ok(FrameResult {
            image: composite.read()?,
            timings: timer.results()?,
        })
    }
}
