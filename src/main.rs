//! The photongi command line: `render` a glTF scene to EXR (+ PNG preview), `info` about a scene or devices.

use anyhow::{bail, Context as _, Result};
use clap::{Args, CommandFactory, Parser, Subcommand};
use glam::Vec3;
use photongi::frame::{FrameSettings, Gather, GiSettings, ProbePlan, Renderer, ShadowTest};
use photongi::passes::impostors::Impostors;
use photongi::passes::lgv::LgvSettings;
use photongi::passes::pathtrace::{Integrator, PathTraceSettings, PathTracer};
use photongi::passes::photons::{PhotonSettings, Tracer, TracerSettings};
use photongi::passes::sslgv::SslgvSettings;
use photongi::scene::analysis::{analyse, Quality};
use photongi::scene::gpu::SceneGpu;
use photongi::scene::{self, CameraOverride, Light, Scene, MAX_COORDINATE};
use photongi::vk::{Context, ContextOptions};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "photongi",
    version = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("PHOTONGI_GIT_REVISION"), ")"),
    about = "Headless Vulkan global illumination of glTF 2.0 scenes, written as linear HDR EXR"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (or the embedded default Cornell box) to a linear HDR EXR with AOV layers.
    Render(Box<RenderArgs>),
    /// Render the ground truth with the GPU path tracer: same scene, camera, lights, size and AOV layers as
    /// `render` (`indirect`: everything but emission, one-bounce direct light and caustics; `caustics`: paths
    /// E D S+ L).
    Reference(Box<ReferenceArgs>),
    /// Compare an EXR with a reference EXR: prints JSON (relMSE, SMAPE, RMSE, mean luminances, FLIP).
    Compare(CompareArgs),
    /// Print what a scene contains (triangles, materials, lights, emitters, cameras, bounds, extensions),
    /// or the Vulkan devices with --devices.
    Info(InfoArgs),
    /// Trace photons with each tracer (fan, yao2010, exact) and print per tracer: GPU ms of impostors and
    /// tracing, segments, impostor fetches per segment and, with --compare-exact, hit accuracy on the same rays;
    /// with --png-prefix, writes a PNG of the photon hits the camera sees per tracer.
    Photons(Box<PhotonsArgs>),
    /// Write the PNG preview of an EXR layer (the tone mapping of `render --png`), side by side for several.
    Preview(PreviewArgs),
    /// Speed against error: render every combination of the swept settings, time each pass, measure the error
    /// against a reference and against the path tracer given the same GPU time; writes JSON and markdown.
    Bench(Box<BenchArgs>),
}

#[derive(Args)]
struct BenchArgs {
    /// glTF files (default: the embedded default scene).
    scenes: Vec<PathBuf>,
    #[command(flatten)]
    options: SceneOptions,
    #[command(flatten)]
    gpu: DeviceArgs,
    /// Reference EXR (one scene only); default: the path tracer at --reference-spp, cached in OUT/cache.
    #[arg(long)]
    reference: Option<PathBuf>,
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    reference_spp: u32,
    /// Swept: image sizes, WIDTHxHEIGHT (each with its own reference).
    #[arg(long, value_delimiter = ',', default_value = "128x128", value_parser = parse_size)]
    sizes: Vec<(u32, u32)>,
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(16..=8192))]
    shadow_res: u32,
    /// What shadows the punctual lights, as `render --shadows`.
    #[arg(long, value_enum, default_value = "rays")]
    shadows: ShadowTest,
    /// Sub-pixel samples of the screen passes (a square), as `render --aa` [default: the interactive preset's].
    #[arg(long, value_parser = parse_samples_per_pixel)]
    aa: Option<u32>,
    /// Swept: photon counts.
    #[arg(long, value_delimiter = ',', default_value = "16384,65536", value_parser = clap::value_parser!(u32).range(1..))]
    photons: Vec<u32>,
    /// Swept: tracers.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "fan,yao2010,exact"
    )]
    tracer: Vec<Tracer>,
    /// Swept: gatherers.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "lgv,splat")]
    gather: Vec<Gather>,
    /// Swept: LGV cells along the longest side, or "auto" (as the scene analysis chooses them).
    #[arg(long, value_delimiter = ',', default_value = "auto", value_parser = resolution_or_auto)]
    lgv_res: Vec<Option<u32>>,
    /// Swept: LGV propagation steps, or "auto" (the grid's cells along its longest side).
    #[arg(long, value_delimiter = ',', default_value = "auto", value_parser = count_or_auto::<u32, 1024>)]
    lgv_iterations: Vec<Option<u32>>,
    /// Swept: SSLGV gathering radius, as a share of the scene's radius (scenes with mirrors or glass only).
    #[arg(long, value_delimiter = ',', default_value = "0.02", value_parser = parse_positive)]
    sslgv_radius: Vec<f32>,
    /// Swept: the caustic passes (SSLGV, specular): as the scene analysis decides (auto), or forced on or off.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "auto")]
    caustics: Vec<CausticsArg>,
    /// Swept: impostor texels per cube face side.
    #[arg(long, value_delimiter = ',', default_value = "128", value_parser = clap::value_parser!(u32).range(16..=4096))]
    impostor_res: Vec<u32>,
    /// Swept: scene probes placed besides the lights' cubes and one per refracting body: this many (fewer where
    /// no candidate adds coverage), or "auto" (as render places them: until 99% of the surface is seen, at most 8).
    #[arg(long, value_delimiter = ',', default_value = "8", value_parser = count_or_auto::<usize, 64>)]
    probes: Vec<Option<usize>>,
    /// Frames timed per run after a warm-up frame: each pass's median is reported.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    frames: u32,
    /// Where references are cached [default: OUT/cache].
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Output folder: SCENE.json, SCENE.md (table), SCENE.svg (relMSE against ms, log-log, with the Pareto
    /// front) per scene, cache/ for references.
    #[arg(long, default_value = "out/bench")]
    out: PathBuf,
}

