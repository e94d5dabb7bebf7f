//! `photongi bench`: speed against error. For a scene, renders every combination of a sweep's settings, times
//! each pass on the GPU (a warm-up frame first: lavapipe compiles pipelines at their first dispatch), and
//! measures the error against a reference (the path tracer's, cached on disk by a hash of everything that
//! decides it, or a given EXR). Each run is paired with the path tracer at equal GPU time, the naive
//! alternative.

use crate::frame::{frame_bytes, FrameSettings, Gather, GiSettings, ProbePlan, Renderer};
use crate::metrics::{compare, flip_ldr, Metrics};
use crate::output::{read_exr, write_exr, Image};
use crate::passes::lgv::{LgvGrid, LgvSettings};
use crate::passes::pathtrace::{Integrator, PathTraceSettings, PathTracer};
use crate::passes::photons::{PhotonSettings, Tracer, TracerSettings};
use crate::passes::sslgv::SslgvSettings;
use crate::scene::analysis::lgv_resolution;
use crate::scene::gpu::SceneGpu;
use crate::scene::{Camera, Scene};
use crate::vk::{Context, PassTiming};
use anyhow::{ensure, Context as _, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The settings a bench sweeps: every combination of the lists that changes the frame is one run.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub photons: Vec<u32>,
    pub tracers: Vec<Tracer>,
    pub gathers: Vec<Gather>,
    pub lgv_resolutions: Vec<Option<u32>>,
    /// Propagation steps; `None`: the grid's cells along its longest side.
    pub lgv_iterations: Vec<Option<u32>>,
    /// SSLGV gathering radius (share of the scene's radius), where the scene gets the SSLGV.
    pub sslgv_radii: Vec<f32>,
    /// Whether the caustic passes (SSLGV, specular) run: `None` as the scene analysis decides
    /// ([`GiSettings::caustic_passes`]).
    pub caustics: Vec<Option<bool>>,
    pub impostor_resolutions: Vec<u32>,
    /// Scene probes: this many (fewer where no candidate adds coverage), or `None`: placed automatically as
    /// `render` does
    /// ([`ProbePlan::default`]: until 99% of the surface is seen, at most 8).
    pub probes: Vec<Option<usize>>,
}

/// One setting of a [`Sweep`], at one image size.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RunSettings {
    pub width: u32,
    pub height: u32,
    pub photons: u32,
    pub tracer: &'static str,
    pub gather: &'static str,
    /// The SSLGV (with the LGV) and the specular pass run.
    pub caustic_passes: bool,
    /// The LGV's resolution and propagation steps (`None`, and left out of the JSON, with splat).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lgv_resolution: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lgv_iterations: Option<u32>,
    /// `None` (left out) where no SSLGV runs: splat, or a scene without mirrors or glass.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sslgv_radius: Option<f32>,
    pub impostor_resolution: u32,
    /// Scene probes asked for (`None`, left out: automatic placement; [`Run::impostor_cubes`] says how many).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probes: Option<usize>,
}

/// What a run measured.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    pub settings: RunSettings,
    pub passes: Vec<PassTiming>,
    /// Impostor cubes the photons were traced against: the lights', one per refracting body, the scene probes.
    pub impostor_cubes: u32,
    /// Sum of the passes' GPU ms.
    pub frame_ms: f64,
    /// GPU memory the renderer allocated (bytes: its buffers and images, the scene's included).
    pub memory_bytes: u64,
    /// The estimate checked against the device before anything is allocated ([`frame_bytes`]).
    pub memory_estimate_bytes: u64,
    /// Error of the full image, and per AOV where the reference has the layer.
    pub error: Errors,
    /// The path tracer given the same GPU time.
    pub equal_time: EqualTime,
}

#[derive(Clone, Debug, Serialize)]
pub struct Errors {
    pub total: Metrics,
    pub flip: f64,
    /// (layer, metrics) for `direct`, `indirect` and `caustics` when the reference has them.
    pub layers: Vec<(String, Metrics)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct EqualTime {
    pub spp: u32,
    pub ms: f64,
    pub total: Metrics,
    pub flip: f64,
}

/// The reference a bench measures against.
pub enum ReferenceSource {
    /// An EXR (its main R,G,B; `direct` and `indirect` layers are used when present).
    File(PathBuf),
    /// The path tracer at this many samples per pixel, cached in `cache`.
    PathTraced { spp: u32, cache: PathBuf },
}

/// FNV-1a, 64 bit: a stable hash of the bytes that decide a cached reference.
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn add(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
        self
    }
}

