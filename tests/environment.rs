//! Environment light (`--env`, `--sky`): the map's orientation, the white furnace, a window's share of the sky,
//! the reference path tracer against Mitsuba 3's envmap emitter, and `render` under a map with a tiny sun.

mod common;
use common::gltf_builder::{sphere, Geometry, GltfBuilder, Material, Node};
use common::gpu::{self, at, luminance};
use glam::Vec3;
use photongi::frame::FrameSettings;
use photongi::output::{Image, Layer};
use photongi::passes::pathtrace::PathTraceSettings;
use photongi::scene::environment::Environment;
use photongi::scene::{self, choose_camera, Camera, CameraOverride, Scene};
use std::f32::consts::PI;

fn camera(scene: &Scene, eye: Vec3, target: Vec3, fov_deg: f32) -> Camera {
    let over = CameraOverride {
        eye: Some(eye),
        target: Some(target),
        fov_deg: Some(fov_deg),
        select: None,
    };
    choose_camera(&scene.cameras, &over, &scene.bounds).unwrap()
}

/// A scene of one sphere of `material` at the origin.
fn lone_sphere(dir: &std::path::Path, material: Material) -> Scene {
    let builder = GltfBuilder::new()
        .material(material)
        .mesh(sphere(48), Some(0))
        .node(Node::new().mesh(0));
    scene::load(&builder.write(dir, "sphere")).unwrap()
}

/// `scene` from `cam` at `settings`, checked finite, beside the path tracer's image of 256 spp at `max_depth`.
fn rendered_and_traced(
    scene: &Scene,
    cam: &Camera,
    settings: &FrameSettings,
    max_depth: u32,
    seed: u32,
) -> (Image, Image) {
    let frame = gpu::render_with(scene, cam, settings);
    gpu::assert_finite(&frame.image);
    let pt = PathTraceSettings {
        spp: 256,
        max_depth,
        seed,
    };
    let traced = gpu::path_trace(scene, cam, (settings.width, settings.height), pt);
    (frame.image, traced)
}

/// A diffuse material of albedo `albedo` without a specular lobe.
fn lambert(albedo: f32) -> Material {
    Material::diffuse([albedo; 3]).specular(0.0)
}

/// The map's convention is Mitsuba's envmap: looking along +Z the camera sees the map's centre (u = 0.5), along +X
/// u = 0.25, straight up the top row; `--env-rotate 90` brings what was seen along +Z to +X. A map whose red is u
/// and green is v, seen by the camera's centre pixel, in `render`'s background and in the path tracer's.
/// A 256 x 128 map whose red is u and green v (at the texel centres), written to `dir`.
fn uv_map(dir: &std::path::Path) -> std::path::PathBuf {
    let (w, h) = (256u32, 128u32);
    let texels: Vec<f32> = (0..w * h)
        .flat_map(|i| {
            let (x, y) = (i % w, i / w);
            [
                (x as f32 + 0.5) / w as f32,
                (y as f32 + 0.5) / h as f32,
                0.0,
            ]
        })
        .collect();
    let map = dir.join("uv.exr");
    let image = Image {
        width: w,
        height: h,
        layers: vec![Layer::new("", &["R", "G", "B"], texels)],
    };
    photongi::output::write_exr(&map, &image).unwrap();
    map
}

