//! The impostor tracers (`fan`, the poster's, and `yao2010`, the baseline) on hard rays, each against the exact
//! BVH hit of the same ray: origins at probe centres, rays through them, grazing and axis-parallel rays, origins
//! hidden from the nearest probe, rays into empty space, thin occluders, and the poster's Figure 1 case (the
//! baseline's initial steps skip a thin occluder; the fan's do not). The impostors are searched alone (no BVH
//! fallback, [`TracerSettings::bvh_fallback`]), except in the case of origins no cube sees, which the fallback is for.
//!
//! Accepted impostor hits lie on the triangle they cross, so where a tracer finds the right surface its hit
//! point equals the exact one to float precision: every case asks for agreement within 1e-3 of the scene's size
//! (its bounding box diagonal), for misses exactly where the exact ray misses, and for finite t, u, v on every
//! hit. The one allowance is the margin pass of the acceptance test (impostor_accept in impostors.glsl), which
//! takes a crossing of a texel's triangle plane within one texel footprint outside the triangle when no crossing
//! inside one is found: rays passing within a texel of a crease or a silhouette may end there, a texel-resolution
//! hit. Sweeps over many directions from one point allow at most 1% of such hits (each is printed); targeted
//! rays allow none, except where a case says why (rays ending a twentieth of a texel from a crease).

mod common;
use common::gltf_builder::{cube, plane, Geometry, GltfBuilder, Light, Material, Node};
use common::gpu::{assert_no_validation_messages, context};
use glam::Vec3;
use photongi::passes::impostors::Impostors;
use photongi::passes::photons::{Tracer, TracerSettings};
use photongi::passes::raycast::{Query, Ray, RayCast, TracerCast};
use photongi::scene::bvh::{RayHit, MISS};
use photongi::scene::gpu::{triangles_by_material, SceneGpu};
use photongi::vk::{Context, GpuTimer};
use std::sync::Arc;

/// Cube map resolution of every impostor here.
const RES: u32 = 64;
/// Hit points agree within this share of the scene's size (its bounding box diagonal).
const TOLERANCE: f32 = 1e-3;
/// A hit lies on its triangle when within this share of the scene's size of it (float precision).
const ON_TRIANGLE: f32 = 1e-4;
/// What share of a case's rays may be margin hits, and may be wrong (see [`Verdict`]).
#[derive(Clone, Copy, Debug)]
struct Allowance {
    margin: f64,
    wrong: f64,
}

/// Targeted rays: every one exact.
const EXACT: Allowance = Allowance {
    margin: 0.0,
    wrong: 0.0,
};
/// Sweeps over all directions from a point, some of which pass within a texel of an edge.
const SWEEP: Allowance = Allowance {
    margin: 0.01,
    wrong: 0.0,
};

/// The impostor tracers under test.
const TRACERS: [Tracer; 3] = [Tracer::Fan, Tracer::Yao2010, Tracer::Pyramid];

/// `tracer` at its default settings, searching the impostors alone (no BVH fallback): the method under test.
fn impostors_alone(tracer: Tracer) -> TracerSettings {
    TracerSettings {
        bvh_fallback: false,
        ..TracerSettings::with(tracer)
    }
}

/// A scene on the GPU with its impostors rendered and readable by compute.
struct Bench {
    ctx: Arc<Context>,
    gpu: SceneGpu,
    impostors: Impostors,
    /// Triangle corners in the order of the GPU's triangle indices.
    triangles: Vec<[Vec3; 3]>,
    /// Every cube's centre: point lights, then the probes.
    centres: Vec<Vec3>,
    /// Bounding box diagonal.
    size: f32,
}

/// How a tracer's hit compares with the exact one.
#[derive(Clone, Debug, PartialEq)]
enum Verdict {
    /// Same point (within the tolerance), or both miss.
    Agrees,
    /// Another point (or a hit where the exact ray misses), on the plane of the tracer's triangle but off the
    /// triangle by `off`, at most a texel footprint: accepted by the margin pass of impostor_accept
    /// (impostors.glsl), a texel-resolution hit.
    Margin { off: f32, error: f32 },
    /// Anything else: a miss of a surface, a hit in empty space, a hit inside another triangle, a non-finite
    /// value.
    Wrong(String),
}

