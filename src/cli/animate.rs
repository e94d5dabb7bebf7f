//! `animate`: a sequence of frames of a scene's glTF animation rendered by one frame loop. The renderer (its
//! pipelines, layouts and buffers) is made once, sized for the whole sequence; per frame what depends on where
//! things are is rewritten (vertices, BVH, lights, emitters, cell areas) and every pass runs again: shadow maps, impostors,
//! photons, grids. Posing the next frame (with its BVH and cell areas) and writing the last one's files run on
//! their own threads beside it.

use super::render::FrameArgs;
use super::{check_validation, context, parse_non_negative, DeviceArgs, PixelArgs, SceneArgs};
use anyhow::{bail, Context as _, Result};
use clap::Args;
use photongi::frame::{MovedScene, Renderer};
use photongi::metrics::{flicker, Flicker};
use photongi::scene::analysis::analyse;
use photongi::scene::animation::Pose;
use photongi::scene::light_power::{footprint_radius, ScenePower};
use photongi::scene::{self, Bounds, Light, Motion, Scene, SceneFile};
use photongi::vk::PassTiming;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Instant;

#[derive(Args)]
pub(crate) struct AnimateArgs {
    #[command(flatten)]
    pub(crate) scene: SceneArgs,
    #[command(flatten)]
    gpu: DeviceArgs,
    /// Folder for the frames (frame_0000.exr, ...: radiance and AOV layers as `render` writes them) and
    /// timings.json; made if missing.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    pixels: PixelArgs,
    /// Also write each frame's tone-mapped PNG preview (frame_0000.png, ...).
    #[arg(long)]
    png: bool,
    /// Frames per second of animation time.
    #[arg(long, default_value_t = 24.0, value_parser = parse_fps)]
    fps: f32,
    /// Time of the first frame, seconds [default: the animation's start; 0 without one].
    #[arg(long, value_parser = parse_non_negative)]
    start: Option<f32>,
    /// Time of the last frame at most, seconds [default: the animation's end].
    #[arg(long, value_parser = parse_non_negative, conflicts_with = "frames")]
    end: Option<f32>,
    /// Frames to render from --start at --fps [default: through --end]; a scene without animations renders
    /// this many frames of its still pose.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES as i64))]
    frames: Option<u32>,
    #[command(flatten)]
    frame: FrameArgs,
}

fn parse_fps(s: &str) -> Result<f32, String> {
    super::number(
        s,
        |v| v > 0.0 && v <= 10_000.0,
        "frames per second in (0, 10000]",
    )
}

/// Most frames a sequence may have.
const MAX_FRAMES: u32 = 100_000;

/// The times of a sequence's frames: from `start` at `fps`, `frames` of them or as many as reach `end`; an
/// error beyond [`MAX_FRAMES`].
pub(crate) fn frame_times(
    start: f32,
    end: Option<f32>,
    frames: Option<u32>,
    fps: f32,
) -> Result<Vec<f32>> {
    let count = match (frames, end) {
        (Some(n), _) => n as f64,
        // The end included when a frame falls on it (within rounding).
        (None, Some(end)) => ((end - start).max(0.0) as f64 * fps as f64 + 1e-3).floor() + 1.0,
        (None, None) => 1.0,
    };
    if count > MAX_FRAMES as f64 {
        bail!(
            "{count} frames from {start} s at {fps} fps; at most {MAX_FRAMES} (use --frames, --end or --fps)"
        );
    }
    Ok((0..count as u32).map(|k| start + k as f32 / fps).collect())
}

/// One frame's measurements.
#[derive(serde::Serialize)]
struct FrameTiming {
    frame: usize,
    time: f32,
    /// From the end of the frame before (for the first: the start of the loop) to this frame's image on the
    /// host: what the loop takes per frame.
    wall_ms: f64,
    /// Of it, waiting for the pose and uploading what moved.
    update_ms: f64,
    /// Posing it and building its buffers on the host (the BVH, the cell areas), beside the frame before's GPU
    /// work.
    prepare_ms: f64,
    /// Sum of its passes' GPU times.
    gpu_ms: f64,
    passes: Vec<PassTiming>,
    /// After the frame before, where the motion does not reach ([`flicker`]; none for the first frame, or where
    /// everything moved).
    flicker: Option<Flicker>,
}