#[test]
fn the_map_is_oriented_as_mitsubas_envmap_and_turns_about_y() {
    let dir = tempfile::tempdir().unwrap();
    let map = uv_map(dir.path());
    // A small sphere far below the camera gives the scene its bounds; the views below never see it.
    let mut scene = lone_sphere(dir.path(), lambert(0.5));
    let origin = Vec3::new(0.0, 50.0, 0.0);
    // (turn, view direction, u (None: straight up, where u is any), v)
    for (rotate, looking, u, v) in [
        (0.0, Vec3::Z, Some(0.5), 0.5),
        (0.0, Vec3::X, Some(0.25), 0.5),
        (0.0, -Vec3::X, Some(0.75), 0.5),
        (0.0, Vec3::new(0.0, 1.0, 0.05), None, 0.0159),
        (90.0, Vec3::X, Some(0.5), 0.5),
    ] {
        scene.environment = Some(Environment::load(&map, 1.0, rotate).unwrap());
        let cam = camera(&scene, origin, origin + looking, 10.0);
        let settings = FrameSettings {
            width: 16,
            height: 16,
            gi: None,
            samples_per_pixel: 1,
            ..FrameSettings::default()
        };
        let frame = gpu::render_with(&scene, &cam, &settings);
        let traced = gpu::path_trace(
            &scene,
            &cam,
            (16, 16),
            PathTraceSettings {
                spp: 4,
                max_depth: 4,
                seed: 1,
            },
        );
        for (what, image) in [("render", &frame.image), ("path tracer", &traced)] {
            // The mean of the four centre pixels: the view axis between them.
            let mut seen = [0.0f32; 2];
            for (x, y) in [(7, 7), (8, 7), (7, 8), (8, 8)] {
                let p = at(image, "", x, y);
                seen[0] += p[0] / 4.0;
                seen[1] += p[1] / 4.0;
            }
            let u_off = u.map_or(0.0, |u| (seen[0] - u).abs());
            assert!(
                u_off < 0.01 && (seen[1] - v).abs() < 0.01,
                "{what}: turned {rotate} deg, looking along {looking}: saw u, v = {seen:?}, expected {u:?}, {v}"
            );
        }
    }
    // `--env-background off`: the camera sees black where it sees no surface.
    if let Some(env) = scene.environment.as_mut() {
        env.background = false;
    }
    let cam = camera(&scene, origin, origin + Vec3::Z, 10.0);
    let frame = gpu::render_with(
        &scene,
        &cam,
        &FrameSettings {
            width: 16,
            height: 16,
            gi: None,
            ..FrameSettings::default()
        },
    );
    assert_eq!(at(&frame.image, "", 8, 8), vec![0.0; 3], "no background");
}

/// A mirror ball (metal, roughness 0) shows the map: `render`'s specular pass against the path tracer over the
/// pixels the ball covers whole, under the map whose red is u and green v (smooth: a pixel's footprint, which
/// the path tracer averages and `render` samples, changes little), turned by 30 degrees.
#[test]
fn a_mirror_ball_reflects_the_map_as_the_path_tracer_does() {
    let dir = tempfile::tempdir().unwrap();
    let mut scene = lone_sphere(
        dir.path(),
        Material::diffuse([0.9; 3]).metallic(1.0).roughness(0.0),
    );
    scene.environment = Some(Environment::load(&uv_map(dir.path()), 1.0, 30.0).unwrap());
    let cam = camera(&scene, Vec3::new(0.0, 0.5, 3.0), Vec3::ZERO, 30.0);
    let size = (48, 48);
    let frame = gpu::render(&scene, &cam, size.0, size.1);
    gpu::assert_finite(&frame.image);
    let settings = PathTraceSettings {
        spp: 64,
        max_depth: 4,
        seed: 2,
    };
    let traced = gpu::path_trace(&scene, &cam, size, settings);
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for y in 0..size.1 {
        for x in 0..size.0 {
            if (at(&frame.image, "albedo", x, y)[0] - 0.9).abs() < 1e-4 {
                let rgb = |image: &Image| <[f32; 3]>::try_from(at(image, "", x, y)).unwrap();
                ours.push(rgb(&frame.image));
                theirs.push(rgb(&traced));
            }
        }
    }
    let m = photongi::metrics::compare(&ours, &theirs).unwrap();
    eprintln!("mirror ball, {} pixels: {m:?}", ours.len());
    assert!(
        // Measured: mean 1.0015, relMSE 0.0085, most of it the few pixels that see the map's seam at u = 0.
        ours.len() > 300 && (m.luminance_ratio - 1.0).abs() < 0.01 && m.rel_mse < 0.015,
        "{m:?}"
    );
}

