//! The text of `photongi info`: what a scene holds and what the renderer will do with it.

use super::light_power::ScenePower;
use super::{LightKind, Scene};
use std::fmt::Write as _;

pub fn describe(scene: &Scene) -> String {
    let mut s = String::new();
    let b = &scene.bounds;
    // Writing to a String cannot fail.
    let _ = (|| -> std::fmt::Result {
        writeln!(s, "scene: {}", scene.source)?;
        writeln!(s, "triangles: {}", scene.triangle_count())?;
        writeln!(s, "vertices: {}", scene.vertices.len())?;
        writeln!(
            s,
            "bounds: min {:?} max {:?} (size {:?})",
            b.min.to_array(),
            b.max.to_array(),
            (b.max - b.min).to_array()
        )?;
        writeln!(s, "materials: {}", scene.materials.len())?;
        for (i, m) in scene.materials.iter().enumerate() {
            let mut traits = Vec::new();
            if m.is_emissive() {
                traits.push(format!("emissive {:?}", m.emissive));
            }
            if m.transmission > 0.0 {
                traits.push(format!(
                    "transmission {} ior {}{}",
                    m.transmission,
                    m.ior,
                    if m.volume { " (solid)" } else { " (thin)" }
                ));
            }
            if m.base_color_texture.is_some()
                || m.metallic_roughness_texture.is_some()
                || m.emissive_texture.is_some()
            {
                traits.push("textured".into());
            }
            if m.normal_texture.is_some() {
                traits.push(format!("normal map (scale {})", m.normal_scale));
            }
            writeln!(
                s,
                "  {i}: '{}' base {:?} metallic {} roughness {}{}{}",
                m.name,
                m.base_color,
                m.metallic,
                m.roughness,
                if traits.is_empty() { "" } else { "; " },
                traits.join(", ")
            )?;
        }
        writeln!(s, "textures: {}", scene.textures.len())?;
        writeln!(s, "lights: {}", scene.lights.len())?;
        let power = ScenePower::of(scene);
        for (l, p) in scene.lights.iter().zip(&power.punctual) {
            let kind = match l.kind {
                LightKind::Point => "point".to_string(),
                LightKind::Spot {
                    inner_cone,
                    outer_cone,
                } => format!(
                    "spot (cone {:.1}..{:.1} deg)",
                    inner_cone.to_degrees(),
                    outer_cone.to_degrees()
                ),
                LightKind::Directional => "directional".to_string(),
            };
            writeln!(
                s,
                "  '{}' {kind} at {:?} dir {:?} intensity {:?}, power {:?} W",
                l.name,
                l.position.to_array(),
                l.direction.to_array(),
                l.intensity.to_array(),
                p.to_array()
            )?;
        }
        let emitters = scene.emissive_triangle_count();
        writeln!(
            s,
            "emissive triangles: {emitters} (power {:?} W)",
            power.emissive.to_array()
        )?;
        if let Some(env) = &scene.environment {
            writeln!(
                s,
                "environment: {} ({}x{}, turned {:.1} deg about +Y{}), power {:?} W, {:.1}% of it in the brightest 1% \
                 of texels",
                env.source,
                env.width,
                env.height,
                env.rotation.to_degrees(),
                if env.background { "" } else { ", no background" },
                power.environment.to_array(),
                100.0 * env.brightest_share(0.01)
            )?;
        }
        writeln!(
            s,
            "total light power: {:?} W (directional lights and the environment through the disc covering the scene)",
            power.total().to_array()
        )?;
        if emitters > 0 {
            let triangles = crate::scene::gpu::triangles_by_material(scene);
            let radius = scene.bounds.radius().max(1e-3);
            let lights = crate::scene::emitters::emitter_lights(
                &scene.vertices,
                &triangles,
                &scene.materials,
                radius,
                0.0,
                1,
            )
            .len();
            let exact = !crate::scene::emitters::emitter_triangles(
                &scene.vertices,
                &triangles,
                &scene.materials,
            )
            .is_empty();
            if exact {
                writeln!(
                    s,
                    "  emissive surfaces light the scene through their photons and, for direct light, their \
                     triangles' exact irradiance, shadowed by {lights} rays a pixel per sub-pixel sample (a batch; \
                     --penumbra-batches of them where the first finds the light partly blocked)"
                )?;
            } else {
                writeln!(
                    s,
                    "  emissive surfaces light the scene through their photons and, for direct light, {lights} \
                     virtual point lights (a set of them per sub-pixel sample, and per batch of --penumbra-batches where \
                     they light the point; over {} emissive triangles)",
                    crate::scene::emitters::MAX_EMITTER_TRIANGLES
                )?;
            }
        }
        writeln!(s, "cameras: {}", scene.cameras.len())?;
        for c in &scene.cameras {
            writeln!(
                s,
                "  '{}' eye {:?} forward {:?} yfov {:.2} deg",
                c.name,
                c.eye.to_array(),
                c.forward.to_array(),
                c.yfov.to_degrees()
            )?;
        }
        if scene.cameras.is_empty() {
            writeln!(s, "  (none: renders use an automatic camera framing the bounds, printed at render time)")?;
        }
        if !scene.animations.is_empty() {
            writeln!(
                s,
                "animations: {} (pose one with --animation, --time)",
                scene.animations.len()
            )?;
            for (i, a) in scene.animations.iter().enumerate() {
                if a.broken {
                    writeln!(s, "  {i} '{}': cannot be read (warnings below)", a.name)?;
                } else {
                    writeln!(s, "  {i} '{}': {:.3} to {:.3} s", a.name, a.start, a.end)?;
                }
            }
        }
        writeln!(
            s,
            "extensions used: {}",
            if scene.extensions_used.is_empty() {
                "none".into()
            } else {
                scene.extensions_used.join(", ")
            }
        )?;
        for w in &scene.warnings {
            writeln!(s, "warning: {w}")?;
        }
        Ok(())
    })();
    s
}
