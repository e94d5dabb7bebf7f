//! Emitted power of every light (W per channel, at efficacy 1), what photon emission splits its budget by and
//! what the emitted photons' flux must add up to.

use super::environment::Environment;
use super::{emitters::luminance, Bounds, Light, LightKind, Scene};
use glam::Vec3;
use std::f32::consts::PI;

/// Power of a punctual light. Directional lights send their illuminance through the disc of radius
/// `footprint_radius` that covers the scene (their photons start there). The KHR_lights_punctual `range` window
/// is a falloff with distance, not a change of power, so it does not enter (the photons take it at their first
/// hit, glsl/photons.comp).
pub fn punctual_power(light: &Light, footprint_radius: f32) -> Vec3 {
    match light.kind {
        LightKind::Point => light.intensity * 4.0 * PI,
        LightKind::Spot {
            inner_cone,
            outer_cone,
        } => light.intensity * 2.0 * PI * spot_solid_angle_factor(inner_cone, outer_cone),
        LightKind::Directional => light.intensity * PI * footprint_radius * footprint_radius,
    }
}

/// Integral over cos(theta) of the KHR_lights_punctual spot falloff t^2, t = clamp((cos - cos_outer) k, 0, 1) with
/// k = 1 / max(cos_inner - cos_outer, 1e-3) (the same guard as the GPU light table): full intensity above the
/// ramp, a quadratic ramp of width 1/k, whose integral is a third of its width. A cone narrower than the ramp
/// (1 - cos_outer < 1/k: an outer cone under 2.6 degrees, where the guard widens the ramp) never reaches full
/// intensity: the integral of (k (cos - cos_outer))^2 up to the axis (taking the ramp as reached gave a 0.6-degree
/// spot 400x its power, and as many times its share of the photons).
fn spot_solid_angle_factor(inner_cone: f32, outer_cone: f32) -> f32 {
    let co = outer_cone.cos();
    let ramp = (inner_cone.cos() - co).max(1e-3);
    let span = 1.0 - co;
    if span <= ramp {
        span * span * span / (3.0 * ramp * ramp)
    } else {
        ramp / 3.0 + (span - ramp)
    }
}

/// Power of a one-sided Lambertian emitter of radiance `radiance` and area `area`: pi L A.
pub fn emitter_power(radiance: [f32; 3], area: f32) -> Vec3 {
    Vec3::from(radiance) * PI * area
}

/// Every light's power, punctual lights first (in scene order), then the emissive triangles summed, then the
/// environment's (through the disc covering the scene, as a directional light's).
pub struct ScenePower {
    pub punctual: Vec<Vec3>,
    pub emissive: Vec3,
    pub environment: Vec3,
}

/// The radius of the disc covering `bounds` that directional lights' and the environment's photons start from.
pub fn footprint_radius(bounds: &Bounds) -> f32 {
    bounds.radius().max(1e-3) * 1.01
}

impl ScenePower {
    pub fn of(scene: &Scene) -> Self {
        Self::with(
            &scene.lights,
            Self::emissive_of(scene),
            scene.environment.as_ref(),
            footprint_radius(&scene.bounds),
        )
    }

    /// The power of `lights`, of emissive surfaces of total `emissive` and of `environment`, in a scene whose
    /// photons from afar start on a disc of radius `footprint` ([`footprint_radius`]).
    pub fn with(
        lights: &[Light],
        emissive: Vec3,
        environment: Option<&Environment>,
        footprint: f32,
    ) -> Self {
        Self {
            punctual: lights
                .iter()
                .map(|l| punctual_power(l, footprint))
                .collect(),
            emissive,
            environment: environment.map_or(Vec3::ZERO, |e| e.power(footprint)),
        }
    }

    /// The emissive triangles' power, summed (it does not depend on the scene's bounds).
    pub fn emissive_of(scene: &Scene) -> Vec3 {
        scene
            .indices
            .chunks_exact(3)
            .map(|t| {
                let p = [t[0], t[1], t[2]].map(|i| Vec3::from(scene.vertices[i as usize].position));
                let emission = super::emitters::triangle_emission(
                    &scene.vertices,
                    [t[0], t[1], t[2]],
                    &scene.materials,
                );
                emitter_power(emission, 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length())
            })
            .sum()
    }

    pub fn total(&self) -> Vec3 {
        self.punctual.iter().copied().sum::<Vec3>() + self.emissive + self.environment
    }

    /// Luminance of the total, the scalar a photon budget is split by.
    pub fn total_luminance(&self) -> f32 {
        luminance(self.total().into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(kind: LightKind) -> Light {
        Light {
            name: "l".into(),
            kind,
            position: Vec3::ZERO,
            direction: -Vec3::Y,
            intensity: Vec3::splat(2.0),
            range: None,
        }
    }

    /// The spot falloff integrated numerically over the sphere (over cos from the outer cone to the axis: it is
    /// zero below), in f64.
    fn numeric_spot_power(inner: f32, outer: f32, intensity: f32) -> f32 {
        let (ci, co) = (f64::from(inner).cos(), f64::from(outer).cos());
        let k = 1.0 / (ci - co).max(1e-3);
        let n = 200_000;
        let step = (1.0 - co) / n as f64;
        let sum: f64 = (0..n)
            .map(|i| {
                let mu = co + (i as f64 + 0.5) * step;
                let t = ((mu - co) * k).clamp(0.0, 1.0);
                t * t * step
            })
            .sum();
        (f64::from(intensity) * 2.0 * std::f64::consts::PI * sum) as f32
    }

    #[test]
    fn point_light_radiates_four_pi_intensity() {
        assert!(
            (punctual_power(&light(LightKind::Point), 1.0) - Vec3::splat(8.0 * PI)).length() < 1e-4
        );
    }

    #[test]
    fn spot_power_matches_numeric_integration() {
        // The last two: cones narrower than the guarded ramp (outer 0.6 and 2 degrees).
        for (inner, outer) in [
            (0.2f32, 0.5f32),
            (0.0, 0.785),
            (0.5, 0.5001),
            (0.1, 1.5),
            (0.005, 0.01),
            (0.017, 0.035),
        ] {
            let got = punctual_power(
                &light(LightKind::Spot {
                    inner_cone: inner,
                    outer_cone: outer,
                }),
                1.0,
            )
            .x;
            let want = numeric_spot_power(inner, outer, 2.0);
            assert!(
                (got - want).abs() < 1e-3 * want,
                "cones {inner}..{outer}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn sun_power_is_illuminance_times_footprint_and_emitters_pi_l_a() {
        assert!(
            (punctual_power(&light(LightKind::Directional), 3.0).x - 2.0 * PI * 9.0).abs() < 1e-3
        );
        assert!(
            (emitter_power([1.0, 2.0, 0.0], 0.5) - Vec3::new(0.5 * PI, PI, 0.0)).length() < 1e-6
        );
    }

    #[test]
    fn scene_power_of_the_default_scene_is_its_point_light() {
        let scene = crate::scene::load_default().unwrap();
        let power = ScenePower::of(&scene);
        assert_eq!(power.emissive, Vec3::ZERO);
        assert!((power.total() - Vec3::splat(8.0 * 4.0 * PI)).length() < 1e-3);
    }
}
