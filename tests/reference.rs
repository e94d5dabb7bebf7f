//! The ground truth path tracer against closed forms and against Mitsuba 3: white furnace, analytic direct
//! light (point light and emissive quad), convergence rate, Fresnel transmission of a glass slab, agreement
//! with the Mitsuba renders in tests/data/reference.

mod common;
use common::gltf_builder::{plane, Geometry, GltfBuilder, Light, Material, Node};
use common::gpu::{self, at};
use glam::Vec3;
use photongi::output::Image;
use photongi::passes::pathtrace::{Integrator, PathTraceSettings, PathTracer};
use photongi::scene::{self, Camera, Scene};
use std::f32::consts::PI;

fn load(b: GltfBuilder) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    scene::load(&b.write(dir.path(), "s")).unwrap()
}

/// Mean over the channels of `layer` and the pixel rectangle [x0, x1) x [y0, y1).
fn mean(image: &Image, layer: &str, (x0, y0, x1, y1): (u32, u32, u32, u32)) -> f32 {
    let mut sum = 0.0;
    let mut count = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let p = at(image, layer, x, y);
            sum += p.iter().sum::<f32>();
            count += p.len();
        }
    }
    sum / count as f32
}

#[test]
fn emissive_quad_lights_a_plane_as_its_form_factor_says() {
    // A 0.5 m square emitter of radiance L facing down at height h over a white Lambertian plane.
    let (l, h, rho) = (3.0f32, 0.3f32, 0.8f32);
    let s = 0.25f32;
    let emitter = Geometry::indexed(
        vec![[-s, h, -s], [-s, h, s], [s, h, s], [s, h, -s]],
        vec![0, 2, 1, 0, 3, 2],
    )
    .normals(vec![[0.0, -1.0, 0.0]; 4]);
    let scene = load(
        GltfBuilder::new()
            .material(Material::diffuse([rho; 3]).specular(0.0))
            .material(
                Material::diffuse([0.0; 3])
                    .specular(0.0)
                    .emissive([1.0; 3], l),
            )
            .mesh(plane(20.0), Some(0))
            .mesh(emitter, Some(1))
            .node(Node::new().mesh(0))
            .node(Node::new().mesh(1)),
    );
    // Looking straight down from below the emitter's height, offset so that the emitter does not hide the view.
    let camera = Camera::look_at(
        "c",
        Vec3::new(0.6, 0.2, 0.0),
        Vec3::new(0.6, 0.0, 0.0),
        1.2,
        0.01,
        10.0,
    );
    let image = gpu::path_trace(
        &scene,
        &camera,
        (32, 32),
        PathTraceSettings {
            spp: 512,
            max_depth: 2,
            seed: 1,
        },
    );
    // Irradiance at p by numerical integration over the emitter.
    let irradiance = |p: Vec3| {
        let n = 200;
        let mut e = 0.0;
        for i in 0..n {
            for j in 0..n {
                let q = Vec3::new(
                    -s + (i as f32 + 0.5) / n as f32 * 2.0 * s,
                    h,
                    -s + (j as f32 + 0.5) / n as f32 * 2.0 * s,
                );
                let d = q - p;
                let (cos_r, cos_e) = (d.y / d.length(), d.y / d.length());
                e += l * cos_r * cos_e / d.length_squared() * (2.0 * s / n as f32).powi(2);
            }
        }
        e
    };
    for (x, y) in [(4, 16), (16, 16), (28, 16), (16, 4)] {
        let ray_point = {
            let ndc = glam::Vec2::new(
                (x as f32 + 0.5) / 32.0 * 2.0 - 1.0,
                (y as f32 + 0.5) / 32.0 * 2.0 - 1.0,
            );
            let t = (camera.yfov * 0.5).tan();
            let right = camera.forward.cross(camera.up);
            let dir = camera.forward + ndc.x * t * right - ndc.y * t * camera.up;
            camera.eye + dir * (camera.eye.y / -dir.y)
        };
        let expected = rho / PI * irradiance(ray_point);
        let got = mean(&image, "", (x - 1, y - 1, x + 2, y + 2));
        eprintln!("pixel ({x},{y}) at {ray_point}: {got} vs {expected}");
        assert!(
            (got - expected).abs() < 0.03 * expected,
            "pixel ({x},{y}) at {ray_point}: {got}, expected {expected}"
        );
    }
}

