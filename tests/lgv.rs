//! The light gathering volume on lavapipe with validation on: injection keeps the photons' diffusely reflected
//! flux, propagation without occlusion conserves it step by step (and occlusion removes some), the indirect
//! light of full renders agrees with Mitsuba's on the Cornell boxes within measured bounds, renders are
//! bit-identical, and no NaN or Inf reaches an AOV on glass, metal and thin geometry.

mod common;
use common::gltf_builder::{cube, plane, GltfBuilder, Light, Material, Node};
use common::gpu::{
    assert_finite, assert_no_validation_messages, camera_looking, context, path_trace, shared,
    sunlit_level,
};
use glam::{Vec3, Vec4};
use photongi::frame::{FrameSettings, Gather, GiSettings, Renderer};
use photongi::metrics::Metrics;
use photongi::passes::impostors::Impostors;
use photongi::passes::lgv::{flux_bound, Lgv, LgvSettings};
use photongi::passes::lgv_density::{DensityLgv, Orientation, BINS_PER_CELL, SLOTS_PER_CELL};
use photongi::passes::pathtrace::PathTraceSettings;
use photongi::passes::photons::{PhotonSettings, PhotonTracer, Tracer, TracerSettings};
use photongi::scene::analysis::lgv_grid;
use photongi::scene::gpu::SceneGpu;
use photongi::scene::light_power::ScenePower;
use photongi::scene::{self, Scene};
use photongi::sh;
use photongi::vk::{buffer_barrier, Access, GpuTimer};

/// Traces `photons` of up to `max_bounces` hits exactly (seed `seed`) against `impostors` and, in the same
/// submission, lets `gather` record its passes on the records; returns the tracer, whose records can be read.
fn trace_and_gather(
    ctx: &std::sync::Arc<photongi::vk::Context>,
    gpu: &SceneGpu,
    impostors: &Impostors,
    scene: &Scene,
    (photons, max_bounces, seed): (u32, u32, u32),
    gather: impl FnOnce(photongi::vk::vk::CommandBuffer, &mut GpuTimer, &PhotonTracer),
) -> PhotonTracer {
    let settings = PhotonSettings {
        photons,
        max_bounces,
        seed,
        tracing: TracerSettings::with(Tracer::Exact),
        batch: None,
    };
    let tracer = PhotonTracer::new(ctx, gpu, scene, &settings).unwrap();
    let mut timer = GpuTimer::new(ctx, 8).unwrap();
    ctx.submit_and_wait("lgv test", |cmd| {
        impostors.record(cmd, &mut timer, gpu);
        impostors.make_sampled(cmd);
        tracer.record(cmd, &mut timer, gpu, impostors, 0);
        buffer_barrier(
            ctx,
            cmd,
            tracer.records(),
            Access::ComputeWrite,
            Access::ComputeRead,
        );
        gather(cmd, &mut timer, &tracer);
        Ok(())
    })
    .unwrap();
    tracer
}

/// The photons' diffusely reflected flux (W per channel) and the LGV's accumulated cells after tracing
/// `photons` of up to `max_bounces` hits exactly and gathering them with `lgv` (impostors of the lights only,
/// 64^2 texels).
fn gather(
    scene: &Scene,
    photons: u32,
    max_bounces: u32,
    lgv: &LgvSettings,
) -> ([f64; 3], Vec<[Vec4; 3]>) {
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, scene).unwrap();
    let impostors = Impostors::new(&ctx, &gpu, &[], 64).unwrap();
    let bound = flux_bound(ScenePower::of(scene).total().max_element(), max_bounces);
    let gi = GiSettings {
        gather: Gather::Lpv,
        lgv: *lgv,
        ..GiSettings::default()
    };
    let grid = lgv_grid(scene, &gi).unwrap();
    let volume = Lgv::new(&ctx, &scene.bounds, grid, lgv, bound, &impostors).unwrap();
    let run = (photons, max_bounces, 3);
    let tracer = trace_and_gather(&ctx, &gpu, &impostors, scene, run, |cmd, timer, tracer| {
        volume.inject(cmd, timer, tracer, 0);
        volume.propagate(cmd, timer, &gpu, &impostors);
    });
    let cells = volume.read_accumulated().unwrap();
    let mut reflected = [0.0f64; 3];
    for r in tracer
        .read()
        .unwrap()
        .records
        .iter()
        .filter(|r| r.is_used())
    {
        for (c, sum) in reflected.iter_mut().enumerate() {
            *sum += (r.albedo()[c] * r.flux[c]) as f64;
        }
    }
    assert_no_validation_messages(&ctx);
    (reflected, cells)
}