/// The value below which `share` of the sorted values lie (nearest rank).
fn percentile(sorted: &[f64], share: f64) -> f64 {
    let rank = ((share * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

impl AnimateArgs {
    /// What clap cannot check: a sequence is not posed at one time.
    pub(crate) fn check(&self) -> Result<(), String> {
        match self.scene.options.time {
            Some(_) => Err(
                "--time poses a still frame: give animate's sequence with --start, --end or --frames".into(),
            ),
            None => Ok(()),
        }
    }
}

pub(crate) fn animate(args: &AnimateArgs) -> Result<()> {
    let options = &args.scene.options;
    let setup_started = Instant::now();
    let mut file = match &args.scene.scene {
        Some(path) => SceneFile::open(path)?,
        None => SceneFile::embedded_default()?,
    };
    let named = Pose {
        animation: options.animation.clone(),
        time: 0.0,
    };
    let range = file.animation_range(&named)?;
    let times = match range {
        Some((start, end)) => frame_times(
            args.start.unwrap_or(start),
            args.end.or(Some(end)),
            args.frames,
            args.fps,
        )?,
        None if options.animation.is_some() => {
            bail!("--animation: the scene has no animations")
        }
        None => match args.frames {
            Some(_) => frame_times(args.start.unwrap_or(0.0), None, args.frames, args.fps)?,
            None => bail!(
                "the scene has no animations: give --frames N to render N frames of its still pose"
            ),
        },
    };
    let pose_at = |time: f32| {
        range.map(|_| Pose {
            animation: options.animation.clone(),
            time,
        })
    };

    // Everything is sized once for the whole sequence: the grids span where the scene goes at any frame, and
    // the gatherers' sums hold the most light any frame emits.
    let mut scene = options.complete(file.scene(pose_at(times[0]).as_ref())?)?;
    let extra_lights: Vec<Light> = options.extra_lights().collect();
    let later_poses: Vec<Pose> = match times.len() > 1 {
        true => times[1..]
            .iter()
            .filter_map(|&time| pose_at(time))
            .collect(),
        false => Vec::new(),
    };
    // Each pose's power within the sequence's bounds, which it is rendered with: a sun's and a sky's power is
    // what falls on the disc the photons start from, which the bounds size. So each pose (posed once here) keeps
    // what its power needs, its lights and its emitters' power, until the bounds are known.
    let mut pose_lights = vec![(scene.lights.clone(), ScenePower::emissive_of(&scene))];
    let mut posed = scene.clone();
    for pose in &later_poses {
        let motion = file.motion(pose)?;
        scene.bounds.grow(motion.bounds.min);
        scene.bounds.grow(motion.bounds.max);
        move_scene(&mut posed, motion, &extra_lights);
        pose_lights.push((posed.lights.clone(), ScenePower::emissive_of(&posed)));
    }
    let footprint = footprint_radius(&scene.bounds);
    let most_power = pose_lights
        .iter()
        .map(|(lights, emissive)| {
            let power = ScenePower::with(lights, *emissive, scene.environment.as_ref(), footprint);
            power.total().max_element()
        })
        .fold(0.0, f32::max);
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("creating the folder {}", args.output.display()))?;
    let ctx = context(&args.gpu)?;
    let settings = args
        .frame
        .frame_settings(args.pixels.width, args.pixels.height);
    for line in args.frame.unused_options() {
        eprintln!("warning: {line}");
    }
    let binding = ctx.limits.max_storage_buffer_range as u64;
    let analysis = analyse(&scene, &settings, Some(binding))?;
    eprint!("{}", analysis.describe());
    let mut renderer =
        Renderer::for_sequence(&ctx, &scene, &settings, most_power, Some(&analysis))?;
    let setup_ms = setup_started.elapsed().as_secs_f64() * 1e3;
    eprintln!(
        "scene: {} ({} triangles, {} lights); {} frames from {:.3} s at {} fps",
        scene.source,
        scene.triangle_count(),
        scene.lights.len(),
        times.len(),
        times[0],
        args.fps
    );

    let bar = indicatif::ProgressBar::new(times.len() as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} frames, {per_sec}, eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let camera_override = args.scene.camera_override();
    let mut timings: Vec<FrameTiming> = Vec::with_capacity(times.len());
    std::thread::scope(|threads| -> Result<()> {
        // Poses the next frame and prepares its buffers (BVH, cell areas) while this one renders (one ahead).
        let (motion_sender, motions) = mpsc::sync_channel::<Result<(Motion, MovedScene, f64)>>(1);
        let later = &times[1..];
        let (plan, mut posed) = (renderer.motion_plan(), scene.clone());
        let extra = &extra_lights;
        let poser = threads.spawn(move || {
            for &time in later {
                let Some(pose) = pose_at(time) else { break };
                let started = Instant::now();
                let prepared = file.motion(&pose).map(|motion| {
                    move_scene(&mut posed, motion.clone(), extra);
                    let moved = plan.prepare(&posed);
                    (motion, moved, started.elapsed().as_secs_f64() * 1e3)
                });
                if motion_sender.send(prepared).is_err() {
                    break;
                }
            }
        });
        // Writes each frame's files, and measures its flicker after the one before, while the next renders (at
        // most two frames wait for it).
        let (image_sender, images) = mpsc::sync_channel::<(usize, photongi::output::Image)>(2);
        let (pixels, output, png) = (&args.pixels, &args.output, args.png);
        let writer = threads.spawn(move || -> Result<Vec<Option<Flicker>>> {
            let mut flickers = vec![None];
            let mut previous: Option<photongi::output::Image> = None;
            for (k, image) in images {
                let exr = output.join(format!("frame_{k:04}.exr"));
                let preview = png.then(|| exr.with_extension("png"));
                pixels.write(&image, &exr, preview.as_deref())?;
                if let Some(before) = &previous {
                    flickers.push(flicker(before, &image)?);
                }
                previous = Some(image);
            }
            Ok(flickers)
        });
        let mut last = Instant::now();
        for (k, &time) in times.iter().enumerate() {
            let update_started = Instant::now();
            let mut prepare_ms = 0.0;
            if k > 0 && range.is_some() {
                let (motion, moved, ms) = motions.recv().context("posing the next frame")??;
                prepare_ms = ms;
                move_scene(&mut scene, motion, &extra_lights);
                renderer.apply(&scene, moved)?;
            }
            let update_ms = update_started.elapsed().as_secs_f64() * 1e3;
            let camera = scene::choose_camera(&scene.cameras, &camera_override, &scene.bounds)?;
            let frame = renderer.render(&camera)?;
            let now = Instant::now();
            timings.push(FrameTiming {
                frame: k,
                time,
                wall_ms: (now - last).as_secs_f64() * 1e3,
                update_ms,
                prepare_ms,
                gpu_ms: frame.timings.iter().filter_map(|t| t.ms).sum(),
                passes: frame.timings,
                flicker: None,
            });
            last = now;
            if image_sender.send((k, frame.image)).is_err() {
                break;
            }
            bar.inc(1);
        }
        drop(image_sender);
        drop(motions);
        poser.join().expect("the posing thread does not panic");
        let flickers = writer.join().expect("the writing thread does not panic")?;
        for (timing, flicker) in timings.iter_mut().zip(flickers) {
            timing.flicker = flicker;
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    write_summary(args, &ctx.info, &scene, setup_ms, &timings)?;
    check_validation(&ctx)
}

/// `scene` moved to where `motion` puts the file's vertices, lights and cameras; the command line's lights
/// follow the file's, the sequence's bounds stay.
fn move_scene(scene: &mut Scene, motion: Motion, extra_lights: &[Light]) {
    let bounds: Bounds = scene.bounds;
    scene.vertices = motion.vertices;
    scene.indices = motion.indices;
    scene.lights = motion.lights;
    scene.lights.extend(extra_lights.iter().cloned());
    scene.cameras = motion.cameras;
    scene.bounds = bounds;
}

/// Prints the summary (frame time median and 95th percentile, frames per second, the first frame's overhead)
/// and writes it with every frame's timings to timings.json in the output folder.
fn write_summary(
    args: &AnimateArgs,
    device: &photongi::vk::DeviceInfo,
    scene: &Scene,
    setup_ms: f64,
    timings: &[FrameTiming],
) -> Result<()> {
    let sorted = |value: fn(&FrameTiming) -> f64, from: usize| {
        let mut v: Vec<f64> = timings.iter().skip(from).map(value).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    // The steady state: every frame after the first (which also pays what drivers do lazily at first use).
    let steady = usize::from(timings.len() > 1);
    let wall = sorted(|t| t.wall_ms, steady);
    let gpu = sorted(|t| t.gpu_ms, steady);
    let median = percentile(&wall, 0.5);
    let measured: Vec<Flicker> = timings.iter().filter_map(|t| t.flicker).collect();
    let mean = |value: fn(&Flicker) -> f64| {
        (!measured.is_empty())
            .then(|| measured.iter().map(value).sum::<f64>() / measured.len() as f64)
    };
    let flicker = mean(|f| f.relative_change);
    let summary = serde_json::json!({
        "frames": timings.len(),
        "setup_ms": setup_ms,
        "first_frame_ms": timings[0].wall_ms,
        "first_frame_overhead_ms": setup_ms + timings[0].wall_ms - median,
        "median_frame_ms": median,
        "p95_frame_ms": percentile(&wall, 0.95),
        "median_gpu_ms": percentile(&gpu, 0.5),
        "median_update_ms": percentile(&sorted(|t| t.update_ms, steady), 0.5),
        "median_prepare_ms": percentile(&sorted(|t| t.prepare_ms, steady), 0.5),
        "frames_per_second": 1e3 / median,
        "frame_over_gpu": median / percentile(&gpu, 0.5),
        "mean_flicker": flicker,
        "mean_still_share": mean(|f| f.still_share),
    });
    println!(
        "{} frames: median {:.1} ms (95th percentile {:.1} ms, {:.2} fps), GPU median {:.1} ms ({}); first frame \
         {:.1} ms after {:.1} ms of setup",
        timings.len(),
        median,
        percentile(&wall, 0.95),
        1e3 / median,
        percentile(&gpu, 0.5),
        device.name,
        timings[0].wall_ms,
        setup_ms
    );
    if let Some(flicker) = flicker {
        println!(
            "flicker: {flicker:.2e} (mean relative frame-to-frame change where the motion does not reach: {:.0}% \
             of the pixels)",
            100.0 * mean(|f| f.still_share).unwrap_or(0.0)
        );
    }
    let json = serde_json::json!({
        "device": device,
        "scene": scene.source,
        "width": args.pixels.width,
        "height": args.pixels.height,
        "fps": args.fps,
        "summary": summary,
        "frames": timings,
    });
    let path: &Path = &args.output.join("timings.json");
    std::fs::write(path, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {} frames and {}", timings.len(), path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_run_from_start_at_fps_through_the_end() {
        let times = |start, end, frames, fps| frame_times(start, end, frames, fps).unwrap();
        assert_eq!(
            times(0.0, Some(1.0), None, 4.0),
            [0.0, 0.25, 0.5, 0.75, 1.0]
        );
        // The end is reached within rounding, and never passed.
        assert_eq!(times(0.0, Some(0.3), None, 10.0).len(), 4);
        assert_eq!(times(0.0, Some(0.29), None, 10.0).len(), 3);
        assert_eq!(times(1.0, None, Some(3), 2.0), [1.0, 1.5, 2.0]);
        // An end before the start: the start alone.
        assert_eq!(times(2.0, Some(1.0), None, 24.0), [2.0]);
        // Far too many frames: an error, not a wrapped count.
        let e = frame_times(0.0, Some(1e6), None, 10_000.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 100000"), "{e}");
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 0.5), 2.0);
        assert_eq!(percentile(&v, 0.95), 4.0);
        assert_eq!(percentile(&[7.0], 0.5), 7.0);
    }
}
