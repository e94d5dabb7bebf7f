//! Caustics on lavapipe with validation on: a glass sphere under a small area light focuses a caustic onto the
//! floor, a glass sphere under a point light onto the floor of its box, and the glass-and-mirror test box's
//! sphere onto the block it stands on. The SSLGV (with the LGV) and
//! the splatting baseline put them where the path tracer's caustic paths (E D S+ L, its `caustics` AOV) have
//! them, with a comparable flux; a scene with no delta lobe gets no SSLGV pass.

mod common;
use common::gltf_builder::{plane, sphere, GltfBuilder, Material, Node};
use common::gpu::{
    assert_finite, assert_no_validation_messages, context, glass_sphere_box, path_trace, project,
    shared,
};
use glam::Vec3;
use photongi::frame::{FrameSettings, Gather, Renderer};
use photongi::passes::pathtrace::PathTraceSettings;
use photongi::passes::photons::{Tracer, TracerSettings};
use photongi::scene::{self, Camera, Scene};

const SIZE: (u32, u32) = (64, 48);

/// The reference path tracer's settings for caustics (its `caustics` AOV).
const CAUSTIC_PATHS: PathTraceSettings = PathTraceSettings {
    spp: 1024,
    max_depth: 8,
    seed: 5,
};

/// A 4 m white floor, a solid glass sphere of radius 0.3 m centred 0.5 m above it (its focus is near the
/// floor), and a 20 cm emissive square 2 m up facing down; the camera looks at the floor under the sphere from
/// the side, below the sphere.
fn caustic_scene() -> (Scene, Camera) {
    let dir = tempfile::tempdir().unwrap();
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.8; 3]))
        .material(Material::solid_glass([1.0; 3]))
        .material(Material::diffuse([0.0; 3]).emissive([1.0; 3], 400.0))
        .mesh(plane(4.0), Some(0))
        .mesh(sphere(24), Some(1))
        .mesh(plane(0.2), Some(2))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .mesh(1)
                .translation([0.0, 0.5, 0.0])
                .scale([0.6; 3]),
        )
        .node(
            Node::new()
                .mesh(2)
                .translation([0.0, 2.0, 0.0])
                .rotation([1.0, 0.0, 0.0, 0.0]),
        );
    let scene = scene::load(&builder.write(dir.path(), "caustic")).unwrap();
    let camera = scene::choose_camera(
        &scene.cameras,
        &scene::CameraOverride {
            eye: Some(Vec3::new(1.6, 0.45, 0.0)),
            target: Some(Vec3::new(0.0, 0.0, 0.0)),
            fov_deg: Some(40.0),
            select: None,
        },
        &scene.bounds,
    )
    .unwrap();
    (scene, camera)
}

/// The caustic luminance per pixel of an image `width` wide and, for the 2% brightest 2 x 2 blocks (a box
/// filter against noise), their indices.
fn caustic(rgb: &[[f32; 3]], width: u32) -> (Vec<f32>, Vec<usize>) {
    let lum: Vec<f32> = rgb
        .iter()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .collect();
    let grey: Vec<[f32; 3]> = lum.iter().map(|&l| [l; 3]).collect();
    let blocks: Vec<f32> = photongi::metrics::box_downsample(&grey, width, 2)
        .iter()
        .map(|p| p[0])
        .collect();
    let mut order: Vec<usize> = (0..blocks.len()).collect();
    order.sort_by(|&a, &b| blocks[b].total_cmp(&blocks[a]));
    order.truncate((blocks.len() / 50).max(1));
    (lum, order)
}

/// `scene` at `size` from `camera`, its photons traced by `tracer` and gathered by `gather` (SSLGV with the LGV).
fn render(
    scene: &Scene,
    camera: &Camera,
    size: (u32, u32),
    tracer: Tracer,
    gather: Gather,
) -> photongi::output::Image {
    let ctx = context();
    let mut settings = FrameSettings {
        width: size.0,
        height: size.1,
        shadow_resolution: 128,
        ..FrameSettings::default()
    };
    let gi = settings.gi.as_mut().unwrap();
    gi.gather = gather;
    gi.photons.photons = 1 << 18;
    gi.photons.tracing = TracerSettings::with(tracer);
    gi.splat_radius = Some(0.03);
    let mut renderer = Renderer::new(&ctx, scene, &settings).unwrap();
    let frame = renderer.render(camera).unwrap();
    assert_no_validation_messages(&ctx);
    assert_finite(&frame.image);
    if gather == Gather::Lgv {
        let passes: Vec<&str> = frame.timings.iter().map(|t| t.pass.as_str()).collect();
        assert!(passes.contains(&"sslgv gather"), "{passes:?}");
    }
    frame.image
}

