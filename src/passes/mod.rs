//! One file per GPU pass. Each pass owns its pipelines and the images it writes, records its commands inside
//! a timer scope, and leaves the barriers between passes to `frame.rs`, which states every hand-over.

pub mod composite;
pub mod direct;
pub mod gbuffer;
pub mod impostor_pyramid;
pub mod impostors;
pub mod lgv;
pub mod lgv_density;
pub mod pathtrace;
pub mod photons;
pub mod raycast;
pub mod specular;
pub mod splat;
pub mod sslgv;

use crate::vk::{vk, Access, Buffer, ComputePipeline, Context, DescriptorWrites, Image, ImageDesc};
use std::sync::Arc;

/// The sub-pixel sample a screen pass records (`crate::frame::sub_pixel_offsets`): its index (0: the pixel's
/// centre, which alone stands for every pixel not refined), the frame's sample count, and the pixels that take the
/// samples after the first, written by the composite with the first sample: as a mask (one u32 per pixel, the
/// G-buffer's depth) and as a list (glsl/common/refined_pixels.glsl) over which the later samples' compute passes
/// are dispatched.
#[derive(Clone, Copy)]
pub struct SubPixelSample<'a> {
    pub index: u32,
    pub count: u32,
    /// Batches of shadow rays in penumbrae (glsl/common/direct_light.glsl `direct_light`'s `batches`):
    /// [`crate::frame::FrameSettings::penumbra_batches`] at the first sample, which alone stands for a pixel out of
    /// edges; one at the later ones.
    pub shadow_ray_batches: u32,
    pub refined: &'a Buffer,
    pub refined_list: &'a Buffer,
}

impl SubPixelSample<'_> {
    /// Whether this is the frame's last sample.
    pub fn is_last(&self) -> bool {
        self.index + 1 == self.count
    }

    /// Dispatches a screen pass (local size 8 x 8) of this sample: over a `width` x `height` image at the first,
    /// over the list of refined pixels after it.
    pub fn dispatch<P: bytemuck::Pod>(
        &self,
        pipeline: &ComputePipeline,
        cmd: vk::CommandBuffer,
        writes: &DescriptorWrites,
        push: &P,
        (width, height): (u32, u32),
    ) {
        let push = bytemuck::bytes_of(push);
        match self.index {
            0 => pipeline.dispatch_pixels(cmd, writes, push, width, height),
            _ => pipeline.dispatch_indirect(cmd, writes, push, self.refined_list),
        }
    }
}

/// How a screen target that every sub-pixel sample rewrites was last used before `sample` writes it: nothing
/// before the first sample, the composite's compute reads after each.
pub fn previous_reader(sample: u32) -> Access {
    match sample {
        0 => Access::Undefined,
        _ => Access::ComputeRead,
    }
}

/// A screen-sized RGBA32F storage image that a compute pass writes and a later one reads (one layer).
pub fn screen_image(
    ctx: &Arc<Context>,
    name: &str,
    width: u32,
    height: u32,
) -> anyhow::Result<Image> {
    Image::new(
        ctx,
        ImageDesc {
            name: name.into(),
            format: vk::Format::R32G32B32A32_SFLOAT,
            width,
            height,
            layers: 1,
            usage: vk::ImageUsageFlags::STORAGE,
        },
    )
}