/// The unit cube with its faces (winding and normals) turned inward: a closed room seen from inside.
fn inward_cube() -> Geometry {
    let mut inside = common::gltf_builder::cube();
    inside
        .indices
        .as_mut()
        .expect("indexed cube")
        .chunks_exact_mut(3)
        .for_each(|t| t.swap(1, 2));
    if let Some(n) = inside.normals.as_mut() {
        n.iter_mut().for_each(|v| *v = v.map(|c| -c));
    }
    inside
}

/// A closed cube of side 4 seen from inside, every face of `material` (material 0, mesh 0, node 0), and what
/// `more` adds.
fn furnace_with(material: Material, more: impl FnOnce(GltfBuilder) -> GltfBuilder) -> Scene {
    load(more(
        GltfBuilder::new()
            .material(material)
            .mesh(inward_cube(), Some(0))
            .node(Node::new().mesh(0).scale([4.0; 3])),
    ))
}

/// A closed cube seen from inside, every face emitting Le with albedo rho.
fn furnace(material: Material) -> Scene {
    furnace_with(material, |b| b)
}

/// The path tracer's mean radiance over a 16 x 16 image of `scene` from `eye` towards `target` (vertical field
/// of view `yfov` radians), seed 3.
fn traced_mean(
    scene: &Scene,
    (eye, target, yfov): (Vec3, Vec3, f32),
    spp: u32,
    max_depth: u32,
) -> f32 {
    let camera = Camera::look_at("c", eye, target, yfov, 0.01, 10.0);
    let settings = PathTraceSettings {
        spp,
        max_depth,
        seed: 3,
    };
    mean(
        &gpu::path_trace(scene, &camera, (16, 16), settings),
        "",
        (0, 0, 16, 16),
    )
}

#[test]
fn white_furnace_radiance_is_le_over_one_minus_rho() {
    let (rho, le) = (0.95f32, 0.5f32);
    let scene = furnace(
        Material::diffuse([rho; 3])
            .specular(0.0)
            .emissive([1.0; 3], le),
    );
    let view = (Vec3::new(0.3, -0.2, 0.4), Vec3::new(-1.0, 0.5, -1.0), 1.4);
    let got = traced_mean(&scene, view, 256, 200);
    let expected = le / (1.0 - rho);
    eprintln!("furnace: {got} vs {expected}");
    assert!(
        (got - expected).abs() < 0.01 * expected,
        "furnace radiance {got}, expected {expected}"
    );
}

/// Glass loses no light, whatever its KHR_materials_specular: a smooth solid glass cube (IOR 1.5) inside a black
/// box whose walls glow with radiance 1 is invisible (every pixel 1) at specular 1 and at 0.5. Rays that enter a
/// cube meet its other faces beyond the critical angle, where all the light is reflected; with specular 0.5 half
/// of it was sent into a refraction that does not exist and the path ended there (found by review).
#[test]
fn a_glass_cube_is_invisible_in_a_glowing_box_at_any_specular_factor() {
    for specular in [1.0, 0.5] {
        let glowing = Material::diffuse([0.0; 3])
            .specular(0.0)
            .emissive([1.0; 3], 1.0);
        let scene = furnace_with(glowing, |b| {
            b.material(Material::solid_glass([1.0; 3]).specular(specular))
                .mesh(common::gltf_builder::cube(), Some(1))
                .node(Node::new().mesh(1).rotation([0.2, 0.3, 0.1, 0.927]))
        });
        let view = (Vec3::new(0.2, 0.3, 1.6), Vec3::new(-0.2, -0.3, -1.6), 0.5);
        let got = traced_mean(&scene, view, 64, 64);
        eprintln!("glass cube, specular {specular}: mean radiance {got}");
        assert!(
            (got - 1.0).abs() < 0.01,
            "specular {specular}: mean radiance {got}, expected 1"
        );
    }
}