/// The white furnace: a diffuse sphere of albedo rho under a uniform sky L has radiance rho L everywhere (a convex
/// body sees the whole sky above each point's horizon and nothing of itself). The path tracer and `render` (full
/// global illumination, the interactive preset) on every pixel the sphere covers whole.
#[test]
fn a_diffuse_sphere_under_a_uniform_sky_has_radiance_albedo_times_sky() {
    let dir = tempfile::tempdir().unwrap();
    let mut scene = lone_sphere(dir.path(), lambert(0.8));
    scene.environment = Some(Environment::uniform(Vec3::new(1.0, 0.5, 0.25)));
    let cam = camera(&scene, Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, 30.0);
    let size = (48, 48);
    let settings = FrameSettings {
        width: size.0,
        height: size.1,
        ..FrameSettings::default()
    };
    let (image, traced) = rendered_and_traced(&scene, &cam, &settings, 12, 3);
    let expected = [0.8, 0.4, 0.2];
    let covered = |x, y| (at(&image, "albedo", x, y)[0] - 0.8).abs() < 1e-4;
    let (mut pixels, mut traced_sum, mut worst) = (0, [0.0f64; 3], 0.0f32);
    for y in 0..size.1 {
        for x in 0..size.0 {
            if !covered(x, y) {
                // The background is the sky itself.
                if at(&image, "albedo", x, y)[0] == 0.0 {
                    assert_eq!(
                        at(&image, "", x, y),
                        vec![1.0, 0.5, 0.25],
                        "background at {x},{y}"
                    );
                }
                continue;
            }
            pixels += 1;
            let ours = at(&image, "", x, y);
            let off = (0..3)
                .map(|c| (ours[c] / expected[c] - 1.0).abs())
                .fold(0.0, f32::max);
            if off > 0.01 {
                eprintln!(
                    "{x},{y}: {ours:?} indirect {:?} direct {:?} normal {:?}",
                    at(&image, "indirect", x, y),
                    at(&image, "direct", x, y),
                    at(&image, "normal", x, y)
                );
            }
            for c in 0..3 {
                worst = worst.max((ours[c] / expected[c] - 1.0).abs());
                traced_sum[c] += f64::from(at(&traced, "", x, y)[c]);
            }
        }
    }
    assert!(pixels > 300, "the sphere covers {pixels} pixels");
    eprintln!("render: worst pixel off by {worst}");
    assert!(
        worst < 0.01,
        "render: a pixel is off rho L by {worst} (> 1%)"
    );
    for c in 0..3 {
        let mean = traced_sum[c] / pixels as f64;
        eprintln!(
            "path tracer channel {c}: mean {mean}, expected {}",
            expected[c]
        );
        assert!(
            (mean / f64::from(expected[c]) - 1.0).abs() < 0.01,
            "path tracer channel {c}: mean {mean}, expected {}",
            expected[c]
        );
    }
}

