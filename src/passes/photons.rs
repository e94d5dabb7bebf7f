//! Photons (compute, glsl/photons.comp): emission from every light in proportion to its power, and tracing with the
//! selected [`Tracer`] (glsl/common/tracers.glsl), recording every hit (docs/ARCHITECTURE.md "Photons"). One
//! invocation per photon, deterministic from (photon index, seed); photons are dispatched in chunks so that no
//! dispatch runs long.

use super::impostors::Impostors;
use crate::scene::emitters::luminance;
use crate::scene::gpu::SceneGpu;
use crate::scene::light_power::{footprint_radius, ScenePower};
use crate::scene::Scene;
use crate::vk::{
    buffer_barrier, vk, Access, Buffer, ComputePipeline, Context, DescriptorWrites, GpuTimer,
    MemoryLocation, PassTiming,
};
use anyhow::{bail, ensure, Result};
use glam::Vec3;
use std::sync::Arc;

/// How photon segments find their hits (docs/ARCHITECTURE.md "Tracers").
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Tracer {
    /// BVH ray-triangle intersection: the reference.
    Exact,
    /// The poster's fan-partition initial point, then Szirmay-Kalos refinement in the nearest probe.
    Fan,
    /// The baseline: Szirmay-Kalos search from the ray origin in every impostor.
    Yao2010,
    /// Beyond the poster: the ray walked through the min pyramid of the fan's probe, skipping blocks of texels
    /// no stored surface comes near (docs/TRACERS.md).
    Pyramid,
}

impl Tracer {
    pub const ALL: [Tracer; 4] = [Tracer::Fan, Tracer::Yao2010, Tracer::Pyramid, Tracer::Exact];

    /// The module of `shader` (one that includes tracers.glsl) that holds this tracer: build.rs compiles such a
    /// shader once per tracer.
    pub fn module(self, shader: &str) -> String {
        format!("{shader}:{}", self.name())
    }

    pub fn name(self) -> &'static str {
        match self {
            Tracer::Exact => "exact",
            Tracer::Fan => "fan",
            Tracer::Yao2010 => "yao2010",
            Tracer::Pyramid => "pyramid",
        }
    }

    /// Whether the tracer reads the impostors' min pyramid ([`super::impostors::Impostors::with_pyramid`]).
    pub fn reads_pyramid(self) -> bool {
        self == Tracer::Pyramid
    }
}

/// Parameters of the impostor tracers (specialization constants of glsl/common/tracers.glsl).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracerSettings {
    pub tracer: Tracer,
    /// Fan: intervals M per level.
    pub fan_intervals: u32,
    /// Fan: levels L of the cascade at most.
    pub fan_levels: u32,
    /// Fan: the cascade stops when the best energy changes by less than this fraction.
    pub fan_tolerance: f32,
    /// Fan: linear search steps of the refinement in the probe nearest the initial point.
    pub search_steps: u32,
    /// Both: regula falsi iterations of a refinement.
    pub secant_steps: u32,
    /// yao2010: linear search steps per impostor, from min (rays away from the centre) to max (toward it).
    pub yao_min_steps: u32,
    pub yao_max_steps: u32,
    /// Both: photon segments after a delta event (mirror, glass) and first segments no light map decides go to
    /// the BVH, and for the fan also rays whose origin no probe sees (or sees only edge-on) and rays that pass
    /// behind a silhouette where no other probe sees (docs/TRACERS.md "The BVH fallback"). Off: the impostors
    /// alone, as the poster traces.
    pub bvh_fallback: bool,
}

impl Default for TracerSettings {
    fn default() -> Self {
        Self {
            tracer: Tracer::Fan,
            fan_intervals: 8,
            fan_levels: 4,
            fan_tolerance: 0.05,
            search_steps: 8,
            secant_steps: 6,
            yao_min_steps: 10,
            yao_max_steps: 30,
            bvh_fallback: true,
        }
    }
}

impl TracerSettings {
    pub fn with(tracer: Tracer) -> Self {
        Self {
            tracer,
            ..Self::default()
        }
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(
            (2..=64).contains(&self.fan_intervals),
            "fan intervals {} outside 2..=64",
            self.fan_intervals
        );
        ensure!(
            (1..=16).contains(&self.fan_levels),
            "fan levels {} outside 1..=16",
            self.fan_levels
        );
        ensure!(
            self.fan_tolerance.is_finite() && self.fan_tolerance >= 0.0,
            "fan tolerance {} is not a non-negative number",
            self.fan_tolerance
        );
        for (name, steps) in [
            ("search steps", self.search_steps),
            ("secant steps", self.secant_steps),
            ("yao2010 min steps", self.yao_min_steps),
            ("yao2010 max steps", self.yao_max_steps),
        ] {
            ensure!((1..=256).contains(&steps), "{name} {steps} outside 1..=256");
        }
        Ok(())
    }

