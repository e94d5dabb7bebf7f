//! Distance impostors: radial-distance cube maps (R32F, point sampled) around probe centres, and an
//! orthographic distance map per directional light. Probes are the point and spot lights for now, so each
//! cube is its light's shadow map (and, later, the exact first-hit table of its photons).

use crate::scene::gpu::{LightMap, SceneGpu};
use crate::vk::{
    begin_rendering, image_barrier, vk, Access, Context, DescriptorWrites, GpuTimer,
    GraphicsPipeline, GraphicsPipelineDesc, Image, ImageDesc,
};
use anyhow::Result;
use std::sync::Arc;

/// Stored where a texel sees no geometry: farther than anything, and finite.
const EMPTY_DISTANCE: f32 = 1e30;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    centre_near: [f32; 4],
    dir_half: [f32; 4],
    far_plane: f32,
    ortho: u32,
    face: u32,
    _pad: u32,
}

pub struct Impostors {
    ctx: Arc<Context>,
    pipeline: GraphicsPipeline,
    /// Six layers per cube probe, face order +X -X +Y -Y +Z -Z.
    pub cubes: Image,
    pub orthos: Image,
    cube_depth: Image,
    ortho_depth: Image,
    /// One single-layer view per cube face and per directional map, as render targets.
    cube_targets: Vec<vk::ImageView>,
    ortho_targets: Vec<vk::ImageView>,
    /// 2D-array views of all layers, for `sampler2DArray` lookups.
    pub cube_array: vk::ImageView,
    pub ortho_array: vk::ImageView,
}

fn desc(name: &str, format: vk::Format, res: u32, layers: u32) -> ImageDesc {
    let usage = if format == vk::Format::D32_SFLOAT {
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
    } else {
        vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED
    };
    ImageDesc {
        name: name.into(),
        format,
        width: res,
        height: res,
        layers,
        usage,
    }
}

