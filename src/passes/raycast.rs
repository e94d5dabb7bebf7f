//! Ray casting (compute): a batch of rays traced exactly against the scene BVH, giving the closest hit of each
//! ray or whether anything blocks it. The ground truth that the impostor tracers' hits are measured against.

use super::impostors::Impostors;
use super::photons::TracerSettings;
use crate::scene::bvh::RayHit;
use crate::scene::gpu::SceneGpu;
use crate::scene::light_power::footprint_radius;
use crate::vk::{
    buffer_barrier, vk, Access, Buffer, ComputePipeline, Context, DescriptorWrites, GpuTimer,
    MemoryLocation, PassTiming,
};
use anyhow::{Context as _, Result};
use glam::Vec3;
use std::sync::Arc;

/// One ray (`Ray` of raycast.comp): hits count for t in (0, t_max), in units of `dir`, which need not be unit
/// length. `t_max` may be infinite.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Ray {
    pub origin: [f32; 3],
    pub t_max: f32,
    pub dir: [f32; 3],
    _pad: f32,
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3, t_max: f32) -> Self {
        Self {
            origin: origin.into(),
            t_max,
            dir: dir.into(),
            _pad: 0.0,
        }
    }
}

/// What a ray asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    /// The closest hit.
    Closest,
    /// Only whether anything is hit (shadow rays): `is_hit()` of the result, whose other fields are 0.
    Any,
}

/// Rays on the GPU and where their hits go: `count` [`Ray`]s in `rays`, as many [`RayHit`]s into `hits`.
pub struct RayBatch<'a> {
    pub rays: &'a Buffer,
    pub hits: &'a Buffer,
    pub count: u32,
}

/// Hits of [`RayCast::trace`], one per ray (misses have triangle [`crate::scene::bvh::MISS`]), and the GPU time.
pub struct Traced {
    pub hits: Vec<RayHit>,
    pub timing: PassTiming,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    count: u32,
    any_hit: u32,
}

const GROUP: u32 = 64;

/// One invocation per ray in rows of groups of at most the device's group count limit in x (and of fewer than
/// 2^32 invocations); the shaders index rays by row.
pub(crate) fn dispatch_rows(
    ctx: &Context,
    pipeline: &ComputePipeline,
    cmd: vk::CommandBuffer,
    writes: &DescriptorWrites,
    push: &[u8],
    count: u32,
) {
    let groups = count.div_ceil(GROUP);
    let limit = ctx.limits.max_compute_work_group_count[0].min(u32::MAX / GROUP);
    let row = groups.clamp(1, limit);
    pipeline.dispatch(
        cmd,
        writes,
        push,
        [row * GROUP, groups.div_ceil(row), 1],
        [GROUP, 1, 1],
    );
}

/// IMPOSTOR_BINDING of tracer_rays.comp.
const IMPOSTOR_BINDING: u32 = 12;

pub struct RayCast {
    pipeline: ComputePipeline,
    ctx: Arc<Context>,
    /// GPU ms of every [`RayCast::trace`] so far (0 on a device without timestamps).
    gpu_ms: std::cell::Cell<f64>,
}

impl RayCast {
    pub fn new(ctx: &Arc<Context>) -> Result<Self> {
        let bindings = SceneGpu::bindings(&[7, 8]);
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                "raycast.comp",
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &[],
            )?,
            ctx: ctx.clone(),
            gpu_ms: Default::default(),
        })
    }

    /// GPU milliseconds of all the rays this has traced.
    pub fn gpu_ms(&self) -> f64 {
        self.gpu_ms.get()
    }

    /// Expects the batch's rays readable by compute; leaves its hits ComputeWrite.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        scene: &SceneGpu,
        batch: &RayBatch,
        query: Query,
    ) {
        timer.begin(cmd, "raycast");
        let writes = scene
            .bind(DescriptorWrites::new())
            .storage_buffer(7, batch.rays)
            .storage_buffer(8, batch.hits);
        let push = Push {
            count: batch.count,
            any_hit: u32::from(query == Query::Any),
        };
        dispatch_rows(
            &self.ctx,
            &self.pipeline,
            cmd,
            &writes,
            bytemuck::bytes_of(&push),
            batch.count,
        );
        timer.end(cmd);
    }

    /// Uploads `rays`, traces them, waits and reads the hits back.
    pub fn trace(&self, scene: &SceneGpu, rays: &[Ray], query: Query) -> Result<Traced> {
        let ctx = &self.ctx;
        let count = u32::try_from(rays.len()).context("more than 2^32 rays in one batch")?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let ray_bytes: &[u8] = bytemuck::cast_slice(rays);
        let mut ray_buffer = Buffer::new(
            ctx,
            "raycast rays",
            ray_bytes.len() as u64,
            storage,
            MemoryLocation::CpuToGpu,
        )?;
        ray_buffer.mapped_mut()?[..ray_bytes.len()].copy_from_slice(ray_bytes);
        let hit_bytes = rays.len() * std::mem::size_of::<RayHit>();
        let hit_buffer = Buffer::new(
            ctx,
            "raycast hits",
            hit_bytes as u64,
            storage,
            MemoryLocation::GpuToCpu,
        )?;
        let mut timer = GpuTimer::new(ctx, 1)?;
        // Host writes before a submission are visible to it; only the hits need a barrier, for the host.
        ctx.submit_and_wait("raycast", |cmd| {
            let batch = RayBatch {
                rays: &ray_buffer,
                hits: &hit_buffer,
                count,
            };
            self.record(cmd, &mut timer, scene, &batch, query);
            buffer_barrier(
                ctx,
                cmd,
                &hit_buffer,
                Access::ComputeWrite,
                Access::HostRead,
            );
            Ok(())
        })?;
        let hits = bytemuck::cast_slice(&hit_buffer.mapped()?[..hit_bytes]).to_vec();
        let timing = timer.results()?.pop().expect("the raycast scope");
        self.gpu_ms
            .set(self.gpu_ms.get() + timing.ms.unwrap_or(0.0));
        Ok(Traced { hits, timing })
    }
}