    /// The specialization constants, ids 0.. of tracers.glsl.
    pub fn spec(&self) -> [u32; 8] {
        [
            self.fan_intervals,
            self.fan_levels,
            self.fan_tolerance.to_bits(),
            self.search_steps,
            self.secant_steps,
            self.yao_min_steps,
            self.yao_max_steps,
            self.bvh_fallback as u32,
        ]
    }
}

#[derive(Clone, Debug)]
pub struct PhotonSettings {
    /// Photons emitted, over all lights.
    pub photons: u32,
    /// Hits recorded (and traced) per photon at most.
    pub max_bounces: u32,
    pub seed: u32,
    pub tracing: TracerSettings,
    /// Photons traced per batch: a frame gathers each batch's records before the next batch overwrites them,
    /// so the photon count is not bound by the records one storage buffer can hold. `None`: as many as the
    /// device's largest storage buffer binding holds.
    pub batch: Option<u32>,
}

impl Default for PhotonSettings {
    fn default() -> Self {
        Self {
            photons: 1 << 16,
            max_bounces: 8,
            seed: 0,
            tracing: TracerSettings::default(),
            batch: None,
        }
    }
}

impl PhotonSettings {
    /// Photons per batch: [`PhotonSettings::batch`], else as many as fit one binding of at most `binding_bytes`
    /// (the device's storage buffer range).
    pub fn batch_photons(&self, binding_bytes: u64) -> u32 {
        let per_photon =
            self.max_bounces.max(1) as u64 * std::mem::size_of::<PhotonRecord>() as u64;
        let fits = (binding_bytes / per_photon).clamp(1, u32::MAX as u64) as u32;
        self.photons.min(self.batch.unwrap_or(fits)).max(1)
    }

    /// GPU bytes of one batch: its records and emitted fluxes.
    pub fn batch_bytes(&self, binding_bytes: u64) -> u64 {
        let per_photon = self.max_bounces as u64 * std::mem::size_of::<PhotonRecord>() as u64
            + std::mem::size_of::<Emitted>() as u64;
        self.batch_photons(binding_bytes) as u64 * per_photon
    }

    /// Batches of [`PhotonSettings::batch_photons`] that trace every photon.
    pub fn batches(&self, binding_bytes: u64) -> u32 {
        self.photons.div_ceil(self.batch_photons(binding_bytes))
    }
}

/// Bounds per-invocation work: lavapipe loses the results of invocations that trace very many rays.
pub const MAX_BOUNCES: u32 = 16;

/// Flag bits of [`PhotonRecord::flags`] (glsl/common/photon_records.glsl).
const BOUNCES_MASK: u32 = 0xff;
const SPECULAR_ONLY: u32 = 0x100;
const UNUSED: u32 = u32::MAX;

/// One photon hit (`PhotonRecord` of glsl/common/photon_records.glsl, 64 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PhotonRecord {
    pub position: [f32; 3],
    /// Bits 0-7: scattering events before this hit; bit 8: all of them were delta events; all ones: unused slot.
    pub flags: u32,
    /// Shading normal on the side the photon arrived from.
    pub normal: [f32; 3],
    /// Material of the surface hit.
    pub material: u32,
    /// Unit direction the photon travelled.
    pub direction: [f32; 3],
    /// Length of the segment that ended here (its origin is `position - segment * direction`).
    pub segment: f32,
    /// Flux arriving (W per channel), before the surface scatters it.
    pub flux: [f32; 3],
    /// Diffuse albedo at the hit, packed (`pack_albedo` of photon_records.glsl); see [`PhotonRecord::albedo`].
    pub packed_albedo: u32,
}

