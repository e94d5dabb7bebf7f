//! `compare`: the error metrics of an EXR against a reference EXR, printed as JSON.

use anyhow::{bail, Context as _, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct CompareArgs {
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

/// An EXR whose samples are all finite: one NaN or infinite sample would make every metric NaN.
/// The EXR at `path`, its layer `layer` checked for finite samples: the others are not compared (another
/// renderer's depth layer may hold infinities for the background).
fn read_finite(path: &std::path::Path, layer: &str) -> Result<photongi::output::Image> {
    let image = photongi::output::read_exr(path)?;
    let compared = photongi::output::Image {
        width: image.width,
        height: image.height,
        layers: image
            .layers
            .iter()
            .filter(|l| l.name == layer)
            .cloned()
            .collect(),
    };
    compared
        .validate()
        .with_context(|| format!("{}: metrics need finite samples", path.display()))?;
    Ok(image)
}

pub(crate) fn compare(args: &CompareArgs) -> Result<()> {
    let ref_layer = args.reference_layer.as_deref().unwrap_or(&args.layer);
    let image = read_finite(&args.image, &args.layer)?;
    let reference = read_finite(&args.reference, ref_layer)?;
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
    let ours = image
        .rgb(&args.layer)
        .with_context(|| args.image.display().to_string())?;
    let mut theirs = reference
        .rgb(ref_layer)
        .with_context(|| args.reference.display().to_string())?;
    if let Some(path) = &args.reference_minus {
        let minus = read_finite(path, "")?;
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
