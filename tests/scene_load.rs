//! glTF loading without a GPU: the test scenes, the embedded default, transforms, normals, materials, lights,
//! cameras, and bad input that must fail with a message naming the file and the problem.

mod common;

use common::gltf_builder::{
    cube, plane, Camera, Geometry, GltfBuilder, Light, Material, Node, Texture, TextureRef,
};
use glam::{Mat4, Quat, Vec2, Vec3};
use photongi::scene::{self, LightKind, Scene};
use std::f32::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

const SCENES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/scenes");

fn shared(file: &str) -> PathBuf {
    Path::new(SCENES).join(file)
}

fn load(path: &Path) -> Scene {
    scene::load(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Loading fails with a message that starts with the path and contains every part.
fn assert_fails(path: &Path, parts: &[&str]) {
    let err = scene::load(path)
        .expect_err("loads, but must not")
        .to_string();
    assert!(
        err.starts_with(&format!("{}: ", path.display())),
        "does not name the file: {err}"
    );
    for part in parts {
        assert!(err.contains(part), "lacks {part:?}: {err}");
    }
}

fn triangle() -> Geometry {
    Geometry::indexed(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![0, 1, 2],
    )
}

/// One mesh (the given geometry, default material) on one node.
fn single(geometry: Geometry) -> GltfBuilder {
    GltfBuilder::new()
        .mesh(geometry, None)
        .node(Node::new().mesh(0))
}

fn position(s: &Scene, i: u32) -> Vec3 {
    Vec3::from(s.vertices[i as usize].position)
}

fn normal(s: &Scene, i: u32) -> Vec3 {
    Vec3::from(s.vertices[i as usize].normal)
}

/// Unit normal of each triangle from its CCW winding.
fn face_normals(s: &Scene) -> Vec<Vec3> {
    s.indices
        .chunks_exact(3)
        .map(|t| {
            (position(s, t[1]) - position(s, t[0]))
                .cross(position(s, t[2]) - position(s, t[0]))
                .normalize()
        })
        .collect()
}

/// Every vertex normal of a flat-faced mesh equals its triangle's winding normal and points away from `centre`.
fn assert_front_faces_outward(s: &Scene, centre: Vec3) {
    for (t, face) in s.indices.chunks_exact(3).zip(face_normals(s)) {
        let mid = (position(s, t[0]) + position(s, t[1]) + position(s, t[2])) / 3.0;
        assert!(face.dot(mid - centre) > 0.0, "triangle {t:?} winds inward");
        for &i in t {
            assert!(
                normal(s, i).dot(face) > 0.999,
                "vertex {i}: normal {} vs face {face}",
                normal(s, i)
            );
        }
    }
}

// ---- the test scenes (tests/data) --------------------------------------------------------------------------

#[test]
fn cornell_box_point() {
    let s = load(&shared("CornellBox-Point/CornellBox-Point.gltf"));
    assert_eq!(s.triangle_count(), 34);
    assert_eq!(s.lights.len(), 1);
    let light = &s.lights[0];
    assert_eq!(
        (light.kind, light.position, light.intensity),
        (LightKind::Point, Vec3::new(0.0, 1.8, 0.0), Vec3::splat(8.0))
    );
    assert_eq!(s.cameras.len(), 1);
    let cam = &s.cameras[0];
    assert_eq!(
        (cam.name.as_str(), cam.eye, cam.forward, cam.up),
        ("main", Vec3::new(0.0, 1.0, 3.9), Vec3::NEG_Z, Vec3::Y)
    );
    assert!(cam.znear > 0.0 && cam.zfar > cam.znear);
    assert_eq!(s.materials.len(), 3);
    assert!(s
        .materials
        .iter()
        .all(|m| m.metallic == 0.0 && m.roughness == 1.0 && !m.is_emissive()));
    assert!(
        (s.bounds.min - Vec3::new(-1.0, 0.0, -1.0)).length() < 1e-4,
        "{:?}",
        s.bounds
    );
    assert!(
        (s.bounds.max - Vec3::new(1.0, 2.0, 1.0)).length() < 1e-4,
        "{:?}",
        s.bounds
    );
    assert_eq!(s.extensions_used, ["KHR_lights_punctual"]);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn cornell_box_bevy_glb_is_lit_by_its_emissive_ceiling() {
    let s = load(&shared("CornellBox-Bevy/CornellBox.glb"));
    assert_eq!(s.triangle_count(), 36);
    assert!(s.lights.is_empty() && s.cameras.is_empty());
    let emitters: Vec<_> = s.materials.iter().filter(|m| m.is_emissive()).collect();
    assert_eq!(emitters.len(), 1);
    assert_eq!(
        emitters[0].emissive, [100.0; 3],
        "emissiveFactor 1 x KHR_materials_emissive_strength 100"
    );
    assert_eq!(s.emissive_triangle_count(), 2);
}

#[test]
fn cornell_box_glass_mirror_khr_has_glass_mirror_and_emitter() {
    let s = load(&shared("CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf"));
    assert_eq!(s.triangle_count(), 16732);
    assert_eq!(s.cameras.len(), 1);
    assert!(s.lights.is_empty());
    let glass: Vec<_> = s
        .materials
        .iter()
        .filter(|m| m.transmission > 0.0)
        .collect();
    assert_eq!(glass.len(), 1);
    assert_eq!(
        (glass[0].transmission, glass[0].ior, glass[0].volume),
        (1.0, 1.5, true)
    );
    assert!(
        s.materials
            .iter()
            .any(|m| m.metallic == 1.0 && m.roughness == 0.0 && m.is_specular()),
        "the mirror"
    );
    assert!(s.materials.iter().any(|m| m.emissive == [10.0; 3]));
    assert!(s.emissive_triangle_count() > 0);
}

#[test]
fn original_cornell_box_glass_mirror_names_its_dangling_texture() {
    assert_fails(
        &shared("CornellBox-GlassMirror-nvpro/cornellBox.gltf"),
        &["invalid glTF: textures[0].source: index out of bounds"],
    );
}

#[test]
fn zdm2_glb_has_no_materials_so_gets_the_default_one() {
    let s = load(&shared("zdm2-Sauerbraten-Godot/zdm2.glb"));
    assert_eq!(s.triangle_count(), 58772);
    assert_eq!(s.materials, [photongi::scene::Material::default()]);
    assert!(s.lights.is_empty() && s.cameras.is_empty());
    for v in &s.vertices {
        assert!((Vec3::from(v.normal).length() - 1.0).abs() < 1e-4);
    }
}

#[test]
fn embedded_default_scene_equals_the_shared_file() {
    let embedded = scene::load_default().unwrap();
    let file = load(&shared("CornellBox-Point/CornellBox-Point.gltf"));
    assert_eq!(embedded.source, scene::DEFAULT_SCENE_NAME);
    assert_eq!(embedded.vertices, file.vertices);
    assert_eq!(embedded.indices, file.indices);
    assert_eq!(embedded.materials, file.materials);
    assert_eq!(embedded.lights, file.lights);
    assert_eq!(embedded.cameras, file.cameras);
    assert_eq!(embedded.bounds, file.bounds);
    assert_eq!(embedded.extensions_used, file.extensions_used);
}

// ---- bad input ---------------------------------------------------------------------------------------------

#[test]
fn missing_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nope.gltf");
    assert_fails(&path, &[&format!("file not found at {}", path.display())]);
}

#[test]
fn missing_bin_file_is_named_with_its_absolute_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = single(triangle()).write(dir.path(), "tri");
    std::fs::remove_file(dir.path().join("tri.bin")).unwrap();
    assert_fails(
        &path,
        &[&format!(
            "buffer 0 'tri.bin': file not found at {}",
            dir.path().join("tri.bin").display()
        )],
    );
}

#[test]
fn truncated_bin() {
    let dir = tempfile::tempdir().unwrap();
    let path = single(triangle()).write(dir.path(), "tri");
    let bin = dir.path().join("tri.bin");
    let len = std::fs::metadata(&bin).unwrap().len();
    std::fs::File::options()
        .write(true)
        .open(&bin)
        .unwrap()
        .set_len(len - 4)
        .unwrap();
    assert_fails(
        &path,
        &[
            "buffer 0 'tri.bin': truncated",
            &format!("byteLength is {len} but it holds {} bytes", len - 4),
        ],
    );
}

#[test]
fn index_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let mut g = triangle();
    g.indices = Some(vec![0, 1, 7]);
    assert_fails(
        &single(g).write(dir.path(), "bad"),
        &["mesh 0 primitive 0: index 7 >= vertex count 3"],
    );
}