/// The flux (W per channel) the cells hold: the integrals of their SH.
fn flux(cells: &[[Vec4; 3]]) -> [f64; 3] {
    let mut total = [0.0f64; 3];
    for cell in cells {
        for (c, sum) in total.iter_mut().enumerate() {
            assert!(cell[c].is_finite(), "non-finite cell {cell:?}");
            *sum += sh::integral(cell[c]) as f64;
        }
    }
    total
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-30)
}

/// The density LGV holds exactly the flux of the photon arrivals after a scattering event (and in its direction
/// sums their luminance-weighted incident directions), and its bins twice the default box's surface
/// area: both sides of every triangle count (the walls are single quads, and the blocks are thicker than the
/// bodies whose inner sides are left out).
#[test]
fn the_density_lgv_holds_the_arrivals_flux_and_the_receiving_surface_area() {
    let scene = scene::load_default().unwrap();
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let impostors = Impostors::new(&ctx, &gpu, &[], 64).unwrap();
    let grid = lgv_grid(&scene, &GiSettings::default()).unwrap();
    let bound = flux_bound(ScenePower::of(&scene).total().max_element(), 8);
    let lgv = DensityLgv::new(&ctx, &scene, grid, Orientation::Normal, bound, false).unwrap();
    let tracer = trace_and_gather(
        &ctx,
        &gpu,
        &impostors,
        &scene,
        (16_384, 8, 5),
        |cmd, timer, tracer| {
            lgv.inject(cmd, timer, tracer, 0);
            lgv.resolve(cmd, timer);
        },
    );
    let cells = lgv.read_cells().unwrap();
    assert_no_validation_messages(&ctx);
    assert_eq!(
        cells.len() as u64,
        grid.cell_count() as u64 * SLOTS_PER_CELL
    );
    // Flux per channel, luminance-weighted incident direction and luminance.
    let (mut arrived, mut arrived_direction, mut arrived_luminance) =
        ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    for r in tracer.read().unwrap().records.iter() {
        if r.is_used() && r.bounces() > 0 {
            let lum = photongi::scene::emitters::luminance(r.flux);
            for c in 0..3 {
                arrived[c] += r.flux[c] as f64;
                arrived_direction[c] -= f64::from(lum * r.direction[c]);
            }
            arrived_luminance += f64::from(lum);
        }
    }
    let (mut gathered, mut gathered_direction, mut area) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    for (slot, bin) in cells.iter().enumerate() {
        assert!(bin.iter().all(|v| v.is_finite()), "{bin:?}");
        if slot as u64 % SLOTS_PER_CELL < BINS_PER_CELL {
            for c in 0..3 {
                gathered[c] += bin[c] as f64;
            }
            area += bin[3] as f64;
        } else {
            for (sum, v) in gathered_direction.iter_mut().zip(bin) {
                *sum += f64::from(*v);
            }
        }
    }
    for c in 0..3 {
        assert!(arrived[c] > 0.0);
        assert!(
            relative(gathered[c], arrived[c]) < 1e-5,
            "channel {c}: gathered {} W, arrived {} W",
            gathered[c],
            arrived[c]
        );
    }
    // The direction sums against the luminance (a component can sum to near 0).
    for j in 0..3 {
        assert!(
            (gathered_direction[j] - arrived_direction[j]).abs() < 1e-5 * arrived_luminance,
            "direction sum {j}: gathered {}, arrived {}",
            gathered_direction[j],
            arrived_direction[j]
        );
    }
    let surface = 2.0 * scene.surface_area();
    assert!(
        relative(area, surface) < 1e-5,
        "bins' area {area} m2, both sides of the surface {surface} m2"
    );
}

#[test]
fn injected_flux_equals_the_diffusely_reflected_photon_flux() {
    let scene = scene::load_default().unwrap();
    let settings = LgvSettings {
        iterations: Some(0),
        occlusion: false,
        ..LgvSettings::default()
    };
    let (reflected, cells) = gather(&scene, 16_384, 8, &settings);
    let injected = flux(&cells);
    for c in 0..3 {
        assert!(reflected[c] > 0.0);
        // Fixed point loses nothing measurable; the rest is float rounding of each VPL's coefficients.
        assert!(
            relative(injected[c], reflected[c]) < 1e-5,
            "channel {c}: injected {} W, reflected {} W",
            injected[c],
            reflected[c]
        );
    }
}

/// A 4 m grey floor lit by a narrow spot straight down at its centre, and a 3 m post in a corner from 1 m below
/// the floor to 2 m above it, which gives the grid height: all photon hits are on the floor within 0.5 m of the
/// centre (first hits), at least 8 cells (of 12.5 cm) from every side of the grid.
fn spot_on_a_floor() -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let down = [
        -std::f32::consts::FRAC_1_SQRT_2,
        0.0,
        0.0,
        std::f32::consts::FRAC_1_SQRT_2,
    ];
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.8; 3]))
        .mesh(plane(4.0), Some(0))
        .mesh(cube(), Some(0))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .mesh(1)
                .translation([1.5, 0.5, 1.5])
                .scale([0.5, 3.0, 0.5]),
        )
        .node(
            Node::new()
                .light(Light::spot(50.0, 0.1, 0.15))
                .translation([0.0, 2.0, 0.0])
                .rotation(down),
        );
    scene::load(&builder.write(dir.path(), "spot")).unwrap()
}

