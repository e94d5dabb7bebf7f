//! The impostor tracers (`fan`, the poster's, and `yao2010`, the baseline) on hard rays, each against the exact
//! BVH hit of the same ray: origins at probe centres, rays through them, grazing and axis-parallel rays, origins
//! hidden from the nearest probe, rays into empty space, thin occluders, and the poster's Figure 1 case (the
//! baseline's initial steps skip a thin occluder; the fan's do not).
//!
//! Accepted impostor hits lie on the triangle they cross, so where a tracer finds the right surface its hit
//! point equals the exact one to float precision: every case asks for agreement within 1e-3 of the scene's
//! bounding radius, and for finite t, u, v on every hit.

mod common;
use common::gltf_builder::{cube, plane, Geometry, GltfBuilder, Light, Material, Node};
use common::gpu::{assert_no_validation_messages, context};
use glam::Vec3;
use photongi::passes::impostors::Impostors;
use photongi::passes::photons::{Tracer, TracerSettings};
use photongi::passes::raycast::{Query, Ray, RayCast, TracerCast};
use photongi::scene::bvh::{RayHit, MISS};
use photongi::scene::gpu::SceneGpu;
use photongi::vk::{image_barrier, Access, Context, GpuTimer};
use std::sync::Arc;

/// Cube map resolution of every impostor here.
const RES: u32 = 64;
/// Hit points agree within this share of the scene's bounding radius.
const TOLERANCE: f32 = 1e-3;

/// The impostor tracers under test.
const TRACERS: [Tracer; 2] = [Tracer::Fan, Tracer::Yao2010];

/// A scene on the GPU with its impostors rendered and readable by compute.
struct Bench {
    ctx: Arc<Context>,
    gpu: SceneGpu,
    impostors: Impostors,
    radius: f32,
}

impl Bench {
    /// Loads `builder`'s scene and renders cubes at its point lights and at `probes`.
    fn new(builder: GltfBuilder, probes: &[Vec3]) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let scene = photongi::scene::load(&builder.write(dir.path(), "scene")).unwrap();
        let ctx = context();
        let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
        let impostors = Impostors::new(&ctx, &gpu, probes, RES).unwrap();
        let mut timer = GpuTimer::new(&ctx, 1).unwrap();
        ctx.submit_and_wait("impostors", |cmd| {
            impostors.record(cmd, &mut timer, &gpu);
            for image in impostors.images() {
                image_barrier(
                    &ctx,
                    cmd,
                    image,
                    Access::ColorAttachmentWrite,
                    Access::ComputeSampled,
                );
            }
            Ok(())
        })
        .unwrap();
        Self {
            ctx,
            gpu,
            impostors,
            radius: scene.bounds.radius(),
        }
    }

    fn exact(&self, rays: &[Ray]) -> Vec<RayHit> {
        RayCast::new(&self.ctx)
            .unwrap()
            .trace(&self.gpu, rays, Query::Closest)
            .unwrap()
            .hits
    }

    fn traced(&self, settings: &TracerSettings, rays: &[Ray]) -> Vec<RayHit> {
        TracerCast::new(&self.ctx, settings)
            .unwrap()
            .trace(&self.gpu, &self.impostors, rays)
            .unwrap()
            .hits
    }

    /// Traces `rays` (unit directions) with every impostor tracer at its default settings and asserts that each
    /// finds the exact hit point (or misses where the exact ray misses) for all of them.
    fn assert_exact(&self, case: &str, rays: &[Ray]) {
        let exact = self.exact(rays);
        let mut report = Vec::new();
        for tracer in TRACERS {
            let hits = self.traced(&TracerSettings::with(tracer), rays);
            let wrong: Vec<String> = rays
                .iter()
                .zip(&hits)
                .zip(&exact)
                .enumerate()
                .filter_map(|(i, ((ray, got), want))| {
                    let verdict = verdict(ray, got, want, TOLERANCE * self.radius);
                    verdict.map(|v| format!("  ray {i} {}: {v}", describe(ray)))
                })
                .collect();
            println!(
                "{case}: {}: {} of {} rays agree with exact",
                tracer.name(),
                rays.len() - wrong.len(),
                rays.len()
            );
            if !wrong.is_empty() {
                report.push(format!(
                    "{case}: {}: {} of {} rays wrong:\n{}",
                    tracer.name(),
                    wrong.len(),
                    rays.len(),
                    wrong[..wrong.len().min(12)].join("\n")
                ));
            }
        }
        assert!(report.is_empty(), "{}", report.join("\n"));
        assert_no_validation_messages(&self.ctx);
    }
}

