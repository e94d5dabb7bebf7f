//! G-buffer raster from the camera: world position + view depth, shading normal + roughness, base colour +
//! metallic, emission + material index, each RGBA32F (read by later compute passes as storage images).

use super::{previous_reader, SubPixelSample};
use crate::scene::gpu::SceneGpu;
use crate::scene::Camera;
use crate::vk::{
    begin_rendering, image_barrier, vk, Access, Binding, Context, DescriptorWrites, GpuTimer,
    GraphicsPipeline, GraphicsPipelineDesc, Image, ImageDesc, Sampler,
};
use anyhow::Result;
use glam::{Mat4, Vec2};
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    view_projection: [[f32; 4]; 4],
    eye: [f32; 4],
    forward: [f32; 4],
    material: u32,
    normal_variance: f32,
    sample_index: u32,
    samples: u32,
}

/// Variance per axis of the box filter over a pixel, in pixels^2: the footprint geometric specular antialiasing
/// widens lobes over (Tokuyoshi and Kaplanyan's 0.25 is a Gaussian's of 0.5 pixel); each of n sub-pixel samples
/// stands for 1/n of the pixel's area.
const PIXEL_FILTER_VARIANCE: f32 = 1.0 / 12.0;

pub struct GBuffer {
    ctx: Arc<Context>,
    pipeline: GraphicsPipeline,
    /// The same for MASK and BLEND materials: it discards where their surface is not there, so the driver can no
    /// longer test depth before shading; the opaque pipeline keeps that.
    alpha_pipeline: GraphicsPipeline,
    /// The filter variance a whole pixel's lobes are widened over, each of n samples' over 1 / n of it (0: no
    /// specular antialiasing).
    pixel_variance: f32,
    pub position_depth: Image,
    pub normal_roughness: Image,
    pub base_metallic: Image,
    pub emission_material: Image,
    depth: Image,
    /// White 1x1 texture bound to the texture slots a material does not use.
    placeholder: (Image, Sampler),
}

impl GBuffer {
    /// Targets of `width` x `height`; with `specular_aa`, lobes widened over each sample's share of the pixel.
    pub fn new(ctx: &Arc<Context>, width: u32, height: u32, specular_aa: bool) -> Result<Self> {
        let target = |name: &str, format| {
            let usage = if format == vk::Format::D32_SFLOAT {
                // Later sub-pixel samples start from a depth copied from the refined pixels' mask.
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_DST
            } else {
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::STORAGE
            };
            Image::new(
                ctx,
                ImageDesc {
                    name: name.into(),
                    format,
                    width,
                    height,
                    layers: 1,
                    usage,
                },
            )
        };
        let rgba = vk::Format::R32G32B32A32_SFLOAT;
        let placeholder = Image::new(
            ctx,
            ImageDesc {
                name: "placeholder texture".into(),
                format: vk::Format::R8G8B8A8_UNORM,
                width: 1,
                height: 1,
                layers: 1,
                usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            },
        )?;
        placeholder.upload(&[255; 4])?;
        let placeholder = (
            placeholder,
            Sampler::nearest_clamped(ctx, "placeholder sampler")?,
        );
        let pipeline = |name, alpha_tested: bool| {
            GraphicsPipeline::new(
                ctx,
                &GraphicsPipelineDesc {
                    name,
                    vertex_shader: "gbuffer.vert",
                    fragment_shader: "gbuffer.frag",
                    vertex_stride: std::mem::size_of::<crate::scene::Vertex>() as u32,
                    attributes: &[
                        (0, vk::Format::R32G32B32_SFLOAT, 0),
                        (1, vk::Format::R32G32B32_SFLOAT, 12),
                        (2, vk::Format::R32G32_SFLOAT, 24),
                        (3, vk::Format::R32G32B32A32_SFLOAT, 36),
                        (4, vk::Format::R32G32B32A32_SFLOAT, 52),
                        (5, vk::Format::R32G32_SFLOAT, 68),
                    ],
                    color_formats: &[rgba; 4],
                    depth_format: Some(vk::Format::D32_SFLOAT),
                    bindings: &[
                        Binding::storage_buffer(0),
                        Binding::sampled(1, 1),
                        Binding::sampled(2, 1),
                        Binding::sampled(3, 1),
                        Binding::sampled(4, 1),
                    ],
                    push_bytes: std::mem::size_of::<Push>() as u32,
                    spec: &[u32::from(alpha_tested)],
                    additive: false,
                },
            )
        };
        Ok(Self {
            ctx: ctx.clone(),
            pipeline: pipeline("gbuffer", false)?,
            alpha_pipeline: pipeline("gbuffer (alpha-tested)", true)?,
            pixel_variance: match specular_aa {
                true => PIXEL_FILTER_VARIANCE,
                false => 0.0,
            },
            position_depth: target("gbuffer position+depth", rgba)?,
            normal_roughness: target("gbuffer normal+roughness", rgba)?,
            base_metallic: target("gbuffer base colour+metallic", rgba)?,
            emission_material: target("gbuffer emission+material", rgba)?,
            depth: target("gbuffer depth", vk::Format::D32_SFLOAT)?,
            placeholder,
        })
    }

