//! One frame: the passes in order, with every hand-over between them stated as a barrier, timed per pass.
//!
//! shadow maps (raster) -> gbuffer (raster) -> impostors (raster) -> per photon batch: photons (compute), then
//! LGV inject (compute) or splat (raster) -> LGV geometry, propagate (compute) -> direct (compute) -> composite
//! (compute) -> readback (transfer). Batches (as many photons as one storage buffer's records hold) let any
//! photon count through: each batch is gathered before the next overwrites its records, and the gatherers add
//! up (the fixed-point injections exactly, so the image does not depend on the batch size). With the LGV, scenes
//! that can have caustics get the SSLGV (inject per batch, gather after the last); scenes
//! with mirrors or glass get the specular pass (camera rays through the impostors) before direct. The lights' shadow maps
//! and the photon tracers' impostors (the lights' cubes again, and the scene probes') are separate sets, each at
//! its own resolution. Without global illumination ([`FrameSettings::gi`] `None`) the impostors, photon and LGV
//! passes are left out and the image is direct light only.

use crate::output::Image as OutImage;
use crate::passes::composite::{Composite, Shading};
use crate::passes::lgv::{flux_bound, Lgv, LgvGrid, LgvLookup, LgvSettings};
use crate::passes::lgv_density::{cell_areas, DensityLgv, Orientation};
use crate::passes::photons::{PhotonSettings, PhotonTracer};
use crate::passes::specular::Specular;
use crate::passes::splat::{default_radius, Splat};
use crate::passes::sslgv::{Sslgv, SslgvSettings};
use crate::passes::SubPixelSample;
use crate::passes::{
    direct::Direct, gbuffer::GBuffer, impostor_pyramid::ImpostorPyramid, impostors::Impostors,
};
use crate::scene::analysis::{has_caustics, lgv_grid, refractor_cubes, Analysis};
use crate::scene::gpu::{Geometry, SceneGpu};
use crate::scene::light_power::ScenePower;
use crate::scene::probes::scene_probes;
use crate::scene::{Camera, Scene, Vertex};
use crate::stopwatch::{HostPhase, Stopwatch};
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
    /// The light gathering volume read as a density estimate: arrivals' flux over the surface area of each
    /// cell, by surface orientation (src/passes/lgv_density.rs).
    Lgv,
    /// The same density estimate with the L1 SH of the arrivals' incident directions (the poster's literal
    /// reading).
    LgvSh,
    /// Kaplanyan's light propagation volume: every hit a VPL, propagated across the grid (src/passes/lgv.rs).
    Lpv,
    /// The baseline: every arrival splatted in screen space with a kernel.
    Splat,
}

impl Gather {
    /// The command-line name (`lgv`, `lgv-sh`, `lpv`, `splat`).
    pub fn name(self) -> &'static str {
        match self {
            Gather::Lgv => "lgv",
            Gather::LgvSh => "lgv-sh",
            Gather::Lpv => "lpv",
            Gather::Splat => "splat",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        <Self as clap::ValueEnum>::value_variants()
            .iter()
            .copied()
            .find(|g| g.name() == name)
    }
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

/// How the direct light finds what shadows a punctual light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShadowTest {
    /// A BVH ray per light, pixel and sample: exact hard shadows, as the references have them.
    Rays,
    /// The light's distance map (a cube, or an orthographic map for a sun) with 2x2 percentage-closer filtering.
    Maps,
}

/// Settings of a frame that decide GPU resources.
#[derive(Clone, Debug)]
pub struct FrameSettings {
    pub width: u32,
    pub height: u32,
    /// Texels per side of each light's shadow cube-map face (directional maps get twice as many), with
    /// [`ShadowTest::Maps`].
    pub shadow_resolution: u32,
    pub shadows: ShadowTest,
    /// `None`: direct light only.
    pub gi: Option<GiSettings>,
    /// Sub-pixel samples of the screen passes (a square: [`sub_pixel_offsets`]), box-filtered as the references
    /// are; photons and grids are made once and shared by all. 1 here (each pixel shaded at its centre); the
    /// presets choose more ([`crate::scene::analysis::Quality`]).
    pub samples_per_pixel: u32,
    /// Batches of shadow rays (to the emitters, and the environment) that a pixel's first sample traces where its
    /// first batch finds the light partly blocked (glsl/common/direct_light.glsl): a penumbra's noise falls as one
    /// over its square root, with no more sub-pixel samples. 1 here; the presets take as many as their samples per
    /// pixel, so that a penumbra gets as many rays as if every sample traced its own.
    pub penumbra_batches: u32,
    /// Geometric specular antialiasing: GGX lobes widened by the normal's variation within each sample's
    /// footprint (glsl/gbuffer.frag).
    pub specular_aa: bool,
}