#[derive(Args)]
struct PreviewArgs {
    /// EXR files, each optionally with a layer: FILE.exr or FILE.exr:LAYER (default the main R,G,B). Several
    /// of the same size go side by side, left to right.
    #[arg(required = true)]
    images: Vec<String>,
    /// Output PNG.
    #[arg(short, long)]
    output: PathBuf,
    /// Exposure in stops (radiance x 2^EV before tone mapping).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    exposure: f32,
}

/// Scene probes: the cube-map impostors besides the lights' own.
#[derive(Args, Clone)]
struct ProbeArgs {
    /// A scene probe at X,Y,Z. Repeatable.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    probe: Vec<Vec3>,
    /// Place up to N more scene probes automatically (greedy cover of the surfaces), stopping at --coverage
    /// [default: 8, or the --quality preset's].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=64))]
    probes: Option<u32>,
    /// Surface coverage (share of area seen from some probe) at which automatic placement stops [default: 0.99,
    /// or the --quality preset's].
    #[arg(long, value_parser = parse_share)]
    coverage: Option<f64>,
}

/// The impostor tracers' parameters.
#[derive(Args, Clone)]
struct TracerArgs {
    /// Fan: intervals per level (M).
    #[arg(long, default_value_t = TracerSettings::default().fan_intervals, value_parser = clap::value_parser!(u32).range(2..=64))]
    fan_intervals: u32,
    /// Fan: cascade levels at most (L).
    #[arg(long, default_value_t = TracerSettings::default().fan_levels, value_parser = clap::value_parser!(u32).range(1..=16))]
    fan_levels: u32,
    /// Fan: stop the cascade when the best energy changes by less than this fraction.
    #[arg(long, default_value_t = TracerSettings::default().fan_tolerance, value_parser = parse_non_negative)]
    fan_tolerance: f32,
    /// Fan: linear steps of the refinement search.
    #[arg(long, default_value_t = TracerSettings::default().search_steps, value_parser = steps())]
    search_steps: u32,
    /// Fan and yao2010: regula falsi iterations per refinement.
    #[arg(long, default_value_t = TracerSettings::default().secant_steps, value_parser = steps())]
    secant_steps: u32,
    /// yao2010: linear steps per impostor for rays leaving the probe (min) and heading toward it (max).
    #[arg(long, default_value_t = TracerSettings::default().yao_min_steps, value_parser = steps())]
    yao_min_steps: u32,
    #[arg(long, default_value_t = TracerSettings::default().yao_max_steps, value_parser = steps())]
    yao_max_steps: u32,
    /// Fan and yao2010: hand the BVH the photon segments after a mirror or glass, and (fan) the rays no probe
    /// can follow; off: the impostors alone (docs/TRACERS.md "The BVH fallback").
    #[arg(long, value_enum, default_value_t = Switch::On)]
    bvh_fallback: Switch,
}

/// An option that is on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Switch {
    On,
    Off,
}

impl TracerArgs {
    fn settings(&self, tracer: Tracer) -> TracerSettings {
        TracerSettings {
            tracer,
            fan_intervals: self.fan_intervals,
            fan_levels: self.fan_levels,
            fan_tolerance: self.fan_tolerance,
            search_steps: self.search_steps,
            secant_steps: self.secant_steps,
            yao_min_steps: self.yao_min_steps,
            yao_max_steps: self.yao_max_steps,
            bvh_fallback: self.bvh_fallback == Switch::On,
        }
    }
}

#[derive(Args)]
struct PhotonsArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
    #[command(flatten)]
    probes: ProbeArgs,
    /// Tracers to run, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "fan,yao2010,exact"
    )]
    tracer: Vec<Tracer>,
    /// Photons emitted over all lights.
    #[arg(long, default_value_t = 1 << 16, value_parser = clap::value_parser!(u32).range(1..))]
    photons: u32,
    /// Hits per photon at most.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=photongi::passes::photons::MAX_BOUNCES as i64))]
    max_bounces: u32,
    #[arg(long, default_value_t = 0)]
    seed: u32,
    #[command(flatten)]
    tracing: TracerArgs,
    /// Texels per side of each impostor cube face.
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(16..=4096))]
    impostor_res: u32,
    /// Re-trace every segment exactly and report hit accuracy, false hits and misses.
    #[arg(long)]
    compare_exact: bool,
    /// Hit tolerance of --compare-exact as a share of the scene's bounding radius.
    #[arg(long, default_value_t = photongi::tracing::accuracy::DEFAULT_TOLERANCE, value_parser = parse_positive)]
    tolerance: f32,
    /// Write PREFIX-TRACER.png per tracer: the photon hits the camera sees, flux summed per pixel (no PNG
    /// without it).
    #[arg(long, value_name = "PREFIX")]
    png_prefix: Option<String>,
    /// Size of those PNGs.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=16384))]
    png_size: u32,
    /// Write the figures as JSON (keys per tracer: trace_ms, segments, fallback_share, fetches_per_segment,
    /// hit_accuracy, false_hits, misses).
    #[arg(long)]
    json: Option<PathBuf>,
}

/// The scene, its camera and extra lights: shared by every command that renders.
#[derive(Args, Clone)]
struct SceneArgs {
    /// glTF 2.0 file (.gltf or .glb); without it, the embedded default scene (a Cornell box with a point light).
    scene: Option<PathBuf>,
    #[command(flatten)]
    options: SceneOptions,
}

/// A scene's camera and extra lights.
#[derive(Args, Clone)]
struct SceneOptions {
    /// Use the file's camera with this name or index.
    #[arg(long)]
    camera: Option<String>,
    /// Camera position X,Y,Z (metres, glTF frame), replacing the chosen camera's.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    eye: Option<Vec3>,
    /// Point the camera looks at, X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    target: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long, value_parser = parse_fov)]
    fov: Option<f32>,
    /// Add a light: point:X,Y,Z:INTENSITY[:R,G,B] (intensity in cd, read as W/sr), or
    /// spot:X,Y,Z:DX,DY,DZ:INTENSITY:INNER_DEG,OUTER_DEG[:R,G,B]. Repeatable.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_light)]
    light: Vec<Light>,
    /// Add a directional light: DX,DY,DZ:ILLUMINANCE[:R,G,B] (direction it travels; lux read as W/m2). Repeatable.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_sun)]
    sun: Vec<Light>,
}