#[test]
fn non_finite_attributes() {
    let dir = tempfile::tempdir().unwrap();
    let mut g = triangle();
    g.positions[1][0] = f32::NAN;
    assert_fails(
        &single(g).write(dir.path(), "nan"),
        &["mesh 0 primitive 0: POSITION[1] is not finite"],
    );
    let g = triangle().normals(vec![
        [0.0, 0.0, 1.0],
        [0.0, 0.0, f32::INFINITY],
        [0.0, 0.0, 1.0],
    ]);
    assert_fails(
        &single(g).write(dir.path(), "inf"),
        &["NORMAL[1] is not finite"],
    );
    let g = triangle().uvs(vec![[0.0, 0.0], [0.0, 0.0], [f32::NAN, 0.0]]);
    assert_fails(
        &single(g).write(dir.path(), "uv"),
        &["TEXCOORD_0[2] is not finite"],
    );
}

#[test]
fn required_extensions_we_do_not_read_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let b = single(triangle())
        .require_extension("KHR_materials_volume")
        .require_extension("KHR_draco_mesh_compression");
    assert_fails(
        &b.write(dir.path(), "draco"),
        &["requires unsupported extension(s) KHR_draco_mesh_compression ("],
    );
    // gltf itself does not know KHR_materials_volume; the loader reads it, so requiring it is fine.
    let s = load(
        &single(triangle())
            .require_extension("KHR_materials_volume")
            .write(dir.path(), "volume"),
    );
    assert_eq!(s.triangle_count(), 1);
}

#[test]
fn scene_without_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let empty = GltfBuilder::new().node(Node::new().name("nothing"));
    assert_fails(
        &empty.write(dir.path(), "empty"),
        &["no triangles to render"],
    );
    let lines = single(Geometry::unindexed(vec![[0.0; 3], [1.0, 0.0, 0.0]]).mode(1));
    assert_fails(
        &lines.write(dir.path(), "lines"),
        &["no triangles to render"],
    );
}

#[test]
fn accessor_and_view_ranges_are_checked_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &str); 6] = [
        (
            "count",
            |j| j["accessors"][0]["count"] = 4.into(),
            "mesh 0 primitive 0: POSITION (accessor 0): 4 elements of 12 bytes (stride 12) from byte 0 overrun bufferView 0 (36 bytes)",
        ),
        ("offset", |j| j["accessors"][0]["byteOffset"] = (1u64 << 62).into(), "overrun bufferView 0"),
        ("stride", |j| j["bufferViews"][0]["byteStride"] = 4.into(), "byteStride 4 is less than an element (12 bytes)"),
        ("view", |j| j["bufferViews"][1]["byteLength"] = 1000.into(), "bufferView 1: bytes 36..+1000 lie outside buffer 0"),
        ("layout", |j| j["accessors"][1]["componentType"] = 5126.into(), "indices (accessor 1): is F32 Scalar, allowed: U8 Scalar, U16 Scalar, U32 Scalar"),
        ("zero", |j| j["accessors"][1]["count"] = 0.into(), "indices (accessor 1): count is 0"),
    ];
    for (name, edit, message) in cases {
        assert_fails(
            &single(triangle()).edit_json(edit).write(dir.path(), name),
            &[message],
        );
    }
}

#[test]
fn sparse_accessors_are_read_and_range_checked() {
    let dir = tempfile::tempdir().unwrap();
    // One sparse value: vertex (index 0, from the index buffer) takes vertex 2's position (bytes 24.. of view 0).
    let sparse = |indices_offset: u32| {
        move |j: &mut serde_json::Value| {
            j["accessors"][0]["sparse"] = serde_json::json!({
                "count": 1,
                "indices": { "bufferView": 1, "byteOffset": indices_offset, "componentType": 5125 },
                "values": { "bufferView": 0, "byteOffset": 24 },
            })
        }
    };
    let s = load(
        &single(triangle())
            .edit_json(sparse(0))
            .write(dir.path(), "sparse"),
    );
    assert_eq!(s.vertices[0].position, [0.0, 1.0, 0.0]);
    assert_fails(
        &single(triangle()).edit_json(sparse(100)).write(dir.path(), "bad_sparse"),
        &["POSITION (accessor 0): sparse indices: 1 elements of 4 bytes (stride 4) from byte 100 overrun bufferView 1"],
    );
}

/// A sparse accessor without a bufferView is zeros that its sparse values replace (glTF 2.0 3.6.2.3): exporters
/// write morph targets that move a few vertices this way. Its count must be POSITION's, which bounds it; POSITION
/// itself without one is refused by name, and so (by gltf's validation) is an accessor of zeros alone.
#[test]
fn a_sparse_morph_target_without_a_buffer_view_moves_its_vertices() {
    let dir = tempfile::tempdir().unwrap();
    // Target 0 moves vertex 0 (index 0, from the index buffer) by vertex 2's position (0, 1, 0); weight 0.5.
    let target = |j: &mut serde_json::Value| {
        let accessors = j["accessors"].as_array_mut().unwrap();
        accessors.push(serde_json::json!({
            "componentType": 5126, "count": 3, "type": "VEC3",
            "sparse": {
                "count": 1,
                "indices": { "bufferView": 1, "byteOffset": 0, "componentType": 5125 },
                "values": { "bufferView": 0, "byteOffset": 24 },
            },
        }));
        let target = accessors.len() - 1;
        j["meshes"][0]["primitives"][0]["targets"] = serde_json::json!([{ "POSITION": target }]);
        j["meshes"][0]["weights"] = serde_json::json!([0.5]);
    };
    let s = load(
        &single(triangle())
            .edit_json(target)
            .write(dir.path(), "sparse_target"),
    );
    let base = load(&single(triangle()).write(dir.path(), "base"));
    assert_eq!(
        s.vertices[0].position,
        (Vec3::from(base.vertices[0].position) + Vec3::new(0.0, 0.5, 0.0)).to_array()
    );
    assert_eq!(s.vertices[1].position, base.vertices[1].position);

    let miscounted = move |j: &mut serde_json::Value| {
        target(j);
        j["accessors"].as_array_mut().unwrap().last_mut().unwrap()["count"] = 1000000000.into();
    };
    assert_fails(
        &single(triangle())
            .edit_json(miscounted)
            .write(dir.path(), "miscounted"),
        &["morph target POSITION (accessor 2): has 1000000000 elements but POSITION has 3"],
    );
    let viewless_position = |j: &mut serde_json::Value| {
        j["accessors"][0]
            .as_object_mut()
            .unwrap()
            .remove("bufferView");
        j["accessors"][0]["sparse"] = serde_json::json!({
            "count": 1,
            "indices": { "bufferView": 1, "byteOffset": 0, "componentType": 5125 },
            "values": { "bufferView": 0, "byteOffset": 24 },
        });
    };
    assert_fails(
        &single(triangle())
            .edit_json(viewless_position)
            .write(dir.path(), "viewless_position"),
        &["POSITION (accessor 0): has no bufferView"],
    );
    let zero_colors = |j: &mut serde_json::Value| {
        let accessors = j["accessors"].as_array_mut().unwrap();
        accessors.push(serde_json::json!({ "componentType": 5126, "count": 3, "type": "VEC3" }));
        let colors = accessors.len() - 1;
        j["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = colors.into();
    };
    assert_fails(
        &single(triangle())
            .edit_json(zero_colors)
            .write(dir.path(), "zero_colors"),
        &["accessors[2].bufferView: missing data"],
    );
}

#[test]
fn node_cycles_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let b = single(triangle()).edit_json(|j| j["nodes"][0]["children"] = serde_json::json!([0]));
    assert_fails(
        &b.write(dir.path(), "cycle"),
        &["node 0: met twice in the node hierarchy"],
    );
}