impl Default for FrameSettings {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            shadow_resolution: 512,
            shadows: ShadowTest::Rays,
            gi: Some(GiSettings::default()),
            samples_per_pixel: 1,
            penumbra_batches: 1,
            specular_aa: true,
        }
    }
}

impl FrameSettings {
    /// Texels per side of the lights' shadow maps: none to speak of with shadow rays (the maps are still bound,
    /// never read).
    pub fn shadow_map_resolution(&self) -> u32 {
        match self.shadows {
            ShadowTest::Maps => self.shadow_resolution,
            ShadowTest::Rays => 16,
        }
    }
}

/// Most sub-pixel samples a frame takes (16 x 16).
pub const MAX_SAMPLES_PER_PIXEL: u32 = 256;

/// Where in the pixel each of `samples` sub-pixel samples falls, as offsets from its centre in pixels: the
/// [`multi_jittered`] pattern with its sample nearest the centre moved to the centre and put first. The first
/// sample alone stands for every pixel the composite does not refine: at the centre it is a smooth pixel's
/// box-filtered value, where any other place would shift the image by the same fraction of a pixel everywhere.
/// For the refined pixels, which average all the samples, the move shifts the pattern's mean by 1 / `samples` of
/// it (0.044 of a pixel at 4 samples). An error unless `samples` is a square from 1 to [`MAX_SAMPLES_PER_PIXEL`].
pub fn sub_pixel_offsets(samples: u32) -> Result<Vec<glam::Vec2>> {
    let mut pattern = multi_jittered(samples)?;
    let nearest = (0..pattern.len())
        .min_by(|&a, &b| pattern[a].length().total_cmp(&pattern[b].length()))
        .unwrap_or(0);
    pattern.swap(0, nearest);
    pattern[0] = glam::Vec2::ZERO;
    Ok(pattern)
}

/// Multi-jittered sampling of a pixel (Chiu, Shirley and Wang 1994, shuffled as Kensler 2013 does), as offsets
/// from its centre: k^2 samples, one in each cell of a k x k grid over the pixel, and at the same time each at its
/// own one of k^2 evenly spaced columns and rows, so an edge's coverage is measured to 1 / k^2 of a pixel whatever
/// its direction. The same pattern every frame (a fixed shuffle), so still images stay bit-identical.
fn multi_jittered(samples: u32) -> Result<Vec<glam::Vec2>> {
    let k = (samples as f64).sqrt().round() as usize;
    if samples == 0 || k * k != samples as usize || samples > MAX_SAMPLES_PER_PIXEL {
        bail!(
            "samples per pixel must be a square from 1 to {MAX_SAMPLES_PER_PIXEL} (1, 4, 9, 16, ...), not {samples}"
        );
    }
    // Cell (i, j) (column i, row j) starts with x in sub-column j of column i and y in sub-row i of row j: the
    // canonical arrangement, every sub-column and sub-row used once.
    let mut x: Vec<Vec<usize>> = (0..k)
        .map(|i| (0..k).map(|j| i * k + j).collect())
        .collect();
    let mut y: Vec<Vec<usize>> = (0..k)
        .map(|j| (0..k).map(|i| j * k + i).collect())
        .collect();
    // Shuffling the x's among the cells of a column (and the y's among those of a row) keeps both properties.
    let mut random = crate::random::SplitMix64(0x5eed_0fa1_15a3);
    for column in x.iter_mut().chain(y.iter_mut()) {
        for a in (1..k).rev() {
            let b = (random.next_u64() % (a as u64 + 1)) as usize;
            column.swap(a, b);
        }
    }
    let n = samples as f32;
    Ok((0..k * k)
        .map(|c| {
            let (i, j) = (c % k, c / k);
            glam::Vec2::new(x[i][j] as f32 + 0.5, y[j][i] as f32 + 0.5) / n - glam::Vec2::splat(0.5)
        })
        .collect())
}

pub struct FrameResult {
    pub image: OutImage,
    pub timings: Vec<PassTiming>,
    /// The frame on the host: recording, submitting and waiting for the GPU ("frame"), reading back.
    pub host: Vec<HostPhase>,
}

