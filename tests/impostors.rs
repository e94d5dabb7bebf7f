//! Distance impostors against exact ray casting: every texel of a cube around a light and around a scene
//! probe stores the distance, shading normal and triangle of the surface the BVH finds along its centre
//! direction.

mod common;
use common::gpu;
use glam::Vec3;
use photongi::passes::raycast::{Query, Ray, RayCast};
use photongi::scene::bvh::MISS;
use photongi::scene::gpu::SceneGpu;
use photongi::vk::Access;

#[test]
fn cube_texels_match_exact_hits_for_a_light_and_a_scene_probe() {
    let scene = photongi::scene::load_default().unwrap();
    let ctx = gpu::context();
    let scene_gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let probe = Vec3::new(0.3, 1.1, 0.4);
    let res = 32;
    let impostors = gpu::rendered_impostors(&ctx, &scene_gpu, &[probe], res);
    let (vertices, triangles) = (
        &scene.vertices,
        photongi::scene::gpu::triangles_by_material(&scene),
    );
    let raycast = RayCast::new(&ctx).unwrap();
    for (cube, centre) in [(0, scene.lights[0].position), (1, probe)] {
        let texels = impostors
            .read_cube(cube, Access::ColorAttachmentWrite)
            .unwrap();
        let rays: Vec<Ray> = (0..6 * res * res)
            .map(|k| gpu::cube_texel_direction(k / (res * res), k % res, (k / res) % res, res))
            .map(|d| Ray::new(centre, d, f32::INFINITY))
            .collect();
        let hits = raycast
            .trace(&scene_gpu, &rays, Query::Closest)
            .unwrap()
            .hits;
        let mut agree = 0;
        for (texel, hit) in texels.iter().zip(&hits) {
            let (distance, surface) = *texel;
            assert!(distance.is_finite() && surface.iter().all(|v| v.is_finite()));
            if hit.triangle == MISS {
                // The box is open at the front: nothing there, stored as farther than anything.
                agree += usize::from(distance >= 1e29);
                continue;
            }
            // The Cornell box is flat shaded: every vertex of a triangle has its normal.
            let t = triangles[hit.triangle as usize];
            let normal = Vec3::from(vertices[t[0] as usize].normal);
            let same = (distance - hit.t).abs() < 1e-3 * hit.t
                && (Vec3::new(surface[0], surface[1], surface[2]) - normal).length() < 1e-3
                && surface[3] == hit.triangle as f32;
            agree += usize::from(same);
        }
        // Texels on silhouettes may see the other surface than their exact centre ray: a few per edge at most.
        let fraction = agree as f64 / texels.len() as f64;
        eprintln!(
            "cube {cube}: {agree} of {} texels agree with the exact hit ({fraction:.4})",
            texels.len()
        );
        assert!(
            fraction > 0.98,
            "cube {cube}: only {fraction} of the texels agree with exact hits"
        );
    }
    gpu::assert_no_validation_messages(&ctx);
}