#[test]
fn dangling_light_index_is_a_validation_error() {
    let dir = tempfile::tempdir().unwrap();
    let b = single(triangle())
        .node(Node::new().light(Light::point(1.0)))
        .edit_json(|j| j["nodes"][1]["extensions"]["KHR_lights_punctual"]["light"] = 5.into());
    assert_fails(&b.write(dir.path(), "light"), &["invalid glTF: nodes[1]"]);
}

#[test]
fn every_truncation_of_a_glb_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let b = GltfBuilder::new()
        .texture(Texture::rgba(1, 1, &[255; 4]))
        .material(Material::diffuse([1.0; 3]).base_color_texture(TextureRef::new(0)))
        .mesh(cube(), Some(0))
        .node(Node::new().mesh(0));
    let glb = std::fs::read(b.write_glb(dir.path(), "whole")).unwrap();
    let path = dir.path().join("cut.glb");
    for len in 0..glb.len() {
        std::fs::write(&path, &glb[..len]).unwrap();
        assert_fails(&path, &[]);
    }
}

#[test]
fn undecodable_image() {
    let dir = tempfile::tempdir().unwrap();
    let b = GltfBuilder::new()
        .texture(Texture::encoded(b"not an image".to_vec()))
        .material(
            Material::diffuse([1.0; 3])
                .name("paint")
                .base_color_texture(TextureRef::new(0)),
        )
        .mesh(triangle(), Some(0))
        .node(Node::new().mesh(0));
    assert_fails(
        &b.write(dir.path(), "img"),
        &["material 0 'paint': baseColorTexture: image 0: cannot decode"],
    );
}

// ---- containers and URIs -----------------------------------------------------------------------------------

#[test]
fn external_embedded_and_glb_containers_load_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let b = single(cube());
    let external = load(&b.write(dir.path(), "external"));
    let embedded = load(&b.write_embedded(dir.path(), "embedded"));
    let glb = load(&b.write_glb(dir.path(), "binary"));
    let encoded = load(
        &b.edit_json(|j| j["buffers"][0]["uri"] = "with%20space.bin".into())
            .write(dir.path(), "with space"),
    );
    for other in [&embedded, &glb, &encoded] {
        assert_eq!(other.vertices, external.vertices);
        assert_eq!(other.indices, external.indices);
    }
}

// ---- geometry ----------------------------------------------------------------------------------------------

#[test]
fn nested_trs_and_matrix_nodes_equal_their_flattened_twin() {
    let dir = tempfile::tempdir().unwrap();
    let (t, r, s) = (
        Vec3::new(1.0, 2.0, 3.0),
        Quat::from_rotation_y(0.7),
        Vec3::new(2.0, 1.0, 0.5),
    );
    let middle = Mat4::from_rotation_x(0.3) * Mat4::from_translation(Vec3::new(0.0, -1.0, 0.5));
    let (lt, lr, ls) = (
        Vec3::new(0.2, 0.0, 0.0),
        Quat::from_rotation_z(-1.1),
        Vec3::new(1.0, 3.0, 1.0),
    );
    let nested = GltfBuilder::new()
        .mesh(cube(), None)
        .node(
            Node::new()
                .translation(t.into())
                .rotation(r.into())
                .scale(s.into())
                .children([1]),
        )
        .node(Node::new().matrix(middle.to_cols_array()).children([2]))
        .node(
            Node::new()
                .translation(lt.into())
                .rotation(lr.into())
                .scale(ls.into())
                .mesh(0),
        );
    let world = Mat4::from_scale_rotation_translation(s, r, t)
        * middle
        * Mat4::from_scale_rotation_translation(ls, lr, lt);
    let flat = GltfBuilder::new()
        .mesh(cube(), None)
        .node(Node::new().matrix(world.to_cols_array()).mesh(0));
    let (a, b) = (
        load(&nested.write(dir.path(), "nested")),
        load(&flat.write(dir.path(), "flat")),
    );
    assert_eq!(a.indices, b.indices);
    for (va, vb) in a.vertices.iter().zip(&b.vertices) {
        assert!(
            (Vec3::from(va.position) - Vec3::from(vb.position)).length() < 1e-5,
            "{va:?} vs {vb:?}"
        );
        assert!(
            (Vec3::from(va.normal) - Vec3::from(vb.normal)).length() < 1e-5,
            "{va:?} vs {vb:?}"
        );
    }
    // Non-uniform scale and shear: normals still match the faces (the inverse transpose).
    assert_front_faces_outward(&a, world.transform_point3(Vec3::ZERO));
}

#[test]
fn mirroring_node_keeps_ccw_front_faces() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(
        &GltfBuilder::new()
            .mesh(cube(), None)
            .node(Node::new().scale([-1.0, 2.0, 1.0]).mesh(0))
            .write(dir.path(), "mirror"),
    );
    assert_front_faces_outward(&s, Vec3::ZERO);
}

#[test]
fn missing_normals_become_flat_face_normals() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(&single(cube().without_normals()).write(dir.path(), "flat"));
    assert_eq!(
        (s.triangle_count(), s.vertices.len()),
        (12, 36),
        "vertices are duplicated per triangle"
    );
    assert_front_faces_outward(&s, Vec3::ZERO);
}

#[test]
fn zero_normals_are_replaced_by_the_face_normal() {
    let dir = tempfile::tempdir().unwrap();
    let mut g = plane(2.0);
    g.normals = Some(vec![[0.0, 1.0, 0.0], [0.0; 3], [0.0; 3], [0.0, 1.0, 0.0]]);
    let s = load(&single(g).write(dir.path(), "zero"));
    assert!(
        s.vertices.iter().all(|v| v.normal == [0.0, 1.0, 0.0]),
        "{:?}",
        s.vertices
    );
}