/// Which Vulkan device and whether to validate.
#[derive(Args, Clone)]
struct DeviceArgs {
    /// Vulkan device index (see `photongi info --devices`); default: env PHOTONGI_DEVICE, else the first GPU.
    #[arg(long)]
    device: Option<usize>,
    /// Enable the Khronos validation layer with synchronization validation; any message fails the command.
    #[arg(long)]
    validate: bool,
}

/// Where the image goes and how big it is.
#[derive(Args, Clone)]
struct ImageArgs {
    /// Output EXR: radiance as R,G,B plus AOV layers (direct, indirect, caustics, albedo, normal, depth).
    #[arg(short, long, default_value = "out.exr")]
    output: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=16384))]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=16384))]
    height: u32,
    /// Also write a tone-mapped sRGB PNG preview; without a value, next to the EXR with .png.
    #[arg(long, num_args = 0..=1)]
    png: Option<Option<PathBuf>>,
    /// Preview exposure in stops (radiance x 2^EV before tone mapping).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    exposure: f32,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
    #[command(flatten)]
    image: ImageArgs,
    /// Presets of photons, grids, impostors, probes and shadow maps; the options below override them.
    #[arg(long, value_enum, default_value = "interactive")]
    quality: Quality,
    /// What shadows the punctual lights' direct light: `rays` (a BVH ray per light and sample: exact) or `maps`
    /// (their distance maps, 2x2 PCF).
    #[arg(long, value_enum, default_value = "rays")]
    shadows: ShadowTest,
    /// Texels per side of each light's shadow cube-map face (directional maps get twice as many), with
    /// `--shadows maps` [preset: 256, 512, 1024].
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=8192))]
    shadow_res: Option<u32>,
    /// Texels per side of each impostor cube face the photon tracers search (lights' and scene probes')
    /// [preset: 64, 128, 256].
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=4096))]
    impostor_res: Option<u32>,
    /// Sub-pixel samples of the screen passes (G-buffer, direct, specular, composite), a square (1, 4, 9, 16,
    /// ...) of multi-jittered samples box-filtered as the references are, the later ones only where the first
    /// finds an edge; photons and grids are shared by all [preset: 1, 4, 16].
    #[arg(long, value_parser = parse_samples_per_pixel)]
    aa: Option<u32>,
    /// Shade highlights with the lobes as they are: no geometric specular antialiasing (by default GGX lobes
    /// are widened by how much the normal varies within each sample's share of the pixel).
    #[arg(long)]
    no_specular_aa: bool,
    /// Write per-pass GPU milliseconds as JSON.
    #[arg(long)]
    timings_json: Option<PathBuf>,
    /// Indirect light: `lgv` (photons' irradiance gathered in the light gathering volume, by surface
    /// orientation), `lgv-sh` (the same with the SH of incident directions, the poster's literal reading), `lpv`
    /// (Kaplanyan's light propagation volume: hits as VPLs, propagated), `splat` (the baseline: photons splatted
    /// in screen space) or `none` (direct light only).
    #[arg(long, value_enum, default_value = "lgv")]
    gather: GatherArg,
    /// Kernel radius of `--gather splat` in metres (default: a disc holding about 64 photons on average).
    #[arg(long, value_parser = parse_positive)]
    splat_radius: Option<f32>,
    /// Photon tracer.
    #[arg(long, value_enum, default_value = "fan")]
    tracer: Tracer,
    #[command(flatten)]
    tracing: TracerArgs,
    #[command(flatten)]
    probes: ProbeArgs,
    /// Photons emitted over all lights [preset: 16384, 65536, 262144].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    photons: Option<u32>,
    /// Hits per photon at most.
    #[arg(long, default_value_t = PhotonSettings::default().max_bounces, value_parser = clap::value_parser!(u32).range(1..=photongi::passes::photons::MAX_BOUNCES as i64))]
    max_bounces: u32,
    /// Photon seed.
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// Photons traced per batch (each batch is gathered before the next reuses its records) [default: as many
    /// as the device's largest storage buffer holds].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    photon_batch: Option<u32>,
    /// LGV cells along the scene's longest side [default: the scene analysis's: for `lgv` from the photons'
    /// density over the surface area, 16 for `lpv`].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    lgv_res: Option<u32>,
    /// LGV propagation steps (default: the grid's cells along its longest side).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1024))]
    lgv_iterations: Option<u32>,
    /// Propagate without the geometry volume's occlusion.
    #[arg(long)]
    no_occlusion: bool,
    /// The caustic passes (SSLGV, and camera rays through mirrors and glass): `auto` runs them where some
    /// material is a mirror or transmits.
    #[arg(long, value_enum, default_value = "auto")]
    caustics: CausticsArg,
    /// SSLGV (caustics) gathering steps.
    #[arg(long, default_value_t = SslgvSettings::default().iterations, value_parser = clap::value_parser!(u32).range(0..=1024))]
    sslgv_iterations: u32,
    /// SSLGV edge stop: neighbouring pixels farther apart than this share of the scene radius are different
    /// surfaces.
    #[arg(long, default_value_t = SslgvSettings::default().radius, value_parser = parse_positive)]
    sslgv_radius: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum CausticsArg {
    Auto,
    On,
    Off,
}

impl CausticsArg {
    /// [`GiSettings::caustic_passes`]: `None` leaves it to the scene analysis.
    fn forced(self) -> Option<bool> {
        match self {
            CausticsArg::Auto => None,
            CausticsArg::On => Some(true),
            CausticsArg::Off => Some(false),
        }
    }
}

/// How indirect light is gathered, or not at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum GatherArg {
    Lgv,
    LgvSh,
    Lpv,
    Splat,
    None,
}

