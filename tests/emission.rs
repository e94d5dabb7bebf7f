//! Emission is seen with its radiance (emissiveFactor x KHR_materials_emissive_strength) from the front face
//! (counter-clockwise winding) only; KHR_materials_unlit surfaces emit their base colour.

mod common;
use common::gltf_builder::{Geometry, GltfBuilder, Light, Material, Node};
use common::gpu::{self, at};
use glam::Vec3;
use photongi::scene::{self, Camera};

/// A 2 x 2 quad in the plane z = 0 facing +Z when `indices` run counter-clockwise seen from +Z.
fn quad(indices: Vec<u32>) -> Geometry {
    Geometry::indexed(
        vec![
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
        ],
        indices,
    )
}

/// The camera 3 m in front of the quad, looking at its centre.
fn front_camera() -> Camera {
    Camera::look_at(
        "front",
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        0.8,
        0.01,
        10.0,
    )
}

/// An emissive quad ([`quad`]).
fn quad_scene(indices: Vec<u32>) -> scene::Scene {
    let dir = tempfile::tempdir().unwrap();
    let path = GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]).emissive([0.5, 1.0, 0.25], 4.0))
        .mesh(quad(indices), Some(0))
        .node(Node::new().mesh(0))
        .write(dir.path(), "quad");
    scene::load(&path).unwrap()
}

#[test]
fn emission_shows_on_the_front_face_only() {
    let camera = front_camera();
    let front = gpu::render(&quad_scene(vec![0, 1, 2, 0, 2, 3]), &camera, 32, 32);
    assert_eq!(
        at(&front.image, "", 16, 16),
        vec![2.0, 4.0, 1.0],
        "front face: emissive factor x strength"
    );
    assert_eq!(at(&front.image, "", 0, 0), vec![0.0; 3], "background");
    let back = gpu::render(&quad_scene(vec![0, 2, 1, 0, 3, 2]), &camera, 32, 32);
    assert_eq!(
        at(&back.image, "", 16, 16),
        vec![0.0; 3],
        "back face emits nothing"
    );
    assert!(
        at(&back.image, "depth", 16, 16)[0] > 2.9,
        "the back face is still seen"
    );
}

/// KHR_materials_unlit: the surface shows its base colour whatever the light (a point light in front of it here),
/// and it is an emitter of that radiance (which lights the scene like any emissive surface).
#[test]
fn an_unlit_material_shows_its_base_colour_and_emits_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = GltfBuilder::new()
        .material(Material::diffuse([0.25, 0.5, 0.75]))
        .mesh(quad(vec![0, 1, 2, 0, 2, 3]), Some(0))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .light(Light::point(10.0))
                .translation([0.0, 0.0, 1.0]),
        )
        .require_extension("KHR_materials_unlit")
        .edit_json(|j| {
            j["materials"][0]["extensions"] = serde_json::json!({"KHR_materials_unlit": {}})
        })
        .write(dir.path(), "unlit");
    let scene = scene::load(&path).unwrap();
    let m = &scene.materials[0];
    assert_eq!(m.emissive, [0.25, 0.5, 0.75], "emits its base colour");
    assert_eq!(m.base_color[..3], [0.0; 3], "reflects nothing");
    let camera = front_camera();
    let frame = gpu::render(&scene, &camera, 32, 32);
    assert_eq!(
        at(&frame.image, "", 16, 16),
        vec![0.25, 0.5, 0.75],
        "the base colour, unlit by the point light"
    );
}

/// COLOR_0 multiplies an unlit surface's colour as it does a base colour: a quad of base colour (0.25, 0.5, 0.75)
/// and vertex colour (1, 0.5, 0) shows and emits (0.25, 0.25, 0) in the frame, the path tracer and its power.
#[test]
fn vertex_colours_multiply_what_an_unlit_surface_emits() {
    let dir = tempfile::tempdir().unwrap();
    let path = GltfBuilder::new()
        .material(Material::diffuse([0.25, 0.5, 0.75]))
        .mesh(
            quad(vec![0, 1, 2, 0, 2, 3]).colors(vec![[1.0, 0.5, 0.0]; 4]),
            Some(0),
        )
        .node(Node::new().mesh(0))
        .require_extension("KHR_materials_unlit")
        .edit_json(|j| {
            j["materials"][0]["extensions"] = serde_json::json!({"KHR_materials_unlit": {}})
        })
        .write(dir.path(), "unlit-coloured");
    let scene = scene::load(&path).unwrap();
    let expected = [0.25, 0.25, 0.0];
    let camera = front_camera();
    let frame = gpu::render(&scene, &camera, 32, 32);
    let shown = at(&frame.image, "", 16, 16);
    let traced = gpu::path_trace(
        &scene,
        &camera,
        (32, 32),
        photongi::passes::pathtrace::PathTraceSettings {
            spp: 4,
            max_depth: 1,
            seed: 1,
        },
    );
    let traced = at(&traced, "", 16, 16);
    for (what, rgb) in [("frame", &shown), ("path tracer", &traced)] {
        assert!(
            rgb.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-5),
            "{what}: {rgb:?}, expected {expected:?}"
        );
    }
    // The quad (4 m2) emits pi L per m2 from its front.
    let power = photongi::scene::light_power::ScenePower::of(&scene).emissive;
    let want = Vec3::from(expected) * 4.0 * std::f32::consts::PI;
    assert!(
        (power - want).length() < 1e-4 * want.length(),
        "{power} W, expected {want}"
    );
}