#[test]
fn strips_and_fans_become_lists_and_lines_are_skipped_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let quad = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    let fan = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let b = GltfBuilder::new()
        .mesh_of(vec![
            (Geometry::unindexed(quad).mode(5), None),
            (Geometry::unindexed(fan).mode(6), None),
            (
                Geometry::unindexed(vec![[0.0; 3], [1.0, 0.0, 0.0]]).mode(1),
                None,
            ),
        ])
        .node(Node::new().mesh(0));
    let s = load(&b.write(dir.path(), "modes"));
    assert_eq!(s.triangle_count(), 4);
    assert!(
        face_normals(&s).iter().all(|n| n.dot(Vec3::Z) > 0.999),
        "all face +Z: {:?}",
        face_normals(&s)
    );
    assert_eq!(s.warnings.len(), 1);
    assert!(
        s.warnings[0].contains("mesh 0 primitive 2: mode Lines"),
        "{:?}",
        s.warnings
    );
}

#[test]
fn uvs_are_read_and_default_to_zero() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(&single(plane(1.0)).write(dir.path(), "uv"));
    assert_eq!(
        s.vertices.iter().map(|v| v.uv).collect::<Vec<_>>(),
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]
    );
    let s = load(&single(triangle()).write(dir.path(), "no_uv"));
    assert!(s.vertices.iter().all(|v| v.uv == [0.0; 2]));
}

// ---- materials and textures --------------------------------------------------------------------------------

#[test]
fn material_factors_and_extensions() {
    let dir = tempfile::tempdir().unwrap();
    let b = GltfBuilder::new()
        .material(
            Material::diffuse([0.5, 0.25, 1.0])
                .name("lamp")
                .emissive([1.0, 0.5, 0.0], 4.0)
                .specular_color(0.0, [1.0, 0.0, 0.0]),
        )
        .material(
            Material::diffuse([1.0; 3])
                .name("glass")
                .roughness(0.0)
                .transmission(1.0)
                .ior(1.33)
                .volume(0.1)
                .double_sided(),
        )
        .mesh(triangle(), Some(1))
        .mesh(triangle(), Some(0))
        .mesh(triangle(), None)
        .mesh(triangle(), None)
        .node(Node::new().mesh(0))
        .node(Node::new().mesh(1))
        .node(Node::new().mesh(2))
        .node(Node::new().mesh(3));
    let s = load(&b.write(dir.path(), "materials"));
    // In order of first use; the default material is appended once.
    let names: Vec<_> = s.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["glass", "lamp", "default"]);
    let (glass, lamp) = (&s.materials[0], &s.materials[1]);
    assert_eq!(
        (
            glass.transmission,
            glass.ior,
            glass.volume,
            glass.double_sided,
            glass.roughness
        ),
        (1.0, 1.33, true, true, 0.0)
    );
    assert_eq!(
        (lamp.base_color, lamp.emissive),
        ([0.5, 0.25, 1.0, 1.0], [4.0, 2.0, 0.0])
    );
    assert_eq!(
        (
            lamp.specular,
            lamp.specular_color,
            lamp.metallic,
            lamp.transmission
        ),
        (0.0, [1.0, 0.0, 0.0], 0.0, 0.0)
    );
    assert_eq!(
        s.materials[2].metallic, 1.0,
        "the glTF default material is metallic"
    );
    let per_triangle: Vec<u32> = s
        .indices
        .chunks_exact(3)
        .map(|t| s.vertices[t[0] as usize].material)
        .collect();
    assert_eq!(per_triangle, [0, 1, 2, 2]);
    assert_eq!(
        s.extensions_used,
        [
            "KHR_materials_emissive_strength",
            "KHR_materials_ior",
            "KHR_materials_specular",
            "KHR_materials_transmission",
            "KHR_materials_volume"
        ]
    );
}

#[test]
fn textures_per_colour_space_with_sampler_and_texture_transform() {
    let dir = tempfile::tempdir().unwrap();
    let pixels: Vec<u8> = (0..16).collect();
    let b = GltfBuilder::new()
        .texture(Texture::rgba(2, 2, &pixels).nearest().wrap(33071, 33648))
        .material(
            Material::diffuse([1.0; 3])
                .base_color_texture(TextureRef::new(0).transform(
                    [0.5, 0.25],
                    FRAC_PI_2,
                    [2.0, 3.0],
                ))
                .emissive_texture(TextureRef::new(0))
                .metallic_roughness_texture(TextureRef::new(0).tex_coord(1)),
        )
        .mesh(plane(1.0), Some(0))
        .node(Node::new().mesh(0));
    let s = load(&b.write(dir.path(), "textured"));
    let m = &s.materials[0];
    let (base, emissive, mr) = (
        m.base_color_texture.unwrap(),
        m.emissive_texture.unwrap(),
        m.metallic_roughness_texture.unwrap(),
    );
    assert_eq!(
        s.textures.len(),
        2,
        "one sRGB texture shared by base colour and emission, one linear"
    );
    assert_eq!(base.texture, emissive.texture);
    assert_ne!(base.texture, mr.texture);
    let (srgb, linear) = (
        &s.textures[base.texture as usize],
        &s.textures[mr.texture as usize],
    );
    assert!(srgb.srgb && !linear.srgb);
    assert_eq!(
        (srgb.width, srgb.height, &srgb.rgba8[..]),
        (2, 2, pixels.as_slice())
    );
    assert_eq!(
        (
            srgb.sampler.wrap_s,
            srgb.sampler.wrap_t,
            srgb.sampler.nearest
        ),
        (0, 1, true)
    );
    // uv' = T * R * S * uv with R = [[cos, sin], [-sin, cos]]: (1, 0) -> S (2, 0) -> R (0, -2) -> T (0.5, -1.75).
    let apply = |t: [[f32; 2]; 3], uv: Vec2| {
        Vec2::from(t[0]) * uv.x + Vec2::from(t[1]) * uv.y + Vec2::from(t[2])
    };
    assert!(
        (apply(base.transform, Vec2::X) - Vec2::new(0.5, -1.75)).length() < 1e-6,
        "{:?}",
        base.transform
    );
    assert!(
        (apply(base.transform, Vec2::Y) - Vec2::new(3.5, 0.25)).length() < 1e-6,
        "{:?}",
        base.transform
    );
    assert_eq!(emissive.transform, [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]);
    // TEXCOORD_1 is read where a texture asks for it (it was TEXCOORD_0, with a warning).
    assert_eq!((base.tex_coord, mr.tex_coord), (0, 1));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.extensions_used, ["KHR_texture_transform"]);
}

/// A normal map's KHR_texture_transform (which the gltf crate reads on texture infos only) is read from its JSON,
/// its texCoord override included; a malformed one is an error naming it.
#[test]
fn a_normal_maps_texture_transform_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let transform = serde_json::json!({"offset": [0.5, 0.25], "rotation": FRAC_PI_2, "scale": [2.0, 3.0], "texCoord": 1});
    let b = |t: serde_json::Value| {
        GltfBuilder::new()
            .texture(Texture::rgba(1, 1, &[128, 128, 255, 255]))
            .material(Material::diffuse([1.0; 3]))
            .mesh(plane(1.0).uvs1(vec![[0.0; 2]; 4]), Some(0))
            .node(Node::new().mesh(0))
            .edit_json(move |j| {
                j["materials"][0]["normalTexture"] = serde_json::json!({
                    "index": 0,
                    "extensions": {"KHR_texture_transform": t.clone()}
                });
                j["extensionsUsed"] = serde_json::json!(["KHR_texture_transform"]);
            })
    };
    let s = load(&b(transform).write(dir.path(), "normal-transform"));
    let normal = s.materials[0].normal_texture.unwrap();
    // The same matrix as the base colour's above.
    let apply = |uv: Vec2| {
        Vec2::from(normal.transform[0]) * uv.x
            + Vec2::from(normal.transform[1]) * uv.y
            + Vec2::from(normal.transform[2])
    };
    assert!((apply(Vec2::X) - Vec2::new(0.5, -1.75)).length() < 1e-6);
    assert!((apply(Vec2::Y) - Vec2::new(3.5, 0.25)).length() < 1e-6);
    assert_eq!(normal.tex_coord, 1);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let path = b(serde_json::json!({"scale": "big"})).write(dir.path(), "bad-transform");
    let err = format!("{:#}", photongi::scene::load(&path).unwrap_err());
    assert!(
        err.contains("normalTexture: KHR_texture_transform scale is not two numbers"),
        "{err}"
    );
}