/// A black dielectric sphere (only the GGX lobe of IOR 1.5 reflects) under a uniform sky of radiance 1: each pixel
/// is the lobe's directional albedo at its view angle, which `render` reads from its table of our BRDF
/// (src/brdf_albedo.rs) and the path tracer integrates. Compared in rings of cos(theta_v), where the old analytic
/// fit (Karis') was 24% high face-on and 2.5x low at grazing angles at roughness 1.
#[test]
fn a_black_rough_dielectric_under_a_uniform_sky_reflects_its_lobes_albedo() {
    for roughness in [0.5, 1.0] {
        let dir = tempfile::tempdir().unwrap();
        let mut scene = lone_sphere(dir.path(), Material::diffuse([0.0; 3]).roughness(roughness));
        scene.environment = Some(Environment::uniform(Vec3::ONE));
        let eye = Vec3::new(0.0, 0.0, 3.0);
        let cam = camera(&scene, eye, Vec3::ZERO, 24.0);
        let size = (48, 48);
        // Without the specular antialiasing, which widens the lobe where the normal varies within a pixel (and
        // so lowers its albedo at grazing angles on a sphere of 48 pixels).
        let settings = FrameSettings {
            width: size.0,
            height: size.1,
            specular_aa: false,
            ..FrameSettings::default()
        };
        let (image, traced) = rendered_and_traced(&scene, &cam, &settings, 4, 5);
        // Sums of ours and the path tracer's luminance in rings of cos(theta_v): [0, 0.35), [0.35, 0.7), [0.7, 1].
        let mut rings = [[0.0f64; 2]; 3];
        let on_sphere = |x: u32, y: u32| at(&image, "depth", x, y)[0] > 0.0;
        for y in 1..size.1 - 1 {
            for x in 1..size.0 - 1 {
                // Pixels the sphere covers whole: it is seen at them and at their neighbours (the AOVs are of
                // the pixel's first sample, the path tracer's pixels average their area).
                if !(on_sphere(x, y)
                    && on_sphere(x - 1, y)
                    && on_sphere(x + 1, y)
                    && on_sphere(x, y - 1)
                    && on_sphere(x, y + 1))
                {
                    continue;
                }
                let n = Vec3::from_slice(&at(&image, "normal", x, y));
                // The sphere has radius 0.5 at the origin: the point seen is 0.5 n.
                let n = n.normalize();
                let nv = n.dot((eye - 0.5 * n).normalize());
                let ring = ((nv / 0.35) as usize).min(2);
                rings[ring][0] += f64::from(luminance(&at(&image, "", x, y)));
                rings[ring][1] += f64::from(luminance(&at(&traced, "", x, y)));
            }
        }
        for (ring, [ours, traced]) in rings.iter().enumerate() {
            let ratio = ours / traced;
            eprintln!("roughness {roughness}, ring {ring}: render / path tracer {ratio}");
            // Measured: 0.993-1.001 (the path tracer's noise at 256 spp); Karis' fit was 0.5-1.24 of it.
            assert!(
                *traced > 0.0 && (ratio - 1.0).abs() < 0.02,
                "roughness {roughness}, cos(theta_v) ring {ring}: render / path tracer = {ratio}"
            );
        }
    }
}