/// Bytes of distance maps with their surfaces (4 + 16 per texel) and one depth buffer (4 per texel) per map kind,
/// for `cubes` cube maps and `orthos` directional maps (twice the side) of `resolution` texels per side.
fn maps_bytes(resolution: u32, cubes: u64, orthos: u64) -> u64 {
    let texels = (resolution as u64).pow(2);
    20 * (6 * texels * cubes.max(1) + 4 * texels * orthos.max(1)) + 4 * (texels + 4 * texels)
}

/// Bytes of GPU memory a frame needs, checked against the device before anything is allocated: per pixel the
/// G-buffer (4 x RGBA32F + depth), direct radiance, the packed AOVs and their readback copy, and the gatherers'
/// screen targets; the shadow maps and the photon tracers' impostors (at most the placement's probes; with their
/// min pyramid where the tracer reads it); the scene's buffers and textures; one batch of photon records, and
/// the LGV ([`LgvGrid::bytes`]).
/// `binding_bytes`: the device's storage buffer range, which sizes the photon batches.
pub fn frame_bytes(scene: &Scene, settings: &FrameSettings, binding_bytes: u64) -> u64 {
    let grid = grid_gatherer(settings).map(|gi| lgv_grid(scene, gi));
    frame_bytes_on(scene, settings, binding_bytes, grid.and_then(Result::ok))
}

/// The GI settings of a frame whose gatherer is a grid (not splatting), which [`lgv_grid`] sizes.
fn grid_gatherer(settings: &FrameSettings) -> Option<&GiSettings> {
    settings.gi.as_ref().filter(|gi| gi.gather != Gather::Splat)
}

/// [`frame_bytes`] with the LGV on `grid` (the analysis's [`lgv_grid`], found once per renderer: it traces a
/// pilot of the photons).
fn frame_bytes_on(
    scene: &Scene,
    settings: &FrameSettings,
    binding_bytes: u64,
    grid: Option<LgvGrid>,
) -> u64 {
    // G-buffer (4 RGBA32F and depth), direct light, the composite's AOVs and their readback (6 RGBA32F each),
    // the refined pixels' mask and list.
    const BYTES_PER_PIXEL: u64 = 4 * 16 + 4 + 16 + 2 * 96 + 8;
    let pixels = settings.width as u64 * settings.height as u64;
    let orthos = scene
        .lights
        .iter()
        .filter(|l| l.kind == crate::scene::LightKind::Directional)
        .count() as u64;
    let cubes = scene.lights.len() as u64 - orthos;
    let scene_bytes = (scene.vertices.len() * std::mem::size_of::<crate::scene::Vertex>()
        + scene.indices.len() * 4) as u64
        + scene
            .textures
            .iter()
            .map(|t| t.rgba8.len() as u64)
            .sum::<u64>();
    let gi_bytes = settings.gi.as_ref().map_or(0, |gi| {
        let photons = gi.photons.batch_bytes(binding_bytes);
        let probes = refractor_cubes(scene, &gi.photons.tracing).len()
            + gi.probes.given.len()
            + gi.probes.extra;
        let mut impostors = maps_bytes(gi.impostor_resolution, cubes + probes as u64, orthos);
        if gi.photons.tracing.tracer.reads_pyramid() {
            impostors +=
                ImpostorPyramid::bytes(gi.impostor_resolution, 6 * (cubes + probes as u64));
        }
        // The SSLGV's fixed-point flux, steps and irradiance (24 + 2 x 16 + 16; splatting's two targets are less)
        // and the specular pass's radiance.
        let screen = pixels * (72 + 16);
        let lgv = match gi.gather {
            Gather::Lgv | Gather::LgvSh => grid.map_or(0, |g| DensityLgv::bytes(&g)),
            Gather::Lpv => grid.map_or(0, |g| g.bytes()),
            Gather::Splat => 0,
        };
        photons + impostors + screen + lgv
    });
    pixels * BYTES_PER_PIXEL
        + maps_bytes(settings.shadow_map_resolution(), cubes, orthos)
        + scene_bytes
        + gi_bytes
}

/// What moving a [`Renderer`]'s scene takes on the host, from [`Renderer::motion_plan`]: it can run on another
/// thread while the renderer draws the frame before.
#[derive(Clone, Debug)]
pub struct MotionPlan {
    emitter_light_sets: u32,
    texture_layers: Vec<u32>,
    /// The density LGV's grid and bins, whose cell areas follow the surfaces.
    density: Option<(LgvGrid, Orientation)>,
}