/// Light that only BSDF sampling can find keeps its whole weight: a white floor whose shading normals lean 60
/// degrees towards +x, and below its plane a small emitter facing up, beside it: the directions to the emitter lie
/// above the shading normal's horizon but below the geometric normal's, where next-event estimation takes none. The
/// floor's radiance is rho / pi x the emitter's integral of Le cos(shading) cos(emitter) / r^2 (by quadrature here);
/// MIS weighed those BSDF samples against the emitter's density and lost almost all of it (found by review).
#[test]
fn light_below_the_geometric_horizon_keeps_its_mis_weight() {
    let lean = 60f32.to_radians();
    let shading = Vec3::new(lean.sin(), lean.cos(), 0.0);
    let (rho, side, centre) = (0.8f32, 0.6f32, Vec3::new(1.0, -0.3, 0.0));
    let scene = load(
        GltfBuilder::new()
            .material(Material::diffuse([rho; 3]).specular(0.0))
            .material(
                Material::diffuse([0.0; 3])
                    .specular(0.0)
                    .emissive([1.0; 3], 1.0),
            )
            .mesh(plane(2.0).normals(vec![shading.into(); 4]), Some(0))
            .mesh(plane(side), Some(1))
            .node(Node::new().mesh(0))
            .node(Node::new().mesh(1).translation(centre.into())),
    );
    let got = traced_mean(&scene, (Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, 0.05), 512, 2);
    let n = 400;
    let cell = side / n as f32;
    let irradiance: f32 = (0..n * n)
        .map(|k| {
            let (i, j) = ((k % n) as f32 + 0.5, (k / n) as f32 + 0.5);
            let q = centre + Vec3::new(i * cell - 0.5 * side, 0.0, j * cell - 0.5 * side);
            let r2 = q.length_squared();
            let w = q / r2.sqrt();
            w.dot(shading).max(0.0) * (-w.y) / r2 * cell * cell
        })
        .sum();
    let expected = rho / PI * irradiance;
    eprintln!("floor radiance {got}, expected {expected}");
    assert!(
        (got / expected - 1.0).abs() < 0.06,
        "floor radiance {got}, expected {expected}"
    );
}

#[test]
fn point_light_over_a_plane_matches_the_direct_pass() {
    let scene = load(
        GltfBuilder::new()
            .material(Material::diffuse([0.7, 0.5, 0.3]))
            .mesh(plane(8.0), Some(0))
            .node(Node::new().mesh(0))
            .node(
                Node::new()
                    .light(Light::point(4.0))
                    .translation([0.4, 1.2, -0.3]),
            ),
    );
    let camera = Camera::look_at("c", Vec3::new(0.0, 2.0, 2.5), Vec3::ZERO, 0.9, 0.01, 20.0);
    let size = (32, 24);
    let traced = gpu::path_trace(
        &scene,
        &camera,
        size,
        PathTraceSettings {
            spp: 64,
            max_depth: 2,
            seed: 5,
        },
    );
    let raster = gpu::render(&scene, &camera, size.0, size.1).image;
    // The path tracer's box filter averages each pixel; the raster samples its centre: compare 4x4 blocks, away
    // from the horizon (top rows), where one pixel spans metres of floor and the two filters differ.
    for (bx, by) in [(2, 4), (3, 2), (7, 5), (4, 3)] {
        let block = (bx * 4, by * 4, bx * 4 + 4, by * 4 + 4);
        let (a, b) = (
            mean(&traced, "direct", block),
            mean(&raster, "direct", block),
        );
        assert!(
            (a - b).abs() < 0.03 * b + 1e-4,
            "block ({bx},{by}): path tracer {a}, direct pass {b}"
        );
    }
    // Point lights have no indirect light on a lone plane.
    assert!(mean(&traced, "indirect", (0, 0, 32, 24)) < 1e-6);
}