// ---- lights and cameras ------------------------------------------------------------------------------------

#[test]
fn punctual_lights_take_their_node_transform() {
    let dir = tempfile::tempdir().unwrap();
    let down = Quat::from_rotation_x(-FRAC_PI_2);
    let b = single(plane(4.0))
        .node(
            Node::new()
                .name("bulb")
                .translation([0.0, 1.0, 0.0])
                .light(Light::point(2.0).color([1.0, 0.5, 0.25]).range(10.0)),
        )
        .node(
            Node::new()
                .translation([1.0, 2.0, 0.0])
                .rotation(down.into())
                .children([3]),
        )
        .node(
            Node::new()
                .translation([0.0, 0.0, -1.0])
                .light(Light::spot(5.0, 0.2, 0.4)),
        )
        .node(
            Node::new()
                .rotation(down.into())
                .scale([3.0, 3.0, 3.0])
                .light(Light::directional(100.0)),
        );
    let s = load(&b.write(dir.path(), "lights"));
    assert_eq!(s.lights.len(), 3);
    let (point, spot, sun) = (&s.lights[0], &s.lights[1], &s.lights[2]);
    assert_eq!(
        (point.name.as_str(), point.kind, point.range),
        ("bulb", LightKind::Point, Some(10.0))
    );
    assert_eq!(
        (point.position, point.intensity),
        (Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, 1.0, 0.5))
    );
    assert_eq!(
        spot.kind,
        LightKind::Spot {
            inner_cone: 0.2,
            outer_cone: 0.4
        }
    );
    assert!(
        (spot.position - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6,
        "1 m along the parent's -Z (down): {}",
        spot.position
    );
    assert!(
        (spot.direction - Vec3::NEG_Y).length() < 1e-6,
        "{}",
        spot.direction
    );
    assert_eq!(
        (spot.name.as_str(), spot.intensity, spot.range),
        ("light 1", Vec3::splat(5.0), None)
    );
    assert_eq!(sun.kind, LightKind::Directional);
    assert!(
        (sun.direction - Vec3::NEG_Y).length() < 1e-6,
        "normalised despite the scale: {}",
        sun.direction
    );
}

#[test]
fn perspective_cameras_in_node_order_and_orthographic_ones_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let b = single(cube())
        .node(Node::new().camera(Camera::perspective(0.8).name("a")).translation([0.0, 0.0, 5.0]).children([3]))
        .node(Node::new().name("node c").camera(Camera::perspective(0.5).clip(0.1, None)).translation([0.0, 0.0, 50.0]))
        .node(Node::new().camera(Camera::perspective(0.6)).translation([5.0, 0.0, 0.0]).rotation(Quat::from_rotation_y(FRAC_PI_2).into()))
        .node(Node::new().name("ortho").translation([0.0, 5.0, 0.0]))
        .edit_json(|j| {
            j["cameras"].as_array_mut().unwrap().push(serde_json::json!({ "type": "orthographic", "orthographic": { "xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0 } }));
            j["nodes"][4]["camera"] = 3.into();
        });
    let s = load(&b.write(dir.path(), "cameras"));
    let names: Vec<_> = s.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        ["a", "camera 1", "node c"],
        "depth-first node order; names from camera, node, or position"
    );
    let side = &s.cameras[1];
    assert!(
        (side.eye - Vec3::new(5.0, 0.0, 5.0)).length() < 1e-6,
        "child of the camera node at z = 5: {}",
        side.eye
    );
    assert!(
        (side.forward - Vec3::NEG_X).length() < 1e-6 && (side.up - Vec3::Y).length() < 1e-6,
        "{side:?}"
    );
    assert_eq!((side.yfov, side.znear, side.zfar), (0.6, 0.01, 100.0));
    let far = &s.cameras[2];
    assert_eq!(
        far.znear, 0.1,
        "an infinite projection keeps its near plane"
    );
    assert!(
        far.zfar.is_finite() && far.zfar > 50.0 + 0.5,
        "and gets a far plane that holds the scene: {}",
        far.zfar
    );
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("node 4 'ortho': orthographic camera 3 skipped")),
        "{:?}",
        s.warnings
    );
}

