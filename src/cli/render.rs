//! `render`: the scene with photon-traced global illumination, to a linear HDR EXR with AOV layers.

use super::{
    check_validation, context, parse_positive, parse_samples_per_pixel, scene_and_camera,
    DeviceArgs, ImageArgs, ProbeArgs, SceneArgs, TracerArgs,
};
use anyhow::{Context as _, Result};
use clap::Args;
use photongi::frame::{FrameSettings, Gather, GiSettings, Renderer, ShadowTest};
use photongi::passes::lgv::LgvSettings;
use photongi::passes::photons::{PhotonSettings, Tracer};
use photongi::passes::sslgv::SslgvSettings;
use photongi::scene::analysis::{analyse, Quality};
use photongi::stopwatch::Stopwatch;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct RenderArgs {
    #[command(flatten)]
    pub(crate) scene: SceneArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
    #[command(flatten)]
    image: ImageArgs,
    #[command(flatten)]
    pub(crate) frame: FrameArgs,
    /// Write per-pass GPU milliseconds as JSON.
    #[arg(long)]
    timings_json: Option<PathBuf>,
}

/// The options of a frame: quality preset, shadows, photons, tracer, gatherer, grids and probes (`render` and
/// `animate` share them).
#[derive(Args)]
pub(crate) struct FrameArgs {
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
    /// Batches of shadow rays to the emitters and the environment where a pixel's first batch finds them partly
    /// blocked: in a penumbra, N times the rays of one batch at the pixel's first sample, whatever `--aa` is
    /// (a penumbra's noise falls as 1 / sqrt(N); `info` says the rays of a batch) [preset: 1, 4, 16].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    penumbra_batches: Option<u32>,
    /// Shade highlights with the lobes as they are: no geometric specular antialiasing (by default GGX lobes
    /// are widened by how much the normal varies within each sample's share of the pixel).
    #[arg(long)]
    no_specular_aa: bool,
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
    /// density over the surface their light lands on, 16 for `lpv`].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    lgv_res: Option<u32>,
    /// LGV propagation steps of `--gather lpv` (default: the grid's cells along its longest side).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1024))]
    lgv_iterations: Option<u32>,
    /// `--gather lpv`: propagate without the geometry volume's occlusion.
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
pub(super) enum CausticsArg {
    Auto,
    On,
    Off,
}

impl CausticsArg {
    /// [`GiSettings::caustic_passes`]: `None` leaves it to the scene analysis.
    pub(super) fn forced(self) -> Option<bool> {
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

impl FrameArgs {
    /// The options given that the chosen gatherer does not read, one line each for a warning (they were
    /// silently ignored: an unchanged image with no word why).
    pub(crate) fn unused_options(&self) -> Vec<String> {
        use clap::ValueEnum as _;
        let gather = self.gather;
        let name = gather
            .to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_string());
        let unused = |given: bool, option: &str, read_by: &str| {
            given.then(|| {
                format!("{option} has no effect with --gather {name} (it is read by {read_by})")
            })
        };
        let lpv = gather == GatherArg::Lpv;
        let none = gather == GatherArg::None;
        [
            unused(
                self.lgv_iterations.is_some() && !lpv,
                "--lgv-iterations",
                "--gather lpv",
            ),
            unused(self.no_occlusion && !lpv, "--no-occlusion", "--gather lpv"),
            unused(
                self.splat_radius.is_some() && gather != GatherArg::Splat,
                "--splat-radius",
                "--gather splat",
            ),
            unused(none && self.photons.is_some(), "--photons", "the gatherers"),
            unused(
                none && self.lgv_res.is_some(),
                "--lgv-res",
                "the grid gatherers",
            ),
            unused(
                none && self.impostor_res.is_some(),
                "--impostor-res",
                "the photon tracers",
            ),
            unused(
                none && self.caustics == CausticsArg::On,
                "--caustics on",
                "the gatherers",
            ),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// The --quality preset for `width` x `height` with the options given on top.
    pub(crate) fn frame_settings(&self, width: u32, height: u32) -> FrameSettings {
        let gather = match self.gather {
            GatherArg::Lgv => Some(Gather::Lgv),
            GatherArg::LgvSh => Some(Gather::LgvSh),
            GatherArg::Lpv => Some(Gather::Lpv),
            GatherArg::Splat => Some(Gather::Splat),
            GatherArg::None => None,
        };
        let preset = self.quality.settings(width, height);
        let gi = preset.gi.clone().unwrap_or_default();
        FrameSettings {
            shadow_resolution: self.shadow_res.unwrap_or(preset.shadow_resolution),
            shadows: self.shadows,
            samples_per_pixel: self.aa.unwrap_or(preset.samples_per_pixel),
            penumbra_batches: self.penumbra_batches.unwrap_or(preset.penumbra_batches),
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

pub(crate) fn render(args: &RenderArgs) -> Result<()> {
    args.image.check_folders(args.timings_json.as_deref())?;
    let mut watch = Stopwatch::new();
    let (scene, camera) = scene_and_camera(&args.scene)?;
    watch.lap("load");
    let ctx = context(&args.gpu)?;
    watch.lap("device");
    let settings = args
        .frame
        .frame_settings(args.image.pixels.width, args.image.pixels.height);
    for line in args.frame.unused_options() {
        eprintln!("warning: {line}");
    }
    let binding = ctx.limits.max_storage_buffer_range as u64;
    let analysis = analyse(&scene, &settings, Some(binding))?;
    eprint!("{}", analysis.describe());
    watch.lap("analysis");
    let mut renderer = Renderer::analysed(&ctx, &scene, &settings, &analysis)?;
    watch.extend(&renderer.setup);
    let frame = renderer.render(&camera)?;
    watch.extend(&frame.host);
    args.image.write(&frame.image)?;
    watch.lap("write");
    let total: f64 = frame.timings.iter().filter_map(|t| t.ms).sum();
    for t in &frame.timings {
        match t.ms {
            Some(ms) => println!("  {:<12} {ms:9.3} ms", t.pass),
            None => println!("  {:<12}       n/a", t.pass),
        }
    }
    println!("  {:<12} {total:9.3} ms (GPU, {})", "total", ctx.info.name);
    // Setting up for the frame, not the frame: printed apart from its total.
    for t in &renderer.setup_gpu {
        if let Some(ms) = t.ms {
            println!("  setup (GPU, before the frame): {} {ms:.3} ms", t.pass);
        }
    }
    let phases: Vec<String> = watch
        .phases
        .iter()
        .map(|p| format!("{} {:.0}", p.phase, p.ms))
        .collect();
    // "frame" holds the GPU's work and the waits for it; the rest is the host's alone.
    println!(
        "  host (wall ms): {}; total {:.0}",
        phases.join(", "),
        watch.total_ms()
    );
    if let Some(path) = &args.timings_json {
        let json = serde_json::json!({
            "device": ctx.info,
            "scene": scene.source,
            "width": args.image.pixels.width,
            "height": args.image.pixels.height,
            "passes": frame.timings,
            "total_ms": total,
            "setup_passes": renderer.setup_gpu,
            "host": watch.phases,
            "host_total_ms": watch.total_ms(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    check_validation(&ctx)
}

#[cfg(test)]
mod tests {
    use crate::{Cli, Command};
    use clap::Parser;

    #[test]
    fn png_path_defaults_next_to_the_exr() {
        let cli = Cli::try_parse_from(["photongi", "render", "-o", "x/y.exr", "--png"]).unwrap();
        let Command::Render(r) = cli.command else {
            panic!("render")
        };
        assert_eq!(r.image.png, Some(None));
    }
}
