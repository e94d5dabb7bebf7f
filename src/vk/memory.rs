//! Buffers, images and samplers backed by named gpu-allocator allocations; each frees itself on drop.

use super::barrier::{buffer_barrier, image_barrier, Access};
use super::Context;
use anyhow::{ensure, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
pub use gpu_allocator::MemoryLocation;
use std::sync::{Arc, Mutex};

/// A named allocation from gpu-allocator; `what` describes the resource in the error.
fn allocate(
    ctx: &Context,
    name: &str,
    requirements: vk::MemoryRequirements,
    location: MemoryLocation,
    linear: bool,
    what: impl FnOnce() -> String,
) -> Result<Allocation> {
    let desc = AllocationCreateDesc {
        name,
        requirements,
        location,
        linear,
        allocation_scheme: AllocationScheme::GpuAllocatorManaged,
    };
    ctx.allocator()
        .allocate(&desc)
        .with_context(|| format!("allocating {}", what()))
}

pub struct Buffer {
    ctx: Arc<Context>,
    pub raw: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self> {
        // Vulkan forbids zero-sized buffers; an empty list still gets a valid (tiny) binding.
        let size = size.max(16);
        let raw = unsafe {
            ctx.device.create_buffer(
                &vk::BufferCreateInfo::default()
                    .size(size)
                    .usage(usage)
                    .sharing_mode(vk::SharingMode::EXCLUSIVE),
                None,
            )?
        };
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(raw) };
        let what = || format!("buffer '{name}' of {size} bytes");
        let allocation = match allocate(ctx, name, requirements, location, true, what) {
            Ok(a) => a,
            Err(e) => {
                unsafe { ctx.device.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        unsafe {
            ctx.device
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())?
        };
        ctx.set_name(raw, name);
        Ok(Self {
            ctx: ctx.clone(),
            raw,
            size,
            allocation: Some(allocation),
        })
    }

    /// A GPU-only buffer holding `data`, uploaded through a staging buffer; ready for any read afterwards.
    pub fn with_data(
        ctx: &Arc<Context>,
        name: &str,
        data: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> Result<Self> {
        let buffer = Self::new(
            ctx,
            name,
            data.len() as u64,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let staging = Self::staging(ctx, name, data)?;
        ctx.submit_and_wait(&format!("upload {name}"), |cmd| {
            let region = [vk::BufferCopy::default().size(data.len().max(1) as u64)];
            if !data.is_empty() {
                unsafe {
                    ctx.device
                        .cmd_copy_buffer(cmd, staging.raw, buffer.raw, &region)
                };
            }
            buffer_barrier(ctx, cmd, &buffer, Access::TransferDst, Access::AnyRead);
            Ok(())
        })?;
        Ok(buffer)
    }

    /// Overwrites the start of each GPU buffer (TRANSFER_DST usage) with its bytes, which fit, in one transfer
    /// named `name`, and waits for it. Earlier GPU work on the buffers must be done (as between frames); they are
    /// ready for any read afterwards.
    pub fn overwrite(ctx: &Arc<Context>, name: &str, writes: &[(&Buffer, &[u8])]) -> Result<()> {
        let staged = writes
            .iter()
            .map(|(buffer, data)| {
                ensure!(
                    data.len() as u64 <= buffer.size,
                    "{name}: {} bytes do not fit a buffer of {}",
                    data.len(),
                    buffer.size
                );
                Self::staging(ctx, name, data)
            })
            .collect::<Result<Vec<_>>>()?;
        ctx.submit_and_wait(name, |cmd| {
            for ((buffer, data), staging) in writes.iter().zip(&staged) {
                buffer_barrier(ctx, cmd, buffer, Access::AnyRead, Access::TransferDst);
                if !data.is_empty() {
                    let region = [vk::BufferCopy::default().size(data.len() as u64)];
                    unsafe {
                        ctx.device
                            .cmd_copy_buffer(cmd, staging.raw, buffer.raw, &region)
                    };
                }
                buffer_barrier(ctx, cmd, buffer, Access::TransferDst, Access::AnyRead);
            }
            Ok(())
        })
    }

    /// A host-visible buffer filled with `data`, the source of an upload copy.
    pub fn staging(ctx: &Arc<Context>, name: &str, data: &[u8]) -> Result<Self> {
        let mut staging = Self::new(
            ctx,
            &format!("{name} (staging)"),
            data.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.mapped_mut()?[..data.len()].copy_from_slice(data);
        Ok(staging)
    }

    /// Records zeroing the whole buffer (needs TRANSFER_DST usage; its contents before are not needed) and
    /// makes the zeros available to `next`.
    pub fn record_zero(&self, cmd: vk::CommandBuffer, next: Access) {
        let ctx = &self.ctx;
        buffer_barrier(ctx, cmd, self, Access::Undefined, Access::TransferDst);
        unsafe {
            ctx.device
                .cmd_fill_buffer(cmd, self.raw, 0, vk::WHOLE_SIZE, 0)
        };
        buffer_barrier(ctx, cmd, self, Access::TransferDst, next);
    }

    /// Readies a buffer that compute shaders add batch `batch` of a sum to with atomics: zeroed for the first
    /// batch, else the previous batch's additions made visible to the next.
    pub fn record_batch_sum(&self, cmd: vk::CommandBuffer, batch: u32) {
        match batch {
            0 => self.record_zero(cmd, Access::ComputeReadWrite),
            _ => buffer_barrier(
                &self.ctx,
                cmd,
                self,
                Access::ComputeReadWrite,
                Access::ComputeReadWrite,
            ),
        }
    }

    /// Copies a GPU buffer (needs TRANSFER_SRC usage), last used as `last`, to the host and waits for it.
    pub fn read_back(&self, last: Access) -> Result<Vec<u8>> {
        let ctx = &self.ctx;
        let readback = Self::new(
            ctx,
            "readback",
            self.size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        ctx.submit_and_wait("readback", |cmd| {
            buffer_barrier(ctx, cmd, self, last, Access::TransferSrc);
            let region = [vk::BufferCopy::default().size(self.size)];
            unsafe {
                ctx.device
                    .cmd_copy_buffer(cmd, self.raw, readback.raw, &region)
            };
            buffer_barrier(ctx, cmd, &readback, Access::TransferDst, Access::HostRead);
            Ok(())
        })?;
        Ok(readback.mapped()?[..self.size as usize].to_vec())
    }

    /// The mapped bytes of a host-visible buffer (after the GPU work that wrote it has been waited for).
    pub fn mapped(&self) -> Result<&[u8]> {
        let a = self.allocation.as_ref().expect("live allocation");
        a.mapped_slice().context("buffer is not host-visible")
    }

    pub fn mapped_mut(&mut self) -> Result<&mut [u8]> {
        let a = self.allocation.as_mut().expect("live allocation");
        a.mapped_slice_mut().context("buffer is not host-visible")
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if let Some(a) = self.allocation.take() {
            // Freeing can only fail on a foreign allocation, which cannot happen here.
            let _ = self.ctx.allocator().free(a);
        }
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
    }
}

/// What an image is: a 2D image, or an array of `layers`.
#[derive(Clone, Debug)]
pub struct ImageDesc {
    pub name: String,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    pub usage: vk::ImageUsageFlags,
}

pub struct Image {
    ctx: Arc<Context>,
    pub raw: vk::Image,
    /// A view of every layer (2D, or 2D array when there are several).
    pub view: vk::ImageView,
    pub desc: ImageDesc,
    /// Mip levels (1: the image alone).
    pub levels: u32,
    allocation: Option<Allocation>,
    /// Extra views made by [`Image::layer_view`], destroyed with the image.
    extra_views: Mutex<Vec<vk::ImageView>>,
}

impl Image {
    pub fn new(ctx: &Arc<Context>, desc: ImageDesc) -> Result<Self> {
        Self::with_levels(ctx, desc, 1)
    }

    /// Records copying level 0 of `layers` (in TRANSFER_SRC_OPTIMAL) into `buffer` from byte `offset`, layer after
    /// layer, each in rows of texels.
    pub fn record_copy_to_buffer(
        &self,
        cmd: vk::CommandBuffer,
        layers: std::ops::Range<u32>,
        buffer: &Buffer,
        offset: u64,
    ) {
        let region = [vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .base_array_layer(layers.start)
                    .layer_count(layers.len() as u32),
            )
            .image_extent(vk::Extent3D {
                width: self.desc.width,
                height: self.desc.height,
                depth: 1,
            })];
        unsafe {
            self.ctx.device.cmd_copy_image_to_buffer(
                cmd,
                self.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer.raw,
                &region,
            )
        };
    }

    /// Records clearing every layer of level 0 to zero (its contents before are not needed); leaves it ready for
    /// `next`.
    pub fn record_zero(&self, cmd: vk::CommandBuffer, next: Access) {
        let ctx = &self.ctx;
        image_barrier(ctx, cmd, self, Access::Undefined, Access::TransferDst);
        let range = vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .level_count(1)
            .layer_count(self.desc.layers);
        unsafe {
            ctx.device.cmd_clear_color_image(
                cmd,
                self.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &vk::ClearColorValue::default(),
                &[range],
            )
        };
        image_barrier(ctx, cmd, self, Access::TransferDst, next);
    }

    /// An image with `levels` mip levels (each half the size of the one before, down to 1 texel a side).
    pub fn with_levels(ctx: &Arc<Context>, desc: ImageDesc, levels: u32) -> Result<Self> {
        let limit = ctx.limits.max_image_dimension2_d;
        if desc.width == 0 || desc.height == 0 || desc.width > limit || desc.height > limit {
            anyhow::bail!(
                "image '{}' of {}x{} is outside what the device supports (1..={limit} per side)",
                desc.name,
                desc.width,
                desc.height
            );
        }
        let raw = unsafe {
            ctx.device.create_image(
                &vk::ImageCreateInfo::default()
                    .image_type(vk::ImageType::TYPE_2D)
                    .format(desc.format)
                    .extent(vk::Extent3D {
                        width: desc.width,
                        height: desc.height,
                        depth: 1,
                    })
                    .mip_levels(levels)
                    .array_layers(desc.layers)
                    .samples(vk::SampleCountFlags::TYPE_1)
                    .tiling(vk::ImageTiling::OPTIMAL)
                    .usage(desc.usage)
                    .initial_layout(vk::ImageLayout::UNDEFINED),
                None,
            )
        }
        .with_context(|| {
            format!(
                "creating image '{}' ({}x{}x{})",
                desc.name, desc.width, desc.height, desc.layers
            )
        })?;
        let requirements = unsafe { ctx.device.get_image_memory_requirements(raw) };
        let what = || format!("image '{}' ({} bytes)", desc.name, requirements.size);
        let allocation = match allocate(
            ctx,
            &desc.name,
            requirements,
            MemoryLocation::GpuOnly,
            false,
            what,
        ) {
            Ok(a) => a,
            Err(e) => {
                unsafe { ctx.device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        unsafe {
            ctx.device
                .bind_image_memory(raw, allocation.memory(), allocation.offset())?
        };
        ctx.set_name(raw, &desc.name);
        let mut image = Self {
            ctx: ctx.clone(),
            raw,
            view: vk::ImageView::null(),
            desc,
            levels,
            allocation: Some(allocation),
            extra_views: Mutex::new(Vec::new()),
        };
        let view_type = if image.desc.layers == 1 {
            vk::ImageViewType::TYPE_2D
        } else {
            vk::ImageViewType::TYPE_2D_ARRAY
        };
        image.view = image.make_view(0, image.desc.layers, view_type, "all layers")?;
        Ok(image)
    }

    fn aspect(&self) -> vk::ImageAspectFlags {
        match self.desc.format {
            vk::Format::D32_SFLOAT | vk::Format::D16_UNORM => vk::ImageAspectFlags::DEPTH,
            _ => vk::ImageAspectFlags::COLOR,
        }
    }

    /// Every layer and level of the image, for barriers.
    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange::default()
            .aspect_mask(self.aspect())
            .level_count(self.levels)
            .layer_count(self.desc.layers)
    }

    fn make_view(
        &self,
        base: u32,
        count: u32,
        view_type: vk::ImageViewType,
        what: &str,
    ) -> Result<vk::ImageView> {
        let range = vk::ImageSubresourceRange::default()
            .aspect_mask(self.aspect())
            .level_count(self.levels)
            .base_array_layer(base)
            .layer_count(count);
        let view = unsafe {
            self.ctx.device.create_image_view(
                &vk::ImageViewCreateInfo::default()
                    .image(self.raw)
                    .view_type(view_type)
                    .format(self.desc.format)
                    .subresource_range(range),
                None,
            )?
        };
        self.ctx
            .set_name(view, &format!("{} ({what})", self.desc.name));
        Ok(view)
    }

    /// A 2D-array view of `count` layers from `base` (the six faces of one cube as a multiview target; an
    /// array of any size for `sampler2DArray`).
    pub fn layer_view(&self, base: u32, count: u32) -> Result<vk::ImageView> {
        let view = self.make_view(
            base,
            count,
            vk::ImageViewType::TYPE_2D_ARRAY,
            &format!("layers {base}..{}", base + count),
        )?;
        self.extra_views.lock().expect("views lock").push(view);
        Ok(view)
    }

    /// Uploads tightly packed texels of every layer (level 0) and leaves the image ready for sampling in any
    /// shader.
    pub fn upload(&self, texels: &[u8]) -> Result<()> {
        self.upload_levels(&[texels])
    }

    /// Uploads each level's tightly packed texels of every layer (`levels[k]`: level k, layer after layer) and
    /// leaves the image ready for sampling in any shader.
    pub fn upload_levels(&self, levels: &[&[u8]]) -> Result<()> {
        let ctx = &self.ctx;
        let staging = Buffer::staging(ctx, &self.desc.name, &levels.concat())?;
        let mut offset = 0;
        let regions: Vec<vk::BufferImageCopy> = levels
            .iter()
            .enumerate()
            .map(|(level, texels)| {
                let region = self.copy_region(level as u32).buffer_offset(offset);
                offset += texels.len() as u64;
                region
            })
            .collect();
        ctx.submit_and_wait(&format!("upload {}", self.desc.name), |cmd| {
            image_barrier(ctx, cmd, self, Access::Undefined, Access::TransferDst);
            self.record_copy_regions(cmd, &staging, &regions);
            image_barrier(ctx, cmd, self, Access::TransferDst, Access::AnySampled);
            Ok(())
        })
    }

    /// The copy of every layer of mip level `level` from tightly packed texels.
    fn copy_region(&self, level: u32) -> vk::BufferImageCopy {
        vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(self.aspect())
                    .mip_level(level)
                    .layer_count(self.desc.layers),
            )
            .image_extent(vk::Extent3D {
                width: (self.desc.width >> level).max(1),
                height: (self.desc.height >> level).max(1),
                depth: 1,
            })
    }

    /// Records a copy of tightly packed texels from `buffer` into every layer of level 0 (in TransferDst).
    pub fn record_copy_from(&self, cmd: vk::CommandBuffer, buffer: &Buffer) {
        self.record_copy_regions(cmd, buffer, &[self.copy_region(0)]);
    }

    fn record_copy_regions(
        &self,
        cmd: vk::CommandBuffer,
        buffer: &Buffer,
        region: &[vk::BufferImageCopy],
    ) {
        unsafe {
            self.ctx.device.cmd_copy_buffer_to_image(
                cmd,
                buffer.raw,
                self.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                region,
            )
        };
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        unsafe {
            for view in self.extra_views.get_mut().expect("views lock").drain(..) {
                self.ctx.device.destroy_image_view(view, None);
            }
            self.ctx.device.destroy_image_view(self.view, None);
        }
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator().free(a);
        }
        unsafe { self.ctx.device.destroy_image(self.raw, None) };
    }
}

/// A sampler object, destroyed on drop.
pub struct Sampler {
    ctx: Arc<Context>,
    pub raw: vk::Sampler,
}

impl Sampler {
    pub fn new(ctx: &Arc<Context>, name: &str, info: &vk::SamplerCreateInfo) -> Result<Self> {
        let raw = unsafe { ctx.device.create_sampler(info, None)? };
        ctx.set_name(raw, name);
        Ok(Self {
            ctx: ctx.clone(),
            raw,
        })
    }

    /// Nearest texel, clamped: for distance maps, which must never be filtered.
    pub fn nearest_clamped(ctx: &Arc<Context>, name: &str) -> Result<Self> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        Self::new(ctx, name, &info)
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        unsafe { self.ctx.device.destroy_sampler(self.raw, None) };
    }
}