/// A closed box of side 2 with a square window of side 0.6 in the middle of its ceiling, under a uniform sky L:
/// the floor's direct light is L x the window's projected solid angle (the form factor of a parallel square
/// above a point, pi F). A camera inside looking down at the middle of the floor.
#[test]
fn a_closed_box_with_a_window_lets_in_the_windows_solid_angle_of_sky() {
    let dir = tempfile::tempdir().unwrap();
    let (half, window) = (1.0f32, 0.3f32);
    // The ceiling (y = 2) as four quads around the window, facing down; the other faces of the box facing in.
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    let mut quad = |corners: [[f32; 3]; 4]| {
        let base = positions.len() as u32;
        positions.extend(corners);
        indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
    };
    let (a, b) = (half, window);
    let ceiling = 2.0 * half;
    for (x0, x1, z0, z1) in [
        (-a, a, -a, -b),
        (-a, a, b, a),
        (-a, -b, -b, b),
        (b, a, -b, b),
    ] {
        quad([
            [x0, ceiling, z0],
            [x0, ceiling, z1],
            [x1, ceiling, z1],
            [x1, ceiling, z0],
        ]);
    }
    // Floor facing up, then the four walls facing in.
    quad([[-a, 0.0, -a], [a, 0.0, -a], [a, 0.0, a], [-a, 0.0, a]]);
    quad([
        [-a, 0.0, -a],
        [-a, 0.0, a],
        [-a, ceiling, a],
        [-a, ceiling, -a],
    ]);
    quad([[a, 0.0, -a], [a, ceiling, -a], [a, ceiling, a], [a, 0.0, a]]);
    quad([
        [-a, 0.0, -a],
        [-a, ceiling, -a],
        [a, ceiling, -a],
        [a, 0.0, -a],
    ]);
    quad([[-a, 0.0, a], [a, 0.0, a], [a, ceiling, a], [-a, ceiling, a]]);
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]).specular(0.0))
        .mesh(Geometry::indexed(positions, indices), Some(0))
        .node(Node::new().mesh(0));
    let mut scene = scene::load(&builder.write(dir.path(), "window-box")).unwrap();
    let sky = 2.0;
    scene.environment = Some(Environment::uniform(Vec3::splat(sky)));
    let eye = Vec3::new(0.0, 1.5, 0.0);
    let cam = camera(&scene, eye, Vec3::new(0.0, 0.0, 0.001), 40.0);
    let size = (32, 32);
    // The floor point each pixel sees: the pinhole camera's ray met with y = 0.
    let tan = (20.0f32).to_radians().tan();
    let right = cam.forward.cross(cam.up);
    let floor_point = |x: u32, y: u32| {
        let fx = (x as f32 + 0.5) / size.0 as f32 * 2.0 - 1.0;
        let fy = 1.0 - (y as f32 + 0.5) / size.1 as f32 * 2.0;
        let d = cam.forward + fx * tan * right + fy * tan * cam.up;
        eye + d * (eye.y / -d.y)
    };
    // Radiance rho / pi x L x pi F of the floor at p: F of a rectangle parallel to the floor, by the midpoint rule.
    let expected = |p: Vec3| {
        let n = 64;
        let mut pi_f = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let q = Vec3::new(
                    -b + 2.0 * b * (i as f32 + 0.5) / n as f32,
                    ceiling,
                    -b + 2.0 * b * (j as f32 + 0.5) / n as f32,
                );
                let d = q - p;
                let r2 = d.length_squared();
                let cos = d.y / r2.sqrt();
                pi_f += f64::from(cos * cos / r2 * (2.0 * b / n as f32).powi(2));
            }
        }
        0.5 / PI * sky * pi_f as f32
    };
    let traced = gpu::path_trace(
        &scene,
        &cam,
        size,
        PathTraceSettings {
            spp: 1024,
            max_depth: 2,
            seed: 9,
        },
    );
    let frame = gpu::render_with(
        &scene,
        &cam,
        &FrameSettings {
            width: size.0,
            height: size.1,
            samples_per_pixel: 16,
            // As the final preset: the sky's rays that find the window are those of 16 batches.
            penumbra_batches: 16,
            ..FrameSettings::default()
        },
    );
    gpu::assert_finite(&frame.image);
    let (mut want, mut traced_sum, mut ours) = (0.0f64, 0.0f64, 0.0f64);
    for y in 0..size.1 {
        for x in 0..size.0 {
            want += f64::from(expected(floor_point(x, y)));
            traced_sum += f64::from(luminance(&at(&traced, "direct", x, y)));
            ours += f64::from(luminance(&at(&frame.image, "direct", x, y)));
        }
    }
    eprintln!("window box floor: expected {want}, path tracer {traced_sum}, render {ours}");
    assert!(
        (traced_sum / want - 1.0).abs() < 0.01,
        "path tracer: {traced_sum} vs {want}"
    );
    assert!((ours / want - 1.0).abs() < 0.02, "render: {ours} vs {want}");
    // Light comes in through the window only: the box's indirect light is a fraction of its direct light.
    let indirect: f64 = (0..size.1)
        .flat_map(|y| (0..size.0).map(move |x| (x, y)))
        .map(|(x, y)| f64::from(luminance(&at(&frame.image, "indirect", x, y))))
        .sum();
    assert!(
        indirect > 0.0 && indirect < ours,
        "indirect {indirect} vs direct {ours}"
    );
}

