//! The commands, one module each, and what several share: the argument groups, the value parsers, loading
//! the scene and choosing its camera, and creating the Vulkan context.

pub(crate) mod animate;
pub(crate) mod bench;
pub(crate) mod compare;
pub(crate) mod info;
pub(crate) mod photons;
pub(crate) mod preview;
pub(crate) mod reference;
pub(crate) mod render;

use anyhow::{bail, Result};
use clap::Args;
use glam::Vec3;
use photongi::frame::ProbePlan;
use photongi::passes::impostors::Impostors;
use photongi::passes::photons::{Tracer, TracerSettings};
use photongi::scene::animation::Pose;
use photongi::scene::environment::Environment;
use photongi::scene::gpu::SceneGpu;
use photongi::scene::{self, CameraOverride, Light, Scene, MAX_COORDINATE};
use photongi::vk::{Context, ContextOptions};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Scene probes: the cube-map impostors besides the lights' own.
#[derive(Args, Clone)]
struct ProbeArgs {
    /// A scene probe at X,Y,Z. Repeatable.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    probe: Vec<Vec3>,
    /// Place up to N more scene probes automatically (greedy cover of the surfaces), stopping at --coverage
    /// [default: 8, or the --quality preset's].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=64))]
    probes: Option<u32>,
    /// Surface coverage (share of area seen from some probe) at which automatic placement stops [default: 0.99,
    /// or the --quality preset's].
    #[arg(long, value_parser = parse_share)]
    coverage: Option<f64>,
}

/// The impostor tracers' parameters.
#[derive(Args, Clone)]
struct TracerArgs {
    /// Fan: intervals per level (M).
    #[arg(long, default_value_t = TracerSettings::default().fan_intervals, value_parser = clap::value_parser!(u32).range(2..=64))]
    fan_intervals: u32,
    /// Fan: cascade levels at most (L).
    #[arg(long, default_value_t = TracerSettings::default().fan_levels, value_parser = clap::value_parser!(u32).range(1..=16))]
    fan_levels: u32,
    /// Fan: stop the cascade when the best energy changes by less than this fraction.
    #[arg(long, default_value_t = TracerSettings::default().fan_tolerance, value_parser = parse_non_negative)]
    fan_tolerance: f32,
    /// Fan: linear steps of the refinement search.
    #[arg(long, default_value_t = TracerSettings::default().search_steps, value_parser = steps())]
    search_steps: u32,
    /// Fan and yao2010: regula falsi iterations per refinement.
    #[arg(long, default_value_t = TracerSettings::default().secant_steps, value_parser = steps())]
    secant_steps: u32,
    /// yao2010: linear steps per impostor for rays leaving the probe (min) and heading toward it (max).
    #[arg(long, default_value_t = TracerSettings::default().yao_min_steps, value_parser = steps())]
    yao_min_steps: u32,
    #[arg(long, default_value_t = TracerSettings::default().yao_max_steps, value_parser = steps())]
    yao_max_steps: u32,
    /// Fan and yao2010: hand the BVH the photon segments after a mirror or glass, and (fan) the rays no probe
    /// can follow; off: the impostors alone (docs/TRACERS.md "The BVH fallback").
    #[arg(long, value_enum, default_value_t = Switch::On)]
    bvh_fallback: Switch,
}

/// An option that is on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Switch {
    On,
    Off,
}

impl TracerArgs {
    fn settings(&self, tracer: Tracer) -> TracerSettings {
        TracerSettings {
            tracer,
            fan_intervals: self.fan_intervals,
            fan_levels: self.fan_levels,
            fan_tolerance: self.fan_tolerance,
            search_steps: self.search_steps,
            secant_steps: self.secant_steps,
            yao_min_steps: self.yao_min_steps,
            yao_max_steps: self.yao_max_steps,
            bvh_fallback: self.bvh_fallback == Switch::On,
        }
    }
}

/// The scene, its camera and extra lights: shared by every command that renders.
#[derive(Args, Clone)]
pub(crate) struct SceneArgs {
    /// glTF 2.0 file (.gltf or .glb); without it, the embedded default scene (a Cornell box with a point light).
    scene: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) options: SceneOptions,
}