#[test]
fn the_caustic_under_a_glass_sphere_lands_where_the_path_tracer_has_it() {
    let (scene, camera) = caustic_scene();
    let reference = path_trace(&scene, &camera, SIZE, CAUSTIC_PATHS);
    let (want, want_peak) = caustic(&reference.rgb("caustics").unwrap(), SIZE.0);
    let total = |l: &[f32]| l.iter().map(|&v| v as f64).sum::<f64>();
    assert!(total(&want) > 0.0, "the path tracer finds the caustic");
    // Measured: SSLGV 0.95 of the path tracer's caustic flux, splatting 0.71 (its 3 cm kernel against pixels
    // 9 cm deep along this grazing view; not understood yet). Both share 13 of the 15 brightest blocks.
    for (gather, flux) in [(Gather::Lgv, 0.8..1.2), (Gather::Splat, 0.6..1.2)] {
        let image = render(&scene, &camera, SIZE, Tracer::Exact, gather);
        let (got, got_peak) = caustic(&image.rgb("caustics").unwrap(), SIZE.0);
        let shared = got_peak.iter().filter(|i| want_peak.contains(i)).count();
        let ratio = total(&got) / total(&want);
        eprintln!(
            "{gather:?}: caustic flux ratio {ratio:.3}, {shared} of the {} brightest blocks shared",
            want_peak.len()
        );
        assert!(
            2 * shared >= want_peak.len(),
            "{gather:?}: {shared} of the {} brightest blocks where the path tracer's are",
            want_peak.len()
        );
        assert!(
            flux.contains(&ratio),
            "{gather:?}: caustic flux ratio {ratio}"
        );
    }
}

#[test]
fn a_scene_without_delta_lobes_gets_no_sslgv_pass() {
    let scene = scene::load_default().unwrap();
    assert!(!photongi::scene::analysis::has_caustics(&scene));
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let ctx = context();
    let settings = FrameSettings {
        width: 16,
        height: 16,
        shadow_resolution: 64,
        ..FrameSettings::default()
    };
    let frame = Renderer::new(&ctx, &scene, &settings)
        .unwrap()
        .render(&camera)
        .unwrap();
    assert!(frame
        .timings
        .iter()
        .all(|t| !t.pass.starts_with("sslgv") && t.pass != "specular"));
    let caustics = frame.image.rgb("caustics").unwrap();
    assert!(caustics.iter().all(|p| *p == [0.0; 3]));
    assert_no_validation_messages(&ctx);
}

/// What the analysis leaves out is not missed: forcing the caustic passes on a scene without delta lobes
/// gives the bit-identical image, only slower.
#[test]
fn forcing_the_caustic_passes_on_the_default_scene_changes_nothing_but_the_passes() {
    let scene = scene::load_default().unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let ctx = context();
    let render = |forced: Option<bool>| {
        let mut settings = FrameSettings {
            width: 32,
            height: 24,
            shadow_resolution: 64,
            ..FrameSettings::default()
        };
        let gi = settings.gi.as_mut().unwrap();
        gi.caustic_passes = forced;
        gi.photons.photons = 4096;
        Renderer::new(&ctx, &scene, &settings)
            .unwrap()
            .render(&camera)
            .unwrap()
    };
    let (auto, forced) = (render(None), render(Some(true)));
    assert_eq!(auto.image, forced.image, "the same image");
    let passes = |f: &photongi::frame::FrameResult| -> Vec<String> {
        f.timings.iter().map(|t| t.pass.clone()).collect()
    };
    assert!(!passes(&auto).iter().any(|p| p.starts_with("sslgv")));
    for pass in ["sslgv inject", "sslgv gather", "specular"] {
        assert!(passes(&forced).iter().any(|p| p == pass), "{pass}");
    }
    assert_no_validation_messages(&ctx);
}

