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
                // The box is open at the front: nothing there, stored as farther than anything, naming no
                // triangle.
                agree += usize::from(distance >= 1e29 && surface[3] < 0.0);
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

/// Whether `p` lies on triangle `corners` to within `tolerance` (m): in its plane and inside its edges.
fn lies_on(p: Vec3, [a, b, c]: [Vec3; 3], tolerance: f32) -> bool {
    let n = (b - a).cross(c - a).normalize();
    let inside_edge = |from: Vec3, to: Vec3| {
        let outward = (to - from).cross(n).normalize();
        (p - from).dot(outward) <= tolerance
    };
    (p - a).dot(n).abs() <= tolerance && inside_edge(a, b) && inside_edge(b, c) && inside_edge(c, a)
}

#[test]
fn texels_name_the_scene_triangle_in_every_draw_of_a_face() {
    // 16732 triangles in 66 chunks: a cube face draws the chunks its pyramid reaches, in runs that start anywhere
    // in the index buffer, where gl_PrimitiveID counts from 0 again.
    let path = gpu::shared("scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf");
    let scene = photongi::scene::load(&path).unwrap();
    let ctx = gpu::context();
    let scene_gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    assert!(
        scene_gpu.chunks.len() > 8,
        "{} chunks",
        scene_gpu.chunks.len()
    );
    let probe = Vec3::new(0.3, 1.1, 0.4);
    let res = 32;
    let impostors = gpu::rendered_impostors(&ctx, &scene_gpu, &[probe], res);
    let triangles = photongi::scene::gpu::triangles_by_material(&scene);
    let corners = |t: usize| triangles[t].map(|v| Vec3::from(scene.vertices[v as usize].position));
    let texels = impostors
        .read_cube(0, Access::ColorAttachmentWrite)
        .unwrap();
    let rays: Vec<Ray> = (0..6 * res * res)
        .map(|k| gpu::cube_texel_direction(k / (res * res), k % res, (k / res) % res, res))
        .map(|d| Ray::new(probe, d, f32::INFINITY))
        .collect();
    let raycast = RayCast::new(&ctx).unwrap();
    let hits = raycast
        .trace(&scene_gpu, &rays, Query::Closest)
        .unwrap()
        .hits;
    let mut checked = 0;
    for ((texel, hit), ray) in texels.iter().zip(&hits).zip(&rays) {
        let (distance, surface) = *texel;
        // Texels whose surface is the exact hit's (not the other side of a silhouette): the triangle they name
        // holds the hit point (the hit's own triangle, or its neighbour where the ray meets a shared edge).
        if hit.triangle == MISS || (distance - hit.t).abs() > 1e-3 * hit.t {
            continue;
        }
        let p = probe + hit.t * Vec3::from(ray.dir);
        let named = surface[3] as usize;
        assert!(
            named < triangles.len() && lies_on(p, corners(named), 1e-3 * hit.t),
            "a texel names triangle {named}, which does not hold its surface point (triangle {})",
            hit.triangle
        );
        checked += 1;
    }
    assert!(checked > texels.len() / 2, "{checked} texels checked");
    gpu::assert_no_validation_messages(&ctx);
}