impl Bench {
    /// Loads `builder`'s scene and renders cubes at its point lights and at `probes`.
    fn new(builder: GltfBuilder, probes: &[Vec3]) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let scene = photongi::scene::load(&builder.write(dir.path(), "scene")).unwrap();
        let ctx = context();
        let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
        let impostors = Impostors::new(&ctx, &gpu, probes, RES)
            .and_then(Impostors::with_pyramid)
            .unwrap();
        let mut timer = GpuTimer::new(&ctx, 1).unwrap();
        ctx.submit_and_wait("impostors", |cmd| {
            impostors.record(cmd, &mut timer, &gpu);
            impostors.make_sampled(cmd);
            Ok(())
        })
        .unwrap();
        let triangles = triangles_by_material(&scene)
            .iter()
            .map(|t| t.map(|i| Vec3::from(scene.vertices[i as usize].position)))
            .collect();
        let centres = scene
            .lights
            .iter()
            .filter(|l| !matches!(l.kind, photongi::scene::LightKind::Directional))
            .map(|l| l.position)
            .chain(probes.iter().copied())
            .collect();
        Self {
            ctx,
            gpu,
            impostors,
            triangles,
            centres,
            size: 2.0 * scene.bounds.radius(),
        }
    }

    /// The exact (BVH) closest hits of `rays`.
    fn exact(&self, rays: &[Ray]) -> Vec<RayHit> {
        RayCast::new(&self.ctx)
            .unwrap()
            .trace(&self.gpu, rays, Query::Closest)
            .unwrap()
            .hits
    }

    /// The hits of `rays` through the impostor tracer of `settings`.
    fn traced(&self, settings: &TracerSettings, rays: &[Ray]) -> Vec<RayHit> {
        TracerCast::new(&self.ctx, settings)
            .unwrap()
            .trace(&self.gpu, &self.impostors, rays)
            .unwrap()
            .hits
    }

    /// How far the point lies off triangle `t` (0 on it), with the shader's clamped barycentrics.
    fn off_triangle(&self, t: u32, p: Vec3) -> f32 {
        let [p0, p1, p2] = self.triangles[t as usize];
        let (e1, e2, x) = (p1 - p0, p2 - p0, p - p0);
        let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d20, d21) = (x.dot(e1), x.dot(e2));
        let det = d00 * d11 - d01 * d01;
        let (u, v) = ((d11 * d20 - d01 * d21) / det, (d00 * d21 - d01 * d20) / det);
        let (mut cu, mut cv) = (u.max(0.0), v.max(0.0));
        if cu + cv > 1.0 {
            let sum = cu + cv;
            cu /= sum;
            cv /= sum;
        }
        (x - cu * e1 - cv * e2).length()
    }

    /// One texel's footprint at `p` as the farthest cube sees it: the largest margin any cube accepts there.
    fn footprint(&self, p: Vec3) -> f32 {
        let far = self
            .centres
            .iter()
            .map(|c| c.distance(p))
            .fold(0.0, f32::max);
        2.0 * far / RES as f32
    }

    /// How the tracer's hit `got` of `ray` compares with the exact hit `want`.
    fn verdict(&self, ray: &Ray, got: &RayHit, want: &RayHit) -> Verdict {
        let tolerance = TOLERANCE * self.size;
        if ![got.t, got.u, got.v].iter().all(|x| x.is_finite()) {
            return Verdict::Wrong(format!("non-finite values {got:?}"));
        }
        let (p, q) = (point(ray, got.t), point(ray, want.t));
        let describe = |h: &RayHit, p: Vec3| format!("{p:?} (t {}, triangle {})", h.t, h.triangle);
        let error = p.distance(q);
        match (got.triangle != MISS, want.triangle != MISS) {
            (false, false) => return Verdict::Agrees,
            (true, true) if error <= tolerance => return Verdict::Agrees,
            (false, true) => {
                return Verdict::Wrong(format!("miss where exact hits {}", describe(want, q)))
            }
            _ => {}
        }
        let off = self.off_triangle(got.triangle, p);
        let exact = if want.triangle == MISS {
            "exact misses".to_string()
        } else {
            format!("exact {}, {error} apart", describe(want, q))
        };
        if off > ON_TRIANGLE * self.size && off <= self.footprint(p) {
            Verdict::Margin {
                off,
                error: if want.triangle == MISS {
                    f32::INFINITY
                } else {
                    error
                },
            }
        } else {
            Verdict::Wrong(format!(
                "hit {} {off} off its triangle; {exact}",
                describe(got, p)
            ))
        }
    }

    /// Traces `rays` (unit directions) with every impostor tracer ([`impostors_alone`]) and asserts that each
    /// finds the exact hit point (or misses where the exact ray misses) for every ray.
    fn assert_exact(&self, case: &str, rays: &[Ray]) {
        self.assert_agree(case, rays, |_| EXACT);
    }

    /// [`Self::assert_agree`] for a sweep over many directions, which may pass within a texel of edges.
    fn assert_sweep(&self, case: &str, rays: &[Ray]) {
        self.assert_agree(case, rays, |_| SWEEP);
    }

    /// Like [`Self::assert_exact`], but up to the shares `allowed(tracer)` of the rays may be margin hits or wrong.
    fn assert_agree(&self, case: &str, rays: &[Ray], allowed: impl Fn(Tracer) -> Allowance) {
        let exact = self.exact(rays);
        let mut report = Vec::new();
        for tracer in TRACERS {
            let allowed = allowed(tracer);
            let hits = self.traced(&impostors_alone(tracer), rays);
            let (mut margins, mut wrong) = (Vec::new(), Vec::new());
            for (i, ((ray, got), want)) in rays.iter().zip(&hits).zip(&exact).enumerate() {
                let line = |what: String| format!("  ray {i} {}: {what}", describe(ray));
                match self.verdict(ray, got, want) {
                    Verdict::Agrees => {}
                    Verdict::Margin { off, error } => margins.push(line(format!(
                        "margin hit {:?} (t {}, triangle {}) {off} off its triangle; exact t {} triangle {}, \
                         {error} apart",
                        point(ray, got.t),
                        got.t,
                        got.triangle,
                        want.t,
                        want.triangle
                    ))),
                    Verdict::Wrong(what) => wrong.push(line(what)),
                }
            }
            println!(
                "{case}: {}: {} of {} rays agree with exact, {} margin hits, {} wrong",
                tracer.name(),
                rays.len() - margins.len() - wrong.len(),
                rays.len(),
                margins.len(),
                wrong.len()
            );
            for line in margins.iter().chain(&wrong) {
                println!("{line}");
            }
            for (what, count, share) in [
                ("wrong", wrong.len(), allowed.wrong),
                ("margin hits", margins.len(), allowed.margin),
            ] {
                if count as f64 > share * rays.len() as f64 {
                    report.push(format!(
                        "{case}: {}: {count} of {} rays {what} (a share of {share} allowed)",
                        tracer.name(),
                        rays.len()
                    ));
                }
            }
        }
        assert!(report.is_empty(), "{}", report.join("\n"));
        assert_no_validation_messages(&self.ctx);
    }
}

