//! Scene probes on the GPU with validation on: coverage of surface samples seen from probes, and greedy probe
//! placement on synthetic rooms and the test scenes.

mod common;
use common::gltf_builder::{cube, Geometry, GltfBuilder, Node};
use common::gpu::{assert_no_validation_messages, context, shared};
use glam::Vec3;
use photongi::scene::gpu::SceneGpu;
use photongi::scene::probes::{coverage, place_probes, surface_samples, Placement};
use photongi::scene::{self, Scene};
use photongi::vk::Context;
use std::sync::Arc;

const SAMPLES: usize = 4000;

/// The unit cube wound inwards: a room whose walls face into it, as an architectural model's do.
fn inward_cube() -> Geometry {
    let mut room = cube();
    for t in room.indices.as_mut().unwrap().chunks_exact_mut(3) {
        t.swap(1, 2);
    }
    for n in room.normals.as_mut().unwrap() {
        *n = n.map(|x| -x);
    }
    room
}

/// A `[0, 8] x [0, 3] x [0, 4]` hall split at x = 4 by a one-sided partition facing room A (x < 4), with a
/// 1 x 2 doorway at z in [1.5, 2.5].
fn two_rooms() -> Scene {
    // Quads (corner, u, v) wound counter-clockwise around u x v = -X, toward room A.
    let partition = [
        ([4.0, 0.0, 0.0], [0.0, 0.0, 1.5], [0.0, 3.0, 0.0]),
        ([4.0, 0.0, 2.5], [0.0, 0.0, 1.5], [0.0, 3.0, 0.0]),
        ([4.0, 2.0, 1.5], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
    ];
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for (corner, u, v) in partition {
        let [c, u, v] = [corner, u, v].map(Vec3::from);
        let base = positions.len() as u32;
        positions.extend([c, c + u, c + u + v, c + v].map(<[f32; 3]>::from));
        indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
    }
    load(
        GltfBuilder::new()
            .mesh(inward_cube(), None)
            .mesh(Geometry::indexed(positions, indices), None)
            .node(
                Node::new()
                    .mesh(0)
                    .translation([4.0, 1.5, 2.0])
                    .scale([8.0, 3.0, 4.0]),
            )
            .node(Node::new().mesh(1)),
        "two-rooms",
    )
}

fn load(builder: GltfBuilder, name: &str) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    scene::load(&builder.write(dir.path(), name)).unwrap()
}

fn upload(scene: &Scene) -> (Arc<Context>, SceneGpu) {
    let ctx = context();
    let scene_gpu = SceneGpu::upload(&ctx, scene).unwrap();
    (ctx, scene_gpu)
}

fn coverage_of(ctx: &Arc<Context>, scene_gpu: &SceneGpu, scene: &Scene, probes: &[Vec3]) -> f64 {
    let samples = surface_samples(scene, SAMPLES, 1);
    let (coverage, covered) = coverage(ctx, scene_gpu, probes, &samples).unwrap();
    assert_eq!(coverage.samples, SAMPLES);
    assert_eq!(covered.len(), SAMPLES);
    coverage.fraction
}

#[test]
fn one_probe_at_the_centre_of_a_box_room_sees_it_all() {
    let scene = load(
        GltfBuilder::new().mesh(inward_cube(), None).node(
            Node::new()
                .mesh(0)
                .translation([0.0, 1.5, 0.0])
                .scale([4.0, 3.0, 5.0]),
        ),
        "room",
    );
    let (ctx, scene_gpu) = upload(&scene);
    let centre = coverage_of(&ctx, &scene_gpu, &scene, &[Vec3::new(0.0, 1.5, 0.0)]);
    let outside = coverage_of(&ctx, &scene_gpu, &scene, &[Vec3::new(0.0, 10.0, 0.0)]);
    assert_no_validation_messages(&ctx);
    assert!(centre > 0.99, "coverage {centre}");
    // From above only the ceiling shows (its back): 20 of the 94 m2.
    assert!(outside < 0.25, "coverage from outside {outside}");
}

