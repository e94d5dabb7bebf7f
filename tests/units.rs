//! Radiometric units against closed forms: a white Lambertian plane (KHR_materials_specular factor 0, so no
//! specular lobe) under a point light, a spot light inside and outside its cone, and a sun. The radiance of
//! the plane at p is rho/pi x E(p), with E = I cos / d^2 (point, spot) or E cos (sun).

mod common;
use common::gltf_builder::{plane, GltfBuilder, Light, Material, Node};
use common::gpu::{self, at};
use glam::{Vec3, Vec4Swizzles};
use photongi::scene::{self, Camera, Scene};

const RHO: f32 = 0.8;
const SIZE: u32 = 96;

/// The plane y = 0 (20 m wide, albedo RHO, no specular) with the given light nodes.
fn plane_scene(lights: Vec<Node>) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let mut b = GltfBuilder::new()
        .material(Material::diffuse([RHO; 3]).specular(0.0))
        .mesh(plane(20.0), Some(0))
        .node(Node::new().mesh(0));
    for l in lights {
        b = b.node(l);
    }
    scene::load(&b.write(dir.path(), "plane")).unwrap()
}

fn camera() -> Camera {
    let mut c = Camera::look_at(
        "down",
        Vec3::new(0.0, 4.0, 0.0),
        Vec3::ZERO,
        70f32.to_radians(),
        0.01,
        100.0,
    );
    c.fit_clip_planes(&photongi::scene::Bounds {
        min: Vec3::new(-10.0, 0.0, -10.0),
        max: Vec3::new(10.0, 0.0, 10.0),
    });
    c
}

/// The point of the plane seen through the centre of pixel (x, y).
fn plane_point(c: &Camera, x: u32, y: u32) -> Vec3 {
    let ndc = glam::Vec2::new(
        (x as f32 + 0.5) / SIZE as f32 * 2.0 - 1.0,
        (y as f32 + 0.5) / SIZE as f32 * 2.0 - 1.0,
    );
    let inv = (c.projection(1.0) * c.view()).inverse();
    let far = inv * ndc.extend(0.5).extend(1.0);
    let dir = (far.xyz() / far.w - c.eye).normalize();
    c.eye + dir * (-c.eye.y / dir.y)
}

/// Pixels on a grid across the image.
fn pixels() -> impl Iterator<Item = (u32, u32)> {
    (0..8).flat_map(|i| (0..8).map(move |j| (6 + i * 12, 5 + j * 12)))
}

fn assert_close(got: &[f32], want: f32, what: &str) {
    for &g in &got[..3] {
        assert!(
            (g - want).abs() <= 0.01 * want.abs() + 1e-7,
            "{what}: radiance {g}, expected {want}"
        );
    }
}

#[test]
fn point_light_radiance_is_rho_i_cos_over_pi_d2() {
    let (intensity, light) = (2.5, Vec3::new(0.3, 1.0, -0.2));
    let scene = plane_scene(vec![Node::new()
        .light(Light::point(intensity))
        .translation(light.into())]);
    let camera = camera();
    let frame = gpu::render(&scene, &camera, SIZE, SIZE);
    for (x, y) in pixels() {
        let p = plane_point(&camera, x, y);
        let d = light - p;
        let expected =
            RHO / std::f32::consts::PI * intensity * (d.y / d.length()) / d.length_squared();
        assert_close(
            &at(&frame.image, "direct", x, y),
            expected,
            &format!("pixel ({x},{y}) at {p}"),
        );
    }
}

#[test]
fn spot_light_matches_the_point_light_inside_the_inner_cone_and_is_dark_outside_the_outer() {
    let (intensity, height) = (3.0, 1.0);
    let (inner, outer) = (40f32.to_radians(), 50f32.to_radians());
    // The spot points along its node's -Z; a -90 degree turn about X points it down.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let spot = Node::new()
        .light(Light::spot(intensity, inner, outer))
        .translation([0.0, height, 0.0])
        .rotation([-h, 0.0, 0.0, h]);
    let scene = plane_scene(vec![spot]);
    let camera = camera();
    let frame = gpu::render(&scene, &camera, SIZE, SIZE);
    let (mut inside, mut outside) = (0, 0);
    for (x, y) in pixels() {
        let p = plane_point(&camera, x, y);
        let d = Vec3::new(0.0, height, 0.0) - p;
        let angle = (d.y / d.length()).acos();
        let got = at(&frame.image, "direct", x, y);
        if angle < inner - 0.02 {
            inside += 1;
            let expected =
                RHO / std::f32::consts::PI * intensity * (d.y / d.length()) / d.length_squared();
            assert_close(&got, expected, &format!("inside the cone at {p}"));
        } else if angle > outer + 0.02 {
            outside += 1;
            assert!(
                got[..3].iter().all(|&v| v == 0.0),
                "outside the cone at {p}: {got:?}"
            );
        }
    }
    assert!(
        inside >= 4 && outside >= 4,
        "{inside} samples inside, {outside} outside the cone"
    );
}

#[test]
fn sun_radiance_is_rho_e_cos_over_pi() {
    let mut scene = plane_scene(vec![]);
    let illuminance = 1.7;
    scene
        .lights
        .push(scene::parse_sun(&format!("0.3,-1,0.2:{illuminance}")).unwrap());
    let cos = 1.0 / Vec3::new(0.3, -1.0, 0.2).length();
    let camera = camera();
    let frame = gpu::render(&scene, &camera, SIZE, SIZE);
    for (x, y) in pixels() {
        assert_close(
            &at(&frame.image, "direct", x, y),
            RHO / std::f32::consts::PI * illuminance * cos,
            &format!("pixel ({x},{y})"),
        );
    }
}