#[test]
fn glass_slab_transmits_and_reflects_what_fresnel_says() {
    // A solid glass slab between the camera and an emitter; a second emitter behind the camera sees the
    // reflection. At normal incidence, with every internal reflection, T = (1 - R) / (1 + R), R = 0.04.
    let slab = |front: f32, back: f32| {
        let mut box_ = common::gltf_builder::cube();
        box_.positions
            .iter_mut()
            .for_each(|p| *p = [p[0] * 4.0, p[1] * 4.0, p[2] * 0.2]);
        let facing = |z: f32, toward_positive: bool| {
            let idx = if toward_positive {
                vec![0, 1, 2, 0, 2, 3]
            } else {
                vec![0, 2, 1, 0, 3, 2]
            };
            Geometry::indexed(
                vec![
                    [-4.0, -4.0, z],
                    [4.0, -4.0, z],
                    [4.0, 4.0, z],
                    [-4.0, 4.0, z],
                ],
                idx,
            )
        };
        let mut b = GltfBuilder::new()
            .material(
                Material::diffuse([1.0; 3])
                    .roughness(0.0)
                    .transmission(1.0)
                    .ior(1.5)
                    .volume(0.2),
            )
            .mesh(box_, Some(0))
            .node(Node::new().mesh(0));
        if back > 0.0 {
            b = b
                .material(
                    Material::diffuse([0.0; 3])
                        .specular(0.0)
                        .emissive([1.0; 3], back),
                )
                .mesh(facing(-2.0, true), Some(1))
                .node(Node::new().mesh(1));
        }
        if front > 0.0 {
            b = b
                .material(
                    Material::diffuse([0.0; 3])
                        .specular(0.0)
                        .emissive([1.0; 3], front),
                )
                .mesh(facing(6.0, false), Some(1))
                .node(Node::new().mesh(1));
        }
        load(b)
    };
    let camera = Camera::look_at(
        "c",
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        10f32.to_radians(),
        0.01,
        20.0,
    );
    let settings = PathTraceSettings {
        spp: 256,
        max_depth: 32,
        seed: 7,
    };
    let r = 0.04f32;
    let transmitted = mean(
        &gpu::path_trace(&slab(0.0, 1.0), &camera, (16, 16), settings.clone()),
        "",
        (0, 0, 16, 16),
    );
    let reflected = mean(
        &gpu::path_trace(&slab(1.0, 0.0), &camera, (16, 16), settings),
        "",
        (0, 0, 16, 16),
    );
    eprintln!("glass slab: T {transmitted} R {reflected}");
    assert!(
        (transmitted - (1.0 - r) / (1.0 + r)).abs() < 0.006,
        "transmitted {transmitted}"
    );
    assert!(
        (reflected - 2.0 * r / (1.0 + r)).abs() < 0.006,
        "reflected {reflected}"
    );
    assert!(
        (transmitted + reflected - 1.0).abs() < 0.006,
        "energy {}",
        transmitted + reflected
    );
}

#[test]
fn error_falls_as_one_over_sqrt_spp() {
    let scene = scene::load_default().unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let size = (24, 24);
    let truth = gpu::path_trace(
        &scene,
        &camera,
        size,
        PathTraceSettings {
            spp: 2048,
            max_depth: 8,
            seed: 100,
        },
    )
    .rgb("")
    .unwrap();
    let rmse = |spp, seed| {
        let img = gpu::path_trace(
            &scene,
            &camera,
            size,
            PathTraceSettings {
                spp,
                max_depth: 8,
                seed,
            },
        )
        .rgb("")
        .unwrap();
        photongi::metrics::rmse(&img, &truth)
    };
    let (coarse, fine) = (rmse(16, 1), rmse(64, 2));
    eprintln!(
        "RMSE 16 spp {coarse}, 64 spp {fine}, ratio {}",
        coarse / fine
    );
    assert!(
        (1.6..2.5).contains(&(coarse / fine)),
        "4x the samples cut RMSE by {} (expected about 2)",
        coarse / fine
    );
}

/// A reference EXR box-filtered down by `factor` (its pixels are box-filtered too, so this is exact).
fn downsample(image: &Image, factor: u32) -> Vec<[f32; 3]> {
    photongi::metrics::box_downsample(&image.rgb("").unwrap(), image.width, factor)
}

/// Our reference of a shared scene against Mitsuba's at a quarter of its resolution: mean-luminance ratio
/// within 2% and relMSE below `max_rel_mse` (noise of both, at these sample counts).
fn agrees_with_mitsuba(
    name: &str,
    file: &str,
    camera: scene::CameraOverride,
    which: &str,
    spp: u32,
    max_rel_mse: f64,
) {
    let scene = scene::load(&gpu::shared(&format!("scenes/{name}/{file}"))).unwrap();
    let camera = scene::choose_camera(&scene.cameras, &camera, &scene.bounds).unwrap();
    let mitsuba =
        photongi::output::read_exr(gpu::shared(&format!("reference/{name}/{which}.exr"))).unwrap();
    let size = (mitsuba.width / 4, mitsuba.height / 4);
    let max_depth = if which == "direct" { 2 } else { 12 };
    let ours = gpu::path_trace(
        &scene,
        &camera,
        size,
        PathTraceSettings {
            spp,
            max_depth,
            seed: 11,
        },
    )
    .rgb("")
    .unwrap();
    let m = photongi::metrics::compare(&ours, &downsample(&mitsuba, 4)).unwrap();
    eprintln!("{name} {which}: {m:?}");
    assert!(
        (m.luminance_ratio - 1.0).abs() < 0.02,
        "{name} {which}: mean luminance ratio {}",
        m.luminance_ratio
    );
    assert!(
        m.rel_mse < max_rel_mse,
        "{name} {which}: relMSE {}",
        m.rel_mse
    );
}