/// A posed scene's buffers and cell areas, ready for [`Renderer::apply`].
pub struct MovedScene {
    geometry: Geometry,
    cell_areas: Option<Vec<[f32; 6]>>,
}

impl MotionPlan {
    /// The host's share of moving the renderer to `scene`: the triangles in draw order, their BVH, the lights
    /// and emitters, and the surface area each LGV cell holds.
    pub fn prepare(&self, scene: &Scene) -> MovedScene {
        MovedScene {
            geometry: Geometry::of(scene, self.emitter_light_sets, &self.texture_layers),
            cell_areas: self
                .density
                .map(|(grid, orientation)| cell_areas(scene, &grid, orientation)),
        }
    }
}

/// The gatherer of a frame with global illumination.
enum Gatherer {
    Density(Box<DensityLgv>),
    Propagated(Box<Lgv>),
    Splat(Box<Splat>),
}

impl Gatherer {
    /// The grid the composite and specular passes look indirect light up in.
    fn lookup(&self) -> Option<LgvLookup<'_>> {
        match self {
            Gatherer::Density(lgv) => Some(lgv.lookup()),
            Gatherer::Propagated(lgv) => Some(lgv.lookup()),
            Gatherer::Splat(_) => None,
        }
    }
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
    /// [`sub_pixel_offsets`] of the frame's samples.
    samples: Vec<glam::Vec2>,
    /// [`FrameSettings::penumbra_batches`].
    penumbra_batches: u32,
    shadow_test: ShadowTest,
    /// What [`Renderer::new`] took on the host, by phase: the scene's upload, placing the probes (rays on the
    /// GPU; the largest pipelines are made on threads meanwhile), waiting for the photon and specular pipelines
    /// after it, the other passes (pipelines, buffers, images).
    pub setup: Vec<HostPhase>,
    /// What [`Renderer::new`] had the GPU do: probe placement's rays.
    pub setup_gpu: Vec<PassTiming>,
    /// The most power (W, any channel) a pose may emit: the gatherers' fixed-point sums are scaled for it.
    most_power: f32,
}

impl Renderer {
    pub fn new(ctx: &Arc<Context>, scene: &Scene, settings: &FrameSettings) -> Result<Self> {
        Self::for_sequence(
            ctx,
            scene,
            settings,
            ScenePower::of(scene).total().max_element(),
            None,
        )
    }

    /// [`Renderer::new`] with the scene analysis of `scene` for `settings` ([`crate::scene::analysis::analyse`]),
    /// whose LGV grid is then not found again (it traces a pilot of the photons on the CPU).
    pub fn analysed(
        ctx: &Arc<Context>,
        scene: &Scene,
        settings: &FrameSettings,
        analysis: &Analysis,
    ) -> Result<Self> {
        let power = ScenePower::of(scene).total().max_element();
        Self::for_sequence(ctx, scene, settings, power, Some(analysis))
    }

