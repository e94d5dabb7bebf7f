//! Mirrors and glass seen by the camera (compute, glsl/specular.comp): camera rays that meet a surface with delta
//! lobes (smooth reflection, transmission) go on through the impostors with the frame's photon tracer and are
//! shaded where they land (emission, direct light, the LGV's indirect light). Writes the radiance the delta lobes
//! add, and apart the emission and sky they show after one delta event (paths of two segments, which the
//! reference counts as direct light); the composite adds the one to the pixel, the other to its `direct` layer
//! and the rest to `indirect`.

use super::direct::{bind_direct_light, direct_light_bindings};
use super::gbuffer::GBuffer;
use super::impostors::Impostors;
use super::lgv::{LgvGrid, LgvLookup};
use super::photons::{Tracer, TracerSettings};
use super::{previous_reader, screen_image, SubPixelSample};
use crate::scene::gpu::SceneGpu;
use crate::vk::{
    image_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context, DescriptorWrites,
    GpuTimer, Image, MemoryLocation,
};
use anyhow::Result;
use bytemuck::Zeroable;
use glam::Vec3;
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    grid: LgvGrid,
    eye_eps: [f32; 4],
    /// `SceneGpu::emitter_sampling`.
    emitters: [u32; 4],
    light_count: u32,
    lgv_mode: u32,
    scene_radius: f32,
    sample_index: u32,
    shadow_rays: u32,
    /// `SubPixelSample::shadow_ray_batches`.
    batches: u32,
}

/// IMPOSTOR_BINDING of specular.comp.
const IMPOSTOR_BINDING: u32 = 12;

pub struct Specular {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    /// Bound in place of an LGV when there is none.
    no_lgv: Buffer,
    /// Radiance the delta lobes add, RGBA32F.
    pub radiance: Image,
    /// The part of it that emitters and the sky give after one delta event (rgb), RGBA32F.
    pub seen_emission: Image,
    /// Punctual lights' shadows from BVH rays, not their shadow maps.
    shadow_rays: bool,
}

impl Specular {
    pub fn new(
        ctx: &Arc<Context>,
        width: u32,
        height: u32,
        tracing: &TracerSettings,
        shadow_rays: bool,
    ) -> Result<Self> {
        let mut bindings = SceneGpu::bindings(&[7]);
        bindings.extend([Binding::storage_image(11), Binding::storage_image(25)]);
        bindings.extend(Impostors::bindings(IMPOSTOR_BINDING));
        bindings.extend(direct_light_bindings());
        // The camera's paths through mirrors and glass are blind (no cube is placed to follow them): with the
        // fallback the BVH traces them all, and the exact tracer's module holds nothing else.
        let traced_by = match tracing.bvh_fallback {
            true => Tracer::Exact,
            false => tracing.tracer,
        };
        let module = traced_by.module("specular.comp");
        Ok(Self {
            shadow_rays,
            pipeline: ComputePipeline::new(
                ctx,
                &module,
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &tracing.spec(),
            )?,
            no_lgv: Buffer::new(
                ctx,
                "specular (no LGV)",
                16,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::GpuOnly,
            )?,
            radiance: screen_image(ctx, "specular radiance", width, height)?,
            seen_emission: screen_image(ctx, "specular seen emission", width, height)?,
            ctx: ctx.clone(),
        })
    }

    /// Expects the G-buffer readable by compute, `impostors` and `shadows` sampled, the `lgv` readable; leaves
    /// `radiance` and `seen_emission` ComputeWrite. `sample`: the sub-pixel sample (its emitter lights; from the second on only
    /// the refined pixels, and the previous sample's radiance was read by the composite).
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        scene: &SceneGpu,
        gbuffer: &GBuffer,
        impostors: &Impostors,
        shadows: &Impostors,
        lgv: Option<LgvLookup>,
        eye: Vec3,
        sample: SubPixelSample,
    ) {
        timer.begin(cmd, "specular");
        for image in [&self.radiance, &self.seen_emission] {
            image_barrier(
                &self.ctx,
                cmd,
                image,
                previous_reader(sample.index),
                Access::ComputeWrite,
            );
        }
        let writes = impostors
            .bind(
                scene.bind(
                    DescriptorWrites::new()
                        .storage_buffer(7, lgv.map_or(&self.no_lgv, |l| l.cells)),
                ),
                IMPOSTOR_BINDING,
            )
            .storage_image(11, self.radiance.view)
            .storage_image(25, self.seen_emission.view);
        let writes = bind_direct_light(writes, scene, gbuffer, shadows, &sample);
        let radius = scene.bounds.radius().max(1e-3);
        let push = Push {
            grid: lgv.map_or(LgvGrid::zeroed(), |l| l.grid),
            eye_eps: eye.extend(1e-5 * radius).into(),
            emitters: scene.emitter_sampling(sample.index),
            light_count: scene.light_count,
            lgv_mode: lgv.map_or(0, |l| l.mode as u32),
            scene_radius: radius * 1.01,
            sample_index: sample.index,
            shadow_rays: self.shadow_rays as u32,
            batches: sample.shadow_ray_batches,
        };
        let size = (self.radiance.desc.width, self.radiance.desc.height);
        sample.dispatch(&self.pipeline, cmd, &writes, &push, size);
        timer.end(cmd);
    }
}