/// The hash of what a scene's reference depends on, as loaded: its triangles, materials, textures, lights and
/// environment, with the command line's lights, environment and pose (`--sun`, `--env`, `--time`, ...) and the
/// files a .gltf names, which the file's own bytes do not hold.
fn scene_content_key(scene: &Scene) -> u64 {
    let mut hash = Fnv1a::new();
    hash.add(bytemuck::cast_slice(&scene.vertices))
        .add(bytemuck::cast_slice(&scene.indices))
        .add(format!("{:?} {:?}", scene.materials, scene.lights).as_bytes());
    for t in &scene.textures {
        hash.add(format!("{}x{} {} {:?}", t.width, t.height, t.srgb, t.sampler).as_bytes())
            .add(&t.rgba8);
    }
    if let Some(env) = &scene.environment {
        hash.add(
            format!(
                "{}x{} {:?} {}",
                env.width, env.height, env.rotation, env.background
            )
            .as_bytes(),
        )
        .add(bytemuck::cast_slice(&env.radiance));
    }
    hash.0
}

/// Loads the reference, path-tracing and caching it when needed (`scene_key`: [`scene_content_key`]).
fn reference(
    ctx: &Arc<Context>,
    gpu: &SceneGpu,
    scene_key: u64,
    camera: &Camera,
    size: (u32, u32),
    source: &ReferenceSource,
    integrator: Integrator,
) -> Result<Image> {
    match source {
        ReferenceSource::File(path) => {
            // As `compare` reads a reference: a NaN or an infinity would make every error null.
            let image = read_exr(path)?;
            image
                .validate()
                .with_context(|| format!("{}: metrics need finite samples", path.display()))?;
            Ok(image)
        }
        ReferenceSource::PathTraced { spp, cache } => {
            // The build and the path tracer's code are in the key, so that a reference made by another path
            // tracer is never read as this one's (the version number alone outlived three changes of its output).
            let key = format!(
                "{:?} {:?} {:?} {:?} {size:?} spp {spp} depth 12 seed 0 {integrator:?} v{} git {}",
                camera.eye,
                camera.forward,
                camera.up,
                camera.yfov,
                env!("CARGO_PKG_VERSION"),
                env!("PHOTONGI_GIT_REVISION"),
            );
            let mut hash = Fnv1a::new();
            hash.add(&scene_key.to_le_bytes()).add(key.as_bytes());
            for shader in crate::passes::pathtrace::SHADERS {
                hash.add(bytemuck::cast_slice(&crate::vk::shaders::spirv(shader)?));
            }
            let hash = hash.0;
            let path = cache.join(format!("reference-{hash:016x}.exr"));
            if path.exists() {
                return read_exr(&path);
            }
            let settings = PathTraceSettings {
                spp: *spp,
                max_depth: 12,
                seed: 0,
            };
            let image = PathTracer::new(ctx, size.0, size.1)?
                .with_integrator(integrator)
                .render(gpu, camera, &settings, |_| {})?
                .image;
            std::fs::create_dir_all(cache)
                .with_context(|| format!("creating {}", cache.display()))?;
            // Whole or not at all: a bench stopped while writing, or another writing the same reference, leaves
            // no truncated file for the next to read.
            let partial = cache.join(format!(
                "reference-{hash:016x}.{}.partial.exr",
                std::process::id()
            ));
            write_exr(&partial, &image)?;
            std::fs::rename(&partial, &path)
                .with_context(|| format!("moving {} to {}", partial.display(), path.display()))?;
            Ok(image)
        }
    }
}

