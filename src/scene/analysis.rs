//! "Model only what the scene needs" (docs/ARCHITECTURE.md "Data flow"): what a scene gets, decided from the
//! scene and a quality preset, and printed by `info` and at the start of `render`. Caustic passes (SSLGV, and
//! camera rays through mirrors and glass) only where some material has a delta lobe; the LGV over the scene's
//! bounds with cells from the photons' density over the surface their light lands on ([`lgv_grid`],
//! [`landing_area`]); photons per light by power;
//! probes until a coverage target; buffers sized to the settings (each checked against the device when
//! created: nothing is silently truncated).

use super::landing::landing_area;
use super::Scene;
use crate::frame::{FrameSettings, Gather, GiSettings, ProbePlan, ShadowTest};
use crate::passes::lgv::{LgvGrid, LgvSettings};
use crate::passes::photons::{photon_counts, PhotonRecord, PhotonSettings, TracerSettings};
use crate::scene::light_power::ScenePower;
use crate::scene::probes::refractor_probes;
use anyhow::Result;
use glam::Vec3;
use std::fmt::Write as _;

/// How much a render spends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Quality {
    /// Seconds on a CPU device: few photons, coarse impostors and shadow maps.
    Draft,
    /// `render`'s default.
    Interactive,
    /// More photons, finer impostors and shadow maps, more probes.
    Final,
}

impl Quality {
    /// Sub-pixel samples of this preset's frames.
    pub fn samples_per_pixel(self) -> u32 {
        match self {
            Quality::Draft => 1,
            Quality::Interactive => 4,
            Quality::Final => 16,
        }
    }

    /// The frame settings of this preset at `width` x `height`.
    pub fn settings(self, width: u32, height: u32) -> FrameSettings {
        let (photons, impostor_resolution, probes, coverage, shadow_resolution) = match self {
            Quality::Draft => (1 << 14, 64, 4, 0.95, 256),
            Quality::Interactive => (1 << 16, 128, 8, 0.99, 512),
            Quality::Final => (1 << 18, 256, 16, 0.999, 1024),
        };
        FrameSettings {
            width,
            height,
            shadow_resolution,
            shadows: ShadowTest::Rays,
            samples_per_pixel: self.samples_per_pixel(),
            penumbra_batches: self.samples_per_pixel(),
            specular_aa: true,
            gi: Some(GiSettings {
                photons: PhotonSettings {
                    photons,
                    ..PhotonSettings::default()
                },
                lgv: LgvSettings::default(),
                probes: ProbePlan {
                    extra: probes,
                    coverage,
                    ..ProbePlan::default()
                },
                impostor_resolution,
                ..GiSettings::default()
            }),
        }
    }
}

/// Cells of the propagated LGV along the scene's longest side: finer grids measured less accurate (and up to
/// 180x dearer) on every shared scene, the L1 propagation's error growing with its steps (docs/BENCHMARKS.md).
const PROPAGATED_RESOLUTION: u32 = 16;

/// The density LGV's cells hold about this many photons' share of the surface their light lands on (N s^2 /
/// A_eff, at [`DENSITY_REFERENCE_PHOTONS`], A_eff the photon-weighted area of [`landing_area`]) ...
const PHOTONS_PER_CELL_FACE: f64 = 125.0;
const DENSITY_REFERENCE_PHOTONS: f64 = 65536.0;
/// ... and shrink as N^(-1/6) with more photons N: a kernel density estimate's bias grows as s^2 and its
/// variance as 1 / (N s^2), so their sum is least at s ~ N^(-1/6). Measured on the Cornell boxes: 9-11 cells
/// about equally good at 65536 photons (docs/GI.md).
const DENSITY_EXPONENT: f64 = -1.0 / 6.0;
/// Cells sized by the surface the light lands on are at most this much finer along a side than by the whole
/// surface: the photon-weighted area counts the light where it is densest, and where a small part of the
/// surface holds most of it (GlassMirror's light trap between the emitting block and the ceiling: 9% of the
/// surface) that part, mostly out of sight, would set the cells for the room around it (against Mitsuba at depth
/// 12: 24 cells relMSE 0.023, FLIP 0.116; the capped 13 0.020, 0.107; the whole surface's 7 0.023, 0.096;
/// docs/GI.md).
const MAX_LANDING_REFINEMENT: f64 = 2.0;
/// The automatic density grid's cells along the longest side at most (64^3 cells: 70 MB).
const MAX_DENSITY_RESOLUTION: u32 = 64;

