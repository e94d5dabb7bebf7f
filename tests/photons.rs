//! Photon emission and the exact photon tracer on lavapipe with validation on: emitted flux equals the scene's
//! light power, first hits of a point light follow I cos / d^2, mirror paths are flagged as caustics, records
//! are deterministic and finite, and budgets beyond the device are refused clearly.

mod common;
use common::gltf_builder::{cube, plane, GltfBuilder, Light, Material, Node, Texture};
use common::gpu::{assert_no_validation_messages, context};
use glam::Vec3;
use photongi::passes::impostors::Impostors;
use photongi::passes::photons::{
    trace_photons, PhotonReadback, PhotonSettings, PhotonTracer, Tracer, TracerSettings,
};
use photongi::scene::environment::Environment;
use photongi::scene::gpu::SceneGpu;
use photongi::scene::light_power::ScenePower;
use photongi::scene::{self, Scene};
use std::f64::consts::PI;

const PHOTONS: u32 = 20_000;
/// Light height above the floor of the point-light scene.
const HEIGHT: f32 = 1.0;
const INTENSITY: f32 = 10.0;
/// Node rotations turning a light's -Z straight down, and 60 degrees down from -Z.
const DOWN: [f32; 4] = [
    -std::f32::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    std::f32::consts::FRAC_1_SQRT_2,
];
const SLANT: [f32; 4] = [-0.5, 0.0, 0.0, 0.866_025_4];

fn settings(seed: u32) -> PhotonSettings {
    PhotonSettings {
        photons: PHOTONS,
        max_bounces: 8,
        seed,
        tracing: TracerSettings::with(Tracer::Exact),
        batch: None,
    }
}

/// A grey 20 m floor at y = 0 plus whatever `more` adds.
fn floor_scene(name: &str, more: impl FnOnce(GltfBuilder) -> GltfBuilder) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]))
        .mesh(plane(20.0), Some(0))
        .node(Node::new().mesh(0));
    scene::load(&more(builder).write(dir.path(), name)).unwrap()
}

fn with_light(light: Light, rotation: [f32; 4]) -> Scene {
    floor_scene("light", |b| {
        b.node(
            Node::new()
                .light(light)
                .translation([0.0, HEIGHT, 0.0])
                .rotation(rotation),
        )
    })
}

/// An emissive 1 m quad facing down at y = 1.
fn emissive_quad() -> Scene {
    floor_scene("emissive", |b| {
        b.material(Material::diffuse([0.5; 3]).emissive([1.0, 0.5, 0.25], 3.0))
            .mesh(plane(1.0), Some(1))
            .node(
                Node::new()
                    .mesh(1)
                    .translation([0.0, 1.0, 0.0])
                    .rotation([1.0, 0.0, 0.0, 0.0]),
            )
    })
}

/// The floor under an environment (and no other light).
fn under_environment(environment: Environment) -> Scene {
    let mut scene = floor_scene("environment", |b| b);
    scene.environment = Some(environment);
    scene
}

/// A point light between the floor and a 4 m mirror facing down at y = 2.
fn mirror_scene() -> Scene {
    floor_scene("mirror", |b| {
        b.material(Material::diffuse([1.0; 3]).metallic(1.0).roughness(0.0))
            .mesh(plane(4.0), Some(1))
            .node(
                Node::new()
                    .mesh(1)
                    .translation([0.0, 2.0, 0.0])
                    .rotation([1.0, 0.0, 0.0, 0.0]),
            )
            .node(
                Node::new()
                    .light(Light::point(INTENSITY))
                    .translation([0.0, HEIGHT, 0.0]),
            )
    })
}

/// Traces `scene` on a fresh validated device and reads the photons back; every record must be finite.
fn trace(scene: &Scene, settings: &PhotonSettings) -> PhotonReadback {
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, scene).unwrap();
    let impostors = Impostors::new(&ctx, &gpu, &[], 64).unwrap();
    let photons = trace_photons(&ctx, &gpu, scene, &impostors, settings)
        .unwrap()
        .photons;
    assert_no_validation_messages(&ctx);
    assert_eq!(
        photons.records.len(),
        (settings.photons * settings.max_bounces) as usize
    );
    for r in photons.records.iter().filter(|r| r.is_used()) {
        let values = [r.position, r.normal, r.direction, r.flux];
        assert!(
            values
                .iter()
                .flatten()
                .chain([&r.segment])
                .all(|v| v.is_finite()),
            "non-finite record {r:?}"
        );
        assert!(r.flux.iter().all(|&f| f >= 0.0), "negative flux {r:?}");
    }
    photons
}

