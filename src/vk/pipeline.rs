//! Compute and graphics pipelines over one push-descriptor set and a push-constant block, and the descriptor
//! writes a pass pushes before it dispatches or draws.

use super::{shaders, Buffer, Context};
use anyhow::Result;
use ash::vk;
use std::sync::Arc;

/// One binding of a pass's descriptor set.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    pub binding: u32,
    pub kind: vk::DescriptorType,
    pub count: u32,
}

impl Binding {
    pub fn storage_buffer(binding: u32) -> Self {
        Self {
            binding,
            kind: vk::DescriptorType::STORAGE_BUFFER,
            count: 1,
        }
    }
    pub fn storage_image(binding: u32) -> Self {
        Self {
            binding,
            kind: vk::DescriptorType::STORAGE_IMAGE,
            count: 1,
        }
    }
    pub fn sampled(binding: u32, count: u32) -> Self {
        Self {
            binding,
            kind: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            count,
        }
    }
}

/// Set layout, pipeline layout and pipeline; destroyed together.
struct PipelineParts {
    ctx: Arc<Context>,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
}

impl PipelineParts {
    fn layouts(
        ctx: &Arc<Context>,
        name: &str,
        bindings: &[Binding],
        push_bytes: u32,
        stages: vk::ShaderStageFlags,
    ) -> Result<(vk::DescriptorSetLayout, vk::PipelineLayout)> {
        let vk_bindings: Vec<_> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.kind)
                    .descriptor_count(b.count)
                    .stage_flags(stages)
            })
            .collect();
        let set_layout = unsafe {
            ctx.device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default()
                    .flags(vk::DescriptorSetLayoutCreateFlags::PUSH_DESCRIPTOR_KHR)
                    .bindings(&vk_bindings),
                None,
            )?
        };
        ctx.set_name(set_layout, name);
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(stages)
            .size(push_bytes)];
        let set_layouts = [set_layout];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_bytes > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        let layout = unsafe { ctx.device.create_pipeline_layout(&info, None)? };
        ctx.set_name(layout, name);
        Ok((set_layout, layout))
    }
}

impl Drop for PipelineParts {
    fn drop(&mut self) {
        unsafe {
            self.ctx.device.destroy_pipeline(self.pipeline, None);
            self.ctx.device.destroy_pipeline_layout(self.layout, None);
            self.ctx
                .device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// Specialization constants 0..n of every stage, all u32.
struct Specialization {
    entries: Vec<vk::SpecializationMapEntry>,
    data: Vec<u8>,
}

impl Specialization {
    fn new(values: &[u32]) -> Self {
        let entries = (0..values.len() as u32)
            .map(|i| {
                vk::SpecializationMapEntry::default()
                    .constant_id(i)
                    .offset(i * 4)
                    .size(4)
            })
            .collect();
        Self {
            entries,
            data: bytemuck::cast_slice(values).to_vec(),
        }
    }
    fn info(&self) -> vk::SpecializationInfo<'_> {
        vk::SpecializationInfo::default()
            .map_entries(&self.entries)
            .data(&self.data)
    }
}

pub struct ComputePipeline {
    parts: PipelineParts,
}

impl ComputePipeline {
    /// A pipeline of the embedded compute shader `shader`, with specialization constants `spec` (ids 0..).
    pub fn new(
        ctx: &Arc<Context>,
        shader: &str,
        bindings: &[Binding],
        push_bytes: u32,
        spec: &[u32],
    ) -> Result<Self> {
        let (set_layout, layout) = PipelineParts::layouts(
            ctx,
            shader,
            bindings,
            push_bytes,
            vk::ShaderStageFlags::COMPUTE,
        )?;
        let module = shaders::create_module(ctx, shader)?;
        let specialization = Specialization::new(spec);
        let spec_info = specialization.info();
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec_info);
        let created = unsafe {
            ctx.device.create_compute_pipelines(
                ctx.pipeline_cache(),
                &[vk::ComputePipelineCreateInfo::default()
                    .stage(stage)
                    .layout(layout)],
                None,
            )
        };
        unsafe { ctx.device.destroy_shader_module(module, None) };
        let pipeline = created
            .map_err(|(_, e)| anyhow::anyhow!("creating compute pipeline '{shader}': {e}"))?[0];
        ctx.set_name(pipeline, shader);
        Ok(Self {
            parts: PipelineParts {
                ctx: ctx.clone(),
                set_layout,
                layout,
                pipeline,
            },
        })
    }

    /// Binds the pipeline, pushes `writes` and `push` constants, and dispatches enough groups of
    /// `group` invocations to cover `extent`.
    pub fn dispatch(
        &self,
        cmd: vk::CommandBuffer,
        writes: &DescriptorWrites,
        push: &[u8],
        extent: [u32; 3],
        group: [u32; 3],
    ) {
        self.bind(cmd, writes, push);
        unsafe {
            self.parts.ctx.device.cmd_dispatch(
                cmd,
                extent[0].div_ceil(group[0]),
                extent[1].div_ceil(group[1]),
                extent[2].div_ceil(group[2]),
            );
        }
    }

    /// Binds the pipeline and pushes `writes` and `push` constants.
    fn bind(&self, cmd: vk::CommandBuffer, writes: &DescriptorWrites, push: &[u8]) {
        let ctx = &self.parts.ctx;
        unsafe {
            ctx.device
                .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.parts.pipeline);
            writes.push(ctx, cmd, vk::PipelineBindPoint::COMPUTE, self.parts.layout);
            if !push.is_empty() {
                ctx.device.cmd_push_constants(
                    cmd,
                    self.parts.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    push,
                );
            }
        }
    }
}