#[test]
fn placement_adds_a_probe_in_the_second_room() {
    let scene = two_rooms();
    let (ctx, scene_gpu) = upload(&scene);
    let in_a = Vec3::new(2.0, 1.5, 2.0);
    let alone = coverage_of(&ctx, &scene_gpu, &scene, &[in_a]);
    let Placement {
        probes, coverage, ..
    } = place_probes(&ctx, &scene_gpu, &scene, &[in_a], 8, 0.98).unwrap();
    assert_no_validation_messages(&ctx);
    println!("room A probe alone: {alone:.4}; placed {probes:?}: {coverage:?}");
    assert!((0.4..0.8).contains(&alone), "coverage from room A {alone}");
    assert_eq!(probes[0], in_a);
    assert!(
        probes[1..].iter().any(|p| p.x > 4.0),
        "no probe in room B: {probes:?}"
    );
    assert!(coverage.fraction >= 0.98, "{coverage:?}");
}

#[test]
fn placement_is_deterministic() {
    let scene = two_rooms();
    let (ctx, scene_gpu) = upload(&scene);
    let fixed = [Vec3::new(1.0, 2.0, 1.0)];
    let first = place_probes(&ctx, &scene_gpu, &scene, &fixed, 4, 1.0).unwrap();
    let second = place_probes(&ctx, &scene_gpu, &scene, &fixed, 4, 1.0).unwrap();
    assert_no_validation_messages(&ctx);
    assert_eq!(
        (&first.probes, first.coverage),
        (&second.probes, second.coverage)
    );
    assert!(first.probes.len() > 1, "{first:?}");
}

#[test]
fn placement_covers_the_point_light_cornell_box() {
    let scene = scene::load(&shared("scenes/CornellBox-Point/CornellBox-Point.gltf")).unwrap();
    let (ctx, scene_gpu) = upload(&scene);
    let light = [scene.lights[0].position];
    let alone = coverage_of(&ctx, &scene_gpu, &scene, &light);
    let placement = place_probes(&ctx, &scene_gpu, &scene, &light, 8, 0.99).unwrap();
    assert_no_validation_messages(&ctx);
    println!(
        "CornellBox-Point: the light probe alone covers {alone:.4}; with {} probes {:?}",
        placement.probes.len(),
        placement.coverage
    );
    assert!((0.6..0.9).contains(&alone), "light probe alone {alone}");
    // About 5% of the area, the boxes' bottoms and the floor under them, is seen from nowhere: 0.99 is out of reach
    // and placement stops when no candidate adds anything, before the 8 probes.
    assert!(placement.coverage.fraction > 0.94, "{placement:?}");
    assert!(placement.probes.len() < 1 + 8, "{placement:?}");
    // The light cubes do not count against the scene probes asked for: none asked, none placed (`--probes 0`
    // placed as many as there were lights).
    for extra in [0, 1] {
        let scene_probes =
            scene::probes::scene_probes(&ctx, &scene_gpu, &scene, &[], &[], extra, 0.99).unwrap();
        assert_eq!(
            (scene_probes.placed, scene_probes.probes.len()),
            (extra, extra)
        );
    }
}

#[test]
fn placement_covers_zdm2_but_its_outer_hull() {
    let scene = scene::load(&shared("scenes/zdm2-Sauerbraten-Godot/zdm2.glb")).unwrap();
    let (ctx, scene_gpu) = upload(&scene);
    let placement = place_probes(&ctx, &scene_gpu, &scene, &[], 32, 0.99).unwrap();
    assert_no_validation_messages(&ctx);
    println!(
        "zdm2: {} probes {:?}",
        placement.probes.len(),
        placement.coverage
    );
    // About 40% of zdm2's area is the outside of the level's hull (outer walls and underside facing the void),
    // visible only from outside the scene bounds, where no candidate lies.
    assert_eq!(placement.probes.len(), 32);
    assert!(placement.coverage.fraction > 0.45, "{placement:?}");
}
