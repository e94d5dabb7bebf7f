mod common;
use common::gpu::{assert_no_validation_messages, context, shared};
use photongi::passes::impostors::Impostors;
use photongi::passes::photons::{trace_photons, PhotonSettings, Tracer, TracerSettings};
use photongi::scene::gpu::SceneGpu;
use photongi::scene::probes::place_probes;
use photongi::tracing::accuracy::{hit_accuracy, segments};

#[test]
fn explore() {
    let path = std::env::var("SCENE").unwrap_or_default();
    let scene = if path.is_empty() {
        photongi::scene::load_default().unwrap()
    } else {
        photongi::scene::load(&shared(&path)).unwrap()
    };
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let nprobes: usize = std::env::var("PROBES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4);
    let res: u32 = std::env::var("RES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(128);
    let fixed: Vec<_> = scene
        .lights
        .iter()
        .filter(|l| !matches!(l.kind, photongi::scene::LightKind::Directional))
        .map(|l| l.position)
        .collect();
    let placement = place_probes(&ctx, &gpu, &scene, &fixed, nprobes + fixed.len(), 0.99).unwrap();
    let probes = &placement.probes[fixed.len()..];
    eprintln!("probes {probes:?} coverage {:?}", placement.coverage);
    let impostors = Impostors::new(&ctx, &gpu, probes, res).unwrap();
    for tracer in Tracer::ALL {
        let settings = PhotonSettings {
            photons: 20000,
            max_bounces: 4,
            seed: 1,
            tracing: TracerSettings::with(tracer),
        };
        let run = trace_photons(&ctx, &gpu, &scene, &impostors, &settings).unwrap();
        let segs = segments(&run.photons);
        let acc = hit_accuracy(&ctx, &gpu, &segs, 0.01 * scene.bounds.radius()).unwrap();
        eprintln!(
            "{:?}: {:?} segments {} fetches/seg {:.1} timings {:?} flux {:?}",
            tracer,
            acc,
            run.photons.segments,
            run.photons.fetches as f64 / run.photons.segments as f64,
            run.timings
                .iter()
                .map(|t| (t.pass.clone(), t.ms))
                .collect::<Vec<_>>(),
            run.photons.emitted_flux_total
        );
    }
    assert_no_validation_messages(&ctx);
}

#[test]
fn explore_misses() {
    use photongi::passes::raycast::{Query, Ray, RayCast, TracerCast};
    let scene = photongi::scene::load_default().unwrap();
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let fixed = vec![scene.lights[0].position];
    let placement = place_probes(&ctx, &gpu, &scene, &fixed, 4, 0.99).unwrap();
    let impostors = Impostors::new(&ctx, &gpu, &placement.probes[1..], 128).unwrap();
    let tr = if std::env::var("YAO").is_ok() {
        Tracer::Yao2010
    } else {
        Tracer::Fan
    };
    let settings = PhotonSettings {
        photons: 5000,
        max_bounces: 4,
        seed: 1,
        tracing: TracerSettings::with(Tracer::Exact),
    };
    let run = trace_photons(&ctx, &gpu, &scene, &impostors, &settings).unwrap();
    let segs = segments(&run.photons);
    let rays: Vec<Ray> = segs
        .iter()
        .map(|s| Ray::new(s.origin, s.dir, f32::INFINITY))
        .collect();
    let raycast = RayCast::new(&ctx).unwrap();
    let exact = raycast.trace(&gpu, &rays, Query::Closest).unwrap().hits;
    let again = TracerCast::new(&ctx, &TracerSettings::with(tr))
        .unwrap()
        .trace(&gpu, &impostors, &rays)
        .unwrap();
    let tol = 0.017;
    let mut bad = vec![];
    for i in 0..segs.len() {
        let e = exact[i];
        let ep = (e.triangle != u32::MAX).then(|| segs[i].origin + segs[i].dir * e.t);
        let gp = (again.hits[i].triangle != u32::MAX)
            .then(|| segs[i].origin + segs[i].dir * again.hits[i].t);
        match (gp, ep) {
            (None, Some(q)) => bad.push((i, "miss", q, f32::NAN)),
            (Some(p), Some(q)) if p.distance(q) > tol => bad.push((i, "false", q, p.distance(q))),
            (Some(p), None) => bad.push((i, "false-nohit", p, f32::NAN)),
            _ => {}
        }
    }
    // visibility of exact points from probes
    let probes = &placement.probes;
    let mut vis_rays = vec![];
    for (_, _, q, _) in &bad {
        for c in probes {
            vis_rays.push(Ray::new(*c, *q - *c, 1.0 - 1e-4));
        }
    }
    let occl = raycast.trace(&gpu, &vis_rays, Query::Any).unwrap().hits;
    let mut seen_count = 0;
    for (b, (i, kind, q, d)) in bad.iter().enumerate() {
        let seen: Vec<bool> = (0..probes.len())
            .map(|k| occl[b * probes.len() + k].triangle == u32::MAX)
            .collect();
        let any = seen.iter().any(|&s| s);
        seen_count += any as usize;
        if b < 40 {
            eprintln!("{kind} code {} seg {i} o", again.fetches[*i]);
            eprintln!(
                "   o {:?} d {:?} exact {q:?} dist {d} seen {seen:?} tri exact {} got {}",
                segs[*i].origin, segs[*i].dir, exact[*i].triangle, again.hits[*i].triangle
            );
        }
    }
    eprintln!(
        "{} segments, {} bad, {} of them seen by some probe",
        segs.len(),
        bad.len(),
        seen_count
    );
}

#[test]
fn explore_timing() {
    use photongi::passes::raycast::{Ray, TracerCast};
    let scene = photongi::scene::load_default().unwrap();
    let ctx = context();
    let gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let fixed = vec![scene.lights[0].position];
    let placement = place_probes(&ctx, &gpu, &scene, &fixed, 4, 0.99).unwrap();
    let impostors = Impostors::new(&ctx, &gpu, &placement.probes[1..], 128).unwrap();
    let settings = PhotonSettings {
        photons: 5000,
        max_bounces: 4,
        seed: 1,
        tracing: TracerSettings::with(Tracer::Exact),
    };
    let run = trace_photons(&ctx, &gpu, &scene, &impostors, &settings).unwrap();
    let segs = segments(&run.photons);
    let rays: Vec<Ray> = segs
        .iter()
        .map(|s| Ray::new(s.origin, s.dir, f32::INFINITY))
        .collect();
    let variants = [
        ("yao", TracerSettings::with(Tracer::Yao2010)),
        ("fan", TracerSettings::with(Tracer::Fan)),
        (
            "fan L1",
            TracerSettings {
                fan_levels: 1,
                ..TracerSettings::with(Tracer::Fan)
            },
        ),
        (
            "fan M2 L1",
            TracerSettings {
                fan_levels: 1,
                fan_intervals: 2,
                ..TracerSettings::with(Tracer::Fan)
            },
        ),
        (
            "fan M4 L2 sec2",
            TracerSettings {
                fan_levels: 2,
                fan_intervals: 4,
                secant_steps: 2,
                search_steps: 2,
                ..TracerSettings::with(Tracer::Fan)
            },
        ),
    ];
    for (name, v) in variants {
        let cast = TracerCast::new(&ctx, &v).unwrap();
        for _ in 0..2 {
            let t = cast.trace(&gpu, &impostors, &rays).unwrap();
            let f: u64 = t.fetches.iter().map(|&f| f as u64).sum();
            eprintln!(
                "{name}: {:.1} ms, fetches/ray {:.1}",
                t.timing.ms.unwrap(),
                f as f64 / rays.len() as f64
            );
        }
    }
}