#[test]
fn propagation_without_occlusion_conserves_flux_and_occlusion_blocks() {
    let scene = spot_on_a_floor();
    // Cells of 12.5 cm: light starting within 0.5 m of the centre stays inside the grid for 8 steps.
    let run = |iterations: u32, occlusion: bool| {
        let settings = LgvSettings {
            resolution: Some(32),
            iterations: Some(iterations),
            occlusion,
        };
        // First hits only: all on the floor under the spot.
        let (reflected, cells) = gather(&scene, 4096, 1, &settings);
        (reflected, flux(&cells))
    };
    let (reflected, injected) = run(0, false);
    let mut previous = injected;
    for k in 1..=4 {
        let (_, accumulated) = run(2 * k, false);
        for c in 0..3 {
            // Each step passes on all the flux it was given: the sum grows by the injected flux per step.
            let per_step = (accumulated[c] - injected[c]) / (2 * k) as f64;
            assert!(
                relative(per_step, injected[c]) < 1e-4,
                "{} steps, channel {c}: {per_step} W per step, {} W injected",
                2 * k,
                injected[c]
            );
        }
        previous = accumulated;
    }
    assert!(relative(injected[1], reflected[1]) < 1e-5);
    // With occlusion the floor and the cube absorb what reaches them.
    let (_, occluded) = run(8, true);
    assert!(
        occluded[1] < 0.98 * previous[1],
        "occlusion blocks light: {} vs {}",
        occluded[1],
        previous[1]
    );
}

/// Full GI of a test Cornell box at a quarter of the Mitsuba reference's size, gathered by `gather` (default
/// settings otherwise): its indirect AOV against Mitsuba's full minus direct, and its full image against
/// Mitsuba's full (both box-downsampled, so their noise is 16x lower).
fn against_mitsuba(
    name: &str,
    file: &str,
    camera: &scene::CameraOverride,
    gather: Gather,
) -> (Metrics, Metrics) {
    let scene = scene::load(&shared(&format!("scenes/{name}/{file}"))).unwrap();
    let camera = scene::choose_camera(&scene.cameras, camera, &scene.bounds).unwrap();
    let read = |which: &str| {
        let image =
            photongi::output::read_exr(shared(&format!("reference/{name}/{which}.exr"))).unwrap();
        (image.width, image.rgb("").unwrap())
    };
    let ((width, full), (_, direct)) = (read("full"), read("direct"));
    let indirect: Vec<[f32; 3]> = full
        .iter()
        .zip(&direct)
        .map(|(f, d)| [0, 1, 2].map(|c| f[c] - d[c]))
        .collect();
    let (w, h) = (width / 4, indirect.len() as u32 / width / 4);
    let ctx = context();
    let mut settings = FrameSettings {
        width: w,
        height: h,
        shadow_resolution: 256,
        ..FrameSettings::default()
    };
    settings.gi.as_mut().unwrap().gather = gather;
    let frame = Renderer::new(&ctx, &scene, &settings)
        .unwrap()
        .render(&camera)
        .unwrap();
    assert_no_validation_messages(&ctx);
    assert_finite(&frame.image);
    let compare = |layer: &str, reference: &[[f32; 3]]| {
        let reference = photongi::metrics::box_downsample(reference, width, 4);
        let m = photongi::metrics::compare(&frame.image.rgb(layer).unwrap(), &reference).unwrap();
        eprintln!("{name}, {gather:?}, layer '{layer}': {m:?}");
        m
    };
    (compare("indirect", &indirect), compare("", &full))
}

/// `m`'s mean-luminance ratio lies in `ratio` and its relMSE below `max_rel_mse`.
fn assert_within(what: &str, m: &Metrics, ratio: std::ops::Range<f64>, max_rel_mse: f64) {
    assert!(
        ratio.contains(&m.luminance_ratio),
        "{what}: mean luminance ratio {} outside {ratio:?}",
        m.luminance_ratio
    );
    assert!(m.rel_mse < max_rel_mse, "{what}: relMSE {}", m.rel_mse);
}

