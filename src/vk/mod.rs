//! The thin ash layer (docs/ARCHITECTURE.md "The thin Vulkan layer"): instance and device with checked features,
//! named gpu-allocator memory, sync2 barriers from an [`Access`] enum, one queue with a timeline semaphore, GPU
//! timers, debug messages. Nothing outside this module calls ash directly except to record commands inside a pass.

mod barrier;
mod context;
mod debug;
mod memory;
mod pipeline;
mod pipeline_cache;
pub mod shaders;
mod timer;

pub use ash::vk;
pub use barrier::{buffer_barrier, image_barrier, Access};
pub use context::{Context, ContextOptions, DeviceInfo};
pub use debug::MessageCounts;
pub use memory::{Buffer, Image, ImageDesc, MemoryLocation, Sampler};
pub use pipeline::{
    begin_rendering, Binding, ComputePipeline, DescriptorWrites, GraphicsPipeline,
    GraphicsPipelineDesc,
};
pub use timer::{GpuTimer, PassTiming};
