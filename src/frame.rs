//! One frame: the passes in order, with every hand-over between them stated as a barrier, timed per pass.
//!
//! shadow maps (raster) -> impostors (raster) -> photons (compute) -> LGV inject, geometry, propagate (compute)
//! -> gbuffer (raster) -> direct (compute) -> composite (compute) -> readback (transfer); with the splatting
//! baseline instead of the LGV: ... gbuffer (raster) -> impostors, photons -> splat (raster) -> direct ... .
//! With the LGV, scenes that can have caustics get the SSLGV after the G-buffer (sslgv inject, gather); scenes
//! with mirrors or glass get the specular pass (camera rays through the impostors) before direct. The lights' shadow maps
//! and the photon tracers' impostors (the lights' cubes again, and the scene probes') are separate sets, each at
//! its own resolution. Without global illumination ([`FrameSettings::gi`] `None`) the impostors, photon and LGV
//! passes are left out and the image is direct light only.

use crate::output::Image as OutImage;
use crate::passes::composite::{Composite, Shading};
use crate::passes::lgv::{flux_bound, Lgv, LgvSettings};
use crate::passes::photons::{PhotonSettings, PhotonTracer};
use crate::passes::specular::Specular;
use crate::passes::splat::{default_radius, Splat};
use crate::passes::sslgv::{has_caustics, Sslgv, SslgvSettings};
use crate::passes::{direct::Direct, gbuffer::GBuffer, impostors::Impostors};
use crate::scene::gpu::SceneGpu;
use crate::scene::{probes::scene_probes, Camera, Scene};
use crate::vk::{buffer_barrier, image_barrier, vk, Access, Context, GpuTimer, PassTiming};
use anyhow::{bail, Result};
use glam::Vec3;
use std::sync::Arc;

/// Where the scene probes (the impostor cubes besides the lights') go.
#[derive(Clone, Debug)]
pub struct ProbePlan {
    pub given: Vec<Vec3>,
    /// Place up to this many more automatically, until `coverage`.
    pub extra: usize,
    /// Share of the surface area seen from some probe at which placement stops.
    pub coverage: f64,
}

impl Default for ProbePlan {
    fn default() -> Self {
        Self {
            given: Vec::new(),
            extra: 8,
            coverage: 0.99,
        }
    }
}

/// How photons become indirect light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Gather {
    /// The light gathering volume (3D SH grid, propagated).
    Lgv,
    /// The baseline: every arrival splatted in screen space with a kernel.
    Splat,
}

/// Global illumination: photons traced through the impostors, gathered by `gather`.
#[derive(Clone, Debug)]
pub struct GiSettings {
    pub photons: PhotonSettings,
    pub gather: Gather,
    pub lgv: LgvSettings,
    /// Kernel radius of `splat` (m); `None`: [`default_radius`].
    pub splat_radius: Option<f32>,
    /// Caustics with the LGV.
    pub sslgv: SslgvSettings,
    /// Whether the SSLGV and specular passes run; `None`: where some material has a delta lobe
    /// ([`has_caustics`]).
    pub caustic_passes: Option<bool>,
    pub probes: ProbePlan,
    /// Texels per side of each impostor cube face.
    pub impostor_resolution: u32,
}

impl GiSettings {
    /// Whether `scene` gets the SSLGV and specular passes: as [`GiSettings::caustic_passes`] says, else where
    /// some material has a delta lobe.
    pub fn runs_caustic_passes(&self, scene: &Scene) -> bool {
        self.caustic_passes.unwrap_or_else(|| has_caustics(scene))
    }
}

impl Default for GiSettings {
    fn default() -> Self {
        Self {
            photons: PhotonSettings::default(),
            gather: Gather::Lgv,
            lgv: LgvSettings::default(),
            splat_radius: None,
            sslgv: SslgvSettings::default(),
            caustic_passes: None,
            probes: ProbePlan::default(),
            impostor_resolution: 128,
        }
    }
}

/// Settings of a frame that decide GPU resources.
#[derive(Clone, Debug)]
pub struct FrameSettings {
    pub width: u32,
    pub height: u32,
    /// Texels per side of each light's shadow cube-map face (directional maps get twice as many).
    pub shadow_resolution: u32,
    /// `None`: direct light only.
    pub gi: Option<GiSettings>,
}

impl Default for FrameSettings {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            shadow_resolution: 512,
            gi: Some(GiSettings::default()),
        }
    }
}

