//! Direct light (compute): camera-visible emission plus every punctual light through the glTF BRDF, shadowed
//! by a BVH ray or the light's distance map with 2x2 percentage-closer filtering, and the emissive surfaces: their
//! triangles' exact unshadowed irradiance (`scene::emitters::emitter_triangles`) times the share of it that BVH
//! shadow rays to random points of them find unblocked (virtual point lights, `scene::emitters::emitter_lights`,
//! for their specular part, or for all of it past 64 triangles), not shadow maps: rays through the BVH that is
//! there anyway are exact and need no 6 x res^2 texels per light (README, "Design decisions").

use super::gbuffer::GBuffer;
use super::impostors::Impostors;
use super::{previous_reader, SubPixelSample};
use crate::scene::gpu::{
    SceneGpu, ALPHA_TRIANGLES_BINDING, BRDF_ALBEDO_BINDING, ENVIRONMENT_BINDING,
};
use crate::scene::Camera;
use crate::vk::{
    image_barrier, vk, Access, Binding, ComputePipeline, Context, DescriptorWrites, GpuTimer,
    Image, ImageDesc, Sampler,
};
use anyhow::Result;
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    /// w: ray offset off surfaces.
    eye: [f32; 4],
    /// The camera's rays for the background: forward, right and up scaled to the image plane at distance 1; w of
    /// the first two: the sample's shift in pixels.
    forward_jitter_x: [f32; 4],
    right_jitter_y: [f32; 4],
    up: [f32; 4],
    /// `SceneGpu::emitter_sampling`.
    emitters: [u32; 4],
    light_count: u32,
    sample_index: u32,
    shadow_rays: u32,
    /// `SubPixelSample::shadow_ray_batches`.
    batches: u32,
}

pub struct Direct {
    pipeline: ComputePipeline,
    /// Punctual lights' shadows from BVH rays, not their shadow maps.
    shadow_rays: bool,
    ctx: Arc<Context>,
    /// Point sampling only: distance maps must never be filtered.
    nearest: Sampler,
    /// Emission + direct light, RGBA32F.
    pub radiance: Image,
}

impl Direct {
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32, shadow_rays: bool) -> Result<Self> {
        let bindings: Vec<Binding> = (0..4)
            .map(Binding::storage_image)
            .chain([
                Binding::storage_buffer(4),
                Binding::storage_buffer(5),
                Binding::sampled(6, 1),
                Binding::sampled(7, 1),
                Binding::storage_image(8),
                Binding::storage_buffer(9),
                Binding::storage_buffer(10),
                Binding::storage_buffer(11),
                Binding::storage_buffer(12),
                Binding::storage_buffer(13),
                Binding::sampled(14, 1),
                Binding::sampled(15, 1),
                Binding::storage_buffer(ENVIRONMENT_BINDING),
                Binding::storage_buffer(ALPHA_TRIANGLES_BINDING),
                Binding::storage_buffer(BRDF_ALBEDO_BINDING),
            ])
            .collect();
        let usage = vk::ImageUsageFlags::STORAGE;
        Ok(Self {
            pipeline: ComputePipeline::new(
                ctx,
                "direct.comp",
                &bindings,
                std::mem::size_of::<Push>() as u32,
                &[],
            )?,
            shadow_rays,
            ctx: ctx.clone(),
            nearest: Sampler::nearest_clamped(ctx, "distance maps (nearest)")?,
            radiance: Image::new(
                ctx,
                ImageDesc {
                    name: "direct radiance".into(),
                    format: vk::Format::R32G32B32A32_SFLOAT,
                    width,
                    height,
                    layers: 1,
                    usage,
                },
            )?,
        })
    }

    /// Expects the G-buffer readable by compute and the distance maps sampled; leaves `radiance` ComputeWrite.
    /// `sample`: the sub-pixel sample (its emitter lights; from the second on only the refined pixels, and the
    /// previous sample's radiance was read by the composite), whose G-buffer was shifted by `jitter` pixels.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        scene: &SceneGpu,
        gbuffer: &GBuffer,
        maps: &Impostors,
        camera: &Camera,
        jitter: glam::Vec2,
        sample: SubPixelSample,
    ) {
        timer.begin(cmd, "direct");
        image_barrier(
            &self.ctx,
            cmd,
            &self.radiance,
            previous_reader(sample.index),
            Access::ComputeWrite,
        );
        let [g0, g1, g2, g3] = gbuffer.targets();
        let writes = DescriptorWrites::new()
            .storage_image(0, g0.view)
            .storage_image(1, g1.view)
            .storage_image(2, g2.view)
            .storage_image(3, g3.view)
            .storage_buffer(4, &scene.materials)
            .storage_buffer(5, &scene.lights)
            .sampled(6, &[(maps.cube_array, self.nearest.raw)])
            .sampled(7, &[(maps.ortho_array, self.nearest.raw)])
            .storage_image(8, self.radiance.view)
            .storage_buffer(9, &scene.bvh_nodes)
            .storage_buffer(10, &scene.bvh_triangles)
            .storage_buffer(11, &scene.emitter_lights)
            .storage_buffer(12, sample.refined_list)
            .storage_buffer(13, &scene.emitter_triangles)
            .sampled(
                14,
                &[(
                    scene.texture_arrays.srgb_view,
                    scene.texture_arrays.sampler.raw,
                )],
            )
            .sampled(
                15,
                &[(
                    scene.texture_arrays.linear_view,
                    scene.texture_arrays.sampler.raw,
                )],
            )
            .storage_buffer(ENVIRONMENT_BINDING, &scene.environment)
            .storage_buffer(ALPHA_TRIANGLES_BINDING, &scene.alpha_triangles)
            .storage_buffer(BRDF_ALBEDO_BINDING, &scene.brdf_albedo);
        let (width, height) = (self.radiance.desc.width, self.radiance.desc.height);
        let tan = (0.5 * camera.yfov).tan();
        let right = camera.forward.cross(camera.up) * tan * width as f32 / height as f32;
        let push = Push {
            eye: camera
                .eye
                .extend(1e-5 * scene.bounds.radius().max(1e-3))
                .into(),
            forward_jitter_x: camera.forward.extend(jitter.x).into(),
            right_jitter_y: right.extend(jitter.y).into(),
            up: (camera.up * tan).extend(0.0).into(),
            emitters: scene.emitter_sampling(sample.index),
            light_count: scene.light_count,
            sample_index: sample.index,
            shadow_rays: self.shadow_rays as u32,
            batches: sample.shadow_ray_batches,
        };
        sample.dispatch(&self.pipeline, cmd, &writes, &push, (width, height));
        timer.end(cmd);
    }
}