/// `single(triangle())` whose node carries EXT_mesh_gpu_instancing with these per-instance attributes (each a
/// list of f32 vectors, put in a buffer of their own as a data URI).
fn instanced(attributes: &[(&'static str, Vec<Vec<f32>>)]) -> GltfBuilder {
    let attributes: Vec<(&'static str, Vec<Vec<f32>>)> = attributes.to_vec();
    single(triangle())
        .node(Node::new().mesh(0).translation([0.0, 0.0, 10.0]))
        .edit_json(move |j| {
            let mut ext = serde_json::Map::new();
            for (name, values) in &attributes {
                let bytes: Vec<u8> = values.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
                let uri = format!(
                    "data:application/octet-stream;base64,{}",
                    base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &bytes)
                );
                let buffer = j["buffers"].as_array().unwrap().len();
                j["buffers"].as_array_mut().unwrap().push(serde_json::json!({"uri": uri, "byteLength": bytes.len()}));
                let view = j["bufferViews"].as_array().unwrap().len();
                j["bufferViews"]
                    .as_array_mut()
                    .unwrap()
                    .push(serde_json::json!({"buffer": buffer, "byteLength": bytes.len()}));
                let accessor = j["accessors"].as_array().unwrap().len();
                let kind = format!("VEC{}", values[0].len());
                j["accessors"].as_array_mut().unwrap().push(
                    serde_json::json!({"bufferView": view, "componentType": 5126, "count": values.len(), "type": kind}),
                );
                ext.insert((*name).into(), accessor.into());
            }
            j["nodes"][1]["extensions"] = serde_json::json!({"EXT_mesh_gpu_instancing": {"attributes": ext}});
            j["extensionsUsed"] = serde_json::json!(["EXT_mesh_gpu_instancing"]);
        })
}

/// EXT_mesh_gpu_instancing: each instance's TRS is applied before its node's transform, and every instance becomes
/// triangles of its own; the first node is not instanced.
#[test]
fn gpu_instancing_places_every_instance_under_its_node() {
    let dir = tempfile::tempdir().unwrap();
    let path = instanced(&[
        (
            "TRANSLATION",
            vec![
                vec![0.0, 0.0, 0.0],
                vec![5.0, 0.0, 0.0],
                vec![0.0, 5.0, 0.0],
            ],
        ),
        ("SCALE", vec![vec![1.0; 3], vec![2.0; 3], vec![1.0; 3]]),
        // A quarter turn about +Z for the third: its x edge goes to +y.
        (
            "ROTATION",
            vec![
                vec![0.0, 0.0, 0.0, 1.0],
                vec![0.0, 0.0, 0.0, 1.0],
                vec![
                    0.0,
                    0.0,
                    std::f32::consts::FRAC_1_SQRT_2,
                    std::f32::consts::FRAC_1_SQRT_2,
                ],
            ],
        ),
    ])
    .write(dir.path(), "instanced");
    let s = load(&path);
    assert_eq!(s.triangle_count(), 4, "the plain node and three instances");
    let corners: Vec<[Vec3; 3]> = s
        .indices
        .chunks_exact(3)
        .map(|t| [0, 1, 2].map(|k| position(&s, t[k])))
        .collect();
    let expect = [
        [Vec3::ZERO, Vec3::X, Vec3::Y],
        [
            Vec3::Z * 10.0,
            Vec3::new(1.0, 0.0, 10.0),
            Vec3::new(0.0, 1.0, 10.0),
        ],
        [
            Vec3::new(5.0, 0.0, 10.0),
            Vec3::new(7.0, 0.0, 10.0),
            Vec3::new(5.0, 2.0, 10.0),
        ],
        [
            Vec3::new(0.0, 5.0, 10.0),
            Vec3::new(0.0, 6.0, 10.0),
            Vec3::new(-1.0, 5.0, 10.0),
        ],
    ];
    for (got, want) in corners.iter().zip(&expect) {
        for k in 0..3 {
            assert!(got[k].distance(want[k]) < 1e-5, "{got:?} vs {want:?}");
        }
    }
    assert!(
        !s.warnings
            .iter()
            .any(|w| w.contains("EXT_mesh_gpu_instancing")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn malformed_gpu_instancing_is_an_error_naming_the_node() {
    let dir = tempfile::tempdir().unwrap();
    let uneven = instanced(&[
        ("TRANSLATION", vec![vec![0.0; 3], vec![1.0; 3]]),
        ("SCALE", vec![vec![1.0; 3]]),
    ])
    .write(dir.path(), "uneven");
    assert_fails(
        &uneven,
        &["node 1", "EXT_mesh_gpu_instancing", "different counts"],
    );
    let flat = instanced(&[("TRANSLATION", vec![vec![0.0, 0.0]])]).write(dir.path(), "flat");
    assert_fails(&flat, &["EXT_mesh_gpu_instancing", "TRANSLATION"]);
    let nan = instanced(&[("SCALE", vec![vec![1.0, f32::NAN, 1.0]])]).write(dir.path(), "nan");
    assert_fails(&nan, &["EXT_mesh_gpu_instancing", "SCALE"]);
}

/// An extension the loader does not read, used but not required: the scene loads, with one warning naming it
/// (`render` prints it, `info` lists it), and the ones it reads give none.
#[test]
fn an_unread_extension_is_warned_about_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = single(triangle())
        .edit_json(|j| {
            j["extensionsUsed"] = serde_json::json!([
                "KHR_materials_clearcoat",
                "KHR_materials_clearcoat",
                "KHR_lights_punctual"
            ])
        })
        .write(dir.path(), "clearcoat");
    let s = load(&path);
    let warned: Vec<&String> = s
        .warnings
        .iter()
        .filter(|w| w.contains("extension"))
        .collect();
    assert_eq!(warned.len(), 1, "{:?}", s.warnings);
    assert!(warned[0].contains("KHR_materials_clearcoat"), "{warned:?}");
    assert!(scene::describe(&s).contains("warning: extension KHR_materials_clearcoat"));
}

// ---- animation ---------------------------------------------------------------------------------------------

/// A GLB file's document and its binary chunk (its one buffer), read here independently of photongi's loader.
fn glb(path: &Path) -> (gltf::Document, Vec<u8>) {
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice(&std::fs::read(path).unwrap()).unwrap();
    (document, blob.unwrap())
}

/// InterpolationTest (Khronos, tests/data/scenes/animated): nine cubes, each moved by one animation. Posed by one
/// of them, only its cube moves; the moved vertices' centroid follows the translation: held by STEP, halfway at
/// the middle of a LINEAR interval, through each key value of a CUBICSPLINE.
#[test]
fn an_animation_poses_its_node_with_each_interpolation() {
    let path = shared("animated/InterpolationTest/InterpolationTest.glb");
    let rest = load(&path);
    let (doc, blob) = glb(&path);
    let keys = |name: &str| -> (Vec<f32>, Vec<Vec3>) {
        let animation = doc.animations().find(|a| a.name() == Some(name)).unwrap();
        let channel = animation.channels().next().unwrap();
        let reader = channel.reader(|_| Some(&blob[..]));
        let times = reader.read_inputs().unwrap().collect();
        let Some(gltf::animation::util::ReadOutputs::Translations(v)) = reader.read_outputs()
        else {
            panic!("{name} translates");
        };
        (times, v.map(Vec3::from).collect())
    };
    // The centroid of the vertices the pose moved away from where the file puts them.
    let moved = |name: &str, time: f32| -> Vec3 {
        let pose = scene::animation::Pose {
            animation: Some(name.into()),
            time,
        };
        let s = scene::load_posed(&path, Some(&pose)).unwrap();
        let cube: Vec<Vec3> = s
            .vertices
            .iter()
            .zip(&rest.vertices)
            .filter(|(a, b)| a.position != b.position)
            .map(|(a, _)| Vec3::from(a.position))
            .collect();
        assert_eq!(cube.len(), 24, "{name} at {time}: one cube moves");
        cube.iter().sum::<Vec3>() / cube.len() as f32
    };
    let close = |a: Vec3, b: Vec3, what: &str| assert!(a.distance(b) < 1e-4, "{what}: {a} vs {b}");

    let (times, values) = keys("Linear Translation");
    let (t0, t1) = (times[1], times[2]);
    let mid = moved("Linear Translation", 0.5 * (t0 + t1));
    close(
        mid,
        0.5 * (moved("Linear Translation", t0) + moved("Linear Translation", t1)),
        "LINEAR halfway",
    );
    close(
        moved("Linear Translation", t1) - moved("Linear Translation", t0),
        values[2] - values[1],
        "LINEAR keys",
    );

    let (times, _) = keys("Step Translation");
    let (t0, t1) = (times[1], times[2]);
    close(
        moved("Step Translation", 0.5 * (t0 + t1)),
        moved("Step Translation", t0),
        "STEP holds",
    );

    // CUBICSPLINE outputs are (in-tangent, value, out-tangent) per key.
    let (times, values) = keys("CubicSpline Translation");
    let start = moved("CubicSpline Translation", times[0]);
    for k in 1..times.len() {
        let at = moved("CubicSpline Translation", times[k]);
        close(
            at - start,
            values[3 * k + 1] - values[1],
            &format!("CUBICSPLINE key {k}"),
        );
    }
    // Unknown animations are refused with the list of those the file has.
    let pose = scene::animation::Pose {
        animation: Some("Wobble".into()),
        time: 0.0,
    };
    let err = format!("{:#}", scene::load_posed(&path, Some(&pose)).unwrap_err());
    assert!(
        err.contains("no animation 'Wobble'") && err.contains("'Step Scale'"),
        "{err}"
    );
}

/// One animation that cannot be read leaves the file's others usable: it is a warning (`info` lists it as
/// unreadable), and an error only where it is chosen. AnimatedCornell with a fourth animation that animates the
/// floor's morph weights with translations (VEC3 outputs).
#[test]
fn a_broken_animation_is_an_error_only_where_it_is_chosen() {
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read_to_string(shared("AnimatedCornell/AnimatedCornell.gltf")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&source).unwrap();
    json["animations"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({
            "name": "broken",
            "samplers": [{ "input": 18, "output": 19, "interpolation": "LINEAR" }],
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }],
        }));
    let path = dir.path().join("broken.gltf");
    std::fs::write(&path, json.to_string()).unwrap();

    let still = load(&path);
    let names: Vec<(&str, bool)> = still
        .animations
        .iter()
        .map(|a| (a.name.as_str(), a.broken))
        .collect();
    assert_eq!(
        names,
        [
            ("both", false),
            ("light", false),
            ("box", false),
            ("broken", true)
        ]
    );
    assert!(
        still.warnings.iter().any(|w| w
            .contains("animation 3 'broken': channel 0: output: is F32 Vec3, allowed: F32 Scalar")),
        "{:?}",
        still.warnings
    );
    let pose = |name: &str| scene::animation::Pose {
        animation: Some(name.into()),
        time: 0.5,
    };
    assert!(scene::load_posed(&path, Some(&pose("box"))).is_ok());
    assert!(scene::load_posed(&path, Some(&pose("1"))).is_ok());
    let err = format!(
        "{:#}",
        scene::load_posed(&path, Some(&pose("broken"))).unwrap_err()
    );
    assert!(
        err.contains("broken.gltf") && err.contains("channel 0: output: is F32 Vec3"),
        "{err}"
    );
}

/// A node scaled to 0 (how animations hide things) keeps its light's and camera's directions: the limit of its
/// world transform's as the scale goes to 0, its rotations' alone (a light's scale is not used otherwise). Its
/// parent's rotation counts too.
#[test]
fn a_light_and_a_camera_scaled_to_zero_keep_their_rotations_direction() {
    let dir = tempfile::tempdir().unwrap();
    let down = Quat::from_rotation_x(-FRAC_PI_2);
    let b = single(triangle())
        .node(
            Node::new()
                .rotation(Quat::from_rotation_y(FRAC_PI_2).into())
                .children([2, 3]),
        )
        .node(
            Node::new()
                .rotation(down.into())
                .scale([0.0; 3])
                .light(Light::spot(5.0, 0.2, 0.4)),
        )
        .node(
            Node::new()
                .translation([0.0, 0.0, 5.0])
                .scale([0.0; 3])
                .camera(Camera::perspective(0.8)),
        );
    let s = load(&b.write(dir.path(), "hidden"));
    assert!(
        (s.lights[0].direction - Vec3::NEG_Y).length() < 1e-6,
        "{:?}",
        s.lights[0].direction
    );
    let camera = &s.cameras[0];
    assert!(
        (camera.forward - Vec3::NEG_X).length() < 1e-6,
        "{:?}",
        camera.forward
    );
    assert!((camera.up - Vec3::Y).length() < 1e-6, "{:?}", camera.up);
}

/// AnimatedMorphCube (Khronos): a cube whose two morph targets' weights are animated. Posed at each key time, its
/// vertices are the base shape plus the key's weights times the targets' displacements, read here straight from
/// the file's accessors; and the posed shape differs from the base one.
#[test]
fn morph_target_weights_blend_the_targets() {
    let path = shared("animated/AnimatedMorphCube/AnimatedMorphCube.glb");
    let (document, blob) = glb(&path);
    let node = document.nodes().find(|n| n.mesh().is_some()).unwrap();
    let world = Mat4::from_cols_array_2d(&node.transform().matrix());
    let primitive = node.mesh().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(&blob[..]));
    let base: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
    let targets: Vec<Vec<Vec3>> = reader
        .read_morph_targets()
        .map(|(p, _, _)| p.unwrap().map(Vec3::from).collect())
        .collect();
    let channel = document
        .animations()
        .next()
        .unwrap()
        .channels()
        .next()
        .unwrap();
    let reader = channel.reader(|_| Some(&blob[..]));
    let times: Vec<f32> = reader.read_inputs().unwrap().collect();
    let Some(gltf::animation::util::ReadOutputs::MorphTargetWeights(w)) = reader.read_outputs()
    else {
        panic!("the animation animates weights");
    };
    let weights: Vec<f32> = w.into_f32().collect();
    let n = targets.len();
    let mut shapes_differ = false;
    for (k, &time) in times.iter().enumerate() {
        let pose = scene::animation::Pose {
            animation: None,
            time,
        };
        let s = scene::load_posed(&path, Some(&pose)).unwrap();
        let expected: Vec<Vec3> = (0..base.len())
            .map(|i| {
                let p = base[i]
                    + (0..n)
                        .map(|t| weights[k * n + t] * targets[t][i])
                        .sum::<Vec3>();
                world.transform_point3(p)
            })
            .collect();
        // The loader keeps the primitive's vertex order (it has normals: indexed as in the file).
        assert_eq!(s.vertices.len(), expected.len());
        for (v, e) in s.vertices.iter().zip(&expected) {
            assert!(
                Vec3::from(v.position).distance(*e) < 1e-5,
                "key {k}: {:?} vs {e}",
                v.position
            );
        }
        shapes_differ |= expected
            .iter()
            .zip(&base)
            .any(|(e, b)| e.distance(world.transform_point3(*b)) > 1e-3);
    }
    assert!(
        shapes_differ,
        "some key moves the vertices off the base shape"
    );
}

/// RiggedSimple (Khronos): a cylinder skinned to two joints, the upper one animated. Without a pose its vertices
/// are the blend of its joints' world matrices times their inverse bind matrices (glTF 3.7.3: the mesh node's own
/// transform is not used), computed here from the file's accessors and node transforms; posed, the upper part
/// bends while the base stays.
#[test]
fn a_skinned_mesh_follows_its_joints() {
    let path = shared("animated/RiggedSimple/RiggedSimple.glb");
    let (document, blob) = glb(&path);
    let rest = load(&path);
    // A node's world matrix: the product of its ancestors' (RiggedSimple's are plain TRS).
    let world_of = |node: usize| {
        let mut world = Mat4::IDENTITY;
        let mut at = Some(node);
        while let Some(i) = at {
            let local = document.nodes().nth(i).unwrap().transform().matrix();
            world = Mat4::from_cols_array_2d(&local) * world;
            at = document
                .nodes()
                .find(|p| p.children().any(|c| c.index() == i))
                .map(|p| p.index());
        }
        world
    };
    let mesh_node = document.nodes().find(|n| n.skin().is_some()).unwrap();
    let skin = mesh_node.skin().unwrap();
    let inverse_binds: Vec<Mat4> = skin
        .reader(|_| Some(&blob[..]))
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    let joints: Vec<Mat4> = skin
        .joints()
        .zip(&inverse_binds)
        .map(|(j, ib)| world_of(j.index()) * *ib)
        .collect();
    let primitive = mesh_node.mesh().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(&blob[..]));
    let positions: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
    let joint_ids: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
    assert_eq!(rest.vertices.len(), positions.len());
    for (i, v) in rest.vertices.iter().enumerate() {
        let skinned: Vec3 = (0..4)
            .map(|k| {
                weights[i][k] * joints[joint_ids[i][k] as usize].transform_point3(positions[i])
            })
            .sum();
        assert!(
            Vec3::from(v.position).distance(skinned) < 1e-3,
            "{:?} vs {skinned}",
            v.position
        );
    }
    let pose = scene::animation::Pose {
        animation: None,
        time: 1.0,
    };
    let posed = scene::load_posed(&path, Some(&pose)).unwrap();
    let low = rest.bounds.min.y + 0.05 * (rest.bounds.max.y - rest.bounds.min.y);
    let mut moved = 0.0f32;
    for (a, b) in posed.vertices.iter().zip(&rest.vertices) {
        let d = Vec3::from(a.position).distance(Vec3::from(b.position));
        if b.position[1] < low {
            assert!(d < 1e-3, "the base stays: {:?} moved {d}", b.position);
        }
        moved = moved.max(d);
    }
    assert!(moved > 0.5, "the top bends: at most {moved} m");
}