/// The point at distance `t` along `ray`.
fn point(ray: &Ray, t: f32) -> Vec3 {
    Vec3::from(ray.origin) + t * Vec3::from(ray.dir)
}

/// Origin and direction, for messages.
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

/// The light of the rooms (cube 0) and their scene probe (cube 1).
const LIGHT: Vec3 = Vec3::new(-0.5, 2.4, -0.6);
const PROBE: Vec3 = Vec3::new(1.1, 1.3, -1.0);

/// The room with a 0.8 m block on the floor (x in [0.3, 1.1], z in [0.2, 1.0]), its light and a scene probe.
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
    bench.assert_sweep("origin at a probe centre", &rays);
}

/// For each (a, b): whether the segment from a to b is free of geometry.
fn free(bench: &Bench, pairs: &[(Vec3, Vec3)]) -> Vec<bool> {
    let rays: Vec<Ray> = pairs
        .iter()
        .map(|&(a, b)| Ray::new(a, b - a, 1.0 - 1e-4))
        .collect();
    RayCast::new(&bench.ctx)
        .unwrap()
        .trace(&bench.gpu, &rays, Query::Any)
        .unwrap()
        .hits
        .iter()
        .map(|h| h.triangle == MISS)
        .collect()
}

/// Rays from points around the room aimed exactly through the light's and the probe's centres (with nothing
/// between origin and centre, so that they do pass through it) find the exact first hit beyond the centre.
#[test]
fn ray_through_a_probe_centre() {
    let bench = furnished_room();
    let pairs: Vec<(Vec3, Vec3)> = [LIGHT, PROBE]
        .iter()
        .flat_map(|&c| {
            unit_points(96, 7)
                .into_iter()
                .map(move |p| (ROOM_MIN + 0.1 + p * (ROOM_MAX - ROOM_MIN - 0.2), c))
        })
        .collect();
    let rays: Vec<Ray> = pairs
        .iter()
        .zip(free(&bench, &pairs))
        .filter(|(_, free)| *free)
        .map(|(&(o, c), _)| ray(o, c - o))
        .collect();
    assert!(rays.len() > 100, "{} rays", rays.len());
    bench.assert_sweep("ray through a probe centre", &rays);
}