impl PhotonRecord {
    pub fn is_used(&self) -> bool {
        self.flags != UNUSED
    }
    /// Scattering events before this hit: 0 for a photon straight from its light.
    pub fn bounces(&self) -> u32 {
        self.flags & BOUNCES_MASK
    }
    /// Every earlier scattering event was a mirror or smooth-dielectric one (true for first hits: a caustic
    /// arrival is this with `bounces() > 0`).
    pub fn specular_only(&self) -> bool {
        self.flags & SPECULAR_ONLY != 0
    }
    /// Where the segment that ended here started.
    pub fn origin(&self) -> Vec3 {
        Vec3::from(self.position) - self.segment * Vec3::from(self.direction)
    }
    /// The surface's diffuse (Lambertian) albedo: `unpack_albedo` of photon_records.glsl.
    pub fn albedo(&self) -> Vec3 {
        let p = self.packed_albedo;
        let q = Vec3::new(
            (p & 0x7ff) as f32 / 2047.0,
            ((p >> 11) & 0x7ff) as f32 / 2047.0,
            (p >> 22) as f32 / 1023.0,
        );
        q * q
    }
}

/// `PhotonEmitted` of photon_records.glsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Emitted {
    flux: [f32; 3],
    hits: u32,
    escape_origin: [f32; 3],
    segments: u32,
    escape_dir: [f32; 3],
    fetches: u32,
}

impl Emitted {
    /// Segments traced, and how many of them the BVH fallback traced (packed in `segments`).
    fn segments(&self) -> (u64, u64) {
        (
            (self.segments & 0xffff) as u64,
            (self.segments >> 16) as u64,
        )
    }
}

/// `Source` of photons.comp: photons `first .. first + count` come from light `light`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Source {
    first: u32,
    count: u32,
    light: u32,
    _pad: u32,
}

/// `Source::light` of the emissive triangles, taken together as one source, and of the environment.
const SOURCE_EMISSIVE: u32 = u32::MAX;
const SOURCE_ENVIRONMENT: u32 = u32::MAX - 1;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    centre_footprint: [f32; 4],
    epsilon: f32,
    emitter_total: f32,
    /// The photon after the batch's last (the last group of a dispatch runs past it: the next batch's photons
    /// would write past the batch's records).
    batch_end: u32,
    first_photon: u32,
    max_bounces: u32,
    seed: u32,
    source_count: u32,
    emitter_count: u32,
    batch_first: u32,
}

/// The runs of photons each light, the emissive surfaces and the environment emit: `photons` shared by power.
fn photon_sources(scene: &Scene, photons: u32) -> Result<Vec<Source>> {
    let counts = photon_counts(&ScenePower::of(scene), photons)?;
    let mut first = 0;
    Ok(counts
        .iter()
        .enumerate()
        .filter(|(_, &count)| count > 0)
        .map(|(i, &count)| {
            let light = match i.checked_sub(scene.lights.len()) {
                None => i as u32,
                Some(0) => SOURCE_EMISSIVE,
                Some(_) => SOURCE_ENVIRONMENT,
            };
            first += count;
            Source {
                first: first - count,
                count,
                light,
                _pad: 0,
            }
        })
        .collect())
}

/// IMPOSTOR_BINDING of photons.comp.
const IMPOSTOR_BINDING: u32 = 12;

/// Photons per dispatch.
const CHUNK: u32 = 1 << 16;
const GROUP: u32 = 64;

/// What [`PhotonTracer::read`] returns.
pub struct PhotonReadback {
    /// Sum of every photon's flux as it left its light (W per channel).
    pub emitted_flux_total: [f64; 3],
    /// `max_bounces` slots per photon, photon after photon; a photon's hits in path order, then unused slots.
    pub records: Vec<PhotonRecord>,
    pub max_bounces: u32,
    /// Segments traced (hits and escapes), over all photons.
    pub segments: u64,
    /// Of those, the ones an impostor tracer handed to the BVH ([`TracerSettings::bvh_fallback`]).
    pub fallback_segments: u64,
    /// Impostor texels fetched for them (0 for the exact tracer).
    pub fetches: u64,
    /// The rays photons left the scene along: (origin, unit direction).
    pub escapes: Vec<(Vec3, Vec3)>,
}

impl PhotonReadback {
    /// Impostor texels fetched per segment the impostors traced (not the BVH fallback's).
    pub fn fetches_per_impostor_segment(&self) -> f64 {
        self.fetches as f64 / (self.segments - self.fallback_segments).max(1) as f64
    }

    /// Each photon's hits, in path order.
    pub fn paths(&self) -> impl Iterator<Item = &[PhotonRecord]> {
        self.records
            .chunks_exact(self.max_bounces as usize)
            .map(|slots| &slots[..slots.iter().take_while(|r| r.is_used()).count()])
    }
}

