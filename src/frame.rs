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
        Self { width: 512, height: 512, shadow_resolution: 512 }
    }
}

pub struct FrameResult {
    pub image: OutImage,
    pub timings: Vec<PassTiming>,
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
        for (what, v) in [("width", settings.width), ("height", settings.height), ("shadow resolution", settings.shadow_resolution * 2)] {
            if v == 0 || v > limit {
                bail!("{what} {v} is outside what the device supports (1..={limit})");
            }
        }
        let gpu = SceneGpu::upload(ctx, scene)?;
        Ok(Self {
            impostors: Impostors::new(ctx, &gpu, settings.shadow_resolution)?,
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
        let Self { scene, impostors, gbuffer, direct, composite, timer, .. } = self;
        ctx.submit_and_wait("frame", |cmd| {
            impostors.record(cmd, timer, scene);
            gbuffer.record(cmd, timer, scene, camera);
            for maps in [&impostors.cubes, &impostors.orthos] {
                image_barrier(&ctx, cmd, maps, Access::ColorAttachmentWrite, Access::ComputeSampled);
            }
            for target in gbuffer.targets() {
                image_barrier(&ctx, cmd, target, Access::ColorAttachmentWrite, Access::ComputeRead);
            }
            direct.record(cmd, timer, scene, gbuffer, impostors, camera.eye);
            image_barrier(&ctx, cmd, &direct.radiance, Access::ComputeWrite, Access::ComputeRead);
            composite.record(cmd, timer, gbuffer, &direct.radiance);
            Ok(())
        })?;
        Ok(FrameResult { image: composite.read()?, timings: timer.results()? })
    }
}