/// A scene's camera and extra lights.
#[derive(Args, Clone)]
pub(crate) struct SceneOptions {
    /// Use the file's camera with this name or index.
    #[arg(long)]
    camera: Option<String>,
    /// Camera position X,Y,Z (metres, glTF frame), replacing the chosen camera's.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    eye: Option<Vec3>,
    /// Point the camera looks at, X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    target: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long, value_parser = parse_fov)]
    fov: Option<f32>,
    /// Add a light: point:X,Y,Z:INTENSITY[:R,G,B] (intensity in cd, read as W/sr), or
    /// spot:X,Y,Z:DX,DY,DZ:INTENSITY:INNER_DEG,OUTER_DEG[:R,G,B]. Repeatable.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_light)]
    light: Vec<Light>,
    /// Add a directional light: DX,DY,DZ:ILLUMINANCE[:R,G,B] (direction it travels; lux read as W/m2). Repeatable.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_sun)]
    sun: Vec<Light>,
    #[command(flatten)]
    environment: EnvironmentArgs,
    /// Pose the scene at this time (seconds) of its animation (--animation, else its first): node translation,
    /// rotation and scale, moving meshes, cameras and lights.
    #[arg(long, value_name = "SECONDS", value_parser = parse_non_negative)]
    time: Option<f32>,
    /// The animation --time plays, by name or index (`photongi info` lists them); alone, at time 0.
    #[arg(long, value_name = "NAME|INDEX")]
    animation: Option<String>,
}

/// Light from infinitely far away: an equirectangular map or a uniform sky.
#[derive(Args, Clone)]
pub(crate) struct EnvironmentArgs {
    /// Environment map: equirectangular linear radiance, OpenEXR (.exr) or Radiance (.hdr), oriented as Mitsuba 3's
    /// envmap (the image centre seen looking along +Z, the top row straight up; docs/ENVIRONMENT.md).
    #[arg(long, value_name = "FILE", conflicts_with = "sky")]
    env: Option<PathBuf>,
    /// Scale of the environment map's radiance.
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = parse_non_negative, requires = "env")]
    env_intensity: f32,
    /// Turn the environment map about +Y by DEG degrees (right-handed: 90 brings what was seen along +Z to +X).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_degrees,
          requires = "env")]
    env_rotate: f32,
    /// A uniform sky of radiance R,G,B (W/(m2 sr)) all around.
    #[arg(long, value_name = "R,G,B", value_parser = parse_radiance)]
    sky: Option<Vec3>,
    /// Whether the camera sees the environment where it sees no surface (mirrors and glass show it either way).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    env_background: Switch,
}

impl EnvironmentArgs {
    pub(crate) fn environment(&self) -> Result<Option<Environment>> {
        let environment = match (&self.env, self.sky) {
            (Some(path), _) => Some(Environment::load(
                path,
                self.env_intensity,
                self.env_rotate,
            )?),
            (None, Some(radiance)) => Some(Environment::uniform(radiance)),
            (None, None) => None,
        };
        Ok(environment.map(|mut e| {
            e.background = self.env_background == Switch::On;
            for w in &e.warnings {
                eprintln!("warning: {}: {w}", e.source);
            }
            e
        }))
    }
}

/// Which Vulkan device and whether to validate.
#[derive(Args, Clone)]
struct DeviceArgs {
    /// Vulkan device index (see `photongi info --devices`); default: env PHOTONGI_DEVICE, else the first GPU.
    #[arg(long)]
    device: Option<usize>,
    /// Enable the Khronos validation layer with synchronization validation; any message fails the command.
    #[arg(long)]
    validate: bool,
}

/// Where the image goes and how big it is.
#[derive(Args, Clone)]
struct ImageArgs {
    /// Output EXR: radiance as R,G,B plus AOV layers (direct, indirect, caustics, albedo, normal, depth).
    #[arg(short, long, default_value = "out.exr")]
    output: PathBuf,
    #[command(flatten)]
    pixels: PixelArgs,
    /// Also write a tone-mapped sRGB PNG preview; without a value, next to the EXR with .png. A value must end
    /// in .png: a scene named after a bare --png would be taken for it and overwritten.
    #[arg(long, num_args = 0..=1, value_parser = parse_png_path)]
    png: Option<Option<PathBuf>>,
}