#[test]
fn emitted_flux_equals_light_power() {
    let cases = [
        ("point", with_light(Light::point(INTENSITY), DOWN)),
        ("spot", with_light(Light::spot(INTENSITY, 0.3, 0.6), DOWN)),
        (
            "sun",
            with_light(Light::directional(2.0).color([1.0, 0.8, 0.6]), SLANT),
        ),
        ("emissive quad", emissive_quad()),
        ("default", scene::load_default().unwrap()),
        (
            "uniform sky",
            under_environment(Environment::uniform(Vec3::new(1.0, 0.5, 0.25))),
        ),
        (
            "sky map",
            under_environment(
                Environment::load(&common::gpu::shared("env/sky.exr"), 1.0, 0.0).unwrap(),
            ),
        ),
    ];
    for (name, scene) in cases {
        let want = ScenePower::of(&scene).total();
        // The default scene's photons take more than one dispatch (of 2^16): each must emit its share.
        let photons = if name == "default" { 100_000 } else { PHOTONS };
        let got = trace(
            &scene,
            &PhotonSettings {
                photons,
                ..settings(1)
            },
        )
        .emitted_flux_total;
        for c in 0..3 {
            let error = got[c] / want[c] as f64 - 1.0;
            println!(
                "{name}: channel {c}: {} vs {} W ({:+.4}%)",
                got[c],
                want[c],
                100.0 * error
            );
            assert!(
                error.abs() < 0.005,
                "{name}: channel {c}: {} vs {}",
                got[c],
                want[c]
            );
        }
    }
}

#[test]
fn first_hits_of_a_point_light_follow_inverse_square_cosine() {
    let photons = trace(&with_light(Light::point(INTENSITY), DOWN), &settings(2));
    let first: Vec<_> = photons.paths().filter_map(|p| p.first()).collect();
    assert!(first.iter().all(|r| r.bounces() == 0 && r.specular_only()));
    for r in &first {
        assert!(r.position[1].abs() < 1e-4, "first hit off the floor: {r:?}");
        assert!(
            (Vec3::from(r.normal) - Vec3::Y).length() < 1e-4,
            "normal {r:?}"
        );
        assert!(
            (r.origin() - Vec3::new(0.0, HEIGHT, 0.0)).length() < 1e-3,
            "origin {r:?}"
        );
    }
    // Flux per ring against the integral of I cos / d^2 = I h / d^3 over it: 2 pi I h (1/d_inner - 1/d_outer).
    let edges = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0];
    let h = HEIGHT as f64;
    for ring in edges.windows(2) {
        let measured: f64 = first
            .iter()
            .filter(|r| (ring[0]..ring[1]).contains(&(r.position[0].hypot(r.position[2]) as f64)))
            .map(|r| r.flux[0] as f64)
            .sum();
        let d = |r: f64| (h * h + r * r).sqrt();
        let expected = 2.0 * PI * INTENSITY as f64 * h * (1.0 / d(ring[0]) - 1.0 / d(ring[1]));
        println!("ring {ring:?}: {measured:.4} vs {expected:.4} W");
        assert!(
            (measured / expected - 1.0).abs() < 0.02,
            "ring {ring:?}: {measured} vs {expected} W"
        );
    }
}

/// A point light's KHR_lights_punctual range window falls off the flux its photons bring to their first hit, as
/// it does direct light: the flux per ring of the floor is the integral of I cos w(d) / d^2 over it, with
/// w(d) = clamp(1 - (d / range)^4, 0, 1) (photons took no window: the indirect light of a Cornell box with a 1 m
/// range came out 2x the path tracer's, found by review).
#[test]
fn first_hits_of_a_ranged_point_light_take_its_range_window() {
    let range = 2.0f64;
    let photons = trace(
        &with_light(Light::point(INTENSITY).range(range as f32), DOWN),
        &settings(2),
    );
    let first: Vec<_> = photons.paths().filter_map(|p| p.first()).collect();
    let h = HEIGHT as f64;
    let window = |d: f64| (1.0 - (d / range).powi(4)).clamp(0.0, 1.0);
    for ring in [0.0, 0.5, 1.0, 1.5, 2.0, 3.0].windows(2) {
        let measured: f64 = first
            .iter()
            .filter(|r| (ring[0]..ring[1]).contains(&(r.position[0].hypot(r.position[2]) as f64)))
            .map(|r| r.flux[0] as f64)
            .sum();
        // Midpoint rule over the ring's radius: 2 pi r dr I h / d^3 w(d).
        let steps = 2000;
        let dr = (ring[1] - ring[0]) / steps as f64;
        let expected: f64 = (0..steps)
            .map(|i| {
                let r = ring[0] + (i as f64 + 0.5) * dr;
                let d = (h * h + r * r).sqrt();
                2.0 * PI * r * dr * INTENSITY as f64 * h / d.powi(3) * window(d)
            })
            .sum();
        println!("ring {ring:?}: {measured:.4} vs {expected:.4} W");
        assert!(
            (measured - expected).abs() < 0.02 * expected.max(0.05),
            "ring {ring:?}: {measured} vs {expected} W"
        );
    }
}

