//! Hit accuracy of a photon tracer: its segments re-traced exactly (BVH) on the same rays, each hit
//! classified as accurate (within a tolerance of the exact hit, or both miss), a false hit (a hit where the
//! exact one is elsewhere or absent) or a miss (no hit where there is one).

use crate::passes::photons::PhotonReadback;
use crate::passes::raycast::{Query, Ray, RayCast};
use crate::scene::bvh::MISS;
use crate::scene::gpu::SceneGpu;
use crate::vk::Context;
use anyhow::Result;
use glam::Vec3;
use serde::Serialize;
use std::sync::Arc;

/// Default tolerance of [`hit_accuracy`], as a share of the scene's bounding radius.
pub const DEFAULT_TOLERANCE: f32 = 0.01;

/// One traced ray: origin, unit direction and the tracer's hit point (None: it left the scene).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub origin: Vec3,
    pub dir: Vec3,
    pub hit: Option<Vec3>,
}

/// Every segment the photons traced: one per record, and one per escaped photon.
pub fn segments(photons: &PhotonReadback) -> Vec<Segment> {
    photons
        .paths()
        .flatten()
        .map(|r| Segment {
            origin: r.origin(),
            dir: Vec3::from(r.direction),
            hit: Some(Vec3::from(r.position)),
        })
        .chain(photons.escapes.iter().map(|&(origin, dir)| Segment {
            origin,
            dir,
            hit: None,
        }))
        .collect()
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HitAccuracy {
    pub segments: u64,
    /// Share of segments whose hit is within `tolerance` of the exact hit (or that both miss).
    pub hit_accuracy: f64,
    /// Share of segments with a hit where the exact hit is farther than `tolerance` away or absent.
    pub false_hits: f64,
    /// Share of segments without a hit where the exact ray hits.
    pub misses: f64,
    /// World units.
    pub tolerance: f32,
}

/// Classifies `segments` against exact closest hits of the same rays; `tolerance` in world units.
pub fn hit_accuracy(
    ctx: &Arc<Context>,
    gpu: &SceneGpu,
    segments: &[Segment],
    tolerance: f32,
) -> Result<HitAccuracy> {
    let rays: Vec<Ray> = segments
        .iter()
        .map(|s| Ray::new(s.origin, s.dir, f32::INFINITY))
        .collect();
    let exact = RayCast::new(ctx)?.trace(gpu, &rays, Query::Closest)?.hits;
    let (mut accurate, mut false_hits, mut misses) = (0u64, 0u64, 0u64);
    for (segment, hit) in segments.iter().zip(&exact) {
        let exact_point = (hit.triangle != MISS).then(|| segment.origin + segment.dir * hit.t);
        match (segment.hit, exact_point) {
            (None, None) => accurate += 1,
            (None, Some(_)) => misses += 1,
            (Some(_), None) => false_hits += 1,
            (Some(p), Some(q)) if p.distance(q) <= tolerance => accurate += 1,
            (Some(_), Some(_)) => false_hits += 1,
        }
    }
    let n = segments.len().max(1) as f64;
    Ok(HitAccuracy {
        segments: segments.len() as u64,
        hit_accuracy: accurate as f64 / n,
        false_hits: false_hits as f64 / n,
        misses: misses as f64 / n,
        tolerance,
    })
}
