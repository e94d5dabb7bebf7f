//! Hit accuracy of the impostor tracers on the Cornell boxes: photon segments traced by `fan`, `yao2010` and
//! `pyramid`, then re-traced exactly (BVH) on the same rays. Probes as `photongi photons` places them (lights, then up to 8
//! scene probes for 99% coverage, `scene::probes::scene_probes`), 128^2 texels per cube face.
//!
//! With the BVH fallback (the default here), measured on these photons: fan 0.9940 / yao2010 0.9900 on
//! CornellBox-Point and 0.9954 / 0.9909 on CornellBox-Bevy (the impostors alone got 0.986 / 0.988 and 0.981 /
//! 0.983 in tools/tracer-table.sh, docs/TRACERS.md); pyramid 0.9968 on both at 15.0 and 20.1 fetches per
//! segment (65536 photons), the fan's 42.4 and 69.4. The fan and the pyramid are held to the 0.99 and to
//! at least the baseline's accuracy, the baseline to 0.98; the pyramid to half the fan's fetches and, on the
//! point-light box, to the 20. The rest are hits at sub-texel features (box edges
//! seen edge-on from every probe) and a few surfaces hidden from the probe the search runs in; none is a NaN or a
//! hit off the scene's triangles, since every accepted hit lies on the triangle a texel names.

mod common;
use common::gpu::{assert_no_validation_messages, context, shared, sunlit_level};
use photongi::passes::impostors::Impostors;
use photongi::passes::photons::{trace_photons, PhotonSettings, Tracer, TracerSettings};
use photongi::scene::gpu::SceneGpu;
use photongi::scene::probes::scene_probes;
use photongi::scene::{self, Scene};
use photongi::tracing::accuracy::{hit_accuracy, segments, HitAccuracy, DEFAULT_TOLERANCE};
use photongi::vk::Context;
use std::sync::Arc;

/// Hit accuracy at least, per tracer.
fn threshold(tracer: Tracer) -> f64 {
    match tracer {
        Tracer::Fan | Tracer::Pyramid => 0.99,
        _ => 0.98,
    }
}

/// The photons of `tracer` in `scene` (placed probes, the default BVH fallback), their hit accuracy and texel
/// fetches per impostor segment.
fn traced(ctx: &Arc<Context>, scene: &Scene, tracer: Tracer) -> (HitAccuracy, f64) {
    let gpu = SceneGpu::upload(ctx, scene).unwrap();
    let placement = scene_probes(ctx, &gpu, scene, &[], &[], 8, 0.99).unwrap();
    let impostors = Impostors::new(ctx, &gpu, &placement.probes, 128)
        .and_then(Impostors::with_pyramid)
        .unwrap();
    let settings = PhotonSettings {
        photons: 10_000,
        max_bounces: 4,
        seed: 3,
        tracing: TracerSettings::with(tracer),
        batch: None,
    };
    let photons = trace_photons(ctx, &gpu, scene, &impostors, &settings)
        .unwrap()
        .photons;
    let tolerance = DEFAULT_TOLERANCE * scene.bounds.radius();
    let accuracy = hit_accuracy(ctx, &gpu, &segments(&photons), tolerance).unwrap();
    let per_segment = photons.fetches_per_impostor_segment();
    eprintln!(
        "{}: {}: {accuracy:?}, {per_segment:.1} fetches per segment",
        scene.source,
        tracer.name()
    );
    (accuracy, per_segment)
}

/// Checks the three impostor tracers in `scene`, the pyramid to at most `pyramid_fetches` per segment.
fn check(scene: &Scene, pyramid_fetches: f64) {
    let ctx = context();
    let (mut fetches, mut accuracies) = (Vec::new(), Vec::new());
    let tracers = [Tracer::Fan, Tracer::Yao2010, Tracer::Pyramid];
    for tracer in tracers {
        let (accuracy, per_segment) = traced(&ctx, scene, tracer);
        assert!(
            accuracy.hit_accuracy >= threshold(tracer),
            "{}: {} hit accuracy {:.4} below {}",
            scene.source,
            tracer.name(),
            accuracy.hit_accuracy,
            threshold(tracer)
        );
        fetches.push(per_segment);
        accuracies.push(accuracy.hit_accuracy);
    }
    let [fan, yao, pyramid] = [0, 1, 2];
    for tracer in [fan, pyramid] {
        assert!(
            accuracies[tracer] >= accuracies[yao],
            "{} is at least as accurate as the baseline: {accuracies:?} ({tracers:?})",
            tracers[tracer].name()
        );
    }
    assert!(
        fetches[fan] < fetches[yao],
        "the fan fetches fewer texels per segment than the baseline: {fetches:?}"
    );
    assert!(
        fetches[pyramid] <= 0.5 * fetches[fan] && fetches[pyramid] <= pyramid_fetches,
        "the pyramid fetches at most half the fan's texels per segment and at most {pyramid_fetches}: \
         {fetches:?}"
    );
    assert_no_validation_messages(&ctx);
}