impl RenderArgs {
    /// The --quality preset with the options given on top.
    fn frame_settings(&self) -> FrameSettings {
        let gather = match self.gather {
            GatherArg::Lgv => Some(Gather::Lgv),
            GatherArg::LgvSh => Some(Gather::LgvSh),
            GatherArg::Lpv => Some(Gather::Lpv),
            GatherArg::Splat => Some(Gather::Splat),
            GatherArg::None => None,
        };
        let preset = self.quality.settings(self.image.width, self.image.height);
        let gi = preset.gi.clone().unwrap_or_default();
        FrameSettings {
            shadow_resolution: self.shadow_res.unwrap_or(preset.shadow_resolution),
            shadows: self.shadows,
            samples_per_pixel: self.aa.unwrap_or(preset.samples_per_pixel),
            specular_aa: !self.no_specular_aa,
            gi: gather.map(|gather| GiSettings {
                gather,
                splat_radius: self.splat_radius,
                photons: PhotonSettings {
                    photons: self.photons.unwrap_or(gi.photons.photons),
                    max_bounces: self.max_bounces,
                    seed: self.seed,
                    tracing: self.tracing.settings(self.tracer),
                    batch: self.photon_batch,
                },
                lgv: LgvSettings {
                    resolution: self.lgv_res.or(gi.lgv.resolution),
                    iterations: self.lgv_iterations,
                    occlusion: !self.no_occlusion,
                },
                probes: self.probes.plan(&gi.probes),
                impostor_resolution: self.impostor_res.unwrap_or(gi.impostor_resolution),
                sslgv: SslgvSettings {
                    iterations: self.sslgv_iterations,
                    radius: self.sslgv_radius,
                },
                caustic_passes: self.caustics.forced(),
            }),
            ..preset
        }
    }
}

#[derive(Args)]
struct ReferenceArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
    #[command(flatten)]
    image: ImageArgs,
    /// Samples per pixel.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    spp: u32,
    /// Longest path in segments, camera to light, as Mitsuba's max_depth (1: emitters, 2: direct light).
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u32).range(1..=1024))]
    max_depth: u32,
    /// Random seed: the same seed and settings give a bit-identical image.
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// `hybrid` adds light tracing of the paths from punctual lights through mirrors or glass (point-light
    /// caustics) that path tracing alone cannot find. Default: hybrid where punctual lights meet such materials.
    #[arg(long, value_enum)]
    integrator: Option<Integrator>,
}

#[derive(Args)]
struct CompareArgs {
    /// The image to judge (EXR).
    image: PathBuf,
    /// The reference (EXR), e.g. from `photongi reference` or Mitsuba's.
    reference: PathBuf,
    /// Layer of IMAGE to compare ("" = the main R,G,B).
    #[arg(long, default_value = "")]
    layer: String,
    /// Layer of REFERENCE to compare (default: the same name as --layer).
    #[arg(long)]
    reference_layer: Option<String>,
    /// Subtract this EXR's main R,G,B from the reference first: e.g. Mitsuba's full.exr minus its direct.exr is
    /// its indirect light, to compare with our `indirect` layer.
    #[arg(long)]
    reference_minus: Option<PathBuf>,
    /// Write a false-colour map of per-pixel relMSE (log10 from 1e-4 to 1, viridis).
    #[arg(long)]
    error_png: Option<PathBuf>,
}

#[derive(Args)]
struct InfoArgs {
    /// glTF 2.0 file; without it, the embedded default scene.
    scene: Option<PathBuf>,
    /// List the Vulkan 1.3 devices instead.
    #[arg(long)]
    devices: bool,
    /// Also measure (on the GPU) how much of the surface the light probes see, and place up to N scene probes
    /// for a 99% target.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=64))]
    probes: Option<u32>,
    #[command(flatten)]
    gpu: DeviceArgs,
}

// Value parsers: a value that cannot work is a command-line error (exit status 2), and clap's message names the
// option and quotes the value.

/// A point X,Y,Z within [`MAX_COORDINATE`].
fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Option<Vec<f32>> = s.split(',').map(|p| p.trim().parse().ok()).collect();
    match parts.as_deref() {
        // NaN fails the comparison too.
        Some(&[x, y, z]) if [x, y, z].iter().all(|v| v.abs() <= MAX_COORDINATE) => {
            Ok(Vec3::new(x, y, z))
        }
        _ => Err(format!(
            "expected three numbers X,Y,Z within +-{MAX_COORDINATE:e}"
        )),
    }
}

/// A finite number that `valid` accepts, else "expected {expected}".
fn number<T: std::str::FromStr + Into<f64> + Copy>(
    s: &str,
    valid: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<T, String> {
    s.trim()
        .parse::<T>()
        .ok()
        .filter(|&v| v.into().is_finite() && valid(v.into()))
        .ok_or_else(|| format!("expected {expected}"))
}

fn parse_fov(s: &str) -> Result<f32, String> {
    number(s, |v| v > 0.0 && v < 180.0, "degrees in (0, 180)")
}

fn parse_exposure(s: &str) -> Result<f32, String> {
    number(s, |v| v.abs() <= 100.0, "stops in [-100, 100]")
}

/// Radii and tolerances.
fn parse_samples_per_pixel(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    photongi::frame::sub_pixel_offsets(n)
        .map(|_| n)
        .map_err(|e| e.to_string())
}

fn parse_positive(s: &str) -> Result<f32, String> {
    let max = MAX_COORDINATE as f64;
    number(
        s,
        |v| v > 0.0 && v <= max,
        &format!("a number in (0, {max:e}]"),
    )
}

fn parse_non_negative(s: &str) -> Result<f32, String> {
    let max = MAX_COORDINATE as f64;
    number(
        s,
        |v| (0.0..=max).contains(&v),
        &format!("a number in [0, {max:e}]"),
    )
}

fn parse_share(s: &str) -> Result<f64, String> {
    number(s, |v| (0.0..=1.0).contains(&v), "a share in [0, 1]")
}

fn parse_light(s: &str) -> Result<Light, String> {
    scene::parse_light(s).map_err(|e| e.to_string())
}

fn parse_sun(s: &str) -> Result<Light, String> {
    scene::parse_sun(s).map_err(|e| e.to_string())
}

/// The tracers' step counts.
fn steps() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..=256)
}