// Measured with the default (the density LGV, 9 cells at 65536 photons): indirect ratio 0.974, relMSE 0.023 (the
// fan tracer's misses are most of the 2.6% short: 0.980 with exact photons); full image 0.982, relMSE 0.020. The
// propagated LGV (16 cells, 18 steps): indirect 0.989, relMSE 0.32, most of it the ceiling's self-illumination
// around the light (docs/GI.md).
#[test]
fn the_point_lit_cornell_box_against_mitsuba() {
    let (name, file) = ("CornellBox-Point", "CornellBox-Point.gltf");
    let camera = scene::CameraOverride::default();
    let (indirect, full) = against_mitsuba(name, file, &camera, Gather::Lgv);
    assert_within("lgv indirect", &indirect, 0.94..1.04, 0.04);
    assert_within("lgv full", &full, 0.98..1.02, 0.03);
    let (indirect, _) = against_mitsuba(name, file, &camera, Gather::Lpv);
    assert_within("lpv indirect", &indirect, 0.9..1.1, 0.4);
}

// Measured: the density LGV indirect ratio 0.953, relMSE 0.018; the propagated one 0.935, 0.077.
#[test]
fn the_emissive_quad_cornell_box_against_mitsuba() {
    let (name, file) = ("CornellBox-Bevy", "CornellBox.glb");
    let camera = scene::CameraOverride {
        eye: Some(Vec3::new(-278.0, 273.0, 800.0)),
        target: Some(Vec3::new(-278.0, 273.0, -280.0)),
        fov_deg: Some(39.3),
        select: None,
    };
    // The full image is not compared here: at a quarter of the size the emitter's edges, sampled at pixel
    // centres against Mitsuba's box-filtered pixels, decide its mean (0.94; at the reference's size 1.004).
    let (indirect, _) = against_mitsuba(name, file, &camera, Gather::Lgv);
    assert_within("lgv indirect", &indirect, 0.92..1.04, 0.03);
    let (indirect, _) = against_mitsuba(name, file, &camera, Gather::Lpv);
    assert_within("lpv indirect", &indirect, 0.85..1.1, 0.1);
}

/// Whether every layer of `a` and `b` holds the same bits.
fn same_bits(a: &photongi::output::Image, b: &photongi::output::Image) -> Result<(), String> {
    for (x, y) in a.layers.iter().zip(&b.layers) {
        if !x
            .data
            .iter()
            .zip(&y.data)
            .all(|(p, q)| p.to_bits() == q.to_bits())
        {
            return Err(format!("layer '{}' differs", x.name));
        }
    }
    Ok(())
}

/// The default scene at 40 x 32 with 4096 photons in batches of `batch`, gathered by `gather`, the caustic
/// passes forced on (the SSLGV's injection is batched too).
fn small_frame(batch: Option<u32>, gather: Gather) -> FrameSettings {
    let gi = GiSettings::default();
    FrameSettings {
        width: 40,
        height: 32,
        shadow_resolution: 128,
        gi: Some(GiSettings {
            photons: PhotonSettings {
                photons: 4096,
                batch,
                ..gi.photons
            },
            gather,
            caustic_passes: Some(true),
            ..gi
        }),
        ..FrameSettings::default()
    }
}

#[test]
fn renders_are_bit_identical_and_do_not_depend_on_the_photon_batch() {
    let scene = scene::load_default().unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let ctx = context();
    let settings = small_frame(None, Gather::Lgv);
    let mut renderer = Renderer::new(&ctx, &scene, &settings).unwrap();
    let a = renderer.render(&camera).unwrap();
    let fresh = Renderer::new(&ctx, &scene, &settings)
        .unwrap()
        .render(&camera)
        .unwrap()
        .image;
    let again = renderer.render(&camera).unwrap().image;
    // 4096 photons in batches of 1000: five batches, the last of 96.
    let batched = Renderer::new(&ctx, &scene, &small_frame(Some(1000), Gather::Lgv))
        .unwrap()
        .render(&camera)
        .unwrap();
    for (name, other) in [
        ("a fresh renderer", &fresh),
        ("the same renderer again", &again),
        ("photons in five batches", &batched.image),
    ] {
        same_bits(&a.image, other).unwrap_or_else(|e| panic!("{e} with {name}"));
    }
    // Each batch's passes are timed and added up under one name.
    let passes =
        |t: &[photongi::vk::PassTiming]| t.iter().map(|p| p.pass.clone()).collect::<Vec<_>>();
    assert_eq!(passes(&a.timings), passes(&batched.timings));
    let indirect = a.image.rgb("indirect").unwrap();
    assert!(
        indirect.iter().any(|p| p[1] > 0.0),
        "there is indirect light"
    );
    assert_no_validation_messages(&ctx);
}