/// `animate` reads a file once and poses it frame after frame (`SceneFile::motion`): each pose must be what
/// loading the file posed at that time gives, whatever was posed before (the meshes it keeps are the file's own,
/// not a pose's), for node transforms, skins and morph targets.
#[test]
fn a_file_posed_frame_after_frame_gives_each_pose_as_loading_it_posed_does() {
    for file in [
        "animated/BoxAnimated/BoxAnimated.glb",
        "animated/RiggedSimple/RiggedSimple.glb",
        "animated/AnimatedMorphCube/AnimatedMorphCube.glb",
        "animated/InterpolationTest/InterpolationTest.glb",
        "AnimatedCornell/AnimatedCornell.gltf",
    ] {
        let path = shared(file);
        let mut posed = scene::SceneFile::open(&path).unwrap();
        let first = posed.scene(Some(&Default::default())).unwrap();
        for time in [0.7f32, 0.2, 1.3] {
            let pose = scene::animation::Pose {
                animation: None,
                time,
            };
            let motion = posed.motion(&pose).unwrap();
            let loaded = scene::load_posed(&path, Some(&pose)).unwrap();
            let positions = |v: &[scene::Vertex]| v.iter().map(|v| v.position).collect::<Vec<_>>();
            assert_eq!(
                positions(&motion.vertices),
                positions(&loaded.vertices),
                "{file} at {time}"
            );
            assert_eq!(motion.indices, loaded.indices, "{file}");
            assert_eq!(
                (motion.bounds.min, motion.bounds.max),
                (loaded.bounds.min, loaded.bounds.max)
            );
            let lights = |l: &[scene::Light]| {
                l.iter()
                    .map(|l| (l.position, l.direction))
                    .collect::<Vec<_>>()
            };
            assert_eq!(lights(&motion.lights), lights(&loaded.lights), "{file}");
            let eyes =
                |c: &[scene::Camera]| c.iter().map(|c| (c.eye, c.forward)).collect::<Vec<_>>();
            assert_eq!(eyes(&motion.cameras), eyes(&loaded.cameras), "{file}");
        }
        assert!(!first
            .warnings
            .iter()
            .any(|w| w.contains("animation is ignored")));
    }
}