pub struct FrameResult {
    pub image: OutImage,
    pub timings: Vec<PassTiming>,
}

/// Bytes of GPU memory a frame needs: per pixel the G-buffer (4 x RGBA32F + depth), direct radiance, the packed
/// AOVs and their readback copy; the distance maps with their surfaces; the scene's buffers and textures.
pub fn frame_bytes(scene: &Scene, settings: &FrameSettings) -> u64 {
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
    let gi_bytes = settings.gi.as_ref().map_or(0, |gi| {
        let records = gi.photons.photons as u64 * gi.photons.max_bounces as u64 * 64;
        // Fixed-point injection (8 bytes), two steps and the sum (4 each) per SH coefficient.
        let cells = (gi.lgv.resolution as u64 + 2).pow(3);
        records + cells * 12 * (8 + 3 * 4)
    });
    pixels * BYTES_PER_PIXEL + maps + scene_bytes + gi_bytes
}

/// The gatherer of a frame with global illumination.
enum Gatherer {
    Lgv(Box<Lgv>),
    Splat(Box<Splat>),
}

/// The impostors, the photon tracer and the gatherer of a frame with global illumination.
struct Gi {
    impostors: Impostors,
    photons: PhotonTracer,
    gatherer: Gatherer,
    /// With the LGV, when the scene can have caustics ([`GiSettings::caustic_passes`]).
    caustics: Option<Sslgv>,
    /// When the scene has mirrors or glass (the same test).
    specular: Option<Specular>,
}