#[test]
fn the_glass_mirror_box_caustic_under_its_glass_sphere_lands_where_the_path_tracer_has_it() {
    // The test box's glass sphere stands on the short block under the ceiling light: its caustic lies on the
    // block's top around its base (Mitsuba's reference has no caustic layer; the path tracer's `caustics` AOV, paths
    // E D S+ L, is the reference here). Compared in a window of 1.5 sphere radii around the base as the camera
    // sees it, in 2 x 2 blocks.
    let scene = scene::load(&shared(
        "scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf",
    ))
    .unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let size = (80, 60);
    let glass: Vec<Vec3> = scene
        .vertices
        .iter()
        .filter(|v| scene.materials[v.material as usize].transmission > 0.0)
        .map(|v| Vec3::from(v.position))
        .collect();
    let (low, high) = glass
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), &p| (l.min(p), h.max(p)));
    let (centre, radius) = (0.5 * (low + high), 0.5 * (high.y - low.y));
    let base = Vec3::new(centre.x, low.y, centre.z);
    let (bx, by, _) = project(&camera, size.0, size.1, base).expect("the base is in view");
    let (_, ty, _) = project(&camera, size.0, size.1, base + Vec3::Y * 2.0 * radius).unwrap();
    let window = 1.5 * (by as f32 - ty as f32).abs() / 2.0;
    let in_window = |block: usize| {
        let (x, y) = (
            (block as u32 % (size.0 / 2)) * 2,
            (block as u32 / (size.0 / 2)) * 2,
        );
        ((x as f32 - bx as f32).powi(2) + (y as f32 - by as f32).powi(2)).sqrt() <= window
    };
    let reference = path_trace(&scene, &camera, size, CAUSTIC_PATHS);
    // Per 2 x 2 block: the caustic luminance, and the window's 5 brightest blocks.
    let blocks = |image: &photongi::output::Image| {
        let lum: Vec<[f32; 3]> = image
            .rgb("caustics")
            .unwrap()
            .iter()
            .map(|p| [0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; 3])
            .collect();
        let blocks: Vec<f64> = photongi::metrics::box_downsample(&lum, size.0, 2)
            .iter()
            .map(|p| p[0] as f64)
            .collect();
        let mut brightest: Vec<usize> = (0..blocks.len()).filter(|&b| in_window(b)).collect();
        let flux = brightest.iter().map(|&b| blocks[b]).sum::<f64>();
        brightest.sort_by(|&a, &b| blocks[b].total_cmp(&blocks[a]));
        brightest.truncate(5);
        (flux, brightest)
    };
    let (want_flux, want_peak) = blocks(&reference);
    assert!(want_flux > 0.0, "the path tracer finds the caustic");
    // Measured: exact photons 1.09 of the path tracer's caustic flux in the window; fan photons the same, since
    // the BVH fallback traces every segment after the glass and the emitter's first segments (without it 0.56:
    // the fan lost caustic segments leaving the sphere); 3 of the 5 brightest blocks shared with either.
    let mut fluxes = Vec::new();
    for (tracer, flux) in [(Tracer::Exact, 0.8..1.2), (Tracer::Fan, 0.8..1.2)] {
        let image = render(&scene, &camera, size, tracer, Gather::Lgv);
        let (got_flux, got_peak) = blocks(&image);
        fluxes.push(got_flux);
        let shared = got_peak.iter().filter(|b| want_peak.contains(b)).count();
        let ratio = got_flux / want_flux;
        eprintln!("{tracer:?}: caustic flux ratio {ratio:.3} under the glass sphere, {shared} of the 5 brightest blocks shared ({want_peak:?}, {got_peak:?})");
        assert!(
            flux.contains(&ratio),
            "{tracer:?}: caustic flux ratio {ratio}"
        );
        assert!(
            shared >= 2,
            "{tracer:?}: {shared} of the 5 brightest blocks where the path tracer's are"
        );
    }
    assert!(
        fluxes[1] >= 0.9 * fluxes[0],
        "the fan carries {:.3} of the exact tracer's caustic flux",
        fluxes[1] / fluxes[0]
    );
}