/// Grazing rays in an empty room, along the floor, the ceiling and two walls toward the far wall: starting 5 mm
/// to 5 cm above the surface and rising by 1 in 12 (ending well above the far crease), exactly parallel to it
/// 2, 5 and 30 cm above, and exactly parallel 5 mm above. The last end 5 mm from the crease with the far wall, a
/// twentieth of a texel footprint there, where the texels around the end may all hold the surface the ray runs
/// along: one of those 32 rays may be missed; every other ray must be exact.
#[test]
fn grazing_rays_along_walls() {
    let bench = Bench::new(room(LIGHT, |b| b), &[PROBE]);
    // (a corner point on the surface, its inward normal, the two directions along it into the room)
    let surfaces = [
        (Vec3::new(-1.9, 0.0, -1.9), Vec3::Y, Vec3::X, Vec3::Z),
        (Vec3::new(1.9, 3.0, 1.9), -Vec3::Y, -Vec3::X, -Vec3::Z),
        (Vec3::new(-2.0, 0.1, 1.9), Vec3::X, Vec3::Y, -Vec3::Z),
        (Vec3::new(1.9, 2.9, -2.0), Vec3::Z, -Vec3::X, -Vec3::Y),
    ];
    let (mut rays, mut at_crease) = (Vec::new(), Vec::new());
    for (corner, n, a, b) in surfaces {
        for k in 0..8 {
            let angle = (k as f32 + 0.5) / 8.0 * std::f32::consts::FRAC_PI_2;
            let along = angle.cos() * a + angle.sin() * b;
            for h in [0.005, 0.02, 0.05] {
                rays.push(ray(corner + h * n, along + n / 12.0));
            }
            for h in [0.02, 0.05, 0.3] {
                rays.push(ray(corner + h * n, along));
            }
            at_crease.push(ray(corner + 0.005 * n, along));
        }
    }
    for r in rays.iter().chain(&at_crease) {
        assert!(
            Vec3::from(r.origin).cmpgt(ROOM_MIN).all()
                && Vec3::from(r.origin).cmplt(ROOM_MAX).all()
        );
    }
    // Every ray crosses the room to the far wall.
    let all: Vec<Ray> = rays.iter().chain(&at_crease).copied().collect();
    for (r, h) in all.iter().zip(bench.exact(&all)) {
        assert!(
            h.triangle != MISS && h.t > 2.5,
            "{}: exact t {}",
            describe(r),
            h.t
        );
    }
    bench.assert_exact("grazing rays", &rays);
    bench.assert_agree("grazing rays 5 mm above, parallel", &at_crease, |_| {
        Allowance {
            margin: 0.0,
            wrong: 1.0 / 32.0,
        }
    });
}

