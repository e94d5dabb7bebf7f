//! `preview`: the tone-mapped PNG of EXR layers, side by side.

use super::parse_exposure;
use anyhow::{bail, Context as _, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct PreviewArgs {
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

pub(crate) fn preview(args: &PreviewArgs) -> Result<()> {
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