/// Hits of [`TracerCast::trace`]: one per ray, with the impostor texels each fetched.
pub struct TracedBy {
    pub hits: Vec<RayHit>,
    pub fetches: Vec<u32>,
    pub timing: PassTiming,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TracerPush {
    count: u32,
    scene_radius: f32,
    epsilon: f32,
}

/// Rays through a photon tracer (glsl/tracer_rays.comp): each ray's first hit as photons would find it. Rays
/// are normalised; `t_max` is ignored.
pub struct TracerCast {
    pipeline: ComputePipeline,
    ctx: Arc<Context>,
}

impl TracerCast {
    pub fn new(ctx: &Arc<Context>, settings: &TracerSettings) -> Result<Self> {
        settings.validate()?;
        let mut bindings = SceneGpu::bindings(&[7, 8, 11]);
        bindings.extend(Impostors::bindings(IMPOSTOR_BINDING));
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                &settings.tracer.module("tracer_rays.comp"),
                &bindings,
                std::mem::size_of::<TracerPush>() as u32,
                &settings.spec(),
            )?,
            ctx: ctx.clone(),
        })
    }

    /// Traces `rays` against `impostors`, which must be rendered and ComputeSampled; waits for the hits.
    pub fn trace(&self, scene: &SceneGpu, impostors: &Impostors, rays: &[Ray]) -> Result<TracedBy> {
        let ctx = &self.ctx;
        let count = u32::try_from(rays.len()).context("more than 2^32 rays in one batch")?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let mut ray_buffer = Buffer::new(
            ctx,
            "tracer rays",
            std::mem::size_of_val(rays).max(16) as u64,
            storage,
            MemoryLocation::CpuToGpu,
        )?;
        let ray_bytes: &[u8] = bytemuck::cast_slice(rays);
        ray_buffer.mapped_mut()?[..ray_bytes.len()].copy_from_slice(ray_bytes);
        let hit_bytes = rays.len() * std::mem::size_of::<RayHit>();
        let output = |name: &str, bytes: usize| {
            Buffer::new(
                ctx,
                name,
                bytes.max(16) as u64,
                storage,
                MemoryLocation::GpuToCpu,
            )
        };
        let (hit_buffer, fetch_buffer) = (
            output("tracer hits", hit_bytes)?,
            output("tracer fetches", rays.len() * 4)?,
        );
        let push = TracerPush {
            count,
            scene_radius: footprint_radius(&scene.bounds),
            epsilon: 1e-5 * scene.bounds.radius().max(1e-3),
        };
        let mut timer = GpuTimer::new(ctx, 1)?;
        ctx.submit_and_wait("tracer rays", |cmd| {
            timer.begin(cmd, "tracer rays");
            let writes = impostors.bind(
                scene.bind(
                    DescriptorWrites::new()
                        .storage_buffer(7, &ray_buffer)
                        .storage_buffer(8, &hit_buffer)
                        .storage_buffer(11, &fetch_buffer),
                ),
                IMPOSTOR_BINDING,
            );
            dispatch_rows(
                ctx,
                &self.pipeline,
                cmd,
                &writes,
                bytemuck::bytes_of(&push),
                count,
            );
            timer.end(cmd);
            for buffer in [&hit_buffer, &fetch_buffer] {
                buffer_barrier(ctx, cmd, buffer, Access::ComputeWrite, Access::HostRead);
            }
            Ok(())
        })?;
        Ok(TracedBy {
            hits: bytemuck::cast_slice(&hit_buffer.mapped()?[..hit_bytes]).to_vec(),
            fetches: bytemuck::cast_slice(&fetch_buffer.mapped()?[..rays.len() * 4]).to_vec(),
            timing: timer.results()?.pop().expect("the tracer scope"),
        })
    }
}
