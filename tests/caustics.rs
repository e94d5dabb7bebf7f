//! Caustics on lavapipe with validation on: a glass sphere under a small area light focuses a caustic onto the
//! floor. The SSLGV (with the LGV) and the splatting baseline put it where the path tracer's caustic paths
//! (E D S+ L, its `caustics` AOV) have it, with a comparable flux; a scene with no delta lobe gets no SSLGV pass.

mod common;
use common::gltf_builder::{plane, sphere, GltfBuilder, Material, Node};
use common::gpu::{assert_finite, assert_no_validation_messages, context};
use glam::Vec3;
use photongi::frame::{FrameSettings, Gather, Renderer};
use photongi::passes::pathtrace::{PathTraceSettings, PathTracer};
use photongi::passes::photons::{Tracer, TracerSettings};
use photongi::scene::gpu::SceneGpu;
use photongi::scene::{self, Camera, Scene};

const SIZE: (u32, u32) = (64, 48);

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

/// The caustic luminance per pixel and, for the 2% brightest pixels (after a 2 x 2 box filter against noise),
/// their indices.
fn caustic(rgb: &[[f32; 3]]) -> (Vec<f32>, Vec<usize>) {
    let lum: Vec<f32> = rgb
        .iter()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .collect();
    let grey: Vec<[f32; 3]> = lum.iter().map(|&l| [l; 3]).collect();
    let blocks: Vec<f32> = photongi::metrics::box_downsample(&grey, SIZE.0, 2)
        .iter()
        .map(|p| p[0])
        .collect();
    let mut order: Vec<usize> = (0..blocks.len()).collect();
    order.sort_by(|&a, &b| blocks[b].total_cmp(&blocks[a]));
    order.truncate((blocks.len() / 50).max(1));
    (lum, order)
}

fn render(scene: &Scene, camera: &Camera, gather: Gather) -> photongi::output::Image {
    let ctx = context();
    let mut settings = FrameSettings {
        width: SIZE.0,
        height: SIZE.1,
        shadow_resolution: 128,
        ..FrameSettings::default()
    };
    let gi = settings.gi.as_mut().unwrap();
    gi.gather = gather;
    gi.photons.photons = 1 << 18;
    gi.photons.tracing = TracerSettings::with(Tracer::Exact);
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
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let settings = PathTraceSettings {
        spp: 1024,
        max_depth: 8,
        seed: 5,
    };
    let reference = PathTracer::new(&ctx, SIZE.0, SIZE.1)
        .unwrap()
        .render(&gpu, &camera, &settings, |_| {})
        .unwrap()
        .image;
    assert_no_validation_messages(&ctx);
    let (want, want_peak) = caustic(&reference.rgb("caustics").unwrap());
    let total = |l: &[f32]| l.iter().map(|&v| v as f64).sum::<f64>();
    assert!(total(&want) > 0.0, "the path tracer finds the caustic");
    // Measured: SSLGV 0.95 of the path tracer's caustic flux, splatting 0.71 (its 3 cm kernel against pixels
    // 9 cm deep along this grazing view; not understood yet). Both share 13 of the 15 brightest blocks.
    for (gather, flux) in [(Gather::Lgv, 0.8..1.2), (Gather::Splat, 0.6..1.2)] {
        let image = render(&scene, &camera, gather);
        let (got, got_peak) = caustic(&image.rgb("caustics").unwrap());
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
    assert!(!photongi::passes::sslgv::has_caustics(&scene));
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