impl ComputePipeline {
    /// [`ComputePipeline::dispatch`] over a `width` x `height` image in groups of 8 x 8.
    pub fn dispatch_pixels(
        &self,
        cmd: vk::CommandBuffer,
        writes: &DescriptorWrites,
        push: &[u8],
        width: u32,
        height: u32,
    ) {
        self.dispatch(cmd, writes, push, [width, height, 1], [8, 8, 1]);
    }

    /// [`ComputePipeline::dispatch`] with the workgroup counts read from the first 3 u32 of `args` on the device.
    pub fn dispatch_indirect(
        &self,
        cmd: vk::CommandBuffer,
        writes: &DescriptorWrites,
        push: &[u8],
        args: &Buffer,
    ) {
        self.bind(cmd, writes, push);
        unsafe {
            self.parts
                .ctx
                .device
                .cmd_dispatch_indirect(cmd, args.raw, 0)
        };
    }
}

/// What a raster pipeline is made of.
pub struct GraphicsPipelineDesc<'a> {
    pub name: &'a str,
    pub vertex_shader: &'a str,
    pub fragment_shader: &'a str,
    pub vertex_stride: u32,
    /// (location, format, offset) of each vertex attribute of binding 0.
    pub attributes: &'a [(u32, vk::Format, u32)],
    pub color_formats: &'a [vk::Format],
    pub depth_format: Option<vk::Format>,
    pub bindings: &'a [Binding],
    pub push_bytes: u32,
    pub spec: &'a [u32],
    /// Colour outputs are added to the targets (ONE + ONE) instead of replacing them.
    pub additive: bool,
}

pub struct GraphicsPipeline {
    parts: PipelineParts,
}

