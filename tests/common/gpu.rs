//! The GPU side of the integration tests: a validated device, rendering a scene, reading AOVs at pixels.

use glam::Vec3;
use photongi::frame::{FrameResult, FrameSettings, Renderer};
use photongi::output::Image;
use photongi::passes::pathtrace::{Integrator, PathTraceSettings, PathTracer};
use photongi::scene::gpu::SceneGpu;
use photongi::scene::{self, Camera, Scene};
use photongi::vk::{Context, ContextOptions};
use std::path::PathBuf;
use std::sync::Arc;

/// The path tracer's image of `scene` from `camera` at `size`, on a validated device of its own: no validation
/// message and no NaN or Inf allowed.
pub fn path_trace(
    scene: &Scene,
    camera: &Camera,
    size: (u32, u32),
    settings: PathTraceSettings,
) -> Image {
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, scene).unwrap();
    let image = PathTracer::new(&ctx, size.0, size.1)
        .unwrap()
        .with_integrator(Integrator::for_scene(scene))
        .render(&gpu, camera, &settings, |_| {})
        .unwrap()
        .image;
    assert_no_validation_messages(&ctx);
    assert_finite(&image);
    image
}

/// The camera at `eye` looking at `target`, with the default field of view.
pub fn camera_looking(scene: &Scene, eye: glam::Vec3, target: glam::Vec3) -> Camera {
    photongi::scene::choose_camera(
        &scene.cameras,
        &photongi::scene::CameraOverride {
            eye: Some(eye),
            target: Some(target),
            ..Default::default()
        },
        &scene.bounds,
    )
    .unwrap()
}

/// A device with validation and synchronization validation on.
pub fn context() -> Arc<Context> {
    Arc::new(
        Context::new(&ContextOptions {
            validate: true,
            device_index: None,
        })
        .expect("a Vulkan 1.3 device with validation layers (run tools/test.sh)"),
    )
}

/// Fails the test on any validation message seen by `ctx`.
pub fn assert_no_validation_messages(ctx: &Context) {
    let m = ctx.messages();
    assert_eq!(
        (m.errors(), m.warnings()),
        (0, 0),
        "validation errors and warnings (printed above)"
    );
}

/// Renders one frame of `scene` from `camera` on a fresh validated device, asserting a clean validation log.
pub fn render(scene: &Scene, camera: &Camera, width: u32, height: u32) -> FrameResult {
    let settings = FrameSettings {
        width,
        height,
        ..FrameSettings::default()
    };
    render_with(scene, camera, &settings)
}

/// [`render`] with `settings`.
pub fn render_with(scene: &Scene, camera: &Camera, settings: &FrameSettings) -> FrameResult {
    let ctx = context();
    let frame = Renderer::new(&ctx, scene, settings)
        .expect("renderer")
        .render(camera)
        .expect("frame");
    assert_no_validation_messages(&ctx);
    frame
}

/// Asserts `check` of the metrics of `ours` against `reference` (both `width` x `height`); when it fails,
/// writes the actual and expected images (EXR and PNG preview) and the per-pixel error map
/// (`metrics::error_image`) to target/test-failures/`name`-{actual,expected,difference}.* first, so the failure
/// can be seen.
pub fn assert_image_metrics(
    name: &str,
    ours: &[[f32; 3]],
    reference: &[[f32; 3]],
    width: u32,
    check: impl FnOnce(&photongi::metrics::Metrics) -> Result<(), String>,
) {
    let metrics = photongi::metrics::compare(ours, reference).unwrap();
    eprintln!("{name}: {metrics:?}");
    let Err(why) = check(&metrics) else {
        return;
    };
    let height = ours.len() as u32 / width;
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target/test-failures"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = |what: &str, ext: &str| dir.join(format!("{name}-{what}.{ext}"));
    for (what, rgb) in [("actual", ours), ("expected", reference)] {
        let image = Image {
            width,
            height,
            layers: vec![photongi::output::Layer::new(
                "",
                &["R", "G", "B"],
                rgb.as_flattened().to_vec(),
            )],
        };
        photongi::output::write_exr(file(what, "exr"), &image).unwrap();
        photongi::output::write_png_preview(file(what, "png"), rgb, width, height, 0.0).unwrap();
    }
    let difference = photongi::metrics::error_image(ours, reference);
    photongi::output::write_png_rgb8(file("difference", "png"), &difference, width, height)
        .unwrap();
    panic!(
        "{name}: {why} ({metrics:?}); images in {}",
        dir.join(format!("{name}-*")).display()
    );
}