/// Without TANGENT, a normal map's tangents are MikkTSpace's along the texture coordinates it reads: a plane whose
/// TEXCOORD_1 is TEXCOORD_0 turned (u1 = v0, along +z) gets tangents along +z where its normal map reads
/// TEXCOORD_1, and along +x (u0) where it reads TEXCOORD_0.
#[test]
fn generated_tangents_follow_the_normal_maps_texture_coordinates() {
    let tangent_with = |set: u32| {
        let dir = tempfile::tempdir().unwrap();
        let turned = plane(2.0).uvs1(vec![[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]);
        let builder = GltfBuilder::new()
            .texture(Texture::rgba(1, 1, &[128, 128, 255, 255]))
            .material(Material::diffuse([0.8; 3]))
            .mesh(turned, Some(0))
            .node(Node::new().mesh(0))
            .edit_json(move |j| {
                j["materials"][0]["normalTexture"] =
                    serde_json::json!({"index": 0, "texCoord": set})
            });
        let scene = load(&builder.write(dir.path(), "turned"));
        let t = scene.vertices[0].tangent;
        Vec3::new(t[0], t[1], t[2])
    };
    assert!(
        (tangent_with(1) - Vec3::Z).length() < 1e-4,
        "{}",
        tangent_with(1)
    );
    assert!(
        (tangent_with(0) - Vec3::X).length() < 1e-4,
        "{}",
        tangent_with(0)
    );
}

/// KHR_materials_volume's thickness 0 (its default) is a thin wall: only a thickness above 0 makes a solid body
/// that refracts.
#[test]
fn a_volume_of_thickness_zero_is_a_thin_wall() {
    let volume_with = |thickness: f32| {
        let dir = tempfile::tempdir().unwrap();
        let b = GltfBuilder::new()
            .material(
                Material::diffuse([1.0; 3])
                    .transmission(1.0)
                    .volume(thickness),
            )
            .mesh(plane(1.0), Some(0))
            .node(Node::new().mesh(0));
        load(&b.write(dir.path(), "volume")).materials[0].volume
    };
    assert!(!volume_with(0.0));
    assert!(volume_with(0.5));
}

/// The textures of read extensions whose factors alone are used are warned about, each once, naming the
/// material.
#[test]
fn unread_extension_textures_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let b = GltfBuilder::new()
        .texture(Texture::rgba(1, 1, &[255, 255, 255, 255]))
        .material(Material::diffuse([1.0; 3]).transmission(0.5).name("window"))
        .mesh(plane(1.0), Some(0))
        .node(Node::new().mesh(0))
        .node(Node::new().mesh(0).translation([0.0, 1.0, 0.0]))
        .edit_json(|j| {
            j["materials"][0]["extensions"]["KHR_materials_transmission"]["transmissionTexture"] =
                serde_json::json!({"index": 0})
        });
    let s = load(&b.write(dir.path(), "transmission-texture"));
    let warned: Vec<_> = s
        .warnings
        .iter()
        .filter(|w| w.contains("transmissionTexture is not read"))
        .collect();
    assert_eq!(warned.len(), 1, "{:?}", s.warnings);
    assert!(warned[0].starts_with("material 0 'window'"), "{warned:?}");
}

/// EXT_mesh_gpu_instancing's ROTATION may be normalized shorts: read as glTF's normalized integers (c / 32767),
/// it places the instance as the same rotation in floats does.
#[test]
fn gpu_instancing_reads_rotations_in_normalized_shorts() {
    let dir = tempfile::tempdir().unwrap();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let floats = load(
        &instanced(&[("ROTATION", vec![vec![0.0, h, 0.0, h]])]).write(dir.path(), "float-rotation"),
    );
    let shorts = instanced(&[("ROTATION", vec![vec![0.0, h, 0.0, h]])]).edit_json(|j| {
        let bytes: Vec<u8> = [0i16, 23170, 0, 23170]
            .iter()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &bytes)
        );
        let buffer = j["buffers"].as_array().unwrap().len();
        j["buffers"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"uri": uri, "byteLength": 8}));
        let view = j["bufferViews"].as_array().unwrap().len();
        j["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"buffer": buffer, "byteLength": 8}));
        let accessor = j["nodes"][1]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]
            ["ROTATION"]
            .as_u64()
            .unwrap() as usize;
        j["accessors"][accessor] = serde_json::json!({"bufferView": view, "componentType": 5122,
            "normalized": true, "count": 1, "type": "VEC4"});
    });
    let shorts = load(&shorts.write(dir.path(), "short-rotation"));
    assert_eq!(floats.vertices.len(), shorts.vertices.len());
    for (a, b) in floats.vertices.iter().zip(&shorts.vertices) {
        assert!(
            (Vec3::from(a.position) - Vec3::from(b.position)).length() < 1e-4,
            "{:?} and {:?}",
            a.position,
            b.position
        );
    }
}