/// Everything needed to render a scene repeatedly: uploaded scene data, passes and their resources.
pub struct Renderer {
    ctx: Arc<Context>,
    scene: SceneGpu,
    shadows: Impostors,
    gi: Option<Gi>,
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
        let gi = match &settings.gi {
            Some(gi) => {
                let p = &gi.probes;
                let probes = scene_probes(ctx, &gpu, scene, &p.given, p.extra, p.coverage)?.probes;
                let impostors = Impostors::new(ctx, &gpu, &probes, gi.impostor_resolution)?;
                let caustic_passes = gi.runs_caustic_passes(scene);
                let gatherer = match gi.gather {
                    Gather::Lgv => {
                        let bound = flux_bound(scene, gi.photons.max_bounces);
                        Gatherer::Lgv(Box::new(Lgv::new(
                            ctx,
                            &scene.bounds,
                            &gi.lgv,
                            bound,
                            &impostors,
                        )?))
                    }
                    Gather::Splat => {
                        let radius = gi
                            .splat_radius
                            .unwrap_or_else(|| default_radius(scene, gi.photons.photons));
                        Gatherer::Splat(Box::new(Splat::new(
                            ctx,
                            settings.width,
                            settings.height,
                            radius,
                        )?))
                    }
                };
                let caustics = match gi.gather {
                    Gather::Lgv if caustic_passes => Some(Sslgv::new(
                        ctx,
                        scene,
                        settings.width,
                        settings.height,
                        &gi.sslgv,
                        flux_bound(scene, gi.photons.max_bounces),
                    )?),
                    _ => None,
                };
                let specular = caustic_passes
                    .then(|| {
                        Specular::new(ctx, settings.width, settings.height, &gi.photons.tracing)
                    })
                    .transpose()?;
                Some(Gi {
                    photons: PhotonTracer::new(ctx, &gpu, scene, &gi.photons)?,
                    gatherer,
                    caustics,
                    specular,
                    impostors,
                })
            }
            None => None,
        };
        Ok(Self {
            shadows: Impostors::new(ctx, &gpu, &[], settings.shadow_resolution)?
                .with_timer_scope("shadow maps"),
            gi,
            gbuffer: GBuffer::new(ctx, settings.width, settings.height)?,
            direct: Direct::new(ctx, settings.width, settings.height)?,
            composite: Composite::new(ctx, settings.width, settings.height)?,
            timer: GpuTimer::new(ctx, 16)?,
            scene: gpu,
            ctx: ctx.clone(),
        })
    }

    /// Renders one frame from `camera` and reads back its radiance and AOVs.
    pub fn render(&mut self, camera: &Camera) -> Result<FrameResult> {
        let ctx = self.ctx.clone();
        let Self {
            scene,
            shadows,
            gi,
            gbuffer,
            direct,
            composite,
            timer,
            ..
        } = self;
        ctx.submit_and_wait("frame", |cmd| {
            shadows.record(cmd, timer, scene);
            shadows.make_sampled(cmd);
            let mut sources = Shading {
                eye: camera.eye,
                ..Shading::default()
            };
            if let Some(Gi {
                impostors,
                photons,
                gatherer: Gatherer::Lgv(lgv),
                ..
            }) = gi.as_ref()
            {
                trace(
                    &ctx,
                    cmd,
                    timer,
                    scene,
                    impostors,
                    photons,
                    Access::ComputeRead,
                );
                lgv.record(cmd, timer, scene, impostors, photons);
                buffer_barrier(
                    &ctx,
                    cmd,
                    &lgv.accumulated,
                    Access::ComputeWrite,
                    Access::ComputeRead,
                );
                sources.lgv = Some(lgv);
            }
            gbuffer.record(cmd, timer, scene, camera);
            // The splatting baseline reads positions and normals in its fragment shader first.
            let [position, normal, base_metallic, emission_material] = gbuffer.targets();
            let mut after_gbuffer = Access::ColorAttachmentWrite;
            if let Some(Gi {
                impostors,
                photons,
                gatherer: Gatherer::Splat(splat),
                ..
            }) = gi.as_ref()
            {
                trace(&ctx, cmd, timer, scene, impostors, photons, Access::AnyRead);
                for target in [position, normal] {
                    image_barrier(&ctx, cmd, target, after_gbuffer, Access::FragmentRead);
                }
                after_gbuffer = Access::FragmentRead;
                splat.record(cmd, timer, gbuffer, photons, camera);
                for target in [&splat.indirect, &splat.caustic] {
                    image_barrier(
                        &ctx,
                        cmd,
                        target,
                        Access::ColorAttachmentWrite,
                        Access::ComputeRead,
                    );
                }
                sources.indirect_irradiance = Some(&splat.indirect);
                sources.caustic_irradiance = Some(&splat.caustic);
            }
            for target in [position, normal] {
                image_barrier(&ctx, cmd, target, after_gbuffer, Access::ComputeRead);
            }
            for target in [base_metallic, emission_material] {
                image_barrier(
                    &ctx,
                    cmd,
                    target,
                    Access::ColorAttachmentWrite,
                    Access::ComputeRead,
                );
            }
            if let Some(Gi {
                photons,
                caustics: Some(sslgv),
                ..
            }) = gi.as_ref()
            {
                sslgv.record(cmd, timer, gbuffer, photons, camera);
                image_barrier(
                    &ctx,
                    cmd,
                    &sslgv.irradiance,
                    Access::ComputeWrite,
                    Access::ComputeRead,
                );
                sources.caustic_irradiance = Some(&sslgv.irradiance);
            }
            if let Some(Gi {
                impostors,
                gatherer,
                specular: Some(specular),
                ..
            }) = gi.as_ref()
            {
                let lgv = match gatherer {
                    Gatherer::Lgv(lgv) => Some(lgv.as_ref()),
                    Gatherer::Splat(_) => None,
                };
                specular.record(
                    cmd, timer, scene, gbuffer, impostors, shadows, lgv, camera.eye,
                );
                image_barrier(
                    &ctx,
                    cmd,
                    &specular.radiance,
                    Access::ComputeWrite,
                    Access::ComputeRead,
                );
                sources.specular_radiance = Some(&specular.radiance);
            }
            direct.record(cmd, timer, scene, gbuffer, shadows, camera.eye);
            image_barrier(
                &ctx,
                cmd,
                &direct.radiance,
                Access::ComputeWrite,
                Access::ComputeRead,
            );
            composite.record(cmd, timer, scene, gbuffer, &direct.radiance, sources);
            Ok(())
        })?;
        Ok(FrameResult {
            image: composite.read()?,
            timings: timer.results()?,
        })
    }
}

/// Renders the impostors and traces the photons; leaves the records ready for `next`.
fn trace(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    timer: &mut GpuTimer,
    scene: &SceneGpu,
    impostors: &Impostors,
    photons: &PhotonTracer,
    next: Access,
) {
    impostors.record(cmd, timer, scene);
    impostors.make_sampled(cmd);
    photons.record(cmd, timer, scene, impostors);
    buffer_barrier(ctx, cmd, photons.records(), Access::ComputeWrite, next);
}