fn load_scene(path: &Option<PathBuf>) -> Result<Scene> {
    match path {
        Some(p) => scene::load(p),
        None => scene::load_default(),
    }
}

impl SceneArgs {
    fn scene(&self) -> Result<Scene> {
        self.options.scene(&self.scene)
    }

    fn camera_override(&self) -> CameraOverride {
        self.options.camera_override()
    }
}

impl SceneOptions {
    /// What clap cannot check of one value alone: a camera needs its eye apart from its target.
    fn check(&self) -> Result<(), String> {
        match (self.eye, self.target) {
            (Some(eye), Some(target)) if (target - eye).try_normalize().is_none() => Err(format!(
                "--eye and --target are the same point {eye}: the camera has no view direction"
            )),
            _ => Ok(()),
        }
    }

    /// The scene at `path` (the default scene for None) with the command-line lights added.
    fn scene(&self, path: &Option<PathBuf>) -> Result<Scene> {
        let mut scene = load_scene(path)?;
        scene
            .lights
            .extend(self.light.iter().chain(&self.sun).cloned());
        for w in &scene.warnings {
            eprintln!("warning: {}: {w}", scene.source);
        }
        if scene.lights.is_empty() && scene.emissive_triangle_count() == 0 {
            bail!("{}: the scene has no lights and no emissive surfaces; add one with --light or --sun", scene.source);
        }
        Ok(scene)
    }

    fn camera_override(&self) -> CameraOverride {
        CameraOverride {
            select: self.camera.clone(),
            eye: self.eye,
            target: self.target,
            fov_deg: self.fov,
        }
    }
}

fn context(gpu: &DeviceArgs) -> Result<Arc<Context>> {
    let ctx = Context::new(&ContextOptions {
        validate: gpu.validate,
        device_index: gpu.device,
    })?;
    eprintln!(
        "device: {} ({}, Vulkan {})",
        ctx.info.name, ctx.info.kind, ctx.info.api_version
    );
    Ok(Arc::new(ctx))
}

/// With --validate, any validation message is a failure.
fn check_validation(ctx: &Context) -> Result<()> {
    let m = ctx.messages();
    if m.errors() + m.warnings() > 0 {
        bail!(
            "validation reported {} errors and {} warnings",
            m.errors(),
            m.warnings()
        );
    }
    Ok(())
}

impl ImageArgs {
    /// The PNG preview's path, when asked for one.
    fn png_path(&self) -> Option<PathBuf> {
        self.png.as_ref().map(|png| {
            png.clone()
                .unwrap_or_else(|| self.output.with_extension("png"))
        })
    }

    /// Fails before any rendering when a folder the images go to does not exist.
    fn check_folders(&self) -> Result<()> {
        for path in std::iter::once(self.output.clone()).chain(self.png_path()) {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            if let Some(dir) = dir.filter(|d| !d.is_dir()) {
                bail!(
                    "{}: the folder {} does not exist",
                    path.display(),
                    dir.display()
                );
            }
        }
        Ok(())
    }

    /// Writes the EXR and, when asked, the PNG preview of its radiance.
    fn write(&self, image: &photongi::output::Image) -> Result<()> {
        photongi::output::write_exr(&self.output, image)?;
        println!("wrote {}", self.output.display());
        if let Some(path) = self.png_path() {
            photongi::output::write_png_preview(
                &path,
                &image.rgb("")?,
                image.width,
                image.height,
                self.exposure,
            )?;
            println!("wrote {}", path.display());
        }
        Ok(())
    }
}

/// The scene with its command-line lights, and the camera to render it from (printed).
fn scene_and_camera(args: &SceneArgs) -> Result<(Scene, scene::Camera)> {
    let scene = args.scene()?;
    let camera = scene::choose_camera(&scene.cameras, &args.camera_override(), &scene.bounds)?;
    eprintln!(
        "scene: {} ({} triangles, {} lights); camera '{}' at {:.3?} looking {:.3?}, fov {:.1} deg",
        scene.source,
        scene.triangle_count(),
        scene.lights.len(),
        camera.name,
        camera.eye.to_array(),
        camera.forward.to_array(),
        camera.yfov.to_degrees()
    );
    Ok((scene, camera))
}

