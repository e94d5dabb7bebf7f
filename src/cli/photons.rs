//! `photons`: each tracer's photons, timed and, with --compare-exact, checked against exact tracing.

use super::{
    check_validation, context, parse_positive, scene_and_camera, DeviceArgs, ProbeArgs, SceneArgs,
    TracerArgs,
};
use anyhow::{Context as _, Result};
use clap::Args;
use photongi::passes::photons::{PhotonSettings, Tracer};
use photongi::scene::gpu::SceneGpu;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct PhotonsArgs {
    #[command(flatten)]
    pub(crate) scene: SceneArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
    #[command(flatten)]
    probes: ProbeArgs,
    /// Tracers to run, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "fan,yao2010,pyramid,exact"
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

pub(crate) fn photons(args: &PhotonsArgs) -> Result<()> {
    let (scene, camera) = scene_and_camera(&args.scene)?;
    let ctx = context(&args.gpu)?;
    let gpu = SceneGpu::upload(&ctx, &scene)?;
    let impostors = args.probes.impostors(
        &ctx,
        &gpu,
        &scene,
        args.impostor_res,
        &args.tracing.settings(Tracer::Fan),
        args.tracer.iter().any(|t| t.reads_pyramid()),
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
            // --tolerance (a share of the scene radius) and the distance it makes.
            "tolerance": args.compare_exact.then_some(args.tolerance),
            "tolerance_m": args.compare_exact.then_some(tolerance),
            "tracers": tracers,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    check_validation(&ctx)
}