/// Rays exactly along +-X, +-Y and +-Z from a grid of origins (including origins level with a probe centre, whose
/// rays stay in a plane through it) find the exact first hit.
#[test]
fn rays_parallel_to_cube_axes() {
    let bench = furnished_room();
    let mut origins = Vec::new();
    for x in [-1.5, -0.2, 1.6] {
        for y in [0.5, 1.3, 2.4] {
            for z in [-1.4, 0.1, 1.5] {
                origins.push(Vec3::new(x, y, z));
            }
        }
    }
    // Level with the light and with the probe in one or two coordinates.
    origins.extend([
        Vec3::new(1.5, LIGHT.y, LIGHT.z),
        Vec3::new(LIGHT.x, 0.7, 1.2),
        Vec3::new(-1.7, PROBE.y, 1.4),
        Vec3::new(PROBE.x, 2.0, PROBE.z + 0.5),
    ]);
    let axes = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let rays: Vec<Ray> = origins
        .iter()
        .flat_map(|&o| axes.iter().map(move |&d| ray(o, d)))
        .collect();
    bench.assert_exact("axis-parallel rays", &rays);
}

/// Rays from an origin hidden from the nearest probe by a partition wall (another probe and the light see it)
/// find the exact first hit, in 256 directions.
#[test]
fn origin_hidden_from_the_nearest_probe() {
    let hidden = Vec3::new(-0.4, 1.2, -1.0);
    let seeing = Vec3::new(1.4, 1.0, -0.2);
    let origin = Vec3::new(0.4, 1.0, -1.2);
    let builder = room(Vec3::new(1.5, 2.6, 1.5), |b| {
        // A 5 cm partition at x = 0 from z = -2 to 0.6, 2.2 m high.
        b.node(
            Node::new()
                .mesh(1)
                .translation([0.0, 1.1, -0.7])
                .scale([0.05, 2.2, 2.6]),
        )
    });
    let bench = Bench::new(builder, &[hidden, seeing]);
    let sight = free(&bench, &[(origin, hidden), (origin, seeing)]);
    assert_eq!(
        sight,
        [false, true],
        "the partition hides the origin from the nearest probe only"
    );
    assert!(origin.distance(hidden) < origin.distance(seeing));
    let rays: Vec<Ray> = sphere(256).into_iter().map(|d| ray(origin, d)).collect();
    bench.assert_sweep("origin hidden from the nearest probe", &rays);
}

/// Rays from inside a closed 80 cm box, which no cube sees: the fan hands them to the BVH, whose hits are exact;
/// the impostors alone cannot know the box's inside.
#[test]
fn origins_no_probe_sees_go_to_the_bvh() {
    let centre = Vec3::new(0.8, 0.4, -0.8);
    let builder = room(Vec3::new(-1.0, 2.6, 1.0), |b| {
        b.node(
            Node::new()
                .mesh(1)
                .translation(centre.into())
                .scale([0.8, 0.8, 0.8]),
        )
    });
    let bench = Bench::new(builder, &[Vec3::new(0.0, 1.6, 0.0)]);
    let origins = [centre, centre + Vec3::new(0.1, 0.05, -0.12)];
    let rays: Vec<Ray> = origins
        .iter()
        .flat_map(|&o| sphere(64).into_iter().map(move |d| ray(o, d)))
        .collect();
    let exact = bench.exact(&rays);
    let right = |settings: &TracerSettings| {
        let hits = bench.traced(settings, &rays);
        rays.iter()
            .zip(&hits)
            .zip(&exact)
            .filter(|((r, got), want)| bench.verdict(r, got, want) == Verdict::Agrees)
            .count()
    };
    let (with, alone) = (
        right(&TracerSettings::with(Tracer::Fan)),
        right(&impostors_alone(Tracer::Fan)),
    );
    println!(
        "origins inside a box: the fan with the BVH fallback agrees on {with} of {} rays, alone on {alone}",
        rays.len()
    );
    assert_eq!(with, rays.len(), "every ray from inside the box is exact");
    assert!(alone < rays.len(), "no cube sees the box's inside");
}