/// Errors of `image` against `reference`: the full image, and the layers both have where the reference's holds
/// some light (a scene without caustics has nothing to measure them against).
fn errors(image: &Image, reference: &Image) -> Result<Errors> {
    let (ours, theirs) = (image.rgb("")?, reference.rgb("")?);
    let mut layers = Vec::new();
    for layer in ["direct", "indirect", "caustics"] {
        if image.layer(layer).is_none() || reference.layer(layer).is_none() {
            continue;
        }
        let m = compare(&image.rgb(layer)?, &reference.rgb(layer)?)?;
        if m.mean_luminance_reference > 0.0 {
            layers.push((layer.to_string(), m));
        }
    }
    Ok(Errors {
        total: compare(&ours, &theirs)?,
        flip: flip_ldr(&ours, &theirs, image.width, image.height)?,
        layers,
    })
}

impl Sweep {
    /// The runs on `scene` at a `width` x `height` image. Settings a run does not use (the LGV's with splat,
    /// the SSLGV radius where no SSLGV runs) are not swept there, and a setting that changes nothing (`--caustics
    /// on` where the analysis turns them on anyway) gives no second run.
    pub fn runs(&self, scene: &Scene, width: u32, height: u32) -> Result<Vec<RunSettings>> {
        let mut runs: Vec<RunSettings> = Vec::new();
        for &photons in &self.photons {
            for &tracer in &self.tracers {
                for &caustics in &self.caustics {
                    let caustic_passes = GiSettings {
                        caustic_passes: caustics,
                        ..GiSettings::default()
                    }
                    .runs_caustic_passes(scene);
                    for &gather in &self.gathers {
                        // (LGV resolution, steps, SSLGV radius) of this gatherer.
                        let mut gatherer = Vec::new();
                        match gather {
                            Gather::Splat => gatherer.push((None, None, None)),
                            Gather::Lgv | Gather::LgvSh | Gather::Lpv => {
                                for &resolution in &self.lgv_resolutions {
                                    let gi = GiSettings {
                                        gather,
                                        photons: PhotonSettings {
                                            photons,
                                            ..PhotonSettings::default()
                                        },
                                        lgv: LgvSettings {
                                            resolution,
                                            ..LgvSettings::default()
                                        },
                                        ..GiSettings::default()
                                    };
                                    let resolution = lgv_resolution(scene, &gi);
                                    let grid = LgvGrid::over(&scene.bounds, resolution)?;
                                    for &iterations in &self.lgv_iterations {
                                        // Only the propagated LGV takes steps.
                                        let steps = (gather == Gather::Lpv).then(|| {
                                            LgvSettings {
                                                iterations,
                                                ..gi.lgv
                                            }
                                            .steps(&grid)
                                        });
                                        for &r in &self.sslgv_radii {
                                            gatherer.push((
                                                Some(resolution),
                                                steps,
                                                caustic_passes.then_some(r),
                                            ));
                                        }
                                    }
                                }
                            }
                        }
                        for (lgv_resolution, lgv_iterations, sslgv_radius) in gatherer {
                            for &impostor_resolution in &self.impostor_resolutions {
                                for &probes in &self.probes {
                                    let run = RunSettings {
                                        width,
                                        height,
                                        photons,
                                        tracer: tracer.name(),
                                        gather: gather.name(),
                                        caustic_passes,
                                        lgv_resolution,
                                        lgv_iterations,
                                        sslgv_radius,
                                        impostor_resolution,
                                        probes,
                                    };
                                    if !runs.iter().any(|r| r.same(&run)) {
                                        runs.push(run);
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(runs)
    }
}

impl RunSettings {
    /// Whether both render the same frame.
    fn same(&self, other: &RunSettings) -> bool {
        format!("{self:?}") == format!("{other:?}")
    }
}

fn frame_settings(base: &FrameSettings, run: &RunSettings) -> Result<FrameSettings> {
    let tracer = Tracer::ALL
        .into_iter()
        .find(|t| t.name() == run.tracer)
        .context("a known tracer")?;
    let gi = GiSettings {
        photons: PhotonSettings {
            photons: run.photons,
            tracing: TracerSettings::with(tracer),
            ..PhotonSettings::default()
        },
        gather: Gather::from_name(run.gather).context("a known gatherer")?,
        lgv: LgvSettings {
            resolution: run.lgv_resolution,
            iterations: run.lgv_iterations,
            ..LgvSettings::default()
        },
        sslgv: SslgvSettings {
            radius: run.sslgv_radius.unwrap_or(SslgvSettings::default().radius),
            ..SslgvSettings::default()
        },
        caustic_passes: Some(run.caustic_passes),
        impostor_resolution: run.impostor_resolution,
        // `probes` scene probes: a coverage target above 1 stops the placement only where nothing adds coverage.
        probes: match run.probes {
            Some(extra) => ProbePlan {
                extra,
                coverage: 1.01,
                ..ProbePlan::default()
            },
            None => ProbePlan::default(),
        },
        ..base.gi.clone().unwrap_or_default()
    };
    Ok(FrameSettings {
        gi: Some(gi),
        ..base.clone()
    })
}

/// The median of `values` (the mean of the middle two for an even count); `None` for none.
fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    (n > 0).then(|| 0.5 * (values[(n - 1) / 2] + values[n / 2]))
}

/// Runs the sweep on one scene from `camera` at `base`'s image size, timing each run's passes as their medians
/// over `timed_frames` frames after a warm-up frame; `progress` is called after every run.
#[allow(clippy::too_many_arguments)]
pub fn bench(
    ctx: &Arc<Context>,
    scene: &Scene,
    camera: &Camera,
    base: &FrameSettings,
    sweep: &Sweep,
    source: &ReferenceSource,
    timed_frames: u32,
    mut progress: impl FnMut(&Run),
) -> Result<Vec<Run>> {
    ensure!(timed_frames > 0, "a bench times at least one frame");
    let gpu = SceneGpu::upload(ctx, scene)?;
    let size = (base.width, base.height);
    let integrator = Integrator::for_scene(scene);
    let scene_key = scene_content_key(scene);
    let reference = reference(ctx, &gpu, scene_key, camera, size, source, integrator)?;
    ensure!(
        (reference.width, reference.height) == size,
        "{}the reference is {}x{}, the bench renders {}x{}",
        match source {
            ReferenceSource::File(path) => format!("{}: ", path.display()),
            ReferenceSource::PathTraced { .. } => String::new(),
        },
        reference.width,
        reference.height,
        size.0,
        size.1
    );
    // The path tracer's cost per sample, for the equal-time runs: the reference's integrator (the hybrid one
    // where point lights make caustics, which paths from the camera alone never find).
    let mut tracer = PathTracer::new(ctx, size.0, size.1)?.with_integrator(integrator);
    let probe = PathTraceSettings {
        spp: 4,
        max_depth: 12,
        seed: 1,
    };
    tracer.render(&gpu, camera, &probe, |_| {})?;
    let timed = tracer.render(&gpu, camera, &probe, |_| {})?;
    let ms_per_spp = timed.gpu_ms.unwrap_or(f64::NAN) / probe.spp as f64;
    let mut runs = Vec::new();
    for run in sweep.runs(scene, size.0, size.1)? {
        let settings = frame_settings(base, &run)?;
        let before = ctx.allocated_bytes();
        let mut renderer = Renderer::new(ctx, scene, &settings)?;
        renderer.render(camera)?;
        let memory_bytes = ctx.allocated_bytes().saturating_sub(before);
        let mut frame = renderer.render(camera)?;
        // Frames render bit-identically; their timings vary (a CPU device shares its cores): each pass's
        // median over the timed frames.
        let mut samples: Vec<Vec<f64>> = frame.timings.iter().map(|_| Vec::new()).collect();
        for i in 0..timed_frames {
            if i > 0 {
                frame = renderer.render(camera)?;
            }
            for (sample, t) in samples.iter_mut().zip(&frame.timings) {
                sample.extend(t.ms);
            }
        }
        for (t, sample) in frame.timings.iter_mut().zip(&mut samples) {
            t.ms = median(sample);
        }
        let frame_ms: f64 = frame.timings.iter().filter_map(|t| t.ms).sum();
        let spp = if ms_per_spp.is_finite() && ms_per_spp > 0.0 {
            ((frame_ms / ms_per_spp).floor() as u32).max(1)
        } else {
            1
        };
        let equal = tracer.render(
            &gpu,
            camera,
            &PathTraceSettings {
                spp,
                max_depth: 12,
                seed: 2,
            },
            |_| {},
        )?;
        let pt = equal.image.rgb("")?;
        let theirs = reference.rgb("")?;
        let result = Run {
            settings: run,
            impostor_cubes: renderer.impostor_cubes().unwrap_or(0),
            frame_ms,
            memory_bytes,
            memory_estimate_bytes: frame_bytes(
                scene,
                &settings,
                ctx.limits.max_storage_buffer_range as u64,
            ),
            error: errors(&frame.image, &reference)?,
            equal_time: EqualTime {
                spp,
                ms: equal.gpu_ms.unwrap_or(f64::NAN),
                total: compare(&pt, &theirs)?,
                flip: flip_ldr(&pt, &theirs, size.0, size.1)?,
            },
            passes: frame.timings,
        };
        progress(&result);
        runs.push(result);
    }
    Ok(runs)
}

/// A markdown table of `runs`: settings, frame ms, memory, errors, and the equal-time path tracer's; `shared`: what
/// every run shares (shadows, samples, reference), on the device line.
pub fn markdown(scene: &str, device: &str, shared: &str, runs: &[Run]) -> String {
    let mut s = format!(
        "### {scene}\n\ndevice: {device}; every run: {shared}\n\n| size | photons | tracer | gather | caustic passes | lgv res | lgv steps | \
         sslgv radius | impostor res | probes | cubes | frame ms | MiB | MiB estimate | relMSE | SMAPE | FLIP | indirect relMSE | \
         caustics relMSE | PT spp (equal time) | PT relMSE | PT FLIP |\n|{}\n",
        "---|".repeat(22)
    );
    for r in runs {
        let st = &r.settings;
        let [indirect, caustics] = ["indirect", "caustics"].map(|layer| {
            r.error
                .layers
                .iter()
                .find(|(l, _)| l == layer)
                .map_or("-".to_string(), |(_, m)| format!("{:.4}", m.rel_mse))
        });
        s += &format!(
            "| {}x{} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.0} | {:.0} | {:.4} | {:.4} | {:.3} | {indirect} | {caustics} | {} | \
             {:.4} | {:.3} |\n",
            st.width,
            st.height,
            st.photons,
            st.tracer,
            st.gather,
            if st.caustic_passes { "yes" } else { "no" },
            or_dash(st.lgv_resolution),
            or_dash(st.lgv_iterations),
            or_dash(st.sslgv_radius),
            st.impostor_resolution,
            st.probes.map_or("auto".to_string(), |p| p.to_string()),
            r.impostor_cubes,
            r.frame_ms,
            r.memory_bytes as f64 / (1u64 << 20) as f64,
            r.memory_estimate_bytes as f64 / (1u64 << 20) as f64,
            r.error.total.rel_mse,
            r.error.total.smape,
            r.error.flip,
            r.equal_time.spp,
            r.equal_time.total.rel_mse,
            r.equal_time.flip,
        );
    }
    s
}

/// A table cell: the value, or "-" where the run has none.
fn or_dash(value: Option<impl std::fmt::Display>) -> String {
    value.map_or("-".to_string(), |v| v.to_string())
}

/// The runs on the Pareto front of frame ms against relMSE: none is both faster and more accurate, in ms order.
pub fn pareto_front(runs: &[Run]) -> Vec<&Run> {
    let mut sorted: Vec<&Run> = runs.iter().collect();
    sorted.sort_by(|a, b| a.frame_ms.total_cmp(&b.frame_ms));
    let mut front: Vec<&Run> = Vec::new();
    for r in sorted {
        if front
            .last()
            .is_none_or(|best| r.error.total.rel_mse < best.error.total.rel_mse)
        {
            front.push(r);
        }
    }
    front
}

/// An SVG plot of relMSE against frame GPU ms (log-log): one series per tracer and gatherer, the path tracer at
/// equal time, and the Pareto front.
pub fn plot(path: &Path, title: &str, runs: &[Run]) -> Result<()> {
    use plotters::prelude::*;
    let points = runs.iter().flat_map(|r| {
        [
            (r.frame_ms, r.error.total.rel_mse),
            (r.equal_time.ms, r.equal_time.total.rel_mse),
        ]
    });
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN_POSITIVE, f64::MIN_POSITIVE));
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0) {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    ensure!(
        lo.0 <= hi.0,
        "nothing to plot: no run has a positive time and error"
    );
    let (x_range, y_range) = ((lo.0 / 1.5)..(hi.0 * 1.5), (lo.1 / 1.5)..(hi.1 * 1.5));
    let draw = || -> std::result::Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range.log_scale(), y_range.log_scale())?;
        chart
            .configure_mesh()
            .x_desc("frame GPU ms")
            .y_desc("relMSE against the reference")
            .draw()?;
        let mut kinds: Vec<(&str, &str)> = runs
            .iter()
            .map(|r| (r.settings.tracer, r.settings.gather))
            .collect();
        kinds.sort();
        kinds.dedup();
        for (i, &(tracer, gather)) in kinds.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let series: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| (r.settings.tracer, r.settings.gather) == (tracer, gather))
                .map(|r| (r.frame_ms, r.error.total.rel_mse))
                .collect();
            chart
                .draw_series(series.iter().map(|&p| Circle::new(p, 4, colour.filled())))?
                .label(format!("{tracer} + {gather}"))
                .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
        }
        let pt: Vec<(f64, f64)> = runs
            .iter()
            .map(|r| (r.equal_time.ms, r.equal_time.total.rel_mse))
            .collect();
        chart
            .draw_series(pt.iter().map(|&p| Cross::new(p, 5, BLACK)))?
            .label("path tracer, equal time")
            .legend(|(x, y)| Cross::new((x, y), 5, BLACK));
        let front: Vec<(f64, f64)> = pareto_front(runs)
            .iter()
            .map(|r| (r.frame_ms, r.error.total.rel_mse))
            .collect();
        chart
            .draw_series(LineSeries::new(front, BLACK.stroke_width(1)))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], BLACK));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("plotting {}: {e}", path.display()))
}