#[test]
fn batched_splats_add_up_to_the_unbatched_splats() {
    let scene = scene::load_default().unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let ctx = context();
    let render = |batch| {
        Renderer::new(&ctx, &scene, &small_frame(batch, Gather::Splat))
            .unwrap()
            .render(&camera)
            .unwrap()
            .image
            .rgb("indirect")
            .unwrap()
    };
    let (whole, batched) = (render(None), render(Some(1000)));
    let total: f64 = whole.iter().map(|p| p[1] as f64).sum();
    assert!(total > 0.0, "the splats light the scene");
    // Additive blending adds the splats in another order: float rounding only.
    let worst = whole
        .iter()
        .zip(&batched)
        .map(|(a, b)| (a[1] - b[1]).abs() as f64)
        .fold(0.0, f64::max);
    let mean = total / whole.len() as f64;
    assert!(
        worst < 1e-4 * mean,
        "worst pixel differs by {worst} (mean {mean})"
    );
    assert_no_validation_messages(&ctx);
}

#[test]
fn full_gi_is_finite_on_glass_metal_and_thin_geometry() {
    // A solid glass cube, a thin glass pane, a rough metal cube, a zero-thickness diffuse card standing on
    // its edge and a grey floor, under a point light and a sun; the camera looks at all of them.
    let dir = tempfile::tempdir().unwrap();
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]))
        .material(Material::solid_glass([0.9; 3]))
        .material(Material::thin_glass([0.8, 0.9, 1.0]))
        .material(Material::rough_metal([0.9, 0.6, 0.3]))
        .mesh(plane(6.0), Some(0))
        .mesh(cube(), Some(1))
        .mesh(plane(1.0), Some(2))
        .mesh(cube(), Some(3))
        .mesh(plane(0.8), Some(0))
        .node(Node::new().mesh(0))
        .node(Node::new().mesh(1).translation([0.0, 0.5, 0.0]))
        .node(Node::new().mesh(2).translation([1.5, 0.8, 0.0]).rotation([
            0.5,
            0.0,
            0.0,
            0.866_025_4,
        ]))
        .node(Node::new().mesh(3).translation([-1.5, 0.5, 0.0]))
        .node(Node::new().mesh(4).translation([0.0, 0.4, -1.5]).rotation([
            std::f32::consts::FRAC_1_SQRT_2,
            0.0,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
        ]))
        .node(
            Node::new()
                .light(Light::point(20.0))
                .translation([0.0, 3.0, 0.0]),
        )
        .node(
            Node::new()
                .light(Light::directional(1.0))
                .rotation([-0.5, 0.0, 0.0, 0.866_025_4]),
        );
    let scene = scene::load(&builder.write(dir.path(), "materials")).unwrap();
    let camera = camera_looking(&scene, Vec3::new(0.0, 2.5, 5.0), Vec3::new(0.0, 0.4, 0.0));
    for tracer in [Tracer::Fan, Tracer::Yao2010, Tracer::Exact] {
        let mut settings = FrameSettings {
            width: 48,
            height: 32,
            shadow_resolution: 64,
            ..FrameSettings::default()
        };
        let gi = settings.gi.as_mut().unwrap();
        gi.photons.photons = 8192;
        gi.photons.max_bounces = 16;
        gi.photons.tracing = TracerSettings::with(tracer);
        gi.impostor_resolution = 64;
        let ctx = context();
        let image = Renderer::new(&ctx, &scene, &settings)
            .unwrap()
            .render(&camera)
            .unwrap()
            .image;
        assert_finite(&image);
        let indirect = image.rgb("indirect").unwrap();
        assert!(
            indirect.iter().all(|p| p.iter().all(|&v| v >= 0.0)),
            "{}: negative indirect light",
            tracer.name()
        );
        assert!(indirect.iter().any(|p| p[1] > 0.0));
        assert_no_validation_messages(&ctx);
    }
}

/// Image size of the gatherers' agreement tests.
const AGREEMENT_SIZE: (u32, u32) = (48, 32);

/// Frames gathered by `gather` near the limit the agreement tests ask for: 2^18 exact photons, splat kernels of
/// 0.1 m.
fn near_the_limit(gather: Gather) -> FrameSettings {
    let mut settings = FrameSettings {
        width: AGREEMENT_SIZE.0,
        height: AGREEMENT_SIZE.1,
        shadow_resolution: 128,
        ..FrameSettings::default()
    };
    let gi = settings.gi.as_mut().unwrap();
    gi.gather = gather;
    gi.photons.photons = 1 << 18;
    gi.photons.tracing = TracerSettings::with(Tracer::Exact);
    gi.splat_radius = Some(0.1);
    settings
}