/// How big an image is, and how its preview is exposed.
#[derive(Args, Clone)]
struct PixelArgs {
    /// Image width in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=16384))]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=16384))]
    height: u32,
    /// Preview exposure in stops (radiance x 2^EV before tone mapping).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    exposure: f32,
}

// Value parsers: a value that cannot work is a command-line error (exit status 2), and clap's message names the
// option and quotes the value.

/// A point X,Y,Z within [`MAX_COORDINATE`].
fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Option<Vec<f32>> = s.split(',').map(|p| p.trim().parse().ok()).collect();
    match parts.as_deref() {
        // NaN fails the comparison too.
        Some(&[x, y, z]) if [x, y, z].iter().all(|v| v.abs() <= MAX_COORDINATE) => {
            Ok(Vec3::new(x, y, z))
        }
        _ => Err(format!(
            "expected three numbers X,Y,Z within +-{MAX_COORDINATE:e}"
        )),
    }
}

/// A finite number that `valid` accepts, else "expected {expected}".
fn number<T: std::str::FromStr + Into<f64> + Copy>(
    s: &str,
    valid: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<T, String> {
    s.trim()
        .parse::<T>()
        .ok()
        .filter(|&v| v.into().is_finite() && valid(v.into()))
        .ok_or_else(|| format!("expected {expected}"))
}

fn parse_fov(s: &str) -> Result<f32, String> {
    number(s, |v| v > 0.0 && v < 180.0, "degrees in (0, 180)")
}

fn parse_exposure(s: &str) -> Result<f32, String> {
    number(s, |v| v.abs() <= 100.0, "stops in [-100, 100]")
}

fn parse_samples_per_pixel(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    photongi::frame::sub_pixel_offsets(n)
        .map(|_| n)
        .map_err(|e| e.to_string())
}

/// Radii and tolerances.
fn parse_positive(s: &str) -> Result<f32, String> {
    let max = MAX_COORDINATE as f64;
    number(
        s,
        |v| v > 0.0 && v <= max,
        &format!("a number in (0, {max:e}]"),
    )
}

fn parse_non_negative(s: &str) -> Result<f32, String> {
    let max = MAX_COORDINATE as f64;
    number(
        s,
        |v| (0.0..=max).contains(&v),
        &format!("a number in [0, {max:e}]"),
    )
}

fn parse_degrees(s: &str) -> Result<f32, String> {
    number(s, |v| v.abs() <= 360.0, "degrees in [-360, 360]")
}

/// R,G,B of non-negative radiance.
fn parse_radiance(s: &str) -> Result<Vec3, String> {
    let parts: Option<Vec<f32>> = s.split(',').map(|p| p.trim().parse().ok()).collect();
    match parts.as_deref() {
        Some(&[r, g, b]) if [r, g, b].iter().all(|v| (0.0..=1e30).contains(v)) => {
            Ok(Vec3::new(r, g, b))
        }
        _ => Err("expected three non-negative numbers R,G,B".into()),
    }
}

fn parse_png_path(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    match path.extension() {
        Some(e) if e.eq_ignore_ascii_case("png") => Ok(path),
        _ => Err(
            "a preview's file ends in .png (to name the scene too, put it before --png, or write --png last)"
                .into(),
        ),
    }
}

fn parse_share(s: &str) -> Result<f64, String> {
    number(s, |v| (0.0..=1.0).contains(&v), "a share in [0, 1]")
}

fn parse_light(s: &str) -> Result<Light, String> {
    scene::parse_light(s).map_err(|e| e.to_string())
}

fn parse_sun(s: &str) -> Result<Light, String> {
    scene::parse_sun(s).map_err(|e| e.to_string())
}

/// The tracers' step counts.
fn steps() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..=256)
}