    /// [`Renderer::new`] for a sequence whose lights and emitters emit at most `most_power` W (any channel) in
    /// any of its poses: the gatherers' fixed-point sums are scaled for it ([`flux_bound`]), and
    /// [`Renderer::apply`] refuses a pose that emits more. `analysis`: as [`Renderer::analysed`]'s, where the
    /// caller has it.
    pub fn for_sequence(
        ctx: &Arc<Context>,
        scene: &Scene,
        settings: &FrameSettings,
        most_power: f32,
        analysis: Option<&Analysis>,
    ) -> Result<Self> {
        let limit = ctx.limits.max_image_dimension2_d;
        for (what, v) in [("width", settings.width), ("height", settings.height)] {
            if v == 0 || v > limit {
                bail!("{what} {v} is outside what the device supports (1..={limit})");
            }
        }
        // Directional lights' maps have twice the cubes' texels a side.
        let shadow = settings.shadow_map_resolution();
        if shadow == 0 || 2 * shadow > limit {
            bail!(
                "shadow resolution {shadow} is outside what the device supports (1..={}: directional maps \
                 take twice as many texels a side)",
                limit / 2
            );
        }
        let samples = sub_pixel_offsets(settings.samples_per_pixel)?;
        let grid = match analysis {
            Some(analysis) => analysis.lgv.filter(|_| grid_gatherer(settings).is_some()),
            None => grid_gatherer(settings)
                .map(|gi| lgv_grid(scene, gi))
                .transpose()?,
        };
        let binding = ctx.limits.max_storage_buffer_range as u64;
        let needed = frame_bytes_on(scene, settings, binding, grid);
        let available = ctx.device_local_bytes();
        if needed > available {
            let maps = match settings.shadows {
                ShadowTest::Maps => format!(
                    " with shadow maps of {}^2 texels",
                    settings.shadow_resolution
                ),
                ShadowTest::Rays => String::new(),
            };
            bail!(
                "{}x{}{maps} needs about {:.1} GiB of GPU memory; '{}' has {:.1} GiB",
                settings.width,
                settings.height,
                needed as f64 / (1u64 << 30) as f64,
                ctx.info.name,
                available as f64 / (1u64 << 30) as f64
            );
        }
        let mut watch = Stopwatch::new();
        // A set of emitter lights for each sample, and for each batch of the penumbrae's shadow rays.
        let light_sets = settings.samples_per_pixel.max(settings.penumbra_batches);
        let gpu = SceneGpu::upload_for_samples(ctx, scene, light_sets)?;
        watch.lap("scene upload");
        let (w, h) = (settings.width, settings.height);
        let rays = settings.shadows == ShadowTest::Rays;
        let caustic_passes = settings
            .gi
            .as_ref()
            .is_some_and(|gi| gi.runs_caustic_passes(scene));
        // The largest pipelines are made on threads while the probes are placed: drivers optimise a shader when
        // its pipeline is made (lavapipe every run, about a second for the photon tracer's).
        let (placed, direct, composite) = std::thread::scope(|threads| -> Result<_> {
            let screen = threads.spawn(|| {
                Ok::<_, anyhow::Error>((Direct::new(ctx, w, h, rays)?, Composite::new(ctx, w, h)?))
            });
            let placed = match &settings.gi {
                Some(gi) => {
                    let p = &gi.probes;
                    let refractors = refractor_cubes(scene, &gi.photons.tracing);
                    let photons =
                        threads.spawn(|| PhotonTracer::new(ctx, &gpu, scene, &gi.photons));
                    let specular = threads.spawn(|| {
                        caustic_passes
                            .then(|| Specular::new(ctx, w, h, &gi.photons.tracing, rays))
                            .transpose()
                    });
                    let placement =
                        scene_probes(ctx, &gpu, scene, &refractors, &p.given, p.extra, p.coverage)?;
                    watch.lap("probe placement");
                    let photons = photons
                        .join()
                        .expect("the photon tracer's setup does not panic")?;
                    let specular = specular
                        .join()
                        .expect("the specular pass's setup does not panic")?;
                    watch.lap("photon and specular pipelines (after placement)");
                    Some((placement, photons, specular))
                }
                None => None,
            };
            let (direct, composite) = screen
                .join()
                .expect("the screen passes' setup does not panic")?;
            Ok((placed, direct, composite))
        })?;
        let mut setup_gpu = Vec::new();
        let gi = match (&settings.gi, placed) {
            (Some(gi), Some((placement, photons, specular))) => {
                setup_gpu.push(PassTiming {
                    pass: "probe placement rays".into(),
                    ms: Some(placement.gpu_ms),
                });
                let mut impostors =
                    Impostors::new(ctx, &gpu, &placement.probes, gi.impostor_resolution)?;
                if gi.photons.tracing.tracer.reads_pyramid() {
                    impostors = impostors.with_pyramid()?;
                }
                let bound = flux_bound(most_power, gi.photons.max_bounces);
                // The grid of the memory estimate.
                let grid = || grid.map_or_else(|| lgv_grid(scene, gi), Ok);
                let density = |orientation| -> Result<Gatherer> {
                    let grid = grid()?;
                    let lgv =
                        DensityLgv::new(ctx, scene, grid, orientation, bound, caustic_passes)?;
                    Ok(Gatherer::Density(Box::new(lgv)))
                };
                let gatherer = match gi.gather {
                    Gather::Lgv => density(Orientation::Normal)?,
                    Gather::LgvSh => density(Orientation::IncidentSh)?,
                    Gather::Lpv => Gatherer::Propagated(Box::new(Lgv::new(
                        ctx,
                        &scene.bounds,
                        grid()?,
                        &gi.lgv,
                        bound,
                        &impostors,
                    )?)),
                    Gather::Splat => {
                        let radius = gi
                            .splat_radius
                            .unwrap_or_else(|| default_radius(scene, gi.photons.photons));
                        Gatherer::Splat(Box::new(Splat::new(ctx, w, h, radius)?))
                    }
                };
                // The grid gatherers take their caustics from the SSLGV; splatting has its own.
                let caustics = (caustic_passes && gi.gather != Gather::Splat)
                    .then(|| Sslgv::new(ctx, scene, w, h, &gi.sslgv, bound))
                    .transpose()?;
                Some(Gi {
                    photons,
                    gatherer,
                    caustics,
                    specular,
                    impostors,
                })
            }
            _ => None,
        };
        // Photons and their gatherers are timed once per batch, the screen passes once per sample (the timer adds
        // them up).
        let batches = gi.as_ref().map_or(0, |g| g.photons.batches());
        let timer = GpuTimer::new(ctx, 16 + 3 * batches + 4 * (samples.len() as u32 - 1))?;
        let shadows = Impostors::new(ctx, &gpu, &[], settings.shadow_map_resolution())?
            .with_timer_scope("shadow maps");
        let gbuffer = GBuffer::new(ctx, settings.width, settings.height, settings.specular_aa)?;
        watch.lap("passes");
        Ok(Self {
            shadows,
            gi,
            gbuffer,
            direct,
            composite,
            setup: watch.phases,
            setup_gpu,
            most_power,
            timer,
            samples,
            penumbra_batches: settings.penumbra_batches,
            shadow_test: settings.shadows,
            scene: gpu,
            ctx: ctx.clone(),
        })
    }