/// On an open scene (a floor and a wall) the density LGV and the splatting baseline, with many photons,
/// converge to the path tracer's indirect light. (The propagated LGV does not: it is 2.6x too bright there, its
/// L1 lobes lighting the surfaces they leave; docs/GI.md.)
#[test]
fn density_lgv_and_splat_converge_to_the_path_tracer_on_an_open_scene() {
    // A 4 m grey floor and a 4 x 2 m white wall behind it, lit by a point light in front of the wall: the
    // floor's indirect light (from the wall) varies slowly.
    let dir = tempfile::tempdir().unwrap();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]))
        .material(Material::diffuse([0.9; 3]))
        .mesh(plane(4.0), Some(0))
        .mesh(plane(4.0), Some(1))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .mesh(1)
                .translation([0.0, 1.0, -2.0])
                .rotation([h, 0.0, 0.0, h])
                .scale([1.0, 1.0, 0.5]),
        )
        .node(
            Node::new()
                .light(Light::point(10.0))
                .translation([0.0, 1.0, -1.5]),
        );
    let scene = scene::load(&builder.write(dir.path(), "smooth")).unwrap();
    let camera = camera_looking(&scene, Vec3::new(0.0, 2.0, 3.0), Vec3::new(0.0, 0.0, -0.5));
    let (w, h) = AGREEMENT_SIZE;
    let ctx = context();
    let settings = PathTraceSettings {
        spp: 1024,
        max_depth: 12,
        seed: 1,
    };
    let reference = path_trace(&scene, &camera, (w, h), settings)
        .rgb("indirect")
        .unwrap();
    // Measured: splat / PT 0.975 (relMSE 0.021), LGV / PT 1.001 (0.013).
    for (gather, max_ratio_error, max_rel_mse) in
        [(Gather::Splat, 0.06, 0.04), (Gather::Lgv, 0.05, 0.03)]
    {
        let image = Renderer::new(&ctx, &scene, &near_the_limit(gather))
            .unwrap()
            .render(&camera)
            .unwrap()
            .image;
        assert_no_validation_messages(&ctx);
        let m = photongi::metrics::compare(&image.rgb("indirect").unwrap(), &reference).unwrap();
        eprintln!("{gather:?} vs path tracer, indirect: {m:?}");
        assert!(m.mean_luminance_reference > 0.0);
        assert!(
            (m.luminance_ratio - 1.0).abs() < max_ratio_error,
            "mean indirect luminance, {gather:?} / path tracer: {}",
            m.luminance_ratio
        );
        assert!(m.rel_mse < max_rel_mse, "{gather:?}: relMSE {}", m.rel_mse);
    }
}

/// A closed 2 m box of `material`, seen from inside, lit by a point light off its centre.
fn closed_box(material: Material) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let builder = GltfBuilder::new()
        .material(material)
        .mesh(cube(), Some(0))
        .node(Node::new().mesh(0).scale([2.0; 3]))
        .node(
            Node::new()
                .light(Light::point(5.0))
                .translation([0.3, 0.2, -0.3]),
        );
    scene::load(&builder.write(dir.path(), "closed-box")).unwrap()
}

#[test]
fn lgv_and_splat_agree_with_the_path_tracer_in_a_closed_box() {
    // Inside a closed 2 m grey box lit by a point light off its centre, indirect light comes from every wall
    // and varies slowly: the smooth scene on which all three gatherers agree with many photons (2^18), a small
    // splat kernel (5% of the box's side) and a propagated LGV whose light reaches every cell (the 6-neighbour
    // steps move light one cell along one axis: 64 steps of a 34-cell grid reach nearly all of it from a wall).
    // On the open floor and wall of `density_lgv_and_splat_converge_to_the_path_tracer_on_an_open_scene` the
    // propagated one does not: there its L1 lobes light the surfaces they leave (docs/GI.md).
    let scene = closed_box(Material::diffuse([0.5; 3]));
    let camera = camera_looking(&scene, Vec3::new(0.0, 0.0, 0.95), Vec3::new(0.0, 0.0, -1.0));
    let (w, h) = AGREEMENT_SIZE;
    let ctx = context();
    let render = |gather: Gather| {
        let mut settings = near_the_limit(gather);
        if gather == Gather::Lpv {
            settings.gi.as_mut().unwrap().lgv = LgvSettings {
                resolution: Some(32),
                iterations: Some(64),
                occlusion: true,
            };
        }
        Renderer::new(&ctx, &scene, &settings)
            .unwrap()
            .render(&camera)
            .unwrap()
            .image
            .rgb("indirect")
            .unwrap()
    };
    let [lgv, lpv, splat] = [Gather::Lgv, Gather::Lpv, Gather::Splat].map(render);
    assert_no_validation_messages(&ctx);
    let settings = PathTraceSettings {
        spp: 512,
        max_depth: 12,
        seed: 1,
    };
    let reference = path_trace(&scene, &camera, (w, h), settings)
        .rgb("indirect")
        .unwrap();
    // Measured: splat / PT 0.978 (relMSE 0.010), density LGV / PT 0.998 (0.0035), propagated LGV / PT 0.988 (0.029), propagated / splat 1.010
    // (0.030); its share of it is the L1 propagation's blur (its energy depends on the steps: 0.87 with 34, 1.05
    // with 100).
    for (name, image, against, max_rel_mse) in [
        ("splat / path tracer", &splat, &reference, 0.02),
        ("lgv / path tracer", &lgv, &reference, 0.01),
        ("lpv / path tracer", &lpv, &reference, 0.05),
        ("lpv / splat", &lpv, &splat, 0.05),
    ] {
        let m = photongi::metrics::compare(image, against).unwrap();
        eprintln!("closed box, indirect, {name}: {m:?}");
        assert!(m.mean_luminance_reference > 0.0);
        assert!(
            (m.luminance_ratio - 1.0).abs() < 0.05,
            "{name}: mean indirect luminance ratio {}",
            m.luminance_ratio
        );
        assert!(m.rel_mse < max_rel_mse, "{name}: relMSE {}", m.rel_mse);
    }
}