impl GraphicsPipeline {
    /// Triangle lists, no culling (both faces of every surface reflect, as the reference assumes), depth test
    /// less, dynamic viewport and scissor.
    pub fn new(ctx: &Arc<Context>, desc: &GraphicsPipelineDesc) -> Result<Self> {
        let stages_flags = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let (set_layout, layout) =
            PipelineParts::layouts(ctx, desc.name, desc.bindings, desc.push_bytes, stages_flags)?;
        let vs = shaders::create_module(ctx, desc.vertex_shader)?;
        let fs = shaders::create_module(ctx, desc.fragment_shader);
        let fs = match fs {
            Ok(fs) => fs,
            Err(e) => {
                unsafe { ctx.device.destroy_shader_module(vs, None) };
                return Err(e);
            }
        };
        let specialization = Specialization::new(desc.spec);
        let spec_info = specialization.info();
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(vs)
                .name(c"main")
                .specialization_info(&spec_info),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fs)
                .name(c"main")
                .specialization_info(&spec_info),
        ];
        // Without attributes the vertex shader pulls its data itself (gl_VertexIndex): no vertex buffer.
        let vertex_bindings: &[_] = if desc.attributes.is_empty() {
            &[]
        } else {
            &[vk::VertexInputBindingDescription::default()
                .binding(0)
                .stride(desc.vertex_stride)
                .input_rate(vk::VertexInputRate::VERTEX)]
        };
        let attributes: Vec<_> = desc
            .attributes
            .iter()
            .map(|&(location, format, offset)| {
                vk::VertexInputAttributeDescription::default()
                    .location(location)
                    .binding(0)
                    .format(format)
                    .offset(offset)
            })
            .collect();
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(vertex_bindings)
            .vertex_attribute_descriptions(&attributes);
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(vk::CullModeFlags::NONE)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_format.is_some())
            .depth_write_enable(desc.depth_format.is_some())
            .depth_compare_op(vk::CompareOp::LESS);
        let blend_attachments: Vec<_> = desc
            .color_formats
            .iter()
            .map(|_| {
                let state = vk::PipelineColorBlendAttachmentState::default()
                    .color_write_mask(vk::ColorComponentFlags::RGBA);
                if desc.additive {
                    state
                        .blend_enable(true)
                        .src_color_blend_factor(vk::BlendFactor::ONE)
                        .dst_color_blend_factor(vk::BlendFactor::ONE)
                        .color_blend_op(vk::BlendOp::ADD)
                        .src_alpha_blend_factor(vk::BlendFactor::ONE)
                        .dst_alpha_blend_factor(vk::BlendFactor::ONE)
                        .alpha_blend_op(vk::BlendOp::ADD)
                } else {
                    state
                }
            })
            .collect();
        let blend =
            vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(desc.color_formats)
            .depth_attachment_format(desc.depth_format.unwrap_or(vk::Format::UNDEFINED));
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout)
            .push_next(&mut rendering);
        let created = unsafe {
            ctx.device
                .create_graphics_pipelines(ctx.pipeline_cache(), &[info], None)
        };
        unsafe {
            ctx.device.destroy_shader_module(vs, None);
            ctx.device.destroy_shader_module(fs, None);
        }
        let pipeline = created
            .map_err(|(_, e)| anyhow::anyhow!("creating graphics pipeline '{}': {e}", desc.name))?
            [0];
        ctx.set_name(pipeline, desc.name);
        Ok(Self {
            parts: PipelineParts {
                ctx: ctx.clone(),
                set_layout,
                layout,
                pipeline,
            },
        })
    }

    /// Binds the pipeline, its descriptors and push constants, and sets a full-extent viewport and scissor.
    pub fn bind(
        &self,
        cmd: vk::CommandBuffer,
        writes: &DescriptorWrites,
        push: &[u8],
        extent: vk::Extent2D,
    ) {
        let ctx = &self.parts.ctx;
        unsafe {
            ctx.device
                .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.parts.pipeline);
            writes.push(ctx, cmd, vk::PipelineBindPoint::GRAPHICS, self.parts.layout);
            if !push.is_empty() {
                self.push_constants(cmd, push);
            }
            let viewport = vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: extent.width as f32,
                height: extent.height as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            };
            ctx.device.cmd_set_viewport(cmd, 0, &[viewport]);
            ctx.device.cmd_set_scissor(
                cmd,
                0,
                &[vk::Rect2D {
                    offset: vk::Offset2D::default(),
                    extent,
                }],
            );
        }
    }

    /// Replaces the pushed descriptors between draws.
    pub fn push_descriptors(&self, cmd: vk::CommandBuffer, writes: &DescriptorWrites) {
        writes.push(
            &self.parts.ctx,
            cmd,
            vk::PipelineBindPoint::GRAPHICS,
            self.parts.layout,
        );
    }

    /// Updates the push constants between draws.
    pub fn push_constants(&self, cmd: vk::CommandBuffer, push: &[u8]) {
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        unsafe {
            self.parts
                .ctx
                .device
                .cmd_push_constants(cmd, self.parts.layout, stages, 0, push)
        };
    }
}