fn bevy_camera() -> scene::CameraOverride {
    scene::CameraOverride {
        eye: Some(Vec3::new(-278.0, 273.0, 800.0)),
        target: Some(Vec3::new(-278.0, 273.0, -280.0)),
        fov_deg: Some(39.3),
        select: None,
    }
}

#[test]
fn agrees_with_mitsuba_on_the_point_lit_cornell_box() {
    agrees_with_mitsuba(
        "CornellBox-Point",
        "CornellBox-Point.gltf",
        Default::default(),
        "full",
        256,
        0.02,
    );
    agrees_with_mitsuba(
        "CornellBox-Point",
        "CornellBox-Point.gltf",
        Default::default(),
        "direct",
        64,
        0.02,
    );
}

#[test]
fn agrees_with_mitsuba_on_the_emissive_quad_cornell_box() {
    agrees_with_mitsuba(
        "CornellBox-Bevy",
        "CornellBox.glb",
        bevy_camera(),
        "full",
        256,
        0.02,
    );
    agrees_with_mitsuba(
        "CornellBox-Bevy",
        "CornellBox.glb",
        bevy_camera(),
        "direct",
        64,
        0.02,
    );
}

#[test]
fn agrees_with_mitsuba_on_direct_light_of_the_glass_and_mirror_box() {
    agrees_with_mitsuba(
        "CornellBox-GlassMirror-nvpro",
        "cornellBox.khr.gltf",
        Default::default(),
        "direct",
        64,
        0.05,
    );
}

#[test]
fn follows_mitsuba_at_every_depth_on_the_glass_and_mirror_box() {
    // The light trapped between the emissive block and the ceiling keeps the image growing with the path length
    // cap: Mitsuba 3 with the documented material mapping (remade-depth-series, tools/mitsuba-render.py, 2048 spp at
    // 160x120), halved to 80x60, at each cap. Seed-to-seed deviation of the mean-luminance ratio at these spp
    // (4 seeds): 0.45%, 0.49%, 1.1%, so the bound is 3% (4% at depth 24). The trap crop, rows 7-9 x columns 35-44
    // (the ceiling seen inside the gap), deviates by 1.2%, 1.2%, 2.1% and is checked within 10%: the shared
    // path-depth-series is 12%, 35% and 66% brighter there (docs/REFERENCE.md).
    let name = "CornellBox-GlassMirror-nvpro";
    let scene = scene::load(&gpu::shared(&format!("scenes/{name}/cornellBox.khr.gltf"))).unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let luminance = |p: &[f32; 3]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    let trap = |pixels: &[[f32; 3]]| {
        let rows = 7..10;
        rows.flat_map(|y| (35..45).map(move |x| y * 80 + x))
            .map(|i| luminance(&pixels[i]))
            .sum::<f32>()
            / 30.0
    };
    for (depth, spp, bound) in [(6, 128, 0.03), (12, 256, 0.03), (24, 512, 0.04)] {
        let mitsuba = photongi::output::read_exr(gpu::shared(&format!(
            "reference/{name}/remade-depth-series/depth{depth}.exr"
        )))
        .unwrap();
        let theirs = downsample(&mitsuba, 2);
        let ours = gpu::path_trace(
            &scene,
            &camera,
            (80, 60),
            PathTraceSettings {
                spp,
                max_depth: depth,
                seed: 17,
            },
        )
        .rgb("")
        .unwrap();
        let m = photongi::metrics::compare(&ours, &theirs).unwrap();
        let trap_ratio = trap(&ours) / trap(&theirs);
        eprintln!(
            "depth {depth}: mean luminance ratio {:.4}, trap ratio {trap_ratio:.4}",
            m.luminance_ratio
        );
        assert!(
            (m.luminance_ratio - 1.0).abs() < bound,
            "depth {depth}: mean luminance ratio {}",
            m.luminance_ratio
        );
        assert!(
            (trap_ratio - 1.0).abs() < 0.1,
            "depth {depth}: trap ratio {trap_ratio}"
        );
    }
}

