//! The frame loop of `animate`: a renderer made once and moved from pose to pose renders each frame as a renderer
//! made for that pose does, and still frames are bit-identical.

mod common;

use common::gpu;
use photongi::frame::{FrameSettings, GiSettings, ProbePlan, Renderer};
use photongi::passes::lgv::LgvSettings;
use photongi::passes::photons::PhotonSettings;
use photongi::scene::animation::Pose;
use photongi::scene::{self, Scene, SceneFile};

/// The moving-light, moving-box Cornell box of tools/make-animated-box.py.
const ANIMATED_CORNELL: &str = "scenes/AnimatedCornell/AnimatedCornell.gltf";

fn pose(animation: &str, time: f32) -> Pose {
    Pose {
        animation: Some(animation.into()),
        time,
    }
}

/// Small frames with few photons; no scene probes, whose placement follows the first pose a renderer sees
/// (so that a moved renderer and a fresh one trace against the same cubes: the light's), and the LGV's cells
/// given (7, the first pose's automatic size), whose automatic size follows where the first pose's light lands.
fn settings() -> FrameSettings {
    FrameSettings {
        width: 48,
        height: 48,
        samples_per_pixel: 4,
        gi: Some(GiSettings {
            photons: PhotonSettings {
                photons: 8192,
                ..PhotonSettings::default()
            },
            probes: ProbePlan {
                extra: 0,
                ..ProbePlan::default()
            },
            lgv: LgvSettings {
                resolution: Some(7),
                ..LgvSettings::default()
            },
            ..GiSettings::default()
        }),
        ..FrameSettings::default()
    }
}

fn layers(frame: &photongi::frame::FrameResult) -> Vec<(String, Vec<f32>)> {
    frame
        .image
        .layers
        .iter()
        .map(|l| (l.name.clone(), l.data.clone()))
        .collect()
}

#[test]
fn a_renderer_moved_to_a_pose_renders_it_as_a_renderer_made_for_it() {
    let mut file = SceneFile::open(&gpu::shared(ANIMATED_CORNELL)).unwrap();
    let first: Scene = file.scene(Some(&pose("both", 0.0))).unwrap();
    let later = file.scene(Some(&pose("both", 1.5))).unwrap();
    // Everything moves inside the room: one set of bounds for the whole sequence.
    assert_eq!(
        (first.bounds.min, first.bounds.max),
        (later.bounds.min, later.bounds.max)
    );
    let camera = scene::choose_camera(&later.cameras, &Default::default(), &later.bounds).unwrap();
    let ctx = gpu::context();
    let fresh = Renderer::new(&ctx, &later, &settings())
        .unwrap()
        .render(&camera)
        .unwrap();
    let mut renderer = Renderer::new(&ctx, &first, &settings()).unwrap();
    let before = renderer.render(&camera).unwrap();
    renderer.update(&later).unwrap();
    let moved = renderer.render(&camera).unwrap();
    gpu::assert_no_validation_messages(&ctx);
    for ((name, ours), (_, theirs)) in layers(&moved).iter().zip(layers(&fresh)) {
        let differing = ours.iter().zip(&theirs).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "layer '{name}': {differing} values differ");
    }
    // The light and the box did move: the frames differ.
    assert_ne!(layers(&before), layers(&moved));
}

#[test]
fn a_still_scene_renders_bit_identical_frames() {
    let scene = scene::load_default().unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let ctx = gpu::context();
    let mut renderer = Renderer::new(&ctx, &scene, &settings()).unwrap();
    let first = layers(&renderer.render(&camera).unwrap());
    // Moved to where it already is, and not moved at all.
    renderer.update(&scene).unwrap();
    let updated = layers(&renderer.render(&camera).unwrap());
    let again = layers(&renderer.render(&camera).unwrap());
    gpu::assert_no_validation_messages(&ctx);
    assert!(first == updated && first == again);
}

#[test]
fn a_pose_that_changes_what_the_scene_holds_leaves_its_bounds_or_outshines_it_is_refused() {
    let mut file = SceneFile::open(&gpu::shared(ANIMATED_CORNELL)).unwrap();
    let scene = file.scene(Some(&pose("both", 0.0))).unwrap();
    let ctx = gpu::context();
    let mut renderer = Renderer::new(&ctx, &scene, &settings()).unwrap();
    let mut fewer = scene.clone();
    fewer.indices.truncate(fewer.indices.len() - 3);
    let e = renderer.update(&fewer).unwrap_err().to_string();
    assert!(e.contains("changes what the scene holds"), "{e}");
    let mut outside = scene.clone();
    outside.bounds.max.x += 1.0;
    let e = renderer.update(&outside).unwrap_err().to_string();
    assert!(e.contains("bounds of the whole sequence"), "{e}");
    // A vertex beyond the bounds, though the bounds say otherwise.
    let mut beyond = scene.clone();
    beyond.vertices[0].position[1] += 10.0;
    let e = renderer.update(&beyond).unwrap_err().to_string();
    assert!(e.contains("bounds of the whole sequence"), "{e}");
    // More light than the gatherers' fixed-point sums were scaled for.
    let mut brighter = scene.clone();
    brighter.lights[0].intensity *= 2.0;
    let e = renderer.update(&brighter).unwrap_err().to_string();
    assert!(e.contains("more than the"), "{e}");
}