/// In an open scene (a 4 m floor and a block under a light), rays heading up past everything, and rays just
/// above the floor heading out past its edge, miss for every tracer: from the light, from the probe and from
/// ordinary points.
#[test]
fn rays_into_empty_space_miss() {
    let light = Vec3::new(0.3, 2.0, -0.4);
    let probe = Vec3::new(-0.8, 0.9, 0.6);
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.6; 3]))
        .mesh(plane(4.0), Some(0))
        .mesh(cube(), Some(0))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .mesh(1)
                .translation([0.5, 0.4, 0.2])
                .scale([0.8; 3]),
        )
        .node(
            Node::new()
                .light(Light::point(10.0))
                .translation(light.into()),
        );
    let bench = Bench::new(builder, &[probe]);
    let mut rays = Vec::new();
    // Everything lies below y = 0.8: from above it, every rising ray escapes.
    for o in [
        light,
        probe,
        Vec3::new(1.2, 0.85, -1.5),
        Vec3::new(-1.9, 1.5, 1.9),
    ] {
        rays.extend(
            sphere(128)
                .into_iter()
                .filter(|d| d.y > 0.02)
                .map(|d| ray(o, d)),
        );
        rays.push(ray(o, Vec3::Y));
        rays.push(ray(o, Vec3::new(1.0, 0.0, 0.3)));
    }
    // Just above the floor near its corners, level or barely rising, heading out of the scene.
    for (o, out) in [
        (Vec3::new(-1.9, 0.01, 1.9), Vec3::new(-1.0, 0.0, 0.5)),
        (Vec3::new(1.5, 0.002, -1.8), Vec3::new(0.3, 0.0, -1.0)),
        (Vec3::new(1.8, 0.05, 1.8), Vec3::new(1.0, 1e-3, 1.0)),
        (Vec3::new(-1.0, 0.02, -1.9), Vec3::new(-1.0, 1e-3, -0.2)),
    ] {
        rays.push(ray(o, out));
    }
    let exact = bench.exact(&rays);
    assert!(
        exact.iter().all(|h| h.triangle == MISS),
        "the rays leave the scene"
    );
    bench.assert_exact("rays into empty space", &rays);
}

/// A 1 cm slab and a zero-thickness square in front of a wall: rays aimed at them hit them, not the wall
/// behind.
#[test]
fn thin_objects_in_front_of_a_wall() {
    let light = Vec3::new(0.5, 2.5, 1.0);
    let probe = Vec3::new(-0.5, 1.2, 0.8);
    let slab = Vec3::new(0.2, 1.5, -1.0);
    let square = Vec3::new(-1.2, 1.0, -1.6);
    // The square faces +Z: the plane's +Y turned to +Z (a quarter turn about X).
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let builder = room(light, |b| {
        b.node(
            Node::new()
                .mesh(1)
                .translation(slab.into())
                .scale([1.0, 1.0, 0.01]),
        )
        .node(
            Node::new()
                .mesh(2)
                .translation(square.into())
                .rotation([h, 0.0, 0.0, h])
                .scale([0.6; 3]),
        )
    });
    let bench = Bench::new(builder, &[probe]);
    let mut rays = Vec::new();
    let origins = [
        Vec3::new(0.8, 1.1, 1.6),
        Vec3::new(-1.5, 2.2, 1.2),
        light,
        probe,
    ];
    for o in origins {
        for p in unit_points(24, 3) {
            // Targets on the slab's front and on the square, a few cm inside their edges.
            let on_slab = slab + Vec3::new(0.9 * (p.x - 0.5), 0.9 * (p.y - 0.5), 0.005);
            let on_square = square + Vec3::new(0.5 * (p.x - 0.5), 0.5 * (p.z - 0.5), 0.0);
            rays.push(ray(o, on_slab - o));
            rays.push(ray(o, on_square - o));
        }
    }
    let exact = bench.exact(&rays);
    assert!(
        rays.iter()
            .zip(&exact)
            .all(|(r, h)| h.triangle != MISS && point(r, h.t).z > -1.7),
        "every ray ends on the slab or the square"
    );
    // yao2010's coarse steps in t may step over the zero-thickness square (the Figure 1 failure
    // below, which is the baseline's, not the impostor's): one ray in a hundred. The fan gets every ray.
    bench.assert_agree("thin objects", &rays, |tracer| match tracer {
        Tracer::Yao2010 => Allowance {
            margin: 0.0,
            wrong: 0.01,
        },
        _ => EXACT,
    });
}