#[test]
fn point_light_caustics_match_a_small_sphere_light_of_the_same_power() {
    // Under a glass sphere lit by a 2 cd point light, only the light tracer finds the caustic; the same scene lit by
    // an 8 cm emissive sphere of the same power is path traced. Their caustics (the `caustics` layer over the view
    // of the floor under the sphere) agree: measured 1.527 (point, hybrid, 32 passes) against 1.536 (sphere, path,
    // 256 spp), seed-to-seed deviations 1.0% and 0.6%; the bound is 5%. Mitsuba's particle tracer adds 1.54 over its
    // path tracer in this view (docs/REFERENCE.md).
    let (point, camera) = gpu::glass_sphere_box("point");
    let (sphere, _) = gpu::glass_sphere_box("sphere-light");
    assert_eq!(Integrator::for_scene(&point), Integrator::Hybrid);
    assert_eq!(Integrator::for_scene(&sphere), Integrator::Path);
    let caustics = |scene: &Scene, spp| {
        let image = gpu::path_trace(
            scene,
            &camera,
            (32, 32),
            PathTraceSettings {
                spp,
                max_depth: 8,
                seed: 19,
            },
        );
        mean(&image, "caustics", (0, 0, 32, 32))
    };
    let (lit_by_point, lit_by_sphere) = (caustics(&point, 32), caustics(&sphere, 256));
    eprintln!("caustics: point light {lit_by_point}, sphere light {lit_by_sphere}");
    assert!(
        (lit_by_point / lit_by_sphere - 1.0).abs() < 0.05,
        "caustics: point light {lit_by_point}, sphere light {lit_by_sphere}"
    );
}

#[test]
fn path_tracing_alone_misses_point_light_caustics() {
    // Without the light tracer, nothing reaches the floor under the sphere through it from the point light.
    let (point, camera) = gpu::glass_sphere_box("point");
    let ctx = gpu::context();
    let gpu_scene = photongi::scene::gpu::SceneGpu::upload(&ctx, &point).unwrap();
    let image = PathTracer::new(&ctx, 16, 16)
        .unwrap()
        .with_integrator(Integrator::Path)
        .render(
            &gpu_scene,
            &camera,
            &PathTraceSettings {
                spp: 16,
                max_depth: 8,
                seed: 23,
            },
            |_| {},
        )
        .unwrap()
        .image;
    gpu::assert_no_validation_messages(&ctx);
    assert_eq!(mean(&image, "caustics", (0, 0, 16, 16)), 0.0);
    assert!(mean(&image, "", (0, 0, 16, 16)) > 0.1);
}

#[test]
fn a_mirror_floor_doubles_the_sun_on_a_wall() {
    // A white wall (rho 0.8, no specular lobe) stands on a perfect mirror floor, the sun (1 lux) coming down at 45
    // degrees toward it: the wall gets the sun directly (next-event estimation) and once more from the mirror, at
    // the same cosine (the light tracer, from its disc over the scene): radiance 0.8 / pi x 2 cos 45 = 0.3601.
    // Measured 0.3570 at these 16 passes, 0.3600 and 0.3611 at 64 with other seeds; the bound is 3%.
    let (s, c) = (std::f32::consts::FRAC_1_SQRT_2, (PI / 8.0).cos());
    let scene = load(
        GltfBuilder::new()
            .material(Material::diffuse([1.0; 3]).metallic(1.0).roughness(0.0))
            .material(Material::diffuse([0.8; 3]).specular(0.0))
            .mesh(plane(20.0), Some(0))
            .mesh(plane(4.0), Some(1))
            .node(Node::new().mesh(0))
            .node(
                Node::new()
                    .mesh(1)
                    .translation([0.0, 2.0, -1.0])
                    .rotation([s, 0.0, 0.0, s]),
            )
            // -Z turned 45 degrees about X: travelling down and toward the wall.
            .node(Node::new().light(Light::directional(1.0)).rotation([
                -(PI / 8.0).sin(),
                0.0,
                0.0,
                c,
            ])),
    );
    assert_eq!(Integrator::for_scene(&scene), Integrator::Hybrid);
    let camera = Camera::look_at(
        "c",
        Vec3::new(0.0, 2.0, 3.0),
        Vec3::new(0.0, 2.0, -1.0),
        0.5,
        0.01,
        20.0,
    );
    let image = gpu::path_trace(
        &scene,
        &camera,
        (16, 16),
        PathTraceSettings {
            spp: 16,
            max_depth: 4,
            seed: 29,
        },
    );
    let want = 0.8 / PI * 2.0 * s;
    let got = mean(&image, "", (0, 0, 16, 16));
    eprintln!("wall under the sun and its mirror image: {got} vs {want}");
    assert!(
        (got - want).abs() < 0.03 * want,
        "wall {got}, expected {want}"
    );
}

