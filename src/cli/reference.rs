//! `reference`: the path-traced ground truth, with the same scene, camera, size and layers as `render`.

use super::{check_validation, context, scene_and_camera, DeviceArgs, ImageArgs, SceneArgs};
use anyhow::Result;
use clap::Args;
use photongi::passes::pathtrace::{Integrator, PathTraceSettings, PathTracer};
use photongi::scene::gpu::SceneGpu;

#[derive(Args)]
pub(crate) struct ReferenceArgs {
    #[command(flatten)]
    pub(crate) scene: SceneArgs,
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

pub(crate) fn reference(args: &ReferenceArgs) -> Result<()> {
    args.image.check_folders(None)?;
    let (scene, camera) = scene_and_camera(&args.scene)?;
    let ctx = context(&args.gpu)?;
    let gpu = SceneGpu::upload(&ctx, &scene)?;
    let integrator = args
        .integrator
        .unwrap_or_else(|| Integrator::for_scene(&scene));
    println!("integrator: {integrator:?}");
    let mut tracer = PathTracer::new(&ctx, args.image.pixels.width, args.image.pixels.height)?
        .with_integrator(integrator);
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
    let paths = args.spp as f64 * args.image.pixels.width as f64 * args.image.pixels.height as f64;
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