/// Photons per source (the punctual lights in order, the emissive triangles as one, the environment), in proportion to
/// the luminance of their power: largest-remainder rounding of `photons` x share, then every source with power
/// gets at least one photon, taken from the source with the most.
pub fn photon_counts(power: &ScenePower, photons: u32) -> Result<Vec<u32>> {
    // Lights added on the command line are not checked with the file's (scene::load).
    ensure!(
        power.total().is_finite(),
        "the scene's lights emit {} W, more than f32 holds",
        power.total()
    );
    let weights: Vec<f64> = power
        .punctual
        .iter()
        .chain([&power.emissive, &power.environment])
        .map(|p| luminance((*p).into()).max(0.0) as f64)
        .collect();
    let total: f64 = weights.iter().sum();
    ensure!(
        total > 0.0,
        "the scene's lights emit no power: no photons to trace"
    );
    let powered = weights.iter().filter(|&&w| w > 0.0).count();
    ensure!(
        photons as usize >= powered,
        "{photons} photons cannot give each of the scene's {powered} lights one"
    );
    let exact: Vec<f64> = weights.iter().map(|w| photons as f64 * w / total).collect();
    let mut counts: Vec<u32> = exact.iter().map(|e| e.floor() as u32).collect();
    let mut by_remainder: Vec<usize> = (0..counts.len()).collect();
    by_remainder
        .sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let left = photons - counts.iter().sum::<u32>();
    for &i in by_remainder.iter().take(left as usize) {
        counts[i] += 1;
    }
    for i in 0..counts.len() {
        if weights[i] > 0.0 && counts[i] == 0 {
            let richest = (0..counts.len())
                .max_by_key(|&k| counts[k])
                .expect("a source");
            counts[richest] -= 1;
            counts[i] = 1;
        }
    }
    Ok(counts)
}

/// Emits and traces photons with a [`Tracer`], for the [`SceneGpu`] and [`Impostors`] it was made with.
pub struct PhotonTracer {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    push: Push,
    records: Buffer,
    emitted: Buffer,
    /// Photon ranges per light.
    sources: Buffer,
    settings: PhotonSettings,
    /// Photons per batch: the records and emitted fluxes hold one batch.
    batch_photons: u32,
}