fn load_scene(path: &Option<PathBuf>, pose: Option<&Pose>) -> Result<Scene> {
    match (path, pose) {
        (Some(p), pose) => scene::load_posed(p, pose),
        (None, None) => scene::load_default(),
        (None, Some(_)) => {
            bail!("--time/--animation: the default scene has no animations; name a glTF file")
        }
    }
}

impl SceneArgs {
    fn scene(&self) -> Result<Scene> {
        self.options.scene(&self.scene)
    }

    fn camera_override(&self) -> CameraOverride {
        self.options.camera_override()
    }
}

impl SceneOptions {
    /// What clap cannot check of one value alone: a camera needs its eye apart from its target.
    pub(crate) fn check(&self) -> Result<(), String> {
        match (self.eye, self.target) {
            (Some(eye), Some(target)) if (target - eye).try_normalize().is_none() => Err(format!(
                "--eye and --target are the same point {eye}: the camera has no view direction"
            )),
            _ => Ok(()),
        }
    }

    /// The scene at `path` (the default scene for None) with the command-line lights added.
    fn scene(&self, path: &Option<PathBuf>) -> Result<Scene> {
        let pose = (self.time.is_some() || self.animation.is_some()).then(|| Pose {
            animation: self.animation.clone(),
            time: self.time.unwrap_or(0.0),
        });
        self.complete(load_scene(path, pose.as_ref())?)
    }

    /// The lights the command line adds, after the file's.
    fn extra_lights(&self) -> impl Iterator<Item = Light> + '_ {
        self.light.iter().chain(&self.sun).cloned()
    }

    /// A loaded scene with the command-line lights and environment, its warnings printed; an error if nothing
    /// lights it.
    fn complete(&self, mut scene: Scene) -> Result<Scene> {
        scene.lights.extend(self.extra_lights());
        scene.environment = self.environment.environment()?;
        for w in &scene.warnings {
            eprintln!("warning: {}: {w}", scene.source);
        }
        if scene.lights.is_empty()
            && scene.emissive_triangle_count() == 0
            && scene.environment.is_none()
        {
            bail!(
                "{}: the scene has no lights and no emissive surfaces; add one with --light, --sun, --env or --sky",
                scene.source
            );
        }
        Ok(scene)
    }

    fn camera_override(&self) -> CameraOverride {
        CameraOverride {
            select: self.camera.clone(),
            eye: self.eye,
            target: self.target,
            fov_deg: self.fov,
        }
    }
}

fn context(gpu: &DeviceArgs) -> Result<Arc<Context>> {
    let ctx = Context::new(&ContextOptions {
        validate: gpu.validate,
        device_index: gpu.device,
    })?;
    eprintln!(
        "device: {} ({}, Vulkan {})",
        ctx.info.name, ctx.info.kind, ctx.info.api_version
    );
    Ok(Arc::new(ctx))
}

/// With --validate, any validation message is a failure.
fn check_validation(ctx: &Context) -> Result<()> {
    let m = ctx.messages();
    if m.errors() + m.warnings() > 0 {
        bail!(
            "validation reported {} errors and {} warnings",
            m.errors(),
            m.warnings()
        );
    }
    Ok(())
}

impl ImageArgs {
    /// The PNG preview's path, when asked for one.
    fn png_path(&self) -> Option<PathBuf> {
        self.png.as_ref().map(|png| {
            png.clone()
                .unwrap_or_else(|| self.output.with_extension("png"))
        })
    }