/// The gatherers reflect what they gather through the surface's diffuse albedo and its rough specular lobe's
/// directional albedo. With KHR_materials_specular's factor 0 a dielectric has no specular lobe at all, at
/// grazing angles too (its Fresnel term, F90 included, is scaled by the factor): inside a closed box of such
/// walls (roughness 0.5, where the lobe's grazing share is large) seen edge-on, the density LGV's indirect light
/// against the path tracer's. Measured 0.994 (relMSE 0.0050); 1.105 (0.032) when the lobe's F90 ignored the
/// factor.
#[test]
fn a_surface_without_a_specular_lobe_reflects_gathered_light_as_lambert() {
    let scene = closed_box(Material::diffuse([0.5; 3]).roughness(0.5).specular(0.0));
    // Near a corner, looking along the walls: most of the image is seen at grazing angles.
    let camera = camera_looking(&scene, Vec3::new(0.9, 0.9, 0.9), Vec3::new(0.6, 0.6, -1.0));
    let (image, reference) =
        rendered_and_path_traced(&scene, &camera, &near_the_limit(Gather::Lgv), 256);
    let m = photongi::metrics::compare(
        &image.rgb("indirect").unwrap(),
        &reference.rgb("indirect").unwrap(),
    )
    .unwrap();
    eprintln!("closed box without specular lobes, indirect, lgv / path tracer: {m:?}");
    assert!(
        (m.luminance_ratio - 1.0).abs() < 0.05,
        "mean indirect luminance ratio {}",
        m.luminance_ratio
    );
    assert!(m.rel_mse < 0.02, "relMSE {}", m.rel_mse);
}

/// `scene` rendered with `settings` on a validated device (no message, finite), and the path tracer's image of
/// it at the same size with `spp` samples (depth 12, as `photongi reference`).
fn rendered_and_path_traced(
    scene: &Scene,
    camera: &scene::Camera,
    settings: &FrameSettings,
    spp: u32,
) -> (photongi::output::Image, photongi::output::Image) {
    let ctx = context();
    let image = Renderer::new(&ctx, scene, settings)
        .unwrap()
        .render(camera)
        .unwrap()
        .image;
    assert_no_validation_messages(&ctx);
    assert_finite(&image);
    let trace = PathTraceSettings {
        spp,
        max_depth: 12,
        seed: 1,
    };
    let reference = path_trace(scene, camera, (settings.width, settings.height), trace);
    (image, reference)
}

/// An interior lit through an opening (tests/data/scenes/WindowRoom: a sun through a window, nothing else):
/// the density LGV's indirect light against the path tracer's, within 10% in mean luminance.
#[test]
fn the_density_lgv_lights_a_room_through_its_window_as_the_path_tracer_does() {
    let scene = scene::load(&shared("scenes/WindowRoom/WindowRoom.gltf")).unwrap();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let settings = FrameSettings {
        width: 64,
        height: 64,
        shadow_resolution: 256,
        ..FrameSettings::default()
    };
    let (image, reference) = rendered_and_path_traced(&scene, &camera, &settings, 256);
    // Measured (session 14): indirect ratio 0.981, relMSE 0.0059; full image 0.995, 0.011 (most of it the path
    // tracer's noise).
    for (layer, max_ratio_error, max_rel_mse) in [("indirect", 0.1, 0.02), ("", 0.05, 0.03)] {
        let m =
            photongi::metrics::compare(&image.rgb(layer).unwrap(), &reference.rgb(layer).unwrap())
                .unwrap();
        eprintln!("window room, layer '{layer}', lgv / path tracer: {m:?}");
        assert!(m.mean_luminance_reference > 0.0);
        assert!(
            (m.luminance_ratio - 1.0).abs() < max_ratio_error,
            "layer '{layer}': mean luminance ratio {}",
            m.luminance_ratio
        );
        assert!(
            m.rel_mse < max_rel_mse,
            "layer '{layer}': relMSE {}",
            m.rel_mse
        );
    }
}