#[test]
fn impostor_tracers_hit_what_exact_rays_hit_in_the_point_light_cornell_box() {
    check(&scene::load_default().unwrap(), 20.0);
}

#[test]
fn impostor_tracers_hit_what_exact_rays_hit_in_the_bevy_cornell_box() {
    // Measured 20.0 here, 20.1 on 65536 photons (the 20 not quite reached): held a fetch above.
    check(
        &scene::load(&shared("scenes/CornellBox-Bevy/CornellBox.glb")).unwrap(),
        21.0,
    );
}

/// A game level lit by a sun (tests/data/scenes/zdm2-Sauerbraten-Godot): its 58k triangles are mostly smaller than
/// a texel of the sun's map and of the 8 probes' cubes. With the fallback the fan misses no hit (an escape is
/// the one answer no triangle confirms, so the BVH decides it: before, 7% of the first bounces' hits were lost)
/// and a crossing beside a light map's texel is taken only where its 2x2 texels hold one surface (before, 2.4% of
/// the sun's photons landed 2-16 m from where they should). Measured 0.9958 hit accuracy on 65536 photons
/// (`photongi photons`, docs/TRACERS.md); before both rules 0.9854. The pyramid, with the same fallbacks, 0.9959.
#[test]
fn the_fan_and_the_pyramid_lose_no_hit_and_misplace_few_in_a_sunlit_level() {
    let scene = sunlit_level();
    let ctx = context();
    for tracer in [Tracer::Fan, Tracer::Pyramid] {
        let (accuracy, _) = traced(&ctx, &scene, tracer);
        assert_eq!(accuracy.misses, 0.0, "{}: {accuracy:?}", tracer.name());
        assert!(
            accuracy.hit_accuracy >= 0.99,
            "{}: {accuracy:?}",
            tracer.name()
        );
    }
    assert_no_validation_messages(&ctx);
}

/// Cut-outs are holes for every tracer, as for the BVH: AlphaTest (tests/data/scenes/AlphaTest) with its BLEND
/// materials made MASK at 0.5 (a MASK surface's answer is the same for the photon and its exact re-trace; BLEND's
/// coin depends on the ray's bits). The tracers accept a triangle as geometry, and a hit where the surface is not
/// there goes to the BVH (tracers.glsl, and a light's first lookup, photons.comp); the re-trace honours alpha as
/// the photons do. Measured here: exact 1.0000, fan 0.9975, pyramid 0.9990; before (`photongi photons
/// --compare-exact` of the same scene), a ray through a hole stopped on the cut-out wherever its triangle was a
/// candidate, and the re-trace took every cut-out as opaque: exact 0.9845, fan 0.9843, pyramid 0.9867.
#[test]
fn photons_pass_through_the_holes_of_cut_outs_with_every_tracer() {
    let mut scene = scene::load(&shared("scenes/AlphaTest/AlphaTest.gltf")).unwrap();
    let mut blended = 0;
    for m in &mut scene.materials {
        if m.alpha_mode == scene::AlphaMode::Blend {
            m.alpha_mode = scene::AlphaMode::Mask { cutoff: 0.5 };
            blended += 1;
        }
    }
    assert!(blended > 0, "AlphaTest has BLEND materials");
    let ctx = context();
    for (tracer, at_least) in [
        (Tracer::Exact, 0.9999),
        (Tracer::Fan, 0.995),
        (Tracer::Pyramid, 0.995),
    ] {
        let (accuracy, _) = traced(&ctx, &scene, tracer);
        assert!(
            accuracy.hit_accuracy >= at_least,
            "{}: {accuracy:?}",
            tracer.name()
        );
    }
    assert_no_validation_messages(&ctx);
}