/// The moving-light, moving-box sequence at 64x64 with the interactive preset, frames at 0, 1 and 2 s from one
/// renderer moved from pose to pose, against our path tracer's image of each frame (1024 spp:
/// tests/data/reference/AnimatedCornell). Measured relMSE 0.0066, 0.0073, 0.0064 and mean luminance 0.984,
/// 0.983, 0.986 of the path tracer's (a still frame of the default scene: 0.0124, 0.988); the bounds of a still
/// frame (issue 12: relMSE 0.03, mean within 2%) hold for every frame with room to spare.
#[test]
fn every_frame_of_a_moving_light_sequence_agrees_with_the_path_tracer() {
    let mut file = SceneFile::open(&gpu::shared(ANIMATED_CORNELL)).unwrap();
    let first = file.scene(Some(&pose("both", 0.0))).unwrap();
    let settings = photongi::scene::analysis::Quality::Interactive.settings(64, 64);
    let ctx = gpu::context();
    let mut renderer = Renderer::new(&ctx, &first, &settings).unwrap();
    for time in [0u32, 1, 2] {
        let scene = file.scene(Some(&pose("both", time as f32))).unwrap();
        renderer.update(&scene).unwrap();
        let camera =
            scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
        let frame = renderer.render(&camera).unwrap();
        gpu::assert_finite(&frame.image);
        let reference = photongi::output::read_exr(gpu::shared(&format!(
            "reference/AnimatedCornell/pathtrace-t{time}.exr"
        )))
        .unwrap();
        gpu::assert_image_metrics(
            &format!("animated-cornell-t{time}"),
            &frame.image.rgb("").unwrap(),
            &reference.rgb("").unwrap(),
            64,
            |m| match m.rel_mse < 0.012 && (0.97..1.02).contains(&m.luminance_ratio) {
                true => Ok(()),
                false => Err(format!(
                    "frame at {time} s: relMSE {} and mean {}",
                    m.rel_mse, m.luminance_ratio
                )),
            },
        );
    }
    gpu::assert_no_validation_messages(&ctx);
}

/// Where the motion does not reach, frames do not shimmer: the moving box's frames at 0.5 and 0.75 s, from one
/// moved renderer, change by little there (`metrics::flicker`), while the same frames with another photon seed
/// (the noise a per-frame seed would add) change several times as much. Measured at these small settings (48x48,
/// 8192 photons): 0.0147 over 90% of the pixels, 0.060 with the other seed.
#[test]
fn still_parts_of_a_moving_scene_do_not_shimmer() {
    let mut file = SceneFile::open(&gpu::shared(ANIMATED_CORNELL)).unwrap();
    let (a, b) = (
        file.scene(Some(&pose("box", 0.5))).unwrap(),
        file.scene(Some(&pose("box", 0.75))).unwrap(),
    );
    let camera = scene::choose_camera(&a.cameras, &Default::default(), &a.bounds).unwrap();
    let ctx = gpu::context();
    let mut renderer = Renderer::new(&ctx, &a, &settings()).unwrap();
    let first = renderer.render(&camera).unwrap().image;
    renderer.update(&b).unwrap();
    let second = renderer.render(&camera).unwrap().image;
    let mut reseeded = settings();
    reseeded.gi.as_mut().unwrap().photons.seed = 1;
    let other_seed = Renderer::new(&ctx, &b, &reseeded)
        .unwrap()
        .render(&camera)
        .unwrap()
        .image;
    gpu::assert_no_validation_messages(&ctx);
    let moved = photongi::metrics::flicker(&first, &second)
        .unwrap()
        .unwrap();
    let noise = photongi::metrics::flicker(&first, &other_seed)
        .unwrap()
        .unwrap();
    eprintln!("flicker: moved {moved:?}, another seed {noise:?}");
    assert!(moved.still_share > 0.8, "{moved:?}");
    assert!(moved.relative_change < 0.02 && noise.relative_change > 3.0 * moved.relative_change);
}