impl PhotonTracer {
    pub fn new(
        ctx: &Arc<Context>,
        gpu: &SceneGpu,
        scene: &Scene,
        settings: &PhotonSettings,
    ) -> Result<Self> {
        let PhotonSettings {
            photons,
            max_bounces,
            seed,
            tracing,
            batch,
        } = *settings;
        tracing.validate()?;
        ensure!(photons > 0, "at least one photon is needed");
        ensure!(
            (1..=MAX_BOUNCES).contains(&max_bounces),
            "max bounces {max_bounces} is outside 1..={MAX_BOUNCES}"
        );
        ensure!(batch != Some(0), "a photon batch needs at least one photon");
        let range = ctx.limits.max_storage_buffer_range as u64;
        let batch_photons = settings.batch_photons(range);
        let record_bytes =
            batch_photons as u64 * max_bounces as u64 * std::mem::size_of::<PhotonRecord>() as u64;
        let memory = ctx.device_local_bytes();
        if record_bytes > range.min(memory) {
            bail!(
                "too many photons for the device: batches of {batch_photons} photons x {max_bounces} bounces need \
                 {:.1} MiB of records; '{}' binds at most {:.1} MiB per storage buffer and has {:.1} MiB of GPU \
                 memory (leave the batch size to photongi)",
                record_bytes as f64 / (1u64 << 20) as f64,
                ctx.info.name,
                range as f64 / (1u64 << 20) as f64,
                memory as f64 / (1u64 << 20) as f64
            );
        }

        let sources = photon_sources(scene, photons)?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let source_buffer = Buffer::with_data(
            ctx,
            "photon sources",
            bytemuck::cast_slice(&sources),
            storage,
        )?;
        let usage = storage | vk::BufferUsageFlags::TRANSFER_SRC;
        let records = Buffer::new(
            ctx,
            "photon records",
            record_bytes,
            usage,
            MemoryLocation::GpuOnly,
        )?;
        let emitted = Buffer::new(
            ctx,
            "photons emitted",
            batch_photons as u64 * std::mem::size_of::<Emitted>() as u64,
            usage,
            MemoryLocation::GpuOnly,
        )?;

        let mut bindings = SceneGpu::bindings(&[7, 8, 11]);
        bindings.extend(Impostors::bindings(IMPOSTOR_BINDING));

        // The same footprint as light_power's directional power: the disc the photons start on.
        let radius = scene.bounds.radius().max(1e-3);
        let push = Push {
            centre_footprint: scene
                .bounds
                .center()
                .extend(footprint_radius(&scene.bounds))
                .into(),
            epsilon: 1e-5 * radius,
            emitter_total: gpu.emitter_total,
            batch_end: photons,
            first_photon: 0,
            max_bounces,
            seed,
            source_count: sources.len() as u32,
            emitter_count: gpu.emitter_count,
            batch_first: 0,
        };
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                &tracing.tracer.module("photons.comp"),
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &tracing.spec(),
            )?,
            ctx: ctx.clone(),
            push,
            records,
            emitted,
            sources: source_buffer,
            settings: settings.clone(),
            batch_photons,
        })
    }

    /// Follows `scene` moved by [`SceneGpu::update`] to `gpu`: its lights' and emitters' power may have changed
    /// (a scaled emitter), and with it the photons each emits.
    pub fn update(&mut self, gpu: &SceneGpu, scene: &Scene) -> Result<()> {
        let sources = photon_sources(scene, self.settings.photons)?;
        let bytes: &[u8] = bytemuck::cast_slice(&sources);
        match bytes.len() as u64 <= self.sources.size {
            true => Buffer::overwrite(&self.ctx, "photon sources", &[(&self.sources, bytes)])?,
            false => {
                let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
                self.sources = Buffer::with_data(&self.ctx, "photon sources", bytes, storage)?;
            }
        }
        self.push.source_count = sources.len() as u32;
        self.push.emitter_total = gpu.emitter_total;
        self.push.emitter_count = gpu.emitter_count;
        Ok(())
    }

    /// Emits and traces the photons of batch `batch` (of [`PhotonTracer::batches`]); expects `impostors`
    /// rendered and ComputeSampled. Overwrites the records and emitted fluxes (earlier readers must be done);
    /// leaves both ComputeWrite.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        gpu: &SceneGpu,
        impostors: &Impostors,
        batch: u32,
    ) {
        timer.begin(cmd, "photons");
        let writes = impostors.bind(
            gpu.bind(
                DescriptorWrites::new()
                    .storage_buffer(7, &self.sources)
                    .storage_buffer(8, &self.records)
                    .storage_buffer(11, &self.emitted),
            ),
            IMPOSTOR_BINDING,
        );
        if batch > 0 {
            // Nothing reads the emitted fluxes within a frame, but each batch overwrites them.
            buffer_barrier(
                &self.ctx,
                cmd,
                &self.emitted,
                Access::ComputeWrite,
                Access::ComputeWrite,
            );
        }
        let mut push = self.push;
        let (batch_first, batch_count) = self.batch_range(batch);
        push.batch_first = batch_first;
        push.batch_end = batch_first + batch_count;
        for first in (batch_first..batch_first + batch_count).step_by(CHUNK as usize) {
            if first > batch_first {
                // Chunks write disjoint slots, but the hazard tracking sees the whole bound buffers.
                for buffer in [&self.records, &self.emitted] {
                    buffer_barrier(
                        &self.ctx,
                        cmd,
                        buffer,
                        Access::ComputeWrite,
                        Access::ComputeWrite,
                    );
                }
            }
            push.first_photon = first;
            let count = CHUNK.min(batch_first + batch_count - first);
            self.pipeline.dispatch(
                cmd,
                &writes,
                bytemuck::bytes_of(&push),
                [count, 1, 1],
                [GROUP, 1, 1],
            );
        }
        timer.end(cmd);
    }

    /// Batches that trace every photon ([`PhotonSettings::batches`]).
    pub fn batches(&self) -> u32 {
        self.settings.photons.div_ceil(self.batch_photons)
    }

    /// First photon and photon count of `batch`.
    fn batch_range(&self, batch: u32) -> (u32, u32) {
        let first = batch * self.batch_photons;
        (first, self.batch_photons.min(self.settings.photons - first))
    }

    /// The records buffer (slots of `PhotonRecord`: the batch's photons x max bounces), for the gatherers.
    pub fn records(&self) -> &Buffer {
        &self.records
    }

    /// Record slots of `batch`: its photons x max bounces.
    pub fn slots(&self, batch: u32) -> u32 {
        self.batch_range(batch).1 * self.settings.max_bounces
    }

    /// Copies back what the last submitted [`PhotonTracer::record`] wrote (waits for the copy); every photon
    /// must fit one batch.
    pub fn read(&self) -> Result<PhotonReadback> {
        ensure!(
            self.batches() == 1,
            "reading back {} photons: their records take {} batches on '{}', and only the last is kept",
            self.settings.photons,
            self.batches(),
            self.ctx.info.name
        );
        let records = self.records.read_back(Access::ComputeWrite)?;
        let emitted = self.emitted.read_back(Access::ComputeWrite)?;
        let slots = self.settings.photons as usize * self.settings.max_bounces as usize;
        let record_bytes = slots * std::mem::size_of::<PhotonRecord>();
        let emitted_bytes = self.settings.photons as usize * std::mem::size_of::<Emitted>();
        let emitted: Vec<Emitted> = bytemuck::pod_collect_to_vec(&emitted[..emitted_bytes]);
        let mut total = [0.0f64; 3];
        let (mut segments, mut fallback_segments, mut fetches) = (0u64, 0u64, 0u64);
        let mut escapes = Vec::new();
        for e in emitted {
            for (t, f) in total.iter_mut().zip(e.flux) {
                *t += f as f64;
            }
            let (traced, fallback) = e.segments();
            segments += traced;
            fallback_segments += fallback;
            fetches += e.fetches as u64;
            if e.escape_dir != [0.0; 3] {
                escapes.push((e.escape_origin.into(), e.escape_dir.into()));
            }
        }
        Ok(PhotonReadback {
            emitted_flux_total: total,
            records: bytemuck::pod_collect_to_vec(&records[..record_bytes]),
            max_bounces: self.settings.max_bounces,
            segments,
            fallback_segments,
            fetches,
            escapes,
        })
    }
}