/// The poster's Figure 1 case: one probe only (the light's cube), ray origins 2.2 m from it, rays descending onto a
/// thin shelf 0.8 m ahead, near its far edge. Seen from the light, the ray is hidden by the shelf only over the 15
/// cm after it crosses the shelf; yao2010's steps in t (s = a t / (1 - t), a = 2.2 m, 10 steps) land before and
/// after that stretch, so its first bracket is the wall behind, which it accepts: a farther, wrong surface. The
/// fan's cascade finds the shelf, and so does the pyramid's walk (it skips only blocks whose nearest stored surface
/// is beyond the ray). A family of 75 rays (origins and targets moved by up to 2 cm) behaves alike, so the case
/// does not hang on a rounding. With four times the steps yao2010 finds the shelf too: the coarse initial search,
/// not the impostor, is what fails.
#[test]
fn figure_1_baseline_skips_a_thin_shelf_the_fan_finds() {
    let light = Vec3::new(0.2, 2.7, -0.3);
    // A 50 x 1 x 50 cm shelf centred at (-1, 0.8, 1): its top at y = 0.805.
    let (shelf, half) = (Vec3::new(-1.0, 0.8, 1.0), Vec3::new(0.25, 0.005, 0.25));
    let builder = room(light, |b| {
        b.node(
            Node::new()
                .mesh(1)
                .translation(shelf.into())
                .scale((2.0 * half).into()),
        )
    });
    let bench = Bench::new(builder, &[]);
    let (origin, target) = (Vec3::new(-1.0, 0.95, 0.4), Vec3::new(-0.88, 0.805, 1.14));
    let e = 0.01;
    let mut rays = Vec::new();
    for i in -2..=2 {
        for j in -2..=2 {
            for k in -1..=1 {
                let o = origin + e * Vec3::new(i as f32, k as f32, j as f32);
                let t = target + e * Vec3::new(j as f32, 0.0, i as f32);
                rays.push(ray(o, t - o));
            }
        }
    }
    let exact = bench.exact(&rays);
    let hits: Vec<Vec3> = rays
        .iter()
        .zip(&exact)
        .map(|(r, h)| point(r, h.t))
        .collect();
    for (r, p) in rays.iter().zip(&hits) {
        let on_top = (p.y - (shelf.y + half.y)).abs() < 1e-4
            && (p.x - shelf.x).abs() < half.x
            && (p.z - shelf.z).abs() < half.z;
        assert!(on_top, "{} hits the shelf's top, not {p:?}", describe(r));
        assert!(
            Vec3::from(r.origin).distance(light) > 2.0,
            "the origin is far from the probe"
        );
    }
    // The light's cube sees every hit: the impostor has the surface, the search has to find it.
    let sight: Vec<(Vec3, Vec3)> = rays
        .iter()
        .zip(&hits)
        .map(|(r, &p)| (light, p - 1e-3 * Vec3::from(r.dir)))
        .collect();
    assert!(
        free(&bench, &sight).iter().all(|&f| f),
        "the light sees the hits"
    );

    let fan = bench.traced(&impostors_alone(Tracer::Fan), &rays);
    let pyramid = bench.traced(&impostors_alone(Tracer::Pyramid), &rays);
    let yao = bench.traced(&impostors_alone(Tracer::Yao2010), &rays);
    let many_steps = TracerSettings {
        yao_min_steps: 40,
        yao_max_steps: 120,
        ..impostors_alone(Tracer::Yao2010)
    };
    let yao_fine = bench.traced(&many_steps, &rays);
    let agrees = |hits: &[RayHit]| -> Vec<bool> {
        rays.iter()
            .zip(hits)
            .zip(&exact)
            .map(|((r, got), want)| bench.verdict(r, got, want) == Verdict::Agrees)
            .collect()
    };
    let tolerance = TOLERANCE * bench.size;
    for (i, r) in rays.iter().enumerate() {
        println!(
            "ray {i} {}: exact t {} (triangle {}), fan t {} ({}), yao2010 t {} ({}), yao2010 x4 steps t {} ({})",
            describe(r),
            exact[i].t,
            exact[i].triangle,
            fan[i].t,
            fan[i].triangle,
            yao[i].t,
            yao[i].triangle,
            yao_fine[i].t,
            yao_fine[i].triangle
        );
    }
    let (fan_ok, pyramid_ok) = (agrees(&fan), agrees(&pyramid));
    let (yao_ok, fine_ok) = (agrees(&yao), agrees(&yao_fine));
    let count = |ok: &[bool]| ok.iter().filter(|&&x| x).count();
    println!(
        "figure 1: of {} rays, fan agrees with exact on {}, pyramid on {}, yao2010 on {}, yao2010 with 4x steps \
         on {}",
        rays.len(),
        count(&fan_ok),
        count(&pyramid_ok),
        count(&yao_ok),
        count(&fine_ok)
    );
    assert_eq!(
        count(&fan_ok),
        rays.len(),
        "fan finds the shelf on every ray"
    );
    assert_eq!(
        count(&pyramid_ok),
        rays.len(),
        "pyramid finds the shelf on every ray: no block it skips holds the shelf"
    );
    for (i, (h, want)) in yao.iter().zip(&exact).enumerate() {
        assert!(
            h.triangle == MISS || h.t > want.t + tolerance,
            "ray {i}: yao2010 should end beyond the shelf (or miss): t {} vs {}",
            h.t,
            want.t
        );
    }
    assert!(
        3 * count(&fine_ok) >= 2 * rays.len(),
        "with 4x the steps yao2010 finds the shelf on most rays"
    );
    assert_no_validation_messages(&bench.ctx);
}

