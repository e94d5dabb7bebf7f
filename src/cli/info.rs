//! `info`: what a scene contains (and, with --probes, how much of it the probes see), or the Vulkan devices.

use super::{check_validation, context, load_scene, DeviceArgs, EnvironmentArgs};
use anyhow::Result;
use clap::Args;
use photongi::scene;
use photongi::scene::analysis::{analyse, Quality};
use photongi::scene::gpu::SceneGpu;
use photongi::vk::Context;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct InfoArgs {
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
    environment: EnvironmentArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
}

pub(crate) fn info(args: &InfoArgs) -> Result<()> {
    if args.devices {
        for (i, d) in Context::list_devices()?.iter().enumerate() {
            println!("{i}: {} ({})", d.0, d.1);
        }
        return Ok(());
    }
    let mut scene = load_scene(&args.scene, None)?;
    scene.environment = args.environment.environment()?;
    print!("{}", scene::describe(&scene));
    if !scene.lights.is_empty()
        || scene.emissive_triangle_count() > 0
        || scene.environment.is_some()
    {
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
