//! The BVH traversal on the GPU (the raycast pass over bvh.glsl) against the CPU BVH on the test Cornell boxes,
//! with validation on: the same closest triangle at the same t, the same misses, occlusion that agrees, no NaN.

mod common;
use common::gpu::{assert_no_validation_messages, context, shared};
use glam::Vec3;
use photongi::passes::raycast::{Query, Ray, RayCast};
use photongi::random::SplitMix64 as Rng;
use photongi::scene::bvh::Bvh;
use photongi::scene::gpu::{triangles_by_material, SceneGpu};
use photongi::scene::{self, Scene};

/// Uniform in the scene's bounds.
fn in_bounds(rng: &mut Rng, scene: &Scene) -> Vec3 {
    rng.in_box(scene.bounds.min, scene.bounds.max)
}

const AXES: [Vec3; 6] = [
    Vec3::X,
    Vec3::Y,
    Vec3::Z,
    Vec3::NEG_X,
    Vec3::NEG_Y,
    Vec3::NEG_Z,
];

/// Rays from inside the scene (random and axis-aligned directions, infinite and short), from outside towards it
/// (random and along the axes) and from outside away from it.
fn rays(scene: &Scene) -> Vec<Ray> {
    let mut rng = Rng(7);
    let (centre, radius) = (scene.bounds.center(), scene.bounds.radius());
    let mut rays = Vec::new();
    for i in 0..3000 {
        let o = in_bounds(&mut rng, scene);
        let d = if i % 3 == 0 {
            AXES[i % 6]
        } else {
            rng.direction()
        };
        let t_max = if i % 5 == 0 {
            radius * rng.next_f32()
        } else {
            f32::INFINITY
        };
        rays.push(Ray::new(o, d, t_max));
    }
    for i in 0..1500 {
        let outside = centre + rng.direction() * 2.0 * radius;
        let d = if i % 4 == 0 {
            outside - centre
        } else {
            in_bounds(&mut rng, scene) - outside
        };
        rays.push(Ray::new(outside, d, f32::INFINITY));
    }
    for axis in AXES {
        for _ in 0..100 {
            let o = in_bounds(&mut rng, scene) - axis * 2.0 * radius;
            rays.push(Ray::new(o, axis, f32::INFINITY));
        }
    }
    rays
}

fn check_scene(path: &str) {
    let scene = scene::load(&shared(path)).unwrap();
    let ctx = context();
    let gpu_scene = SceneGpu::upload(&ctx, &scene).unwrap();
    let triangles = triangles_by_material(&scene);
    let bvh = Bvh::build(&scene.vertices, &triangles);
    let rays = rays(&scene);
    let raycast = RayCast::new(&ctx).unwrap();
    let closest = raycast.trace(&gpu_scene, &rays, Query::Closest).unwrap();
    let any = raycast.trace(&gpu_scene, &rays, Query::Any).unwrap();
    let none = raycast.trace(&gpu_scene, &[], Query::Closest).unwrap();
    assert!(none.hits.is_empty());
    assert_no_validation_messages(&ctx);
    assert_eq!(closest.timing.pass, "raycast");
    assert_eq!(closest.hits.len(), rays.len());

    let mut hits = 0;
    for ((ray, gpu), occluded) in rays.iter().zip(&closest.hits).zip(&any.hits) {
        let (o, d) = (Vec3::from(ray.origin), Vec3::from(ray.dir));
        let what = format!("ray {o} {d} t_max {}: gpu {gpu:?}", ray.t_max);
        assert!(
            [gpu.t, gpu.u, gpu.v].iter().all(|x| x.is_finite()),
            "{what}"
        );
        let cpu = bvh.intersect(o, d, ray.t_max);
        assert_eq!(gpu.is_hit(), cpu.is_some(), "{what}, cpu {cpu:?}");
        assert_eq!(occluded.is_hit(), cpu.is_some(), "{what}: occlusion");
        let Some(cpu) = cpu else { continue };
        hits += 1;
        assert_eq!(gpu.triangle, cpu.triangle, "{what}, cpu {cpu:?}");
        assert!((gpu.t - cpu.t).abs() <= 1e-4 * cpu.t, "{what}, cpu {cpu:?}");
        // The hit names a triangle of the index buffer: its barycentric point is the ray's point at t.
        let [v0, v1, v2] = triangles[gpu.triangle as usize]
            .map(|i| Vec3::from(scene.vertices[i as usize].position));
        let on_triangle = v0 + gpu.u * (v1 - v0) + gpu.v * (v2 - v0);
        let scale = 1e-4 * (scene.bounds.radius() + o.length());
        assert!(
            (on_triangle - (o + gpu.t * d)).length() <= scale,
            "{what}: point {on_triangle}"
        );
    }
    let misses = rays.len() - hits;
    assert!(
        hits > rays.len() / 2 && misses > rays.len() / 20,
        "{hits} hits, {misses} misses"
    );
}

#[test]
fn gpu_hits_equal_cpu_hits_in_the_glass_mirror_cornell_box() {
    check_scene("scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf");
}

#[test]
fn gpu_hits_equal_cpu_hits_in_the_point_light_cornell_box() {
    check_scene("scenes/CornellBox-Point/CornellBox-Point.gltf");
}
