//! `bench`: speed against error over a sweep of settings, written as JSON, markdown and SVG.

use super::render::CausticsArg;
use super::{
    check_validation, context, parse_positive, parse_samples_per_pixel, DeviceArgs, SceneOptions,
};
use anyhow::{bail, Context as _, Result};
use clap::{Args, ValueEnum as _};
use photongi::frame::{FrameSettings, Gather, ShadowTest};
use photongi::passes::photons::Tracer;
use photongi::scene::{self, analysis::Quality};
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// glTF files (default: the embedded default scene).
    scenes: Vec<PathBuf>,
    #[command(flatten)]
    pub(crate) options: SceneOptions,
    #[command(flatten)]
    gpu: DeviceArgs,
    /// Reference EXR (one scene only); default: the path tracer at --reference-spp, cached in OUT/cache.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Samples per pixel of the path-traced reference (without --reference).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    reference_spp: u32,
    /// Swept: image sizes, WIDTHxHEIGHT (each with its own reference).
    #[arg(long, value_delimiter = ',', default_value = "128x128", value_parser = parse_size)]
    sizes: Vec<(u32, u32)>,
    /// Texels per side of each light's shadow cube-map face with `--shadows maps`, as `render --shadow-res`
    /// [default: the interactive preset's].
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=8192))]
    shadow_res: Option<u32>,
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

pub(crate) fn bench(args: &BenchArgs) -> Result<()> {
    use photongi::bench::{bench, markdown, output_stem, plot, ReferenceSource, Sweep};
    if let Some(path) = &args.reference {
        if args.scenes.len() > 1 {
            bail!("--reference is one image: give one scene with it");
        }
        // Checked before any run, not after the first size's runs.
        if args.sizes.len() > 1 {
            bail!(
                "{}: --reference is one image of one size: give one --sizes with it",
                path.display()
            );
        }
    }
    // Each scene's outputs are named by its file's stem: two of one name would write over each other.
    let mut stems = std::collections::HashSet::new();
    for path in &args.scenes {
        if !stems.insert(output_stem(&args.out, &path.to_string_lossy())) {
            bail!(
                "{}: another scene of that file name writes the same {}.json, .md and .svg (bench each in an \
                 --out of its own)",
                path.display(),
                output_stem(&args.out, &path.to_string_lossy()).display()
            );
        }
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
        // What every run shares, in the outputs too (runs at another --aa or --shadows told apart).
        let fixed = |(width, height)| FrameSettings {
            width,
            height,
            shadow_resolution: args.shadow_res.unwrap_or(
                Quality::Interactive
                    .settings(width, height)
                    .shadow_resolution,
            ),
            shadows: args.shadows,
            samples_per_pixel: args.aa.unwrap_or(Quality::Interactive.samples_per_pixel()),
            penumbra_batches: Quality::Interactive.samples_per_pixel(),
            ..FrameSettings::default()
        };
        for &(width, height) in &args.sizes {
            let base = fixed((width, height));
            runs.extend(bench(
                &ctx,
                &scene,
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
        let shared = fixed(args.sizes[0]);
        let shadows = shared
            .shadows
            .to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_string());
        let reference = match &args.reference {
            Some(path) => serde_json::json!({ "file": path.display().to_string() }),
            None => serde_json::json!({ "path_traced_spp": args.reference_spp }),
        };
        let json = serde_json::json!({
            "scene": scene.source,
            "device": ctx.info,
            "build": env!("PHOTONGI_GIT_REVISION"),
            "settings": {
                "sizes": args.sizes,
                "shadows": shadows,
                "shadow_resolution": shared.shadow_resolution,
                "samples_per_pixel": shared.samples_per_pixel,
                "penumbra_batches": shared.penumbra_batches,
                "timed_frames": args.frames,
                "reference": reference,
            },
            "runs": runs,
        });
        let json_path = stem.with_extension("json");
        std::fs::write(&json_path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", json_path.display()))?;
        let svg_path = stem.with_extension("svg");
        plot(&svg_path, &scene.source, &runs)?;
        let every_run = format!(
            "{shadows} shadows{}, {} sub-pixel samples, {} penumbra batches, median of {} frames; reference: {}",
            match shared.shadows {
                ShadowTest::Maps => format!(" ({} texels a side)", shared.shadow_resolution),
                ShadowTest::Rays => String::new(),
            },
            shared.samples_per_pixel,
            shared.penumbra_batches,
            args.frames,
            match &args.reference {
                Some(path) => path.display().to_string(),
                None => format!("the path tracer at {} spp", args.reference_spp),
            }
        );
        let table = markdown(&scene.source, &ctx.info.name, &every_run, &runs);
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