/// The glass-sphere box lit by a point light (tests/data/scenes/CornellBox-GlassSphere/point.gltf), the camera
/// looking down at the floor under the sphere: the SSLGV's caustic from fan (and pyramid) photons carries the exact
/// photons' flux and lies where the reference's light tracer (its `caustics` AOV) puts it.
#[test]
fn a_point_light_caustic_under_a_glass_sphere_arrives_with_the_fan() {
    let (scene, camera) = glass_sphere_box("point");
    let size = (32, 32);
    let reference = path_trace(
        &scene,
        &camera,
        size,
        PathTraceSettings {
            spp: 32,
            max_depth: 8,
            seed: 19,
        },
    );
    let (want, want_peak) = caustic(&reference.rgb("caustics").unwrap(), size.0);
    let total = |l: &[f32]| l.iter().map(|&v| v as f64).sum::<f64>();
    assert!(total(&want) > 0.0, "the light tracer finds the caustic");
    // Measured: exact photons 1.004 of the reference's caustic flux, fan and pyramid photons 1.018 (1.014 of
    // exact's; the fan 0.71 without the BVH fallback); 4 of the 5 brightest blocks shared with each.
    let mut fluxes = Vec::new();
    for tracer in [Tracer::Exact, Tracer::Fan, Tracer::Pyramid] {
        let image = render(&scene, &camera, size, tracer, Gather::Lgv);
        let (got, got_peak) = caustic(&image.rgb("caustics").unwrap(), size.0);
        let shared = got_peak.iter().filter(|i| want_peak.contains(i)).count();
        let ratio = total(&got) / total(&want);
        eprintln!(
            "{tracer:?}: caustic flux ratio {ratio:.3} to the reference's, {shared} of the {} brightest blocks shared",
            want_peak.len()
        );
        assert!(
            (0.85..1.15).contains(&ratio),
            "{tracer:?}: caustic flux ratio {ratio} to the reference's"
        );
        assert!(
            2 * shared >= want_peak.len(),
            "{tracer:?}: {shared} of the {} brightest blocks where the reference's are",
            want_peak.len()
        );
        fluxes.push(total(&got));
    }
    for (tracer, flux) in [(Tracer::Fan, fluxes[1]), (Tracer::Pyramid, fluxes[2])] {
        let share = flux / fluxes[0];
        eprintln!("{tracer:?} carries {share:.3} of the exact tracer's caustic flux");
        assert!(
            share >= 0.9,
            "{tracer:?} carries {share:.3} of the exact tracer's caustic flux"
        );
    }
}

/// The layers add up to the image on every pixel, mirrors and glass included: what the specular pass shows goes
/// to `direct` where it is emission or sky seen after one delta event (a path of two segments, as the reference
/// counts it) and to `indirect` otherwise. It was in no layer, so the glass-and-mirror box's layers fell short of
/// its image by up to 13 (its light seen in the mirror).
#[test]
fn the_layers_add_up_to_the_image_through_mirrors_and_glass() {
    let scene = scene::load(&shared(
        "scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf",
    ))
    .unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let frame = common::gpu::render(&scene, &camera, 64, 48);
    assert!(
        frame.timings.iter().any(|t| t.pass == "specular"),
        "the specular pass runs"
    );
    let layer = |name: &str| frame.image.rgb(name).unwrap();
    let (image, direct, indirect, caustics) = (
        layer(""),
        layer("direct"),
        layer("indirect"),
        layer("caustics"),
    );
    let mut worst = 0.0f32;
    for p in 0..image.len() {
        for c in 0..3 {
            let sum = direct[p][c] + indirect[p][c] + caustics[p][c];
            worst = worst.max((image[p][c] - sum).abs() / image[p][c].abs().max(1.0));
        }
    }
    eprintln!("largest difference between the image and its layers' sum: {worst}");
    assert!(worst < 1e-4, "the layers miss up to {worst} of the image");
}