/// Begins dynamic rendering into `colors` (each cleared to its value, or kept as it is with `None`) and
/// `depth` (cleared to its value, or kept with `None`; not stored).
pub fn begin_rendering(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    extent: vk::Extent2D,
    colors: &[(vk::ImageView, Option<[f32; 4]>)],
    depth: Option<(vk::ImageView, Option<f32>)>,
) {
    let color_attachments: Vec<_> = colors
        .iter()
        .map(|&(view, clear)| {
            vk::RenderingAttachmentInfo::default()
                .image_view(view)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(match clear {
                    Some(_) => vk::AttachmentLoadOp::CLEAR,
                    None => vk::AttachmentLoadOp::LOAD,
                })
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue {
                        float32: clear.unwrap_or_default(),
                    },
                })
        })
        .collect();
    let depth_clear = depth.and_then(|(_, clear)| clear);
    let depth_attachment = vk::RenderingAttachmentInfo::default()
        .image_view(depth.map(|(view, _)| view).unwrap_or_default())
        .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
        .load_op(match depth_clear {
            Some(_) => vk::AttachmentLoadOp::CLEAR,
            None => vk::AttachmentLoadOp::LOAD,
        })
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .clear_value(vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue {
                depth: depth_clear.unwrap_or(1.0),
                stencil: 0,
            },
        });
    let mut rendering = vk::RenderingInfo::default()
        .render_area(vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        })
        .layer_count(1)
        .color_attachments(&color_attachments);
    if depth.is_some() {
        rendering = rendering.depth_attachment(&depth_attachment);
    }
    unsafe { ctx.device.cmd_begin_rendering(cmd, &rendering) };
}

enum Entry {
    Buffer(vk::DescriptorBufferInfo),
    Images(Vec<vk::DescriptorImageInfo>),
}

/// The descriptors a pass pushes (VK_KHR_push_descriptor: no pools, no sets to manage).
#[derive(Default)]
pub struct DescriptorWrites {
    entries: Vec<(u32, vk::DescriptorType, Entry)>,
}

impl DescriptorWrites {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn storage_buffer(mut self, binding: u32, buffer: &Buffer) -> Self {
        let info = vk::DescriptorBufferInfo::default()
            .buffer(buffer.raw)
            .range(vk::WHOLE_SIZE);
        self.entries.push((
            binding,
            vk::DescriptorType::STORAGE_BUFFER,
            Entry::Buffer(info),
        ));
        self
    }

    /// A storage image in the GENERAL layout.
    pub fn storage_image(mut self, binding: u32, view: vk::ImageView) -> Self {
        let info = vk::DescriptorImageInfo::default()
            .image_view(view)
            .image_layout(vk::ImageLayout::GENERAL);
        self.entries.push((
            binding,
            vk::DescriptorType::STORAGE_IMAGE,
            Entry::Images(vec![info]),
        ));
        self
    }

    /// Combined image samplers (one per array element) in SHADER_READ_ONLY_OPTIMAL.
    pub fn sampled(mut self, binding: u32, images: &[(vk::ImageView, vk::Sampler)]) -> Self {
        let infos = images
            .iter()
            .map(|&(view, sampler)| {
                vk::DescriptorImageInfo::default()
                    .image_view(view)
                    .sampler(sampler)
                    .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
            })
            .collect();
        self.entries.push((
            binding,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            Entry::Images(infos),
        ));
        self
    }

    fn push(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        bind_point: vk::PipelineBindPoint,
        layout: vk::PipelineLayout,
    ) {
        if self.entries.is_empty() {
            return;
        }
        let writes: Vec<_> = self
            .entries
            .iter()
            .map(|(binding, kind, entry)| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_binding(*binding)
                    .descriptor_type(*kind);
                match entry {
                    Entry::Buffer(info) => w.buffer_info(std::slice::from_ref(info)),
                    Entry::Images(infos) => w.image_info(infos),
                }
            })
            .collect();
        unsafe {
            ctx.push_descriptor
                .cmd_push_descriptor_set(cmd, bind_point, layout, 0, &writes)
        };
    }
}