/// The shared test scene of spheres on a ground plane (tests/data/scenes/EnvSpheres) under `map`
/// (tests/data/env/`map`.exr, or the uniform sky of radiance 1 for "uniform") from its camera, and Mitsuba 3's
/// render of it with the same map (tests/data/reference/EnvSpheres, 4096 spp at 128 x 96).
fn env_spheres(map: &str) -> (Scene, Camera, Image) {
    let mut scene = scene::load(&gpu::shared("scenes/EnvSpheres/EnvSpheres.gltf")).unwrap();
    scene.environment = Some(match map {
        "uniform" => Environment::uniform(Vec3::ONE),
        _ => Environment::load(&gpu::shared(&format!("env/{map}.exr")), 1.0, 0.0).unwrap(),
    });
    let camera = choose_camera(&scene.cameras, &CameraOverride::default(), &scene.bounds).unwrap();
    let mitsuba =
        photongi::output::read_exr(gpu::shared(&format!("reference/EnvSpheres/{map}.exr")))
            .unwrap();
    (scene, camera, mitsuba)
}

/// The reference path tracer against Mitsuba's `envmap` emitter under each of the four maps and a uniform sky:
/// mean luminance within 2% (measured within 0.2% at 256 spp on studio and sky) at half the references'
/// resolution.
#[test]
fn the_path_tracer_agrees_with_mitsubas_envmap_under_every_map() {
    for map in ["studio", "sky", "apartment", "sunset", "uniform"] {
        let (scene, camera, mitsuba) = env_spheres(map);
        let size = (mitsuba.width / 2, mitsuba.height / 2);
        let ours = gpu::path_trace(
            &scene,
            &camera,
            size,
            PathTraceSettings {
                spp: 128,
                max_depth: 12,
                seed: 17,
            },
        );
        let theirs = photongi::metrics::box_downsample(&mitsuba.rgb("").unwrap(), mitsuba.width, 2);
        let m = photongi::metrics::compare(&ours.rgb("").unwrap(), &theirs).unwrap();
        eprintln!("{map}: {m:?}");
        assert!(
            (m.luminance_ratio - 1.0).abs() < 0.02,
            "{map}: mean luminance {} of Mitsuba's",
            m.luminance_ratio
        );
    }
}

/// Pixels whose luminance exceeds 10x the median of their 5x5 neighbourhood.
fn fireflies(rgb: &[[f32; 3]], width: usize) -> Vec<bool> {
    let height = rgb.len() / width;
    let lum: Vec<f32> = rgb.iter().map(|p| luminance(p)).collect();
    (0..rgb.len())
        .map(|i| {
            let (x, y) = ((i % width) as i64, (i / width) as i64);
            let mut around: Vec<f32> = (-2..=2)
                .flat_map(|dy| (-2..=2).map(move |dx| (x + dx, y + dy)))
                .filter(|&(qx, qy)| qx >= 0 && qy >= 0 && qx < width as i64 && qy < height as i64)
                .map(|(qx, qy)| lum[qy as usize * width + qx as usize])
                .collect();
            around.sort_by(f32::total_cmp);
            lum[i] > 10.0 * around[around.len() / 2]
        })
        .collect()
}

/// `render` (the interactive preset) under the map whose sun is a few very bright texels: no firefly where
/// Mitsuba's render has none, and the mean luminance within 5% of it (which our path tracer matches within 0.2%).
#[test]
fn render_under_a_tiny_sun_has_no_fireflies_and_the_references_mean() {
    let (scene, camera, mitsuba) = env_spheres("sky");
    let frame = gpu::render(&scene, &camera, mitsuba.width, mitsuba.height);
    gpu::assert_finite(&frame.image);
    let ours = frame.image.rgb("").unwrap();
    let theirs = mitsuba.rgb("").unwrap();
    let width = mitsuba.width as usize;
    let (ours_hot, theirs_hot) = (fireflies(&ours, width), fireflies(&theirs, width));
    let extra: Vec<usize> = (0..ours.len())
        .filter(|&i| ours_hot[i] && !theirs_hot[i])
        .collect();
    let m = photongi::metrics::compare(&ours, &theirs).unwrap();
    eprintln!("sky: {m:?}; fireflies {extra:?}");
    assert!(extra.is_empty(), "fireflies at pixels {extra:?}");
    assert!(
        (m.luminance_ratio - 1.0).abs() < 0.05,
        "mean luminance {} of Mitsuba's",
        m.luminance_ratio
    );
}
