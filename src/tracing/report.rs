//! What `photongi photons` measures per tracer: GPU time of the impostors and of photon tracing, segments traced,
//! impostor texel fetches per segment, and (against exact rays) the hit accuracy; and a picture of the photon
//! hits the camera sees.

use super::accuracy::{hit_accuracy, segments, HitAccuracy};
use crate::passes::impostors::Impostors;
use crate::passes::photons::{trace_photons, PhotonReadback, PhotonSettings};
use crate::passes::raycast::{Query, Ray, RayCast};
use crate::scene::bvh::MISS;
use crate::scene::gpu::SceneGpu;
use crate::scene::{Camera, Scene};
use crate::vk::Context;
use anyhow::Result;
use serde::Serialize;
use std::sync::Arc;

#[derive(Clone, Debug, Serialize)]
pub struct TracerReport {
    pub tracer: &'static str,
    pub impostors_ms: Option<f64>,
    pub trace_ms: Option<f64>,
    pub segments: u64,
    /// Share of the segments the BVH fallback traced.
    pub fallback_share: f64,
    /// Impostor texels fetched per segment the impostors traced (distances and surfaces); 0 for `exact`.
    pub fetches_per_segment: f64,
    /// With --compare-exact.
    pub accuracy: Option<HitAccuracy>,
}

/// Traces photons with `settings` and reports on them. lavapipe compiles a pipeline's code at its first dispatch,
/// so the photons are traced twice and the second run is the one timed (and returned).
pub fn measure(
    ctx: &Arc<Context>,
    gpu: &SceneGpu,
    scene: &Scene,
    impostors: &Impostors,
    settings: &PhotonSettings,
    compare_tolerance: Option<f32>,
) -> Result<(TracerReport, PhotonReadback)> {
    trace_photons(ctx, gpu, scene, impostors, settings)?;
    let run = trace_photons(ctx, gpu, scene, impostors, settings)?;
    let ms = |pass: &str| {
        run.timings
            .iter()
            .find(|t| t.pass == pass)
            .and_then(|t| t.ms)
    };
    let photons = run.photons;
    let accuracy = match compare_tolerance {
        Some(tolerance) => Some(hit_accuracy(ctx, gpu, &segments(&photons), tolerance)?),
        None => None,
    };
    let report = TracerReport {
        tracer: settings.tracing.tracer.name(),
        impostors_ms: ms("impostors"),
        trace_ms: ms("photons"),
        segments: photons.segments,
        fallback_share: photons.fallback_segments as f64 / photons.segments.max(1) as f64,
        fetches_per_segment: photons.fetches_per_impostor_segment(),
        accuracy,
    };
    Ok((report, photons))
}

/// The flux of the photon hits that `camera` sees (exact visibility from the eye), summed per pixel of a
/// `width` x `height` image and scaled so that lit pixels average 0.5: a picture for the eye, not a radiance.
pub fn photon_hit_image(
    ctx: &Arc<Context>,
    gpu: &SceneGpu,
    photons: &PhotonReadback,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Result<Vec<[f32; 3]>> {
    let view_proj = camera.projection(width as f32 / height as f32) * camera.view();
    let mut pixels = Vec::new();
    let mut rays = Vec::new();
    for record in photons.paths().flatten() {
        let p = glam::Vec3::from(record.position);
        let clip = view_proj * p.extend(1.0);
        if clip.w <= 0.0 {
            continue;
        }
        let (x, y) = (
            (clip.x / clip.w * 0.5 + 0.5) * width as f32,
            (clip.y / clip.w * 0.5 + 0.5) * height as f32,
        );
        if !(0.0..width as f32).contains(&x) || !(0.0..height as f32).contains(&y) {
            continue;
        }
        // Visible when nothing blocks the eye before the hit (a little short of it).
        let to_hit = p - camera.eye;
        rays.push(Ray::new(camera.eye, to_hit, 1.0 - 1e-4));
        pixels.push((y as u32 * width + x as u32, record.flux));
    }
    let blocked = RayCast::new(ctx)?.trace(gpu, &rays, Query::Any)?.hits;
    let mut image = vec![[0.0f32; 3]; (width * height) as usize];
    for ((pixel, flux), hit) in pixels.iter().zip(&blocked) {
        if hit.triangle == MISS {
            for (sum, f) in image[*pixel as usize].iter_mut().zip(flux) {
                *sum += f;
            }
        }
    }
    let lit: Vec<f32> = image
        .iter()
        .map(|p| crate::scene::emitters::luminance(*p))
        .filter(|&l| l > 0.0)
        .collect();
    let mean = lit.iter().sum::<f32>() / lit.len().max(1) as f32;
    if mean > 0.0 {
        for p in &mut image {
            *p = p.map(|v| v * 0.5 / mean);
        }
    }
    Ok(image)
}