/// Rays on the line from a probe's centre through their origin, moving away (a degenerate fan: its closed form
/// looks along that one direction): from just under a shelf the probe sees from above, down to the floor. The
/// probe's texel there holds the shelf's top at the origin's own distance, so the closed form finds no crossing;
/// with the BVH fallback that is the BVH's to decide, as every escape is (before, the pyramid, which picks its
/// probe by the origin alone, answered a miss: the photon left the room through the floor; the fan's probe
/// choice also asks that the probe see the ray leave, so it met the case only where no other probe did).
#[test]
fn a_degenerate_fan_without_a_crossing_goes_to_the_bvh() {
    let shelf_y = 0.8;
    let builder = room(LIGHT, |b| {
        b.node(Node::new().mesh(2).translation([PROBE.x, shelf_y, PROBE.z]))
    });
    let bench = Bench::new(builder, &[PROBE]);
    let rays: Vec<Ray> = (0..16)
        .map(|i| {
            let (a, b) = ((i % 4) as f32 / 3.0 - 0.5, (i / 4) as f32 / 3.0 - 0.5);
            let origin = Vec3::new(PROBE.x + 0.6 * a, shelf_y - 1e-3, PROBE.z + 0.6 * b);
            ray(origin, origin - PROBE)
        })
        .collect();
    let exact = bench.exact(&rays);
    assert!(
        exact.iter().all(|h| h.triangle != MISS),
        "the floor is below"
    );
    for tracer in [Tracer::Fan, Tracer::Pyramid] {
        let hits = bench.traced(&TracerSettings::with(tracer), &rays);
        for ((r, got), want) in rays.iter().zip(&hits).zip(&exact) {
            assert_eq!(
                bench.verdict(r, got, want),
                Verdict::Agrees,
                "{}: {}",
                tracer.name(),
                describe(r)
            );
        }
    }
    assert_no_validation_messages(&bench.ctx);
}