#[test]
fn mirror_paths_arrive_as_caustics() {
    let photons = trace(&mirror_scene(), &settings(3));
    let on_mirror =
        |r: &photongi::passes::photons::PhotonRecord| (r.position[1] - 2.0).abs() < 1e-3;
    let mut caustics = 0;
    for path in photons.paths() {
        for (i, r) in path.iter().enumerate() {
            assert_eq!(r.bounces() as usize, i);
            // Specular only so far exactly when every earlier hit was on the mirror.
            assert_eq!(
                r.specular_only(),
                path[..i].iter().all(on_mirror),
                "{path:?}"
            );
            if i > 0 && r.specular_only() && !on_mirror(r) {
                caustics += 1;
                // A white metal mirror (Schlick F0 = 1) reflects all: the caustic keeps the emitted flux.
                assert!((r.flux[0] / path[0].flux[0] - 1.0).abs() < 1e-5, "{path:?}");
                assert!(r.position[1].abs() < 1e-4, "caustic off the floor: {r:?}");
            }
        }
    }
    // The mirror subtends 2 pi (1 - 1/sqrt(5)) of the light's 4 pi: about 28% of the photons.
    assert!(caustics > PHOTONS / 5, "only {caustics} caustic arrivals");
}

/// Records carry the surface's normal before its normal map: the density LGV bins arrivals by orientation
/// against cell areas binned by vertex normals, so a floor whose map tilts every normal by 30 degrees keeps its
/// light in its own (up-facing) bins. The map still shades: the records' diffuse albedo is the tilted normal's.
#[test]
fn records_keep_the_normal_a_normal_map_tilts() {
    let (normal_map, _) = Texture::tilted_normals(30f32.to_radians());
    let scene = floor_scene("normal_map", |b| {
        b.texture(normal_map)
            .edit_json(|j| {
                j["materials"][0]["normalTexture"] = serde_json::json!({"index": 0, "scale": 1.0})
            })
            .node(
                Node::new()
                    .light(Light::point(INTENSITY))
                    .translation([0.0, HEIGHT, 0.0]),
            )
    });
    assert!(scene.materials[0].normal_texture.is_some());
    let photons = trace(
        &scene,
        &PhotonSettings {
            photons: 2048,
            max_bounces: 1,
            ..settings(2)
        },
    );
    let floor: Vec<_> = photons.records.iter().filter(|r| r.is_used()).collect();
    assert!(floor.len() > 800, "{} records", floor.len());
    for r in floor {
        assert!(
            (Vec3::from(r.normal) - Vec3::Y).length() < 1e-4,
            "normal {r:?}"
        );
    }
}

#[test]
fn same_seed_gives_the_same_records() {
    let scene = mirror_scene();
    let a = trace(&scene, &settings(7));
    let b = trace(&scene, &settings(7));
    assert!(a.records == b.records && a.emitted_flux_total == b.emitted_flux_total);
    assert!(trace(&scene, &settings(8)).records != a.records);
}

#[test]
fn every_material_gives_finite_records() {
    // A solid glass cube, a thin glass pane, a rough metal cube and the floor, lit by a point light and a sun.
    let scene = floor_scene("materials", |b| {
        b.material(Material::solid_glass([0.9; 3]))
            .material(Material::thin_glass([0.8, 0.9, 1.0]))
            .material(Material::rough_metal([0.9, 0.6, 0.3]))
            .mesh(cube(), Some(1))
            .mesh(plane(1.0), Some(2))
            .mesh(cube(), Some(3))
            .node(Node::new().mesh(1).translation([0.0, 0.5, 0.0]))
            .node(
                Node::new()
                    .mesh(2)
                    .translation([1.5, 0.8, 0.0])
                    .rotation(DOWN),
            )
            .node(Node::new().mesh(3).translation([-1.5, 0.5, 0.0]))
            .node(
                Node::new()
                    .light(Light::point(INTENSITY))
                    .translation([0.0, 3.0, 0.0]),
            )
            .node(Node::new().light(Light::directional(1.0)).rotation(SLANT))
    });
    let photons = trace(
        &scene,
        &PhotonSettings {
            max_bounces: 16,
            ..settings(4)
        },
    );
    assert!(
        photons.paths().any(|p| p.len() > 3),
        "some photons bounce on"
    );
}

#[test]
fn too_many_photons_is_a_clear_error() {
    let ctx = context();
    let scene = scene::load_default().unwrap();
    let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    // Batches of every photon at once: their records cannot be bound.
    let settings = PhotonSettings {
        photons: u32::MAX,
        max_bounces: 16,
        batch: Some(u32::MAX),
        ..PhotonSettings::default()
    };
    let error = PhotonTracer::new(&ctx, &gpu, &scene, &settings)
        .err()
        .expect("an error")
        .to_string();
    assert!(error.contains("too many photons for the device"), "{error}");
    // Left to photongi, the batches fit the device, and there are as many as the photons need.
    let settings = PhotonSettings {
        batch: None,
        ..settings
    };
    let tracer = PhotonTracer::new(&ctx, &gpu, &scene, &settings).unwrap();
    let range = ctx.limits.max_storage_buffer_range as u64;
    let per_batch = settings.batch_photons(range);
    assert!(per_batch as u64 * 16 * 64 <= range);
    assert_eq!(tracer.batches(), u32::MAX.div_ceil(per_batch));
    assert!(tracer.batches() > 1);
    drop(tracer);
    assert_no_validation_messages(&ctx);
}
