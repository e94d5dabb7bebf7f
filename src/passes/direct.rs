//! Direct light (compute): camera-visible emission plus every punctual light through the glTF BRDF, shadowed
//! by a BVH ray or the light's distance map with 2x2 percentage-closer filtering, and the emissive surfaces: their
//! triangles' exact unshadowed irradiance (`scene::emitters::emitter_triangles`) times the share of it that BVH
//! shadow rays to random points of them find unblocked (virtual point lights, `scene::emitters::emitter_lights`,
//! for their specular part, or for all of it past 64 triangles), not shadow maps: rays through the BVH that is
//! there anyway are exact and need no 6 x res^2 texels per light (README, "Design decisions").

use super::gbuffer::GBuffer;
use super::impostors::Impostors;
use super::{previous_reader, screen_image, SubPixelSample};
use crate::scene::gpu::SceneGpu;
use crate::scene::Camera;
use crate::vk::{
    image_barrier, vk, Access, Binding, ComputePipeline, Context, DescriptorWrites, GpuTimer, Image,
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

/// The bindings of what glsl/common/direct_light.glsl reads besides the scene (SceneGpu::bind's) in the screen
/// passes that light their pixels with it (direct.comp, specular.comp): the emitter lights at 8, the lights'
/// distance maps at 17-18, the G-buffer at 19-22, the refined pixels' list at 23, the emitter triangles at 24.
pub fn direct_light_bindings() -> Vec<Binding> {
    let mut bindings = vec![Binding::storage_buffer(8)];
    bindings.extend([Binding::sampled(17, 1), Binding::sampled(18, 1)]);
    bindings.extend((19..23).map(Binding::storage_image));
    bindings.extend([Binding::storage_buffer(23), Binding::storage_buffer(24)]);
    bindings
}

/// `writes` plus [`direct_light_bindings`]' resources for sub-pixel sample `sample`.
pub fn bind_direct_light(
    writes: DescriptorWrites,
    scene: &SceneGpu,
    gbuffer: &GBuffer,
    maps: &Impostors,
    sample: &SubPixelSample,
) -> DescriptorWrites {
    let [g0, g1, g2, g3] = gbuffer.targets();
    writes
        .storage_buffer(8, &scene.emitter_lights)
        .sampled(17, &[(maps.cube_array, maps.sampler())])
        .sampled(18, &[(maps.ortho_array, maps.sampler())])
        .storage_image(19, g0.view)
        .storage_image(20, g1.view)
        .storage_image(21, g2.view)
        .storage_image(22, g3.view)
        .storage_buffer(23, sample.refined_list)
        .storage_buffer(24, &scene.emitter_triangles)
}

pub struct Direct {
    pipeline: ComputePipeline,
    /// Punctual lights' shadows from BVH rays, not their shadow maps.
    shadow_rays: bool,
    ctx: Arc<Context>,
    /// Emission + direct light, RGBA32F.
    pub radiance: Image,
}

impl Direct {
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32, shadow_rays: bool) -> Result<Self> {
        let mut bindings = SceneGpu::bindings(&[]);
        bindings.push(Binding::storage_image(11));
        bindings.extend(direct_light_bindings());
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
            radiance: screen_image(ctx, "direct radiance", width, height)?,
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
        let writes = bind_direct_light(
            scene.bind(DescriptorWrites::new()),
            scene,
            gbuffer,
            maps,
            &sample,
        )
        .storage_image(11, self.radiance.view);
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