    /// Fails before any rendering where the folder of an output (these and `also`) does not exist, or where two
    /// outputs are one file (the later would overwrite the earlier: `-o a.png --png` left a PNG and no EXR).
    fn check_folders(&self, also: Option<&Path>) -> Result<()> {
        let outputs: Vec<PathBuf> = [
            Some(self.output.clone()),
            self.png_path(),
            also.map(Path::to_path_buf),
        ]
        .into_iter()
        .flatten()
        .collect();
        let whole: Vec<PathBuf> = outputs
            .iter()
            .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.clone()))
            .collect();
        for (i, path) in outputs.iter().enumerate() {
            if whole[..i].contains(&whole[i]) {
                bail!("{}: two outputs would be this one file", path.display());
            }
        }
        for path in &outputs {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            if let Some(dir) = dir.filter(|d| !d.is_dir()) {
                bail!(
                    "{}: the folder {} does not exist",
                    path.display(),
                    dir.display()
                );
            }
        }
        Ok(())
    }

    /// Writes the EXR and, when asked, the PNG preview of its radiance.
    fn write(&self, image: &photongi::output::Image) -> Result<()> {
        self.pixels
            .write(image, &self.output, self.png_path().as_deref())?;
        println!("wrote {}", self.output.display());
        if let Some(path) = self.png_path() {
            println!("wrote {}", path.display());
        }
        Ok(())
    }
}

impl PixelArgs {
    /// Writes `image` as the EXR `exr` and, with `png`, its preview.
    fn write(
        &self,
        image: &photongi::output::Image,
        exr: &std::path::Path,
        png: Option<&std::path::Path>,
    ) -> Result<()> {
        photongi::output::write_exr(exr, image)?;
        if let Some(path) = png {
            photongi::output::write_png_preview(
                path,
                &image.rgb("")?,
                image.width,
                image.height,
                self.exposure,
            )?;
        }
        Ok(())
    }
}

/// The scene with its command-line lights, and the camera to render it from (printed).
fn scene_and_camera(args: &SceneArgs) -> Result<(Scene, scene::Camera)> {
    let scene = args.scene()?;
    let camera = scene::choose_camera(&scene.cameras, &args.camera_override(), &scene.bounds)?;
    eprintln!(
        "scene: {} ({} triangles, {} lights); camera '{}' at {:.3?} looking {:.3?}, fov {:.1} deg",
        scene.source,
        scene.triangle_count(),
        scene.lights.len(),
        camera.name,
        camera.eye.to_array(),
        camera.forward.to_array(),
        camera.yfov.to_degrees()
    );
    Ok((scene, camera))
}

impl ProbeArgs {
    /// The probe plan, `preset`'s numbers where none are given.
    fn plan(&self, preset: &ProbePlan) -> ProbePlan {
        ProbePlan {
            given: self.probe.clone(),
            extra: self.probes.map_or(preset.extra, |n| n as usize),
            coverage: self.coverage.unwrap_or(preset.coverage),
        }
    }

    /// The scene probes (given, then placed) and the impostors of `res` texels per face at the lights and at
    /// them, with their min pyramid if `pyramid`; prints coverage.
    fn impostors(
        &self,
        ctx: &Arc<Context>,
        gpu: &SceneGpu,
        scene: &Scene,
        res: u32,
        tracing: &TracerSettings,
        pyramid: bool,
    ) -> Result<Impostors> {
        let plan = self.plan(&ProbePlan::default());
        let refractors = scene::analysis::refractor_cubes(scene, tracing);
        let placement = scene::probes::scene_probes(
            ctx,
            gpu,
            scene,
            &refractors,
            &self.probe,
            plan.extra,
            plan.coverage,
        )?;
        eprintln!(
            "probes: {} at lights, {} inside refracting bodies, {} given, {} placed; surface coverage {:.3} \
             ({} samples)",
            gpu.cube_count(),
            placement.refractors,
            placement.given,
            placement.placed,
            placement.coverage.fraction,
            placement.coverage.samples
        );
        let impostors = Impostors::new(ctx, gpu, &placement.probes, res)?;
        if pyramid {
            impostors.with_pyramid()
        } else {
            Ok(impostors)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_and_fov_parse_or_explain() {
        assert_eq!(parse_vec3("1,-2, 3.5").unwrap(), Vec3::new(1.0, -2.0, 3.5));
        assert!(parse_vec3("1,2").unwrap_err().contains("X,Y,Z"));
        assert!(parse_vec3("1,nan,2").is_err() && parse_vec3("0,1e30,0").is_err());
        assert!(parse_fov("0").is_err() && parse_fov("180").is_err() && parse_fov("39.3").is_ok());
    }
}