/// A file of the repository's test data (tests/data: scenes and Mitsuba references, README there).
pub fn shared(path: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data")).join(path)
}

/// The zdm2 game level (tests/data/scenes/zdm2-Sauerbraten-Godot) lit by the sun the docs measure it with
/// (`--sun=-0.3,-1,-0.2:3`): it has no lights of its own.
pub fn sunlit_level() -> photongi::scene::Scene {
    let mut scene =
        photongi::scene::load(&shared("scenes/zdm2-Sauerbraten-Godot/zdm2.glb")).unwrap();
    scene
        .lights
        .push(photongi::scene::parse_sun("-0.3,-1,-0.2:3").unwrap());
    scene
}

/// The world point at `p` projected to its pixel (x, y) and its view depth, or None when off-screen.
pub fn project(camera: &Camera, width: u32, height: u32, p: glam::Vec3) -> Option<(u32, u32, f32)> {
    let clip = camera.projection(width as f32 / height as f32) * camera.view() * p.extend(1.0);
    if clip.w <= 0.0 {
        return None;
    }
    let (x, y) = (
        (clip.x / clip.w * 0.5 + 0.5) * width as f32,
        (clip.y / clip.w * 0.5 + 0.5) * height as f32,
    );
    let inside = (0.0..width as f32).contains(&x) && (0.0..height as f32).contains(&y);
    inside.then(|| (x as u32, y as u32, (p - camera.eye).dot(camera.forward)))
}

/// The channels of layer `layer` at pixel (x, y).
pub fn at(image: &Image, layer: &str, x: u32, y: u32) -> Vec<f32> {
    image
        .layer(layer)
        .unwrap_or_else(|| panic!("layer '{layer}'"))
        .pixel(image.width, x, y)
        .to_vec()
}

pub fn luminance(rgb: &[f32]) -> f32 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// Every sample of every layer is finite.
pub fn assert_finite(image: &Image) {
    for layer in &image.layers {
        assert!(
            layer.data.iter().all(|v| v.is_finite()),
            "non-finite value in layer '{}'",
            layer.name
        );
    }
}

/// The glass-sphere box of tools/make-glass-sphere-box.py (`point` or `sphere-light`), its camera looking down at
/// 45 degrees at the floor under the sphere, so that the caustic fills the view and the sphere is out of it.
pub fn glass_sphere_box(version: &str) -> (Scene, Camera) {
    let scene = scene::load(&shared(&format!(
        "scenes/CornellBox-GlassSphere/{version}.gltf"
    )))
    .unwrap();
    let view = scene::CameraOverride {
        eye: Some(Vec3::new(0.0, 0.45, 0.45)),
        target: Some(Vec3::ZERO),
        fov_deg: Some(14.0),
        select: None,
    };
    let camera = scene::choose_camera(&scene.cameras, &view, &scene.bounds).unwrap();
    (scene, camera)
}

/// The direction through the centre of texel (i, j) of cube face `face` (Vulkan face table, row 0 on top).
pub fn cube_texel_direction(face: u32, i: u32, j: u32, res: u32) -> Vec3 {
    let (sc, tc) = (
        2.0 * (i as f32 + 0.5) / res as f32 - 1.0,
        2.0 * (j as f32 + 0.5) / res as f32 - 1.0,
    );
    match face {
        0 => Vec3::new(1.0, -tc, -sc),
        1 => Vec3::new(-1.0, -tc, sc),
        2 => Vec3::new(sc, 1.0, tc),
        3 => Vec3::new(sc, -1.0, -tc),
        4 => Vec3::new(sc, -tc, 1.0),
        _ => Vec3::new(-sc, -tc, -1.0),
    }
    .normalize()
}

/// The impostors of `scene`'s lights and of `probes` (`res` texels a side), rendered.
pub fn rendered_impostors(
    ctx: &Arc<Context>,
    scene: &SceneGpu,
    probes: &[Vec3],
    res: u32,
) -> photongi::passes::impostors::Impostors {
    let impostors = photongi::passes::impostors::Impostors::new(ctx, scene, probes, res).unwrap();
    let mut timer = photongi::vk::GpuTimer::new(ctx, 1).unwrap();
    ctx.submit_and_wait("impostors", |cmd| {
        impostors.record(cmd, &mut timer, scene);
        Ok(())
    })
    .unwrap();
    impostors
}