/// The LGV's grid over `scene` for `gi`: `--lgv-res` if given; else for the density LGV cells from the photons'
/// density over the surface their light lands on, for the propagated one [`PROPAGATED_RESOLUTION`].
pub fn lgv_grid(scene: &Scene, gi: &GiSettings) -> Result<LgvGrid> {
    LgvGrid::over(&scene.bounds, lgv_resolution(scene, gi))
}

/// The cells along the longest side of [`lgv_grid`].
pub fn lgv_resolution(scene: &Scene, gi: &GiSettings) -> u32 {
    gi.lgv.resolution.unwrap_or_else(|| match gi.gather {
        Gather::Lpv => PROPAGATED_RESOLUTION,
        _ => density_resolution(scene, gi.photons.photons, gi.photons.max_bounces),
    })
}

/// Cells along the longest side of the density LGV for `photons` photons over `scene`: sized for the whole
/// surface, then for the share of it the light lands on, measured on the cells of the first size (a sunlit level's
/// light lands on about half its surface, a Cornell box's on 79%: 1.41x and 1.12x finer; docs/GI.md).
fn density_resolution(scene: &Scene, photons: u32, max_bounces: u32) -> u32 {
    let area = scene.surface_area().max(1e-12);
    let extent = (scene.bounds.max - scene.bounds.min).max_element() as f64;
    let cell = |area: f64| {
        (PHOTONS_PER_CELL_FACE * area / DENSITY_REFERENCE_PHOTONS).sqrt()
            * (photons.max(1) as f64 / DENSITY_REFERENCE_PHOTONS).powf(DENSITY_EXPONENT)
    };
    let whole = ((extent / cell(area)).round() as u32).clamp(1, MAX_DENSITY_RESOLUTION);
    let landing = landing_area(scene, whole, max_bounces).unwrap_or(area);
    let finest = area / (MAX_LANDING_REFINEMENT * MAX_LANDING_REFINEMENT);
    ((extent / cell(landing.max(finest))).round() as u32).clamp(2, MAX_DENSITY_RESOLUTION)
}

/// Whether a scene can have caustics: some material with a delta lobe (transmission, or a roughness below
/// bsdf.glsl's mirror threshold, alpha = roughness^2 < 1e-3) somewhere.
pub fn has_caustics(scene: &Scene) -> bool {
    // Transmission first: the least roughness reads a texture's every texel.
    scene
        .materials
        .iter()
        .any(|m| m.transmission > 0.0 || least_roughness(scene, m).powi(2) < 1e-3)
}

/// The least roughness material `m` takes anywhere: glTF multiplies its roughness factor by its metallic-roughness
/// texture's G, so a texture only smooths it, down to its least texel (a factor of 1 over a texture of mirror
/// texels is a mirror there).
fn least_roughness(scene: &Scene, m: &super::Material) -> f32 {
    let least_texel = m.metallic_roughness_texture.as_ref().map_or(255, |t| {
        let rgba8 = &scene.textures[t.texture as usize].rgba8;
        rgba8
            .chunks_exact(4)
            .map(|texel| texel[1])
            .min()
            .unwrap_or(255)
    });
    m.roughness * least_texel as f32 / 255.0
}

/// Whether light reaches diffuse surfaces from a punctual (delta) light through a mirror or glass: paths a path
/// tracer cannot find, which the reference's light tracer adds (`passes::pathtrace::Integrator`).
pub fn delta_lights_meet_delta_materials(scene: &Scene) -> bool {
    !scene.lights.is_empty() && has_caustics(scene)
}

/// Cubes inside the scene's refracting bodies ([`refractor_probes`]), only where the impostors follow photons
/// into glass: with the BVH fallback every segment after a delta event is traced exactly, and no cube would be
/// read (docs/TRACERS.md "The BVH fallback").
pub fn refractor_cubes(scene: &Scene, tracing: &TracerSettings) -> Vec<Vec3> {
    if tracing.bvh_fallback {
        Vec::new()
    } else {
        refractor_probes(scene)
    }
}

