//! Node hierarchies: a scene with nested TRS and matrix nodes renders the same as its flattened twin, whose
//! vertices carry the world transform already.

mod common;
use common::gltf_builder::{cube, GltfBuilder, Light, Material, Node};
use common::gpu;
use glam::{Mat4, Quat, Vec3};
use photongi::scene::{self, Camera};

#[test]
fn nested_trs_and_matrix_nodes_render_like_the_flattened_twin() {
    let dir = tempfile::tempdir().unwrap();
    let parent = Mat4::from_scale_rotation_translation(
        Vec3::new(1.0, 1.5, 1.0),
        Quat::from_rotation_y(0.6),
        Vec3::new(0.2, 0.0, -0.3),
    );
    let (t, r, s) = (
        Vec3::new(0.1, 0.6, 0.0),
        Quat::from_rotation_x(0.3) * Quat::from_rotation_z(-0.4),
        Vec3::new(0.7, 0.5, 0.9),
    );
    let world = parent * Mat4::from_scale_rotation_translation(s, r, t);
    let floor = |b: GltfBuilder| {
        let mut geometry = common::gltf_builder::plane(6.0);
        geometry.positions.iter_mut().for_each(|p| p[1] -= 0.5);
        b.material(Material::diffuse([0.7; 3]))
            .mesh(geometry, Some(0))
            .node(Node::new().mesh(0))
    };
    let light = Node::new()
        .light(Light::point(6.0))
        .translation([0.5, 2.5, 1.0]);

    let nested = floor(GltfBuilder::new())
        .material(Material::diffuse([0.2, 0.5, 0.8]))
        .mesh(cube(), Some(1))
        .node(Node::new().matrix(parent.to_cols_array()).children([2]))
        .node(
            Node::new()
                .translation(t.into())
                .rotation(r.to_array())
                .scale(s.into())
                .mesh(1),
        )
        .node(light.clone());
    let mut flat_cube = cube();
    let normal_matrix = world.inverse().transpose();
    flat_cube
        .positions
        .iter_mut()
        .for_each(|p| *p = world.transform_point3(Vec3::from(*p)).into());
    if let Some(normals) = flat_cube.normals.as_mut() {
        normals.iter_mut().for_each(|n| {
            *n = normal_matrix
                .transform_vector3(Vec3::from(*n))
                .normalize()
                .into()
        });
    }
    let flat = floor(GltfBuilder::new())
        .material(Material::diffuse([0.2, 0.5, 0.8]))
        .mesh(flat_cube, Some(1))
        .node(Node::new().mesh(1))
        .node(light);

    let nested = scene::load(&nested.write(dir.path(), "nested")).unwrap();
    let flat = scene::load(&flat.write(dir.path(), "flat")).unwrap();
    let camera = Camera::look_at(
        "c",
        Vec3::new(2.0, 2.0, 4.0),
        Vec3::new(0.0, 0.3, 0.0),
        0.9,
        0.01,
        20.0,
    );
    let (a, b) = (
        gpu::render(&nested, &camera, 64, 64).image,
        gpu::render(&flat, &camera, 64, 64).image,
    );
    let lit = a.rgb("").unwrap().iter().filter(|p| p[2] > 0.01).count();
    assert!(
        lit > 300,
        "only {lit} lit pixels: the cube and floor are not in view"
    );
    // World positions agree to float rounding; allow pixels on silhouettes to flip between cube and floor.
    let (ra, rb) = (a.rgb("").unwrap(), b.rgb("").unwrap());
    let differing = ra
        .iter()
        .zip(&rb)
        .filter(|(p, q)| {
            p.iter()
                .zip(q.iter())
                .any(|(x, y)| (x - y).abs() > 1e-3 * (1.0 + x.abs()))
        })
        .count();
    assert!(differing <= 4, "{differing} of {} pixels differ", ra.len());
}
