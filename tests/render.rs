//! Whole frames of real scenes on a validated device: finite, lit, shadowed where the geometry says, and
//! bit-identical when rendered again.

mod common;
use common::gpu::{self, at, luminance};
use glam::Vec3;
use photongi::scene::{self, choose_camera, CameraOverride};

#[test]
fn default_scene_is_lit_shadowed_where_the_tall_box_blocks_the_light_and_deterministic() {
    let scene = scene::load_default().unwrap();
    let camera = choose_camera(&scene.cameras, &CameraOverride::default(), &scene.bounds).unwrap();
    let (w, h) = (128, 128);
    let frame = gpu::render(&scene, &camera, w, h);
    gpu::assert_finite(&frame.image);
    let light = scene.lights[0].position;
    assert_eq!(light, Vec3::new(0.0, 1.8, 0.0));
    // The ray from the light through the middle of the tall box (centre (-0.45, 0.6, -0.45), 1.2 high) meets the
    // floor at (-0.9, 0, -0.9), outside the box's footprint: in its shadow. A floor point in the open is lit.
    let shadowed = Vec3::new(-0.9, 0.0, -0.9);
    assert!((light + (Vec3::new(-0.45, 0.9, -0.45) - light) * 2.0 - shadowed).length() < 1e-6);
    let lit = Vec3::new(0.1, 0.0, 0.6);
    let sample = |p: Vec3| {
        let (x, y, depth) = gpu::project(&camera, w, h, p).expect("on screen");
        let seen_depth = at(&frame.image, "depth", x, y)[0];
        assert!(
            (seen_depth - depth).abs() < 0.05 * depth,
            "the floor is what the pixel sees: {seen_depth} vs {depth}"
        );
        luminance(&at(&frame.image, "direct", x, y))
    };
    let (dark, bright) = (sample(shadowed), sample(lit));
    assert!(bright > 0.1, "lit floor radiance {bright}");
    assert!(
        dark < 1e-4,
        "floor in the tall box's shadow has radiance {dark}"
    );

    let again = gpu::render(&scene, &camera, w, h);
    assert_eq!(frame.image, again.image, "a second render differs");
}

#[test]
fn bevy_cornell_box_with_a_point_light_has_lit_floor_and_box_shadows() {
    let mut scene = scene::load(&gpu::shared("scenes/CornellBox-Bevy/CornellBox.glb")).unwrap();
    scene
        .lights
        .push(scene::parse_light("point:-278,500,-280:100000").unwrap());
    let over = CameraOverride {
        eye: Some(Vec3::new(-278.0, 273.0, 800.0)),
        target: Some(Vec3::new(-278.0, 273.0, -280.0)),
        fov_deg: Some(39.3),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let (w, h) = (96, 96);
    let frame = gpu::render(&scene, &camera, w, h);
    gpu::assert_finite(&frame.image);
    // The emissive ceiling quad is seen with its radiance (emission 100 on the front face).
    let peak = frame
        .image
        .rgb("")
        .unwrap()
        .iter()
        .map(|p| luminance(p))
        .fold(0.0, f32::max);
    assert!(
        peak > 50.0,
        "brightest pixel {peak}: the emitter is not visible"
    );
    // Floor pixels (normal up): most lit, and a real fraction in the boxes' shadows.
    let floor: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            at(&frame.image, "normal", x, y)[1] > 0.95 && at(&frame.image, "depth", x, y)[0] > 0.0
        })
        .map(|(x, y)| luminance(&at(&frame.image, "direct", x, y)))
        .collect();
    let mut sorted = floor.clone();
    sorted.sort_by(f32::total_cmp);
    let median = sorted[sorted.len() / 2];
    let dark = floor.iter().filter(|&&v| v < 0.02 * median).count() as f32 / floor.len() as f32;
    assert!(
        floor.len() > 500 && median > 0.01,
        "{} floor pixels, median {median}",
        floor.len()
    );
    assert!(
        (0.02..0.5).contains(&dark),
        "fraction of the floor in shadow {dark}"
    );
    let again = gpu::render(&scene, &camera, w, h);
    assert_eq!(frame.image, again.image, "a second render differs");
}

/// The direct AOV of a test scene against Mitsuba's direct render (max depth 2) at its size: mean-luminance
/// ratio within `ratio` of 1 and relMSE below `max_rel_mse`.
fn direct_against_mitsuba(
    name: &str,
    file: &str,
    camera: CameraOverride,
    ratio: f64,
    max_rel_mse: f64,
) {
    let scene = scene::load(&gpu::shared(&format!("scenes/{name}/{file}"))).unwrap();
    let camera = choose_camera(&scene.cameras, &camera, &scene.bounds).unwrap();
    let reference =
        photongi::output::read_exr(gpu::shared(&format!("reference/{name}/direct.exr"))).unwrap();
    let frame = gpu::render(&scene, &camera, reference.width, reference.height);
    let ours = frame.image.rgb("direct").unwrap();
    let metrics = photongi::metrics::compare(&ours, &reference.rgb("").unwrap()).unwrap();
    eprintln!("{name} direct vs Mitsuba 3: {metrics:?}");
    assert!(
        (metrics.luminance_ratio - 1.0).abs() < ratio,
        "{name}: mean luminance ratio {}",
        metrics.luminance_ratio
    );
    assert!(
        metrics.rel_mse < max_rel_mse,
        "{name}: relMSE {}",
        metrics.rel_mse
    );
}

#[test]
fn direct_light_matches_mitsuba() {
    direct_against_mitsuba(
        "CornellBox-Point",
        "CornellBox-Point.gltf",
        CameraOverride::default(),
        0.03,
        0.05,
    );
}

/// The emissive quad's direct light from its virtual point lights: their number from the emitter's size, their
/// shadows hard where Mitsuba's are soft (the bound on relMSE is for those penumbrae).
#[test]
fn emissive_direct_light_matches_mitsuba() {
    let camera = CameraOverride {
        eye: Some(glam::Vec3::new(-278.0, 273.0, 800.0)),
        target: Some(glam::Vec3::new(-278.0, 273.0, -280.0)),
        fov_deg: Some(39.3),
        select: None,
    };
    direct_against_mitsuba("CornellBox-Bevy", "CornellBox.glb", camera, 0.03, 0.03);
}