#[test]
fn same_seed_is_bit_identical_and_another_seed_is_not() {
    let scene = scene::load_default().unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let settings = |seed| PathTraceSettings {
        spp: 4,
        max_depth: 6,
        seed,
    };
    let a = gpu::path_trace(&scene, &camera, (16, 16), settings(1));
    assert_eq!(a, gpu::path_trace(&scene, &camera, (16, 16), settings(1)));
    assert_ne!(
        a.rgb("").unwrap(),
        gpu::path_trace(&scene, &camera, (16, 16), settings(2))
            .rgb("")
            .unwrap()
    );
    // The light tracer's splats are summed in fixed point: their order does not change a bit either.
    let (point, camera) = gpu::glass_sphere_box("point");
    let hybrid = gpu::path_trace(&point, &camera, (16, 16), settings(1));
    assert!(mean(&hybrid, "caustics", (0, 0, 16, 16)) > 0.0);
    assert_eq!(
        hybrid,
        gpu::path_trace(&point, &camera, (16, 16), settings(1))
    );
}

#[test]
fn textured_emitter_matches_the_raster_g_buffer() {
    // A 2x2 sRGB emissive texture with a transform, on a quad that fills the view: the path tracer (texture
    // arrays) and the G-buffer (bound textures) must decode and place it the same.
    let texels = [
        255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255,
    ];
    let quad = Geometry::indexed(
        vec![
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
        ],
        vec![0, 1, 2, 0, 2, 3],
    )
    .uvs(vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
    let emissive = Material::diffuse([0.0; 3])
        .specular(0.0)
        .emissive([1.0; 3], 2.0)
        .emissive_texture(common::gltf_builder::TextureRef::new(0).transform(
            [0.25, 0.0],
            0.3,
            [1.5, 1.0],
        ));
    let scene = load(
        GltfBuilder::new()
            .texture(common::gltf_builder::Texture::rgba(2, 2, &texels))
            .material(emissive)
            .mesh(quad, Some(0))
            .node(Node::new().mesh(0)),
    );
    let camera = Camera::look_at("c", Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, 0.8, 0.01, 10.0);
    let traced = gpu::path_trace(
        &scene,
        &camera,
        (32, 32),
        PathTraceSettings {
            spp: 64,
            max_depth: 1,
            seed: 9,
        },
    );
    let raster = gpu::render(&scene, &camera, 32, 32).image;
    for (bx, by) in [(1, 1), (4, 2), (6, 6), (2, 5)] {
        let block = (bx * 4, by * 4, bx * 4 + 4, by * 4 + 4);
        let (a, b) = (mean(&traced, "", block), mean(&raster, "", block));
        assert!(
            (a - b).abs() < 0.05 * b.max(0.05),
            "block ({bx},{by}): path tracer {a}, G-buffer {b}"
        );
    }
}

/// Unpolarised Fresnel reflectance of IOR 1.5 at cos(incidence) c.
fn fresnel_dielectric(c: f32) -> f32 {
    let g = (1.5f32 * 1.5 - 1.0 + c * c).sqrt();
    let (a, b) = ((g - c) / (g + c), (c * (g + c) - 1.0) / (c * (g - c) + 1.0));
    0.5 * a * a * (1.0 + b * b)
}

/// The glTF BRDF of glsl/common/brdf.glsl times cos, on the CPU, for directional albedos (rough lobes only:
/// a smooth lobe's delta is left out).
fn brdf_cos(base: f32, metallic: f32, roughness: f32, n_v: f32, l: Vec3) -> f32 {
    let (n, v) = (Vec3::Z, Vec3::new((1.0 - n_v * n_v).sqrt(), 0.0, n_v));
    let (nl, nv) = (n.dot(l), n.dot(v));
    if nl <= 0.0 {
        return 0.0;
    }
    let h = (v + l).normalize();
    let (vh, nh) = (v.dot(h), n.dot(h));
    let a2 = (roughness * roughness).powi(2);
    let d = a2 / (PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
    let g1 = |x: f32| 2.0 * x / (x + (a2 + (1.0 - a2) * x * x).sqrt());
    let micro = d * g1(nl) * g1(nv) / (4.0 * nl * nv);
    let dielectric = 0.96 * base / PI + fresnel_dielectric(vh) * micro;
    let metal = (base + (1.0 - base) * (1.0 - vh).powi(5)) * micro;
    (dielectric * (1.0 - metallic) + metal * metallic) * nl
}

/// Directional albedo: the integral of brdf_cos over the hemisphere, by the midpoint rule.
fn albedo(base: f32, metallic: f32, roughness: f32, n_v: f32) -> f32 {
    let (nt, np) = (400, 400);
    let mut sum = 0.0;
    for i in 0..nt {
        let theta = (i as f32 + 0.5) / nt as f32 * PI / 2.0;
        for j in 0..np {
            let phi = (j as f32 + 0.5) / np as f32 * 2.0 * PI;
            let l = Vec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            sum += brdf_cos(base, metallic, roughness, n_v, l)
                * theta.sin()
                * (PI / 2.0 / nt as f32)
                * (2.0 * PI / np as f32);
        }
    }
    sum
}

#[test]
fn a_plate_in_a_uniformly_glowing_black_box_shows_the_brdf_albedo() {
    // Inside a black box glowing with Le everywhere, a plate reflects Le times its directional albedo: this checks
    // BSDF sampling and emitter sampling (and their MIS) against the BRDF's own integral, lobe by lobe.
    let le = 1.0f32;
    // The last is the smooth white dielectric of the glass-and-mirror box's emissive block (docs/REFERENCE.md):
    // (1 - F0) Lambert plus a delta mirror of reflectance F(theta_v).
    for (base, metallic, roughness) in [
        (1.0f32, 1.0f32, 1.0f32),
        (1.0, 1.0, 0.5),
        (1.0, 0.0, 1.0),
        (0.5, 0.0, 0.3),
        (1.0, 0.0, 0.0),
    ] {
        let mut b = GltfBuilder::new()
            .material(
                Material::diffuse([0.0; 3])
                    .specular(0.0)
                    .emissive([1.0; 3], le),
            )
            .material(
                Material::diffuse([base; 3])
                    .metallic(metallic)
                    .roughness(roughness),
            );
        b = b
            .mesh(inward_cube(), Some(0))
            .node(Node::new().mesh(0).scale([20.0; 3]));
        b = b.mesh(plane(2.0), Some(1)).node(Node::new().mesh(1));
        let scene = load(b);
        // Viewed at 60 degrees from the normal.
        let n_v = 0.5f32;
        let eye = Vec3::new((1.0 - n_v * n_v).sqrt(), n_v, 0.0) * 3.0;
        let camera = Camera::look_at("c", eye, Vec3::ZERO, 0.05, 0.01, 50.0);
        let image = gpu::path_trace(
            &scene,
            &camera,
            (8, 8),
            PathTraceSettings {
                spp: 512,
                max_depth: 2,
                seed: 13,
            },
        );
        let got = mean(&image, "", (0, 0, 8, 8));
        let mirror = if roughness == 0.0 {
            fresnel_dielectric(n_v)
        } else {
            0.0
        };
        let want = le * (albedo(base, metallic, roughness, n_v) + mirror);
        eprintln!(
            "plate base {base} metallic {metallic} roughness {roughness}: {got} vs albedo {want}"
        );
        assert!(
            (got - want).abs() < 0.02 * want,
            "base {base} metallic {metallic} roughness {roughness}: {got} vs {want}"
        );
    }
}