impl Impostors {
    /// `cube_res` texels per cube face side; directional maps get twice that (they cover the whole scene).
    pub fn new(ctx: &Arc<Context>, scene: &SceneGpu, cube_res: u32) -> Result<Self> {
        let ortho_res = cube_res * 2;
        let (n_cubes, n_orthos) = (scene.cube_count(), scene.ortho_count());
        let cubes = Image::new(
            ctx,
            desc(
                "cube distance maps",
                vk::Format::R32_SFLOAT,
                cube_res,
                6 * n_cubes.max(1),
            ),
        )?;
        let orthos = Image::new(
            ctx,
            desc(
                "directional distance maps",
                vk::Format::R32_SFLOAT,
                ortho_res,
                n_orthos.max(1),
            ),
        )?;
        let cube_depth = Image::new(ctx, desc("cube depth", vk::Format::D32_SFLOAT, cube_res, 1))?;
        let ortho_depth = Image::new(
            ctx,
            desc("directional depth", vk::Format::D32_SFLOAT, ortho_res, 1),
        )?;
        let cube_targets = (0..6 * n_cubes)
            .map(|i| cubes.layer_view(i, 1))
            .collect::<Result<_>>()?;
        let ortho_targets = (0..n_orthos)
            .map(|i| orthos.layer_view(i, 1))
            .collect::<Result<_>>()?;
        let cube_array = cubes.layer_view(0, cubes.desc.layers)?;
        let ortho_array = orthos.layer_view(0, orthos.desc.layers)?;
        // One face per draw rather than multiview: lavapipe (Mesa 22.3) writes wrong layers with multiview.
        let pipeline = GraphicsPipeline::new(
            ctx,
            &GraphicsPipelineDesc {
                name: "distance map",
                vertex_shader: "distance_map.vert",
                fragment_shader: "distance_map.frag",
                vertex_stride: std::mem::size_of::<crate::scene::Vertex>() as u32,
                attributes: &[(0, vk::Format::R32G32B32_SFLOAT, 0)],
                color_formats: &[vk::Format::R32_SFLOAT],
                depth_format: Some(vk::Format::D32_SFLOAT),
                bindings: &[],
                push_bytes: std::mem::size_of::<Push>() as u32,
                spec: &[],
            },
        )?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            cubes,
            orthos,
            cube_depth,
            ortho_depth,
            cube_targets,
            ortho_targets,
            cube_array,
            ortho_array,
        })
    }

    /// Renders every light's map. Leaves both map images in ColorAttachmentWrite (also when unused).
    pub fn record(&self, cmd: vk::CommandBuffer, timer: &mut GpuTimer, scene: &SceneGpu) {
        timer.begin(cmd, "impostors");
        let ctx = &self.ctx;
        image_barrier(
            ctx,
            cmd,
            &self.cubes,
            Access::Undefined,
            Access::ColorAttachmentWrite,
        );
        image_barrier(
            ctx,
            cmd,
            &self.orthos,
            Access::Undefined,
            Access::ColorAttachmentWrite,
        );
        let (mut cube_depth_used, mut ortho_depth_used) = (false, false);
        let radius = scene.bounds.radius().max(1e-3);
        for map in &scene.light_maps {
            let (targets, depth, depth_used, mut push) = match *map {
                LightMap::Cube { index, centre } => {
                    let far = 2.0 * ((centre - scene.bounds.center()).length() + radius) + 1e-3;
                    let push = Push {
                        centre_near: [centre.x, centre.y, centre.z, far * 1e-5],
                        dir_half: [0.0; 4],
                        far_plane: far,
                        ortho: 0,
                        face: 0,
                        _pad: 0,
                    };
                    let faces = &self.cube_targets[6 * index as usize..6 * index as usize + 6];
                    (faces, &self.cube_depth, &mut cube_depth_used, push)
                }
                LightMap::Ortho {
                    index,
                    dir,
                    centre,
                    half_size,
                } => {
                    let push = Push {
                        centre_near: [centre.x, centre.y, centre.z, 0.0],
                        dir_half: [dir.x, dir.y, dir.z, half_size],
                        far_plane: 0.0,
                        ortho: 1,
                        face: 0,
                        _pad: 0,
                    };
                    (
                        std::slice::from_ref(&self.ortho_targets[index as usize]),
                        &self.ortho_depth,
                        &mut ortho_depth_used,
                        push,
                    )
                }
            };
            for (face, &target) in targets.iter().enumerate() {
                // The depth buffer is reused from face to face: order the previous depth writes first.
                let prev = if *depth_used {
                    Access::DepthAttachmentWrite
                } else {
                    Access::Undefined
                };
                image_barrier(ctx, cmd, depth, prev, Access::DepthAttachmentWrite);
                *depth_used = true;
                push.face = face as u32;
                self.draw(cmd, target, depth, &push, scene);
            }
        }
        timer.end(cmd);
    }

    fn draw(
        &self,
        cmd: vk::CommandBuffer,
        target: vk::ImageView,
        depth: &Image,
        push: &Push,
        scene: &SceneGpu,
    ) {
        let extent = vk::Extent2D {
            width: depth.desc.width,
            height: depth.desc.height,
        };
        let device = &self.ctx.device;
        unsafe {
            begin_rendering(
                &self.ctx,
                cmd,
                extent,
                &[(target, [EMPTY_DISTANCE; 4])],
                depth.view,
            );
            self.pipeline.bind(
                cmd,
                &DescriptorWrites::new(),
                bytemuck::bytes_of(push),
                extent,
            );
            device.cmd_bind_vertex_buffers(cmd, 0, &[scene.vertices.raw], &[0]);
            device.cmd_bind_index_buffer(cmd, scene.indices.raw, 0, vk::IndexType::UINT32);
            let index_count: u32 = scene.draws.iter().map(|d| d.index_count).sum();
            device.cmd_draw_indexed(cmd, index_count, 1, 0, 0, 0);
            device.cmd_end_rendering(cmd);
        }
    }
}