    /// Moves the scene to `scene`: [`Renderer::apply`] of [`MotionPlan::prepare`].
    pub fn update(&mut self, scene: &Scene) -> Result<()> {
        let moved = self.motion_plan().prepare(scene);
        self.apply(scene, moved)
    }

    /// What moving this renderer's scene takes, to prepare off the render thread.
    pub fn motion_plan(&self) -> MotionPlan {
        MotionPlan {
            emitter_light_sets: self.scene.emitter_light_sets,
            texture_layers: self.scene.texture_arrays.layer_of.clone(),
            density: match &self.gi {
                Some(Gi {
                    gatherer: Gatherer::Density(lgv),
                    ..
                }) => Some(lgv.layout()),
                _ => None,
            },
        }
    }

    /// Moves the scene to `scene`, `moved` its [`MotionPlan::prepare`]: the scene this renderer was made for,
    /// posed otherwise (the same triangles, materials and lights, and the same bounds: those of the whole
    /// sequence). Rewrites what depends on where things are (vertices, BVH, lights, emitters, the LGV's cell
    /// areas) between frames; everything else a frame computes (shadow maps, impostors, photons, grids) is
    /// computed anew by every [`Renderer::render`]. The scene probes stay where the first pose placed them, and the
    /// density LGV's cells keep the size the first pose's light gave them (`scene::analysis::lgv_grid`).
    pub fn apply(&mut self, scene: &Scene, moved: MovedScene) -> Result<()> {
        let gpu = &self.scene;
        let triangles: u32 = gpu.draws.iter().map(|d| d.index_count / 3).sum();
        if scene.triangle_count() != triangles as usize
            || moved.geometry.triangle_count() != triangles as usize
            || scene.lights.len() != gpu.light_count as usize
        {
            bail!(
                "{}: a pose changes what the scene holds ({} triangles and {} lights, was {triangles} and {}); \
                 only where things are may change from frame to frame",
                scene.source,
                scene.triangle_count(),
                scene.lights.len(),
                gpu.light_count
            );
        }
        let inside = |p: &Vertex| {
            let p = Vec3::from(p.position);
            p.cmpge(gpu.bounds.min).all() && p.cmple(gpu.bounds.max).all()
        };
        if scene.bounds.min != gpu.bounds.min
            || scene.bounds.max != gpu.bounds.max
            || !scene.vertices.iter().all(inside)
        {
            bail!(
                "{}: every pose of a sequence is rendered within the bounds of the whole sequence",
                scene.source
            );
        }
        let power = ScenePower::of(scene).total().max_element();
        if power > self.most_power {
            bail!(
                "{}: a pose emits {power} W, more than the {} W the renderer was made for",
                scene.source,
                self.most_power
            );
        }
        // An error from here on leaves the renderer partly moved: make a new one.
        self.scene.update(&self.ctx, moved.geometry)?;
        self.shadows.update(&self.scene)?;
        if let Some(gi) = &mut self.gi {
            gi.impostors.update(&self.scene)?;
            gi.photons.update(&self.scene, scene)?;
            if let (Gatherer::Density(lgv), Some(areas)) = (&gi.gatherer, &moved.cell_areas) {
                lgv.update(areas)?;
            }
        }
        Ok(())
    }