/// What a scene gets with given frame settings.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The caustic passes run (global illumination on, and some material has a delta lobe, or the settings force
    /// them): the specular pass, and the SSLGV where the gatherer is a grid (splatting has its own caustics).
    pub caustics: bool,
    /// Splatting gathers the light: no grid, no SSLGV.
    pub splats: bool,
    /// The LGV's grid (None without global illumination, or with splatting).
    pub lgv: Option<LgvGrid>,
    /// Photons per source: each punctual light by name, then "emissive surfaces", then "environment".
    pub photons: Vec<(String, u32)>,
    /// Bytes of the photon records, over all batches.
    pub record_bytes: u64,
    /// Batches the photons are traced in, on a device binding `binding_bytes` per storage buffer
    /// ([`PhotonSettings::batches`]; `None` when not asked for a device).
    pub batches: Option<u32>,
}

/// Analyses `scene` for `settings`, on a device that binds at most `binding_bytes` per storage buffer if given.
pub fn analyse(
    scene: &Scene,
    settings: &FrameSettings,
    binding_bytes: Option<u64>,
) -> Result<Analysis> {
    // As the renderer decides (crate::frame): without global illumination no caustic pass runs.
    let caustics = settings
        .gi
        .as_ref()
        .is_some_and(|gi| gi.runs_caustic_passes(scene));
    let splats = settings
        .gi
        .as_ref()
        .is_some_and(|gi| gi.gather == Gather::Splat);
    let (lgv, photons, record_bytes) = match &settings.gi {
        Some(gi) => {
            let counts = photon_counts(&ScenePower::of(scene), gi.photons.photons)?;
            let names = scene
                .lights
                .iter()
                .map(|l| l.name.clone())
                .chain(["emissive surfaces".to_string(), "environment".to_string()]);
            let photons = names.zip(counts).filter(|(_, c)| *c > 0).collect();
            let bytes = gi.photons.photons as u64
                * gi.photons.max_bounces as u64
                * std::mem::size_of::<PhotonRecord>() as u64;
            // Splatting has no grid: no grid to size, nor the pilot photons that size it.
            let lgv = match splats {
                true => None,
                false => Some(lgv_grid(scene, gi)?),
            };
            (lgv, photons, bytes)
        }
        None => (None, Vec::new(), 0),
    };
    let batches = settings
        .gi
        .as_ref()
        .zip(binding_bytes)
        .map(|(gi, bytes)| gi.photons.batches(bytes));
    Ok(Analysis {
        caustics,
        splats,
        lgv,
        photons,
        record_bytes,
        batches,
    })
}