/// A game level of rooms and courtyards lit by a sun (tests/data/scenes/zdm2-Sauerbraten-Godot, from above):
/// the default render's indirect light (fan photons, the density LGV) against the path tracer's, within the
/// issue's 15%. Measured 0.850 here (0.861 while impostor texels drawn after a face's first run of chunks named
/// the wrong triangle: the fan rejected those hits and the BVH traced the segment; named right, the fan keeps
/// them, and its false hits on this level rise from 0.42% to 0.71% of segments): the automatic cells follow the
/// surface the light lands on (50% of the level's; 15 cells instead of 10), 0.806 with cells sized by the whole
/// surface, 0.738 before the fan's escapes and the sun map's edge lookups went to the BVH (docs/TRACERS.md). At 128x128 the same rule gives 0.856, and
/// fixed grids of 14-32 cells 0.843-0.874 (the plateau; exact photons about 0.90, docs/GI.md). The level has no
/// materials, so it is glTF's default white metal of roughness 1, whose lobe the receivers read from our BRDF's
/// table (src/brdf_albedo.rs: albedo 1 - ln 2 = 0.307 face-on) with the light's mean arrival direction. The bound
/// is the goal, met with no room to spare; it fails on a real loss: cells sized by the whole surface (0.81), the
/// fan's lost escapes (0.74), the fan alone (0.45).
#[test]
fn the_default_render_lights_a_sunlit_level_as_the_path_tracer_does() {
    let scene = sunlit_level();
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds).unwrap();
    let settings = photongi::scene::analysis::Quality::Interactive.settings(64, 64);
    let (image, reference) = rendered_and_path_traced(&scene, &camera, &settings, 128);
    let m = photongi::metrics::compare(
        &image.rgb("indirect").unwrap(),
        &reference.rgb("indirect").unwrap(),
    )
    .unwrap();
    eprintln!("zdm2, indirect, default render / path tracer: {m:?}");
    assert!(m.mean_luminance_reference > 0.0);
    assert!(
        (0.85..1.15).contains(&m.luminance_ratio),
        "indirect mean luminance ratio {}",
        m.luminance_ratio
    );
}

/// Two sides of a wall in one cell do not share light: two parallel 2 m panels 0.5 m apart with a point light
/// between them light each other's inner faces; their outer faces see nothing lit (the path tracer's indirect
/// light there is 0). The camera looks at the outer face of one panel. The density LGV keeps the light on the
/// inner side (its orientation bins part the faces); the propagated one lets it through (its cells hold both).
#[test]
fn light_between_two_panels_does_not_leak_to_their_outer_faces() {
    let dir = tempfile::tempdir().unwrap();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    // Panels facing +z and -z at z = -0.25 and +0.25 (planes in XY, rotated from XZ).
    let panel = |z: f32| {
        Node::new()
            .mesh(0)
            .translation([0.0, 0.0, z])
            .rotation([h, 0.0, 0.0, h])
            .scale([0.5, 1.0, 0.5])
    };
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.8; 3]).double_sided())
        .mesh(plane(4.0), Some(0))
        .node(panel(-0.25))
        .node(panel(0.25))
        .node(
            Node::new()
                .light(Light::point(5.0))
                .translation([0.0, 0.0, 0.0]),
        );
    let scene = scene::load(&builder.write(dir.path(), "panels")).unwrap();
    let camera = camera_looking(&scene, Vec3::new(0.3, 0.2, 2.5), Vec3::new(0.0, 0.0, 0.25));
    let ctx = context();
    let indirect = |gather: Gather| {
        let mut settings = FrameSettings {
            width: 32,
            height: 32,
            shadow_resolution: 128,
            ..FrameSettings::default()
        };
        settings.gi.as_mut().unwrap().gather = gather;
        let image = Renderer::new(&ctx, &scene, &settings)
            .unwrap()
            .render(&camera)
            .unwrap()
            .image;
        assert_no_validation_messages(&ctx);
        let indirect = image.rgb("indirect").unwrap();
        let direct = image.rgb("direct").unwrap();
        let mean = |v: &[[f32; 3]]| v.iter().map(|p| p[1] as f64).sum::<f64>() / v.len() as f64;
        (mean(&indirect), mean(&direct))
    };
    let (lgv, direct) = indirect(Gather::Lgv);
    let (lpv, _) = indirect(Gather::Lpv);
    eprintln!("outer face: indirect lgv {lgv:.3e}, lpv {lpv:.3e}, direct {direct:.3e}");
    // The outer face gets no direct light either: the camera sees only the dark side.
    assert!(direct < 1e-6, "direct light on the outer face: {direct}");
    // Measured: lgv exactly 0 (the inner faces are 4 cells away: no bin of the receiver's orientation near it
    // holds light), lpv 1.63.
    assert_eq!(
        lgv, 0.0,
        "the density LGV's indirect light on the outer face"
    );
    assert!(
        lpv > 0.0,
        "the propagated LGV leaks (it is the documented failure case)"
    );
}
