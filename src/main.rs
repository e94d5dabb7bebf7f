//! The photongi command line: `render` a glTF scene to EXR (+ PNG preview), `info` about a scene or devices.

mod cli;

use clap::{CommandFactory, Parser, Subcommand};
use cli::{animate, bench, compare, info, photons, preview, reference, render, SceneOptions};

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
    Render(Box<render::RenderArgs>),
    /// Render a sequence of frames of the scene's glTF animation (or of a still scene) with one frame loop:
    /// DIR/frame_0000.exr, ... with the render options, DIR/timings.json of per-frame GPU times per pass, and a
    /// summary (median and 95th percentile frame time, frames per second, first-frame overhead).
    Animate(Box<animate::AnimateArgs>),
    /// Render the ground truth with the GPU path tracer: same scene, camera, lights, size and AOV layers as
    /// `render` (`indirect`: everything but emission, one-bounce direct light and caustics; `caustics`: paths
    /// E D S+ L).
    Reference(Box<reference::ReferenceArgs>),
    /// Compare an EXR with a reference EXR: prints JSON (relMSE, SMAPE, RMSE, mean luminances, FLIP).
    Compare(compare::CompareArgs),
    /// Print what a scene contains (triangles, materials, lights, emitters, cameras, bounds, extensions),
    /// or the Vulkan devices with --devices.
    Info(info::InfoArgs),
    /// Trace photons with each tracer (fan, yao2010, exact) and print per tracer: GPU ms of impostors and
    /// tracing, segments, impostor fetches per segment and, with --compare-exact, hit accuracy on the same rays;
    /// with --png-prefix, writes a PNG of the photon hits the camera sees per tracer.
    Photons(Box<photons::PhotonsArgs>),
    /// Write the PNG preview of an EXR layer (the tone mapping of `render --png`), side by side for several.
    Preview(preview::PreviewArgs),
    /// Speed against error: render every combination of the swept settings, time each pass, measure the error
    /// against a reference and against the path tracer given the same GPU time; writes JSON and markdown.
    Bench(Box<bench::BenchArgs>),
}

impl Command {
    /// The scene options of the commands that render.
    fn scene_options(&self) -> Option<&SceneOptions> {
        match self {
            Command::Render(a) => Some(&a.scene.options),
            Command::Animate(a) => Some(&a.scene.options),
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
    if let Command::Animate(a) = &cli.command {
        if let Err(message) = a.check() {
            Cli::command()
                .error(clap::error::ErrorKind::ArgumentConflict, message)
                .exit();
        }
    }
    let result = match &cli.command {
        Command::Render(a) => render::render(a),
        Command::Animate(a) => animate::animate(a),
        Command::Reference(a) => reference::reference(a),
        Command::Compare(a) => compare::compare(a),
        Command::Info(a) => info::info(a),
        Command::Photons(a) => photons::photons(a),
        Command::Preview(a) => preview::preview(a),
        Command::Bench(a) => bench::bench(a),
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
}