impl Analysis {
    /// A few lines for people: what runs and why.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "caustics: {}",
            match (self.caustics, self.splats) {
                (true, false) => {
                    "SSLGV and the specular pass (some material is a mirror or transmits, or --caustics on)"
                }
                (true, true) => "the specular pass; splatting gathers the caustics' photons itself",
                (false, _) => {
                    "none (no mirror or transmitting material, --caustics off, or no global illumination): no \
                     SSLGV or specular pass"
                }
            }
        );
        if let Some(g) = &self.lgv {
            let d = g.dims();
            let _ = writeln!(
                s,
                "LGV: {}x{}x{} cells of {:.4} from {:.3?} (the scene's bounds and a cell of margin)",
                d.x,
                d.y,
                d.z,
                g.cell_size(),
                g.origin().to_array()
            );
        }
        if !self.photons.is_empty() {
            let list: Vec<String> = self
                .photons
                .iter()
                .map(|(n, c)| format!("{n}: {c}"))
                .collect();
            let batches = match self.batches {
                Some(n) if n > 1 => format!(" in {n} batches"),
                _ => String::new(),
            };
            let _ = writeln!(
                s,
                "photons by power: {}; records {:.1} MiB{batches}",
                list.join(", "),
                self.record_bytes as f64 / (1u64 << 20) as f64
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::load_default;

    /// A roughness factor of 1 over a metallic-roughness texture with a mirror texel (G = 0) is a mirror there:
    /// the scene has caustics (it was judged by the factor alone, and a textured mirror got no caustic passes nor
    /// the reference's light tracer).
    #[test]
    fn a_textured_mirror_has_caustics() {
        let mut scene = crate::scene::test_scenes::scene_of(&[(Vec3::ZERO, Vec3::X, Vec3::Z)]);
        scene.materials[0].roughness = 1.0;
        assert!(!has_caustics(&scene));
        scene.textures.push(crate::scene::Texture {
            name: "metallic-roughness".into(),
            width: 2,
            height: 1,
            rgba8: vec![0, 255, 255, 255, 0, 0, 255, 255].into(),
            srgb: false,
            sampler: crate::scene::SamplerDesc {
                wrap_s: 2,
                wrap_t: 2,
                nearest: false,
            },
        });
        scene.materials[0].metallic_roughness_texture = Some(crate::scene::TextureRef {
            texture: 0,
            tex_coord: 0,
            transform: [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
        });
        assert!(has_caustics(&scene));
    }

    #[test]
    fn the_default_scene_gets_no_caustic_passes_and_its_photons_by_power() {
        let scene = load_default().unwrap();
        let a = analyse(&scene, &Quality::Interactive.settings(64, 64), None).unwrap();
        assert!(!a.caustics);
        assert_eq!(a.photons.len(), 1);
        assert_eq!(a.photons[0].1, 1 << 16);
        assert_eq!(a.record_bytes, (1u64 << 16) * 8 * 64);
        assert!(a.describe().contains("no SSLGV"));
        // On a device binding 8 MiB per buffer: 16384 photons of 8 records per batch.
        let a = analyse(
            &scene,
            &Quality::Interactive.settings(64, 64),
            Some(8 << 20),
        )
        .unwrap();
        assert_eq!(a.batches, Some(4));
        assert!(a.describe().contains("records 32.0 MiB in 4 batches"));
    }

    #[test]
    fn a_scene_twice_as_large_gets_a_twice_as_large_lgv() {
        let scene = load_default().unwrap();
        let mut large = scene.clone();
        for v in &mut large.vertices {
            v.position = v.position.map(|c| 2.0 * c);
        }
        large.bounds.min *= 2.0;
        large.bounds.max *= 2.0;
        let settings = Quality::Draft.settings(32, 32);
        let (a, b) = (
            analyse(&scene, &settings, None).unwrap().lgv.unwrap(),
            analyse(&large, &settings, None).unwrap().lgv.unwrap(),
        );
        assert_eq!(a.dims(), b.dims());
        assert!((b.cell_size() / a.cell_size() - 2.0).abs() < 1e-5);
        assert!((b.origin() - 2.0 * a.origin()).length() < 1e-4);
    }

    #[test]
    fn light_on_a_small_part_of_the_surface_makes_the_cells_at_most_twice_finer() {
        use crate::scene::test_scenes::{cube, light, scene_of};
        use crate::scene::LightKind;
        // A 1 m box lit inside, beside a dark 4 m box: the light lands on 6 of the 102 m2.
        let mut scene =
            scene_of(&[cube(Vec3::ZERO, 1.0), cube(Vec3::new(2.0, 0.0, 0.0), 4.0)].concat());
        let cells = |s: &Scene| density_resolution(s, 1 << 16, 8);
        let whole = cells(&scene);
        scene
            .lights
            .push(light(LightKind::Point, Vec3::splat(0.5), Vec3::NEG_Y));
        let lit = cells(&scene);
        assert!(
            (lit as f64) >= 1.8 * whole as f64 && (lit as f64) <= 2.0 * whole as f64 + 1.0,
            "{whole} cells without light, {lit} with"
        );
    }

    #[test]
    fn presets_scale_the_work() {
        let [d, i, f] =
            [Quality::Draft, Quality::Interactive, Quality::Final].map(|q| q.settings(8, 8));
        let photons = |s: &FrameSettings| s.gi.as_ref().unwrap().photons.photons;
        assert!(photons(&d) < photons(&i) && photons(&i) < photons(&f));
        assert_eq!(photons(&i), PhotonSettings::default().photons);
    }

    #[test]
    fn the_density_grid_follows_the_photons_and_the_propagated_one_stays() {
        let scene = load_default().unwrap();
        let mut gi = GiSettings::default();
        let cells = |gi: &GiSettings| lgv_grid(&scene, gi).unwrap().dims().x - 2;
        // The default box at the interactive preset's photons: 10 cells (its light lands on 3/4 of its surface;
        // 9-11 measured about equally good).
        assert_eq!(cells(&gi), 10);
        gi.photons.photons = 1 << 18;
        assert_eq!(cells(&gi), 13);
        gi.photons.photons = 1 << 14;
        assert_eq!(cells(&gi), 8);
        gi.gather = Gather::Lpv;
        assert_eq!(cells(&gi), PROPAGATED_RESOLUTION);
        gi.lgv.resolution = Some(7);
        assert_eq!(cells(&gi), 7);
    }
}