    pub fn targets(&self) -> [&Image; 4] {
        [
            &self.position_depth,
            &self.normal_roughness,
            &self.base_metallic,
            &self.emission_material,
        ]
    }

    /// Rasterises the scene, one draw per material, with the image shifted by `jitter` pixels (each pixel sampled
    /// at its centre - `jitter`): sub-pixel sample `sample` of the frame (from the second on only the pixels the
    /// first sample's composite refines, and the previous sample's targets were read by compute passes; expects
    /// `sample.refined` readable by transfers). Leaves the four targets in ColorAttachmentWrite.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        scene: &SceneGpu,
        camera: &Camera,
        jitter: Vec2,
        sample: SubPixelSample,
    ) {
        timer.begin(cmd, "gbuffer");
        let ctx = &self.ctx;
        for image in self.targets() {
            image_barrier(
                ctx,
                cmd,
                image,
                previous_reader(sample.index),
                Access::ColorAttachmentWrite,
            );
        }
        // From the second sample on the depth starts as `sample.refined` (composite.comp writes the bits of 1.0
        // where a pixel is refined, 0 elsewhere): every fragment of the other pixels fails the depth test before
        // it is shaded, and their targets keep what the passes after them do not read.
        let depth_clear = match sample.index {
            0 => {
                image_barrier(
                    ctx,
                    cmd,
                    &self.depth,
                    Access::Undefined,
                    Access::DepthAttachmentWrite,
                );
                Some(1.0)
            }
            _ => {
                image_barrier(
                    ctx,
                    cmd,
                    &self.depth,
                    Access::DepthAttachmentWrite,
                    Access::TransferDst,
                );
                self.depth.record_copy_from(cmd, sample.refined);
                image_barrier(
                    ctx,
                    cmd,
                    &self.depth,
                    Access::TransferDst,
                    Access::DepthAttachmentWrite,
                );
                None
            }
        };
        let extent = vk::Extent2D {
            width: self.depth.desc.width,
            height: self.depth.desc.height,
        };
        let colors = self.targets().map(|image| (image.view, Some([0.0; 4])));
        let aspect = extent.width as f32 / extent.height as f32;
        // A shift of the clip-space image plane: x_ndc += 2 jitter.x / width (pixels are 2 / width wide in NDC).
        let size = Vec2::new(extent.width as f32, extent.height as f32);
        let shift = Mat4::from_translation((2.0 * jitter / size).extend(0.0));
        let mut push = Push {
            view_projection: (shift * camera.projection(aspect) * camera.view()).to_cols_array_2d(),
            eye: camera.eye.extend(1.0).into(),
            forward: camera.forward.extend(0.0).into(),
            material: 0,
            normal_variance: self.pixel_variance / sample.count as f32,
            sample_index: sample.index,
            samples: sample.count,
        };
        unsafe {
            begin_rendering(
                ctx,
                cmd,
                extent,
                &colors,
                Some((self.depth.view, depth_clear)),
            );
            ctx.device
                .cmd_bind_vertex_buffers(cmd, 0, &[scene.vertices.raw], &[0]);
            ctx.device
                .cmd_bind_index_buffer(cmd, scene.indices.raw, 0, vk::IndexType::UINT32);
            let mut bound = None;
            for draw in &scene.draws {
                push.material = draw.material;
                // No dynamic indexing of sampler arrays on every device (lavapipe): push this material's textures.
                let mut writes = DescriptorWrites::new().storage_buffer(0, &scene.materials);
                for (slot, texture) in scene.material_textures[draw.material as usize]
                    .iter()
                    .enumerate()
                {
                    let bound = match texture {
                        Some(t) => (
                            scene.textures[*t as usize].view,
                            scene.samplers[*t as usize].raw,
                        ),
                        None => (self.placeholder.0.view, self.placeholder.1.raw),
                    };
                    writes = writes.sampled(slot as u32 + 1, &[bound]);
                }
                let pipeline = match draw.alpha_tested {
                    true => &self.alpha_pipeline,
                    false => &self.pipeline,
                };
                if bound == Some(draw.alpha_tested) {
                    pipeline.push_descriptors(cmd, &writes);
                    pipeline.push_constants(cmd, bytemuck::bytes_of(&push));
                } else {
                    pipeline.bind(cmd, &writes, bytemuck::bytes_of(&push), extent);
                    bound = Some(draw.alpha_tested);
                }
                ctx.device
                    .cmd_draw_indexed(cmd, draw.index_count, 1, draw.first_index, 0, 0);
            }
            ctx.device.cmd_end_rendering(cmd);
        }
        timer.end(cmd);
    }
}
