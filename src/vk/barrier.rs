//! Synchronization2 barriers described by what the previous and the next use of a resource are.

use super::{Buffer, Context, Image};
use ash::vk;

/// One way a pass touches a resource: the pipeline stage, the memory access and (for images) the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Contents are not needed (first use, or about to be overwritten entirely).
    Undefined,
    ComputeRead,
    ComputeWrite,
    ComputeReadWrite,
    /// A storage image or buffer read by fragment shaders.
    FragmentRead,
    ColorAttachmentWrite,
    DepthAttachmentWrite,
    FragmentSampled,
    ComputeSampled,
    /// Sampled by any shader stage (uploaded textures).
    AnySampled,
    /// Vertex and index fetch.
    VertexInput,
    /// Any later read by any stage (uploaded buffers).
    AnyRead,
    TransferSrc,
    TransferDst,
    HostRead,
}

impl Access {
    pub fn stage(self) -> vk::PipelineStageFlags2 {
        use vk::PipelineStageFlags2 as S;
        match self {
            Access::Undefined => S::NONE,
            Access::ComputeRead
            | Access::ComputeWrite
            | Access::ComputeReadWrite
            | Access::ComputeSampled => S::COMPUTE_SHADER,
            Access::FragmentRead | Access::FragmentSampled => S::FRAGMENT_SHADER,
            Access::ColorAttachmentWrite => S::COLOR_ATTACHMENT_OUTPUT,
            Access::DepthAttachmentWrite => S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS,
            Access::AnySampled | Access::AnyRead => S::ALL_COMMANDS,
            Access::VertexInput => S::VERTEX_INPUT,
            Access::TransferSrc | Access::TransferDst => S::ALL_TRANSFER,
            Access::HostRead => S::HOST,
        }
    }

    pub fn access(self) -> vk::AccessFlags2 {
        use vk::AccessFlags2 as A;
        match self {
            Access::Undefined => A::NONE,
            Access::ComputeRead | Access::FragmentRead => A::SHADER_STORAGE_READ,
            Access::ComputeWrite => A::SHADER_STORAGE_WRITE,
            Access::ComputeReadWrite => A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
            Access::ColorAttachmentWrite => A::COLOR_ATTACHMENT_WRITE | A::COLOR_ATTACHMENT_READ,
            Access::DepthAttachmentWrite => {
                A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_READ
            }
            Access::FragmentSampled | Access::ComputeSampled | Access::AnySampled => {
                A::SHADER_SAMPLED_READ
            }
            Access::VertexInput => A::VERTEX_ATTRIBUTE_READ | A::INDEX_READ,
            Access::AnyRead => A::MEMORY_READ,
            Access::TransferSrc => A::TRANSFER_READ,
            Access::TransferDst => A::TRANSFER_WRITE,
            Access::HostRead => A::HOST_READ,
        }
    }

    pub fn layout(self) -> vk::ImageLayout {
        use vk::ImageLayout as L;
        match self {
            Access::Undefined => L::UNDEFINED,
            Access::ComputeRead
            | Access::ComputeWrite
            | Access::ComputeReadWrite
            | Access::FragmentRead => L::GENERAL,
            Access::ColorAttachmentWrite => L::COLOR_ATTACHMENT_OPTIMAL,
            Access::DepthAttachmentWrite => L::DEPTH_ATTACHMENT_OPTIMAL,
            Access::FragmentSampled | Access::ComputeSampled | Access::AnySampled => {
                L::SHADER_READ_ONLY_OPTIMAL
            }
            Access::TransferSrc => L::TRANSFER_SRC_OPTIMAL,
            Access::TransferDst => L::TRANSFER_DST_OPTIMAL,
            Access::VertexInput | Access::AnyRead | Access::HostRead => L::GENERAL,
        }
    }
}

/// Makes the `prev` use of `buffer` available and visible to its `next` use.
pub fn buffer_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    buffer: &Buffer,
    prev: Access,
    next: Access,
) {
    let barrier = [vk::BufferMemoryBarrier2::default()
        .src_stage_mask(prev.stage())
        .src_access_mask(prev.access())
        .dst_stage_mask(next.stage())
        .dst_access_mask(next.access())
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(buffer.raw)
        .size(vk::WHOLE_SIZE)];
    unsafe {
        ctx.device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().buffer_memory_barriers(&barrier),
        )
    };
}

/// Orders the `prev` use of every layer of `image` before its `next` use, with the layout transition.
pub fn image_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    image: &Image,
    prev: Access,
    next: Access,
) {
    let barrier = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(prev.stage())
        .src_access_mask(prev.access())
        .dst_stage_mask(next.stage())
        .dst_access_mask(next.access())
        .old_layout(prev.layout())
        .new_layout(next.layout())
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image.raw)
        .subresource_range(image.full_range())];
    unsafe {
        ctx.device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&barrier),
        )
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_accesses_carry_write_flags_and_reads_do_not() {
        use vk::AccessFlags2 as A;
        let writes = A::SHADER_STORAGE_WRITE
            | A::COLOR_ATTACHMENT_WRITE
            | A::DEPTH_STENCIL_ATTACHMENT_WRITE
            | A::TRANSFER_WRITE;
        for a in [
            Access::ComputeWrite,
            Access::ComputeReadWrite,
            Access::ColorAttachmentWrite,
            Access::DepthAttachmentWrite,
            Access::TransferDst,
        ] {
            assert!(a.access().intersects(writes), "{a:?}");
        }
        for a in [
            Access::ComputeRead,
            Access::FragmentSampled,
            Access::ComputeSampled,
            Access::TransferSrc,
            Access::HostRead,
            Access::AnyRead,
        ] {
            assert!(!a.access().intersects(writes), "{a:?}");
        }
    }

    #[test]
    fn storage_accesses_use_the_general_layout_and_sampling_the_read_only_one() {
        assert_eq!(Access::ComputeReadWrite.layout(), vk::ImageLayout::GENERAL);
        assert_eq!(
            Access::ComputeSampled.layout(),
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
        );
        assert_eq!(
            Access::DepthAttachmentWrite.layout(),
            vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL
        );
    }
}