/// Whether a tracer's hit `got` agrees with the exact `want` for `ray`: None when it does, else what is wrong.
fn verdict(ray: &Ray, got: &RayHit, want: &RayHit, tolerance: f32) -> Option<String> {
    if got.triangle != MISS && ![got.t, got.u, got.v].iter().all(|x| x.is_finite()) {
        return Some(format!("non-finite hit {got:?}"));
    }
    match (got.triangle != MISS, want.triangle != MISS) {
        (false, false) => None,
        (true, false) => Some(format!(
            "hit {:?} (t {}, triangle {}) where the exact ray misses",
            point(ray, got.t),
            got.t,
            got.triangle
        )),
        (false, true) => Some(format!(
            "miss where exact hits {:?} (t {}, triangle {})",
            point(ray, want.t),
            want.t,
            want.triangle
        )),
        (true, true) => {
            let error = point(ray, got.t).distance(point(ray, want.t));
            (error > tolerance).then(|| {
                format!(
                    "hit {:?} (t {}, triangle {}), exact {:?} (t {}, triangle {}): {error} apart",
                    point(ray, got.t),
                    got.t,
                    got.triangle,
                    point(ray, want.t),
                    want.t,
                    want.triangle
                )
            })
        }
    }
}

fn point(ray: &Ray, t: f32) -> Vec3 {
    Vec3::from(ray.origin) + t * Vec3::from(ray.dir)
}

fn describe(ray: &Ray) -> String {
    format!("o {:?} r {:?}", Vec3::from(ray.origin), Vec3::from(ray.dir))
}

/// The ray from `origin` along unit `dir`.
fn ray(origin: Vec3, dir: Vec3) -> Ray {
    Ray::new(origin, dir.normalize(), f32::INFINITY)
}

/// `n` directions spread evenly over the sphere (Fibonacci lattice).
fn sphere(n: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let ring = (1.0 - y * y).sqrt();
            let phi = golden * i as f32;
            Vec3::new(ring * phi.cos(), y, ring * phi.sin())
        })
        .collect()
}

/// Deterministic points in [0, 1)^3 (a splitmix hash of the index).
fn unit_points(n: usize, seed: u64) -> Vec<Vec3> {
    let mut state = seed;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n).map(|_| Vec3::new(next(), next(), next())).collect()
}

/// The unit cube with its faces turned inward: a closed room seen from inside.
fn inward_cube() -> Geometry {
    let mut inside = cube();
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

/// Room extent: x and z in [-2, 2], y in [0, 3].
const ROOM_MIN: Vec3 = Vec3::new(-2.0, 0.0, -2.0);
const ROOM_MAX: Vec3 = Vec3::new(2.0, 3.0, 2.0);

/// A closed 4 x 3 x 4 m room (mesh 0) with a point light at `light`; meshes 1 (unit cube) and 2 (1 m plane)
/// are there for `more` to place.
fn room(light: Vec3, more: impl FnOnce(GltfBuilder) -> GltfBuilder) -> GltfBuilder {
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.6; 3]))
        .mesh(inward_cube(), Some(0))
        .mesh(cube(), Some(0))
        .mesh(plane(1.0), Some(0))
        .node(
            Node::new()
                .mesh(0)
                .translation([0.0, 1.5, 0.0])
                .scale([4.0, 3.0, 4.0]),
        )
        .node(
            Node::new()
                .light(Light::point(10.0))
                .translation(light.into()),
        );
    more(builder)
}

/// The room with a 0.8 m block on the floor, its light and a scene probe.
const LIGHT: Vec3 = Vec3::new(-0.5, 2.4, -0.6);
const PROBE: Vec3 = Vec3::new(1.1, 1.3, -1.0);

fn furnished_room() -> Bench {
    let builder = room(LIGHT, |b| {
        b.node(
            Node::new()
                .mesh(1)
                .translation([0.7, 0.4, 0.6])
                .scale([0.8; 3]),
        )
    });
    Bench::new(builder, &[PROBE])
}

/// Rays leaving exactly from the centre of the light's cube and of a scene probe's cube, in 256 directions
/// each, find the exact first hit.
#[test]
fn origin_at_a_probe_centre() {
    let bench = furnished_room();
    let rays: Vec<Ray> = [LIGHT, PROBE]
        .iter()
        .flat_map(|&c| sphere(256).into_iter().map(move |d| ray(c, d)))
        .collect();
    bench.assert_exact("origin at a probe centre", &rays);
}

/// Rays from points around the room aimed exactly through the light's and the probe's centres find the exact
/// first hit (the fan degenerates to the line through the centre).
#[test]
fn ray_through_a_probe_centre() {
    let bench = furnished_room();
    let mut rays = Vec::new();
    for c in [LIGHT, PROBE] {
        for p in unit_points(64, 7) {
            let o = ROOM_MIN + Vec3::new(0.1, 0.1, 0.1) + p * (ROOM_MAX - ROOM_MIN - 0.2);
            // Origins inside the block are no photon's: skip them.
            if (o - Vec3::new(0.7, 0.4, 0.6)).abs().max_element() < 0.45 {
                continue;
            }
            rays.push(ray(o, c - o));
        }
    }
    bench.assert_exact("ray through a probe centre", &rays);
}