fn render(args: &RenderArgs) -> Result<()> {
    args.image.check_folders()?;
    let (scene, camera) = scene_and_camera(&args.scene)?;
    let ctx = context(&args.gpu)?;
    let settings = args.frame_settings();
    let binding = ctx.limits.max_storage_buffer_range as u64;
    eprint!("{}", analyse(&scene, &settings, Some(binding))?.describe());
    let mut renderer = Renderer::new(&ctx, &scene, &settings)?;
    let frame = renderer.render(&camera)?;
    args.image.write(&frame.image)?;
    let total: f64 = frame.timings.iter().filter_map(|t| t.ms).sum();
    for t in &frame.timings {
        match t.ms {
            Some(ms) => println!("  {:<12} {ms:9.3} ms", t.pass),
            None => println!("  {:<12}       n/a", t.pass),
        }
    }
    println!("  {:<12} {total:9.3} ms (GPU, {})", "total", ctx.info.name);
    if let Some(path) = &args.timings_json {
        let json = serde_json::json!({
            "device": ctx.info,
            "scene": scene.source,
            "width": args.image.width,
            "height": args.image.height,
            "passes": frame.timings,
            "total_ms": total,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    check_validation(&ctx)
}

fn reference(args: &ReferenceArgs) -> Result<()> {
    args.image.check_folders()?;
    let (scene, camera) = scene_and_camera(&args.scene)?;
    let ctx = context(&args.gpu)?;
    let gpu = SceneGpu::upload(&ctx, &scene)?;
    let integrator = args
        .integrator
        .unwrap_or_else(|| Integrator::for_scene(&scene));
    println!("integrator: {integrator:?}");
    let mut tracer =
        PathTracer::new(&ctx, args.image.width, args.image.height)?.with_integrator(integrator);
    let settings = PathTraceSettings {
        spp: args.spp,
        max_depth: args.max_depth,
        seed: args.seed,
    };
    let bar = indicatif::ProgressBar::new(args.spp as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} spp, {per_sec}, eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let result = tracer.render(&gpu, &camera, &settings, |done| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    args.image.write(&result.image)?;
    let paths = args.spp as f64 * args.image.width as f64 * args.image.height as f64;
    println!(
        "  {} spp in {wall:.2} s wall ({:.1} ms per spp), {:.2} M paths/s, {:.2} M rays/s, GPU {} ({})",
        args.spp,
        wall * 1e3 / args.spp as f64,
        paths / wall * 1e-6,
        result.rays as f64 / wall * 1e-6,
        result.gpu_ms.map_or("n/a".to_string(), |ms| format!("{ms:.1} ms")),
        ctx.info.name
    );
    check_validation(&ctx)
}

fn compare(args: &CompareArgs) -> Result<()> {
    let image = photongi::output::read_exr(&args.image)?;
    let reference = photongi::output::read_exr(&args.reference)?;
    if (image.width, image.height) != (reference.width, reference.height) {
        bail!(
            "{} is {}x{} but {} is {}x{}",
            args.image.display(),
            image.width,
            image.height,
            args.reference.display(),
            reference.width,
            reference.height
        );
    }
    let ref_layer = args.reference_layer.as_deref().unwrap_or(&args.layer);
    let ours = image
        .rgb(&args.layer)
        .with_context(|| args.image.display().to_string())?;
    let mut theirs = reference
        .rgb(ref_layer)
        .with_context(|| args.reference.display().to_string())?;
    if let Some(path) = &args.reference_minus {
        let minus = photongi::output::read_exr(path)?;
        if (minus.width, minus.height) != (reference.width, reference.height) {
            bail!(
                "{} is {}x{} but {} is {}x{}",
                path.display(),
                minus.width,
                minus.height,
                args.reference.display(),
                reference.width,
                reference.height
            );
        }
        let minus = minus.rgb("").with_context(|| path.display().to_string())?;
        for (t, m) in theirs.iter_mut().zip(minus) {
            (0..3).for_each(|c| t[c] -= m[c]);
        }
    }
    let metrics = photongi::metrics::compare(&ours, &theirs)?;
    let flip = photongi::metrics::flip_ldr(&ours, &theirs, image.width, image.height)?;
    let edges = photongi::metrics::edge_split(&ours, &theirs, image.width);
    let json = serde_json::json!({
        "image": args.image.display().to_string(),
        "reference": args.reference.display().to_string(),
        "layer": args.layer,
        "reference_layer": ref_layer,
        "reference_minus": args.reference_minus.as_ref().map(|p| p.display().to_string()),
        "width": image.width,
        "height": image.height,
        "rel_mse_eps": photongi::metrics::REL_MSE_EPS,
        "metrics": metrics,
        "edges": edges,
        "flip_mean": flip,
        "flip_variant": photongi::metrics::FLIP_VARIANT,
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    if let Some(path) = &args.error_png {
        let map = photongi::metrics::error_image(&ours, &theirs);
        photongi::output::write_png_rgb8(path, &map, image.width, image.height)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// WIDTHxHEIGHT, each 1..=16384.
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT"))?;
    let parse = |v: &str| match v.trim().parse::<u32>() {
        Ok(n) if (1..=16384).contains(&n) => Ok(n),
        _ => Err(format!("'{v}' in '{s}' is not a size in 1..=16384")),
    };
    Ok((parse(w)?, parse(h)?))
}

/// LGV cells along the longest side in 1..=256, or "auto" (`None`: the scene analysis chooses).
fn resolution_or_auto(s: &str) -> Result<Option<u32>, String> {
    match count_or_auto::<u32, 256>(s)? {
        Some(0) => Err("expected a count in 1..=256 or 'auto'".into()),
        r => Ok(r),
    }
}

/// A count in 0..=MAX, or "auto" (`None`).
fn count_or_auto<T: TryFrom<u32>, const MAX: u32>(s: &str) -> Result<Option<T>, String> {
    match s {
        "auto" => Ok(None),
        _ => s
            .parse::<u32>()
            .ok()
            .filter(|&n| n <= MAX)
            .and_then(|n| T::try_from(n).ok())
            .map(Some)
            .ok_or_else(|| format!("expected a count in 0..={MAX} or 'auto'")),
    }
}

fn bench(args: &BenchArgs) -> Result<()> {
    use photongi::bench::{bench, markdown, output_stem, plot, ReferenceSource, Sweep};
    if args.reference.is_some() && args.scenes.len() > 1 {
        bail!("--reference is one image: give one scene with it");
    }
    let ctx = context(&args.gpu)?;
    let sweep = Sweep {
        photons: args.photons.clone(),
        tracers: args.tracer.clone(),
        gathers: args.gather.clone(),
        lgv_resolutions: args.lgv_res.clone(),
        lgv_iterations: args.lgv_iterations.clone(),
        sslgv_radii: args.sslgv_radius.clone(),
        caustics: args.caustics.iter().map(|c| c.forced()).collect(),
        impostor_resolutions: args.impostor_res.clone(),
        probes: args.probes.clone(),
    };
    let source = match &args.reference {
        Some(path) => ReferenceSource::File(path.clone()),
        None => ReferenceSource::PathTraced {
            spp: args.reference_spp,
            cache: args.cache.clone().unwrap_or_else(|| args.out.join("cache")),
        },
    };
    let scenes: Vec<Option<PathBuf>> = if args.scenes.is_empty() {
        vec![None]
    } else {
        args.scenes.iter().cloned().map(Some).collect()
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for path in &scenes {
        let scene = args.options.scene(path)?;
        let camera = scene::choose_camera(
            &scene.cameras,
            &args.options.camera_override(),
            &scene.bounds,
        )?;
        // The scene's content decides the cached reference: its file's bytes (or the default scene's name).
        let key = match path {
            Some(p) => std::fs::read(p).with_context(|| p.display().to_string())?,
            None => scene.source.clone().into_bytes(),
        };
        let total: usize = args
            .sizes
            .iter()
            .map(|&(w, h)| Ok(sweep.runs(&scene, w, h)?.len()))
            .sum::<Result<usize>>()?;
        let bar = indicatif::ProgressBar::new(total as u64).with_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} runs {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(scene.source.clone());
        let mut runs = Vec::new();
        for &(width, height) in &args.sizes {
            let base = FrameSettings {
                width,
                height,
                shadow_resolution: args.shadow_res,
                shadows: args.shadows,
                samples_per_pixel: args.aa.unwrap_or(Quality::Interactive.samples_per_pixel()),
                ..FrameSettings::default()
            };
            runs.extend(bench(
                &ctx,
                &scene,
                &key,
                &camera,
                &base,
                &sweep,
                &source,
                args.frames,
                |_| bar.inc(1),
            )?);
        }
        bar.finish();
        let stem = output_stem(&args.out, &scene.source);
        let json = serde_json::json!({
            "scene": scene.source,
            "device": ctx.info,
            "runs": runs,
        });
        let json_path = stem.with_extension("json");
        std::fs::write(&json_path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", json_path.display()))?;
        let svg_path = stem.with_extension("svg");
        plot(&svg_path, &scene.source, &runs)?;
        let table = markdown(&scene.source, &ctx.info.name, &runs);
        let md_path = stem.with_extension("md");
        std::fs::write(&md_path, &table)
            .with_context(|| format!("writing {}", md_path.display()))?;
        println!("{table}");
        eprintln!(
            "wrote {}, {} and {}",
            json_path.display(),
            md_path.display(),
            svg_path.display()
        );
    }
    check_validation(&ctx)
}

fn preview(args: &PreviewArgs) -> Result<()> {
    let mut strips: Vec<(Vec<[f32; 3]>, u32, u32)> = Vec::new();
    for spec in &args.images {
        let (path, layer) = match spec.rsplit_once(".exr:") {
            Some((file, layer)) => (PathBuf::from(format!("{file}.exr")), layer),
            None => (PathBuf::from(spec), ""),
        };
        let image = photongi::output::read_exr(&path)?;
        let rgb = image
            .rgb(layer)
            .with_context(|| path.display().to_string())?;
        if let Some(&(_, w, h)) = strips.first() {
            if (w, h) != (image.width, image.height) {
                bail!(
                    "{} is {}x{}, the first image {w}x{h}",
                    path.display(),
                    image.width,
                    image.height
                );
            }
        }
        strips.push((rgb, image.width, image.height));
    }
    let (_, w, h) = strips[0];
    let n = strips.len() as u32;
    let mut joined = vec![[0.0f32; 3]; (w * n * h) as usize];
    for (i, (rgb, _, _)) in strips.iter().enumerate() {
        for y in 0..h {
            for x in 0..w {
                joined[(y * w * n + i as u32 * w + x) as usize] = rgb[(y * w + x) as usize];
            }
        }
    }
    photongi::output::write_png_preview(&args.output, &joined, w * n, h, args.exposure)?;
    println!("wrote {}", args.output.display());
    Ok(())
}

fn info(args: &InfoArgs) -> Result<()> {
    if args.devices {
        for (i, d) in Context::list_devices()?.iter().enumerate() {
            println!("{i}: {} ({})", d.0, d.1);
        }
        return Ok(());
    }
    let scene = load_scene(&args.scene)?;
    print!("{}", scene::describe(&scene));
    if !scene.lights.is_empty() || scene.emissive_triangle_count() > 0 {
        println!("with render's defaults (--quality interactive):");
        let settings = Quality::Interactive.settings(512, 512);
        for line in analyse(&scene, &settings, None)?.describe().lines() {
            println!("  {line}");
        }
    }
    if let Some(max_probes) = args.probes {
        let ctx = context(&args.gpu)?;
        let gpu = SceneGpu::upload(&ctx, &scene)?;
        let lights = gpu.light_cube_centres();
        let placement =
            scene::probes::place_probes(&ctx, &gpu, &scene, &lights, max_probes as usize, 0.99)?;
        let samples = scene::probes::surface_samples(&scene, scene::probes::PLACEMENT_SAMPLES, 1);
        let (alone, _) = scene::probes::coverage(&ctx, &gpu, &lights, &samples)?;
        println!(
            "probe coverage (fraction of surface area seen from some probe, {} samples):",
            samples.len()
        );
        println!(
            "  light probes alone ({}): {:.3}",
            lights.len(),
            alone.fraction
        );
        println!(
            "  with {} scene probes placed: {:.3}",
            placement.probes.len() - lights.len(),
            placement.coverage.fraction
        );
        for p in &placement.probes[lights.len()..] {
            println!("    probe at {:.3?}", p.to_array());
        }
        check_validation(&ctx)?;
    }
    Ok(())
}

impl ProbeArgs {
    /// The probe plan, `preset`'s numbers where none are given.
    fn plan(&self, preset: &ProbePlan) -> ProbePlan {
        ProbePlan {
            given: self.probe.clone(),
            extra: self.probes.map_or(preset.extra, |n| n as usize),
            coverage: self.coverage.unwrap_or(preset.coverage),
        }
    }

    /// The scene probes (given, then placed) and the impostors of `res` texels per face at the lights and at
    /// them; prints coverage.
    fn impostors(
        &self,
        ctx: &Arc<Context>,
        gpu: &SceneGpu,
        scene: &Scene,
        res: u32,
        tracing: &TracerSettings,
    ) -> Result<Impostors> {
        let plan = self.plan(&ProbePlan::default());
        let refractors = scene::analysis::refractor_cubes(scene, tracing);
        let placement = scene::probes::scene_probes(
            ctx,
            gpu,
            scene,
            &refractors,
            &self.probe,
            plan.extra,
            plan.coverage,
        )?;
        eprintln!(
            "probes: {} at lights, {} inside refracting bodies, {} given, {} placed; surface coverage {:.3} \
             ({} samples)",
            gpu.cube_count(),
            placement.refractors,
            placement.given,
            placement.placed,
            placement.coverage.fraction,
            placement.coverage.samples
        );
        Impostors::new(ctx, gpu, &placement.probes, res)
    }
}

fn photons(args: &PhotonsArgs) -> Result<()> {
    let (scene, camera) = scene_and_camera(&args.scene)?;
    let ctx = context(&args.gpu)?;
    let gpu = SceneGpu::upload(&ctx, &scene)?;
    let impostors = args.probes.impostors(
        &ctx,
        &gpu,
        &scene,
        args.impostor_res,
        &args.tracing.settings(Tracer::Fan),
    )?;
    let tolerance = args.tolerance * scene.bounds.radius().max(1e-3);
    println!(
        "{:<8} {:>13} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "tracer",
        "impostors ms",
        "trace ms",
        "segments",
        "BVH share",
        "fetch/seg",
        "accuracy",
        "false",
        "misses"
    );
    let mut reports = Vec::new();
    for &tracer in &args.tracer {
        let settings = PhotonSettings {
            photons: args.photons,
            max_bounces: args.max_bounces,
            seed: args.seed,
            tracing: args.tracing.settings(tracer),
            batch: None,
        };
        let (report, photons) = photongi::tracing::report::measure(
            &ctx,
            &gpu,
            &scene,
            &impostors,
            &settings,
            args.compare_exact.then_some(tolerance),
        )?;
        let ms = |v: Option<f64>| v.map_or("n/a".into(), |v| format!("{v:.3}"));
        let share = |f: fn(&photongi::tracing::accuracy::HitAccuracy) -> f64| {
            report
                .accuracy
                .as_ref()
                .map_or("-".into(), |a| format!("{:.4}", f(a)))
        };
        println!(
            "{:<8} {:>13} {:>10} {:>10} {:>9.4} {:>9.1} {:>9} {:>9} {:>9}",
            report.tracer,
            ms(report.impostors_ms),
            ms(report.trace_ms),
            report.segments,
            report.fallback_share,
            report.fetches_per_segment,
            share(|a| a.hit_accuracy),
            share(|a| a.false_hits),
            share(|a| a.misses)
        );
        if let Some(prefix) = &args.png_prefix {
            let size = args.png_size;
            let image = photongi::tracing::report::photon_hit_image(
                &ctx, &gpu, &photons, &camera, size, size,
            )?;
            let path = PathBuf::from(format!("{prefix}-{}.png", report.tracer));
            photongi::output::write_png_preview(&path, &image, size, size, 0.0)?;
            eprintln!("wrote {}", path.display());
        }
        reports.push(report);
    }
    println!(
        "device: {}; {} photons, {} cubes of {}^2 texels per face",
        ctx.info.name,
        args.photons,
        impostors.cube_count(),
        args.impostor_res
    );
    if let Some(path) = &args.json {
        let tracers: serde_json::Map<String, serde_json::Value> = reports
            .iter()
            .map(|r| {
                let a = r.accuracy.as_ref();
                (
                    r.tracer.to_string(),
                    serde_json::json!({
                        "impostors_ms": r.impostors_ms,
                        "trace_ms": r.trace_ms,
                        "segments": r.segments,
                        "fallback_share": r.fallback_share,
                        "fetches_per_segment": r.fetches_per_segment,
                        "hit_accuracy": a.map(|a| a.hit_accuracy),
                        "false_hits": a.map(|a| a.false_hits),
                        "misses": a.map(|a| a.misses),
                    }),
                )
            })
            .collect();
        let json = serde_json::json!({
            "device": ctx.info,
            "scene": scene.source,
            "photons": args.photons,
            "max_bounces": args.max_bounces,
            "cubes": impostors.cube_count(),
            "impostor_res": args.impostor_res,
            "tolerance": args.compare_exact.then_some(tolerance),
            "tracers": tracers,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    check_validation(&ctx)
}

impl Command {
    /// The scene options of the commands that render.
    fn scene_options(&self) -> Option<&SceneOptions> {
        match self {
            Command::Render(a) => Some(&a.scene.options),
            Command::Reference(a) => Some(&a.scene.options),
            Command::Photons(a) => Some(&a.scene.options),
            Command::Bench(a) => Some(&a.options),
            Command::Compare(_) | Command::Info(_) | Command::Preview(_) => None,
        }
    }
}

fn main() {
    let cli = Cli::parse();
    if let Some(Err(message)) = cli.command.scene_options().map(SceneOptions::check) {
        Cli::command()
            .error(clap::error::ErrorKind::ArgumentConflict, message)
            .exit();
    }
    let result = match &cli.command {
        Command::Render(a) => render(a),
        Command::Reference(a) => reference(a),
        Command::Compare(a) => compare(a),
        Command::Info(a) => info(a),
        Command::Photons(a) => photons(a),
        Command::Preview(a) => preview(a),
        Command::Bench(a) => bench(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn vectors_and_fov_parse_or_explain() {
        assert_eq!(parse_vec3("1,-2, 3.5").unwrap(), Vec3::new(1.0, -2.0, 3.5));
        assert!(parse_vec3("1,2").unwrap_err().contains("X,Y,Z"));
        assert!(parse_vec3("1,nan,2").is_err() && parse_vec3("0,1e30,0").is_err());
        assert!(parse_fov("0").is_err() && parse_fov("180").is_err() && parse_fov("39.3").is_ok());
    }

    #[test]
    fn png_path_defaults_next_to_the_exr() {
        let cli = Cli::try_parse_from(["photongi", "render", "-o", "x/y.exr", "--png"]).unwrap();
        let Command::Render(r) = cli.command else {
            panic!("render")
        };
        assert_eq!(r.image.png, Some(None));
    }
}