/// What [`trace_photons`] returns.
pub struct PhotonRun {
    pub photons: PhotonReadback,
    /// GPU time of the "impostors" and "photons" passes.
    pub timings: Vec<PassTiming>,
}

/// Renders `impostors`, then emits and traces photons with `settings`, in one submission; waits and reads back.
pub fn trace_photons(
    ctx: &Arc<Context>,
    gpu: &SceneGpu,
    scene: &Scene,
    impostors: &Impostors,
    settings: &PhotonSettings,
) -> Result<PhotonRun> {
    ensure!(
        !settings.tracing.tracer.reads_pyramid() || impostors.has_pyramid(),
        "the {} tracer needs the impostors' min pyramid (Impostors::with_pyramid)",
        settings.tracing.tracer.name()
    );
    let tracer = PhotonTracer::new(ctx, gpu, scene, settings)?;
    ensure!(
        tracer.batches() == 1,
        "{} photons do not fit one batch of records on '{}' ({} photons do): use fewer photons or bounces",
        settings.photons,
        ctx.info.name,
        tracer.batch_photons
    );
    let mut timer = GpuTimer::new(ctx, 2)?;
    ctx.submit_and_wait("photons", |cmd| {
        impostors.record(cmd, &mut timer, gpu);
        impostors.make_sampled(cmd);
        tracer.record(cmd, &mut timer, gpu, impostors, 0);
        Ok(())
    })?;
    Ok(PhotonRun {
        photons: tracer.read()?,
        timings: timer.results()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn power(punctual: &[f32], emissive: f32) -> ScenePower {
        ScenePower {
            punctual: punctual.iter().map(|&p| Vec3::splat(p)).collect(),
            emissive: Vec3::splat(emissive),
            environment: Vec3::ZERO,
        }
    }

    #[test]
    fn counts_follow_power_by_largest_remainder() {
        // Shares 10 x (0.5, 0.25, 0.25): 5, 2.5, 2.5 -> the tie goes to the first.
        assert_eq!(
            photon_counts(&power(&[2.0, 1.0], 1.0), 10).unwrap(),
            vec![5, 3, 2, 0]
        );
        assert_eq!(
            photon_counts(&power(&[1.0, 0.0], 3.0), 8).unwrap(),
            vec![2, 0, 6, 0]
        );
    }

    #[test]
    fn every_light_with_power_gets_a_photon() {
        let counts = photon_counts(&power(&[1000.0, 0.001, 0.001], 0.0), 10).unwrap();
        assert_eq!(counts, vec![8, 1, 1, 0, 0]);
        assert!(photon_counts(&power(&[1.0, 1.0, 1.0], 0.0), 2).is_err());
        assert!(photon_counts(&power(&[0.0], 0.0), 10).is_err());
    }
}