    /// Impostor cubes the photons are traced against (`None` without global illumination).
    pub fn impostor_cubes(&self) -> Option<u32> {
        self.gi.as_ref().map(|gi| gi.impostors.cube_count())
    }

    /// Renders one frame from `camera` and reads back its radiance and AOVs: the lights' shadow maps, then per
    /// sub-pixel sample the screen passes, the first sample's G-buffer also serving the photon gatherers.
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
            samples,
            penumbra_batches,
            shadow_test,
            ..
        } = self;
        let sample_count = samples.len() as u32;
        let mut watch = Stopwatch::new();
        ctx.submit_and_wait("frame", |cmd| {
            match shadow_test {
                ShadowTest::Maps => {
                    shadows.record(cmd, timer, scene);
                    shadows.make_sampled(cmd);
                }
                ShadowTest::Rays => shadows.make_sampled_unrendered(cmd),
            }
            let mut sources = Shading {
                eye: camera.eye,
                ..Shading::default()
            };
            // The splats read positions and normals in fragment shaders, every other pass in compute shaders.
            let splats = matches!(
                gi,
                Some(Gi {
                    gatherer: Gatherer::Splat(_),
                    ..
                })
            );
            for (sample, &jitter) in samples.iter().enumerate() {
                let sample = sample as u32;
                let of = SubPixelSample {
                    index: sample,
                    count: sample_count,
                    shadow_ray_batches: match sample {
                        0 => *penumbra_batches,
                        _ => 1,
                    },
                    refined: &composite.refined,
                    refined_list: &composite.refined_list,
                };
                gbuffer.record(cmd, timer, scene, camera, jitter, of);
                let [position, normal, base_metallic, emission_material] = gbuffer.targets();
                let surface_reader = match splats && sample == 0 {
                    true => Access::FragmentRead,
                    false => Access::ComputeRead,
                };
                for target in [position, normal] {
                    image_barrier(
                        &ctx,
                        cmd,
                        target,
                        Access::ColorAttachmentWrite,
                        surface_reader,
                    );
                }
                if let (0, Some(gi)) = (sample, gi.as_ref()) {
                    gather_photons(&ctx, cmd, timer, scene, gbuffer, gi, camera);
                    sources.lgv = gi.gatherer.lookup();
                    if let Gatherer::Splat(splat) = &gi.gatherer {
                        sources.indirect_irradiance = Some(&splat.indirect);
                        sources.caustic_irradiance = Some(&splat.caustic);
                    }
                    if let Some(sslgv) = &gi.caustics {
                        sources.caustic_irradiance = Some(&sslgv.irradiance);
                    }
                }
                for target in [position, normal] {
                    image_barrier(&ctx, cmd, target, surface_reader, Access::ComputeRead);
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
                    impostors,
                    gatherer,
                    specular: Some(specular),
                    ..
                }) = gi.as_ref()
                {
                    specular.record(
                        cmd,
                        timer,
                        scene,
                        gbuffer,
                        impostors,
                        shadows,
                        gatherer.lookup(),
                        camera.eye,
                        of,
                    );
                    for image in [&specular.radiance, &specular.seen_emission] {
                        image_barrier(&ctx, cmd, image, Access::ComputeWrite, Access::ComputeRead);
                    }
                    sources.specular = Some(specular);
                }
                direct.record(cmd, timer, scene, gbuffer, shadows, camera, jitter, of);
                image_barrier(
                    &ctx,
                    cmd,
                    &direct.radiance,
                    Access::ComputeWrite,
                    Access::ComputeRead,
                );
                composite.record(cmd, timer, scene, gbuffer, &direct.radiance, sources, of);
            }
            Ok(())
        })?;
        watch.lap("frame");
        let image = composite.read()?;
        let timings = timer.results()?;
        watch.lap("readback");
        Ok(FrameResult {
            image,
            timings,
            host: watch.phases,
        })
    }
}