/// Where a bench's outputs for `scene` (a path, or the default scene's name) go under `dir`: its file stem,
/// with anything but letters, digits, '-' and '_' replaced by '-'.
pub fn output_stem(dir: &Path, scene: &str) -> PathBuf {
    let stem = Path::new(scene)
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
    let name: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    dir.join(name.trim_matches('-'))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep() -> Sweep {
        Sweep {
            photons: vec![1000, 2000],
            tracers: vec![Tracer::Fan, Tracer::Exact],
            gathers: vec![Gather::Lpv, Gather::Splat],
            lgv_resolutions: vec![Some(16)],
            lgv_iterations: vec![None, Some(4)],
            sslgv_radii: vec![0.01, 0.02],
            caustics: vec![None],
            impostor_resolutions: vec![64, 128],
            probes: vec![Some(4)],
        }
    }

    #[test]
    fn sweep_is_the_product_of_the_lists_a_run_uses() {
        let mut scene = crate::scene::load_default().unwrap();
        // The default scene has no mirror or glass: no SSLGV, so its radius is not swept. Per photon count and
        // tracer: 2 LGV runs (steps: the grid's 18 cells, 4) + 1 splat run, at 2 impostor resolutions.
        let runs = sweep().runs(&scene, 8, 4).unwrap();
        assert_eq!(runs.len(), 2 * 2 * 3 * 2);
        assert_eq!((runs[3].width, runs[3].height), (8, 4));
        assert_eq!(runs[0].photons, 1000);
        assert_eq!(runs[0].lgv_iterations, Some(18));
        assert_eq!(runs[2].lgv_iterations, Some(4));
        assert!(runs.iter().all(|r| r.sslgv_radius.is_none()));
        let splat = runs.iter().filter(|r| r.gather == "splat");
        assert!(splat.clone().all(|r| r.lgv_resolution.is_none()));
        assert_eq!(splat.count(), 2 * 2 * 2);
        assert_eq!(runs.last().unwrap().impostor_resolution, 128);
        // With glass, the LGV runs sweep the SSLGV radius too.
        scene.materials[0].transmission = 1.0;
        let runs = sweep().runs(&scene, 8, 4).unwrap();
        assert_eq!(runs.len(), 2 * 2 * 5 * 2);
        assert_eq!(runs[2].sslgv_radius, Some(0.02));
        assert_eq!(
            (runs[4].lgv_iterations, runs[4].sslgv_radius),
            (Some(4), Some(0.01))
        );
        // Forcing the caustic passes on where the analysis runs them anyway adds nothing; forcing them off
        // adds the runs without (splat's too: it has no SSLGV, but the specular pass goes).
        let forced = |caustics| {
            let sweep = Sweep {
                caustics,
                ..sweep()
            };
            sweep.runs(&scene, 8, 4).unwrap()
        };
        assert_eq!(forced(vec![None, Some(true)]).len(), runs.len());
        let off = forced(vec![None, Some(false)]);
        assert_eq!(off.len(), 2 * 2 * (5 + 3) * 2);
        assert!(off
            .iter()
            .filter(|r| !r.caustic_passes)
            .all(|r| r.sslgv_radius.is_none()));
    }

    fn run(ms: f64, rel_mse: f64) -> Run {
        let metrics = Metrics {
            rel_mse,
            smape: 0.0,
            rmse: 0.0,
            mean_luminance_image: 1.0,
            mean_luminance_reference: 1.0,
            luminance_ratio: 1.0,
        };
        Run {
            settings: Sweep {
                photons: vec![1],
                tracers: vec![Tracer::Fan],
                gathers: vec![Gather::Lgv],
                lgv_resolutions: vec![Some(1)],
                lgv_iterations: vec![None],
                sslgv_radii: vec![0.02],
                caustics: vec![None],
                impostor_resolutions: vec![1],
                probes: vec![Some(1)],
            }
            .runs(&crate::scene::load_default().unwrap(), 1, 1)
            .unwrap()[0],
            passes: Vec::new(),
            impostor_cubes: 1,
            frame_ms: ms,
            memory_bytes: 0,
            memory_estimate_bytes: 0,
            error: Errors {
                total: metrics,
                flip: 0.0,
                layers: Vec::new(),
            },
            equal_time: EqualTime {
                spp: 1,
                ms,
                total: metrics,
                flip: 0.0,
            },
        }
    }

    #[test]
    fn pareto_front_keeps_runs_no_other_beats_on_both() {
        let runs = [
            run(10.0, 0.5),
            run(20.0, 0.6),
            run(30.0, 0.2),
            run(5.0, 0.9),
            run(40.0, 0.2),
        ];
        let front: Vec<(f64, f64)> = pareto_front(&runs)
            .iter()
            .map(|r| (r.frame_ms, r.error.total.rel_mse))
            .collect();
        assert_eq!(front, [(5.0, 0.9), (10.0, 0.5), (30.0, 0.2)]);
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
    }

    #[test]
    fn output_names_are_plain() {
        let dir = Path::new("out");
        assert_eq!(
            output_stem(dir, "CornellBox-Point (embedded)"),
            dir.join("CornellBox-Point--embedded")
        );
        assert_eq!(
            output_stem(dir, "tests/data/scenes/zdm2-Sauerbraten-Godot/zdm2.glb"),
            dir.join("zdm2")
        );
    }

    #[test]
    fn reference_hash_is_stable_and_sensitive() {
        let hash = |b: &[u8]| Fnv1a::new().add(b).0;
        assert_eq!(hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_ne!(hash(b"spp 256"), hash(b"spp 257"));
    }

    /// The cached reference follows what the command line adds to a scene, not only its file.
    #[test]
    fn a_scene_key_changes_with_its_lights_and_environment() {
        let scene = crate::scene::load_default().unwrap();
        let key = scene_content_key(&scene);
        assert_eq!(
            key,
            scene_content_key(&crate::scene::load_default().unwrap())
        );
        let mut brighter = scene.clone();
        brighter.lights[0].intensity *= 2.0;
        assert_ne!(scene_content_key(&brighter), key);
        let mut sky = scene.clone();
        sky.environment = Some(crate::scene::environment::Environment::uniform(
            glam::Vec3::ONE,
        ));
        assert_ne!(scene_content_key(&sky), key);
    }
}