/// Renders the impostors, traces the photons batch by batch, each gathered before the next overwrites it, and
/// finishes the gathering (LGV propagation, SSLGV gathering); leaves what the composite reads ComputeRead.
/// Expects `gbuffer`'s positions and normals readable by the gatherers.
fn gather_photons(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    timer: &mut GpuTimer,
    scene: &SceneGpu,
    gbuffer: &GBuffer,
    gi: &Gi,
    camera: &Camera,
) {
    let Gi {
        impostors, photons, ..
    } = gi;
    impostors.record(cmd, timer, scene);
    impostors.make_sampled(cmd);
    // The splats read the records in vertex shaders.
    let reader = match gi.gatherer {
        Gatherer::Density(_) | Gatherer::Propagated(_) => Access::ComputeRead,
        Gatherer::Splat(_) => Access::AnyRead,
    };
    for batch in 0..photons.batches() {
        if batch > 0 {
            // The previous batch's gatherers finish reading before the records are overwritten.
            buffer_barrier(ctx, cmd, photons.records(), reader, Access::ComputeWrite);
        }
        photons.record(cmd, timer, scene, impostors, batch);
        buffer_barrier(ctx, cmd, photons.records(), Access::ComputeWrite, reader);
        match &gi.gatherer {
            Gatherer::Density(lgv) => lgv.inject(cmd, timer, photons, batch),
            Gatherer::Propagated(lgv) => lgv.inject(cmd, timer, photons, batch),
            Gatherer::Splat(splat) => splat.record(cmd, timer, gbuffer, photons, camera, batch),
        }
        if let Some(sslgv) = &gi.caustics {
            sslgv.inject(cmd, timer, gbuffer, photons, camera, batch);
        }
    }
    match &gi.gatherer {
        Gatherer::Density(lgv) => {
            lgv.resolve(cmd, timer);
            buffer_barrier(
                ctx,
                cmd,
                &lgv.cells,
                Access::ComputeWrite,
                Access::ComputeRead,
            );
        }
        Gatherer::Propagated(lgv) => {
            lgv.propagate(cmd, timer, scene, impostors);
            buffer_barrier(
                ctx,
                cmd,
                &lgv.accumulated,
                Access::ComputeWrite,
                Access::ComputeRead,
            );
        }
        Gatherer::Splat(splat) => {
            for target in [&splat.indirect, &splat.caustic] {
                image_barrier(
                    ctx,
                    cmd,
                    target,
                    Access::ColorAttachmentWrite,
                    Access::ComputeRead,
                );
            }
        }
    }
    if let Some(sslgv) = &gi.caustics {
        sslgv.gather(cmd, timer, gbuffer, camera);
        image_barrier(
            ctx,
            cmd,
            &sslgv.irradiance,
            Access::ComputeWrite,
            Access::ComputeRead,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_pixel_samples_are_multi_jittered_from_the_centre() {
        assert_eq!(sub_pixel_offsets(1).unwrap(), vec![glam::Vec2::ZERO]);
        for k in [2usize, 3, 4, 16] {
            let n = k * k;
            let samples = multi_jittered(n as u32).unwrap();
            assert_eq!(samples.len(), n);
            // One sample per cell of the k x k grid ...
            let mut cells = vec![0; n];
            // ... and per column and row of the n x n one, at its centre.
            let (mut columns, mut rows) = (vec![0; n], vec![0; n]);
            for s in &samples {
                let u = *s + glam::Vec2::splat(0.5);
                assert!(u.cmpgt(glam::Vec2::ZERO).all() && u.cmplt(glam::Vec2::ONE).all());
                cells[(u.y * k as f32) as usize * k + (u.x * k as f32) as usize] += 1;
                let (x, y) = (u.x * n as f32 - 0.5, u.y * n as f32 - 0.5);
                assert!((x - x.round()).abs() < 1e-3 && (y - y.round()).abs() < 1e-3);
                columns[x.round() as usize] += 1;
                rows[y.round() as usize] += 1;
            }
            assert!(cells.iter().chain(&columns).chain(&rows).all(|&c| c == 1));
            assert_eq!(
                samples,
                multi_jittered(n as u32).unwrap(),
                "a fixed pattern"
            );
            // The centre first, in place of the sample nearest it; the others as they were.
            let offsets = sub_pixel_offsets(n as u32).unwrap();
            assert_eq!(offsets[0], glam::Vec2::ZERO);
            let moved = samples
                .iter()
                .filter(|s| !offsets.contains(s))
                .collect::<Vec<_>>();
            assert_eq!(moved.len(), 1);
            assert!(samples.iter().all(|s| s.length() >= moved[0].length()));
        }
        for bad in [0, 2, 8, 17, 1024] {
            assert!(sub_pixel_offsets(bad).is_err(), "{bad} samples");
        }
    }
}
