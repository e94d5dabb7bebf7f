//! Distance impostors: radial-distance cube maps (R32F, point sampled) around probe centres, and an
//! orthographic distance map per directional light, each texel with the surface's shading normal and triangle
//! index (RGBA32F). Probes are every point and spot light (its cube is its shadow map and the exact first-hit table of
//! its photons), then the scene probes (`scene::probes`), cube index = light cubes + probe index.

use super::impostor_pyramid::ImpostorPyramid;
use crate::scene::gpu::{LightMap, SceneGpu, TriangleChunk};
use crate::vk::{
    begin_rendering, buffer_barrier, image_barrier, vk, Access, Binding, Buffer, Context,
    DescriptorWrites, GpuTimer, GraphicsPipeline, GraphicsPipelineDesc, Image, ImageDesc,
    MemoryLocation, Sampler,
};
use anyhow::{ensure, Result};
use glam::Vec3;
use std::sync::Arc;

/// Stored where a texel sees no geometry: farther than anything, and finite.
const EMPTY_DISTANCE: f32 = 1e30;
/// The surface (normal, triangle) stored there: no normal, and a triangle index below 0 (impostors.glsl
/// `surface_triangle`), so that no tracer tests a triangle the texel does not see.
const EMPTY_SURFACE: [f32; 4] = [0.0, 0.0, 0.0, -1.0];

/// The binding of the cubes' min pyramid in the shaders that include glsl/common/tracers.glsl
/// (IMPOSTOR_PYRAMID_BINDING there).
pub const PYRAMID_BINDING: u32 = 33;

/// Texels keep their triangle index in a float, exact up to 2^24.
const MAX_TRIANGLES: u32 = 1 << 24;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    centre_near: [f32; 4],
    dir_half: [f32; 4],
    far_plane: f32,
    ortho: u32,
    face: u32,
    /// The scene triangle of the draw's first (gl_PrimitiveID counts from 0 in every draw).
    first_triangle: u32,
}

pub struct Impostors {
    ctx: Arc<Context>,
    pipeline: GraphicsPipeline,
    /// Six layers per cube probe, face order +X -X +Y -Y +Z -Z.
    pub cubes: Image,
    pub orthos: Image,
    /// Shading normal (xyz, as authored) and triangle index (w, as a float) of the texels of `cubes` and `orthos`.
    pub cube_surfaces: Image,
    pub ortho_surfaces: Image,
    /// Scene probe centres, after the light cubes.
    probes: Vec<Vec3>,
    /// Every cube's centre for the tracers (`ImpostorCentres` of glsl/common/impostors.glsl): a header with the
    /// cube count, then one vec4 per cube, light cubes first.
    pub centres: Buffer,
    cube_count: u32,
    cube_depth: Image,
    ortho_depth: Image,
    /// (distance, surface) single-layer views per cube face and per directional map, as render targets.
    cube_targets: Vec<[vk::ImageView; 2]>,
    ortho_targets: Vec<[vk::ImageView; 2]>,
    /// 2D-array views of all layers, for `sampler2DArray` lookups.
    pub cube_array: vk::ImageView,
    pub ortho_array: vk::ImageView,
    cube_surface_array: vk::ImageView,
    ortho_surface_array: vk::ImageView,
    /// Point sampling: distances are never filtered.
    nearest: Sampler,
    /// The cubes' min pyramid for the `pyramid` tracer ([`Impostors::with_pyramid`]); empty otherwise.
    pyramid: ImpostorPyramid,
    /// The GPU timer scope of [`Impostors::record`].
    timer_scope: &'static str,
}

fn desc(name: &str, format: vk::Format, res: u32, layers: u32) -> ImageDesc {
    let usage = if format == vk::Format::D32_SFLOAT {
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
    } else {
        vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_SRC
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

/// The cubes' centres as the shaders read them: a header with their count and whether the scene has alpha-tested
/// surfaces (the acceptance test then asks whether a surface is there), then the light cubes' and the probes'.
fn centre_table(scene: &SceneGpu, probes: &[Vec3]) -> Vec<[f32; 4]> {
    let n_cubes = scene.cube_count() as usize + probes.len();
    let mut centres = vec![[0.0f32; 4]; 1 + n_cubes];
    for map in &scene.light_maps {
        if let LightMap::Cube { index, centre } = *map {
            centres[1 + index as usize] = centre.extend(0.0).into();
        }
    }
    for (i, probe) in probes.iter().enumerate() {
        centres[1 + scene.cube_count() as usize + i] = probe.extend(0.0).into();
    }
    // The header's count as a uint, as the shader reads it.
    centres[0][0] = f32::from_bits(n_cubes as u32);
    centres[0][1] = f32::from_bits(u32::from(scene.has_alpha_tested()));
    centres
}

impl Impostors {
    /// Cubes at the lights and at `probes`, `cube_res` texels per face side; directional maps get twice that
    /// (they cover the whole scene).
    pub fn new(
        ctx: &Arc<Context>,
        scene: &SceneGpu,
        probes: &[Vec3],
        cube_res: u32,
    ) -> Result<Self> {
        let triangles: u32 = scene.draws.iter().map(|d| d.index_count / 3).sum();
        ensure!(
            triangles <= MAX_TRIANGLES,
            "the scene has {triangles} triangles; impostor texels name their triangle exactly for at most {MAX_TRIANGLES}"
        );
        let ortho_res = cube_res * 2;
        let (n_cubes, n_orthos) = (
            scene.cube_count() + probes.len() as u32,
            scene.ortho_count(),
        );
        let rgba = vk::Format::R32G32B32A32_SFLOAT;
        let cube_surfaces = Image::new(
            ctx,
            desc("cube surfaces", rgba, cube_res, 6 * n_cubes.max(1)),
        )?;
        let ortho_surfaces = Image::new(
            ctx,
            desc("directional surfaces", rgba, ortho_res, n_orthos.max(1)),
        )?;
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
        let targets = |distances: &Image, surfaces: &Image, count: u32| {
            (0..count)
                .map(|i| Ok([distances.layer_view(i, 1)?, surfaces.layer_view(i, 1)?]))
                .collect::<Result<Vec<_>>>()
        };
        let cube_targets = targets(&cubes, &cube_surfaces, 6 * n_cubes)?;
        let ortho_targets = targets(&orthos, &ortho_surfaces, n_orthos)?;
        let cube_array = cubes.layer_view(0, cubes.desc.layers)?;
        let ortho_array = orthos.layer_view(0, orthos.desc.layers)?;
        let cube_surface_array = cube_surfaces.layer_view(0, cube_surfaces.desc.layers)?;
        let ortho_surface_array = ortho_surfaces.layer_view(0, ortho_surfaces.desc.layers)?;
        let centres = Buffer::with_data(
            ctx,
            "impostor centres",
            bytemuck::cast_slice(&centre_table(scene, probes)),
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )?;
        // One face per draw rather than multiview: lavapipe (Mesa 22.3) writes wrong layers with multiview.
        let pipeline = GraphicsPipeline::new(
            ctx,
            &GraphicsPipelineDesc {
                name: "distance map",
                vertex_shader: "distance_map.vert",
                fragment_shader: "distance_map.frag",
                vertex_stride: std::mem::size_of::<crate::scene::Vertex>() as u32,
                attributes: &[
                    (0, vk::Format::R32G32B32_SFLOAT, 0),
                    (1, vk::Format::R32G32B32_SFLOAT, 12),
                    (2, vk::Format::R32G32_SFLOAT, 24),
                    (3, vk::Format::R32_UINT, 32),
                    (4, vk::Format::R32G32B32A32_SFLOAT, 36),
                    (5, vk::Format::R32G32_SFLOAT, 68),
                ],
                color_formats: &[vk::Format::R32_SFLOAT, rgba],
                depth_format: Some(vk::Format::D32_SFLOAT),
                bindings: &[
                    Binding::storage_buffer(0),
                    Binding::sampled(1, 1),
                    Binding::sampled(2, 1),
                ],
                push_bytes: std::mem::size_of::<Push>() as u32,
                // Alpha-tested fragments only where the scene has such materials.
                spec: &[u32::from(scene.has_alpha_tested())],
                additive: false,
            },
        )?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            cubes,
            orthos,
            cube_surfaces,
            ortho_surfaces,
            probes: probes.to_vec(),
            centres,
            cube_count: n_cubes,
            cube_depth,
            ortho_depth,
            cube_targets,
            ortho_targets,
            cube_array,
            ortho_array,
            cube_surface_array,
            ortho_surface_array,
            nearest: Sampler::nearest_clamped(ctx, "impostor texels")?,
            pyramid: ImpostorPyramid::empty(ctx)?,
            timer_scope: "impostors",
        })
    }

    /// Builds the cubes' min pyramid with every [`Impostors::record`], as the `pyramid` tracer reads it.
    pub fn with_pyramid(mut self) -> Result<Self> {
        self.pyramid = ImpostorPyramid::new(&self.ctx, self.resolution(), self.cubes.desc.layers)?;
        Ok(self)
    }

    /// Whether [`Impostors::with_pyramid`] built the min pyramid (without it the `pyramid` tracer would walk
    /// every texel).
    pub fn has_pyramid(&self) -> bool {
        self.pyramid.is_built()
    }

    /// Follows the lights of `scene` moved by [`SceneGpu::update`] (the probes stay).
    pub fn update(&self, scene: &SceneGpu) -> Result<()> {
        let table = centre_table(scene, &self.probes);
        Buffer::overwrite(
            &self.ctx,
            "impostor centres",
            &[(&self.centres, bytemuck::cast_slice(&table))],
        )
    }

    /// The texels of cube `cube` (faces in order, rows top first): radial distance and (normal, triangle), after
    /// a submitted [`Impostors::record`]; `current` is the maps' access now. Waits for the copy, and leaves the maps
    /// as they were.
    pub fn read_cube(&self, cube: u32, current: Access) -> Result<Vec<(f32, [f32; 4])>> {
        let ctx = &self.ctx;
        let res = self.cubes.desc.width;
        let texels = 6 * res as u64 * res as u64;
        let readback = Buffer::new(
            ctx,
            "impostor readback",
            texels * 20,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        ctx.submit_and_wait("impostor readback", |cmd| {
            for (image, offset) in [(&self.cubes, 0), (&self.cube_surfaces, texels * 4)] {
                image_barrier(ctx, cmd, image, current, Access::TransferSrc);
                image.record_copy_to_buffer(cmd, 6 * cube..6 * cube + 6, &readback, offset);
                image_barrier(ctx, cmd, image, Access::TransferSrc, current);
            }
            buffer_barrier(ctx, cmd, &readback, Access::TransferDst, Access::HostRead);
            Ok(())
        })?;
        let bytes = readback.mapped()?;
        let (distances, surfaces) = bytes[..texels as usize * 20].split_at(texels as usize * 4);
        let distances: &[f32] = bytemuck::cast_slice(distances);
        let surfaces: &[[f32; 4]] = bytemuck::cast_slice(surfaces);
        Ok(distances
            .iter()
            .copied()
            .zip(surfaces.iter().copied())
            .collect())
    }

    /// Names the GPU timer scope of [`Impostors::record`] (default "impostors").
    pub fn with_timer_scope(mut self, scope: &'static str) -> Self {
        self.timer_scope = scope;
        self
    }

    /// Number of cubes: the light cubes, then the scene probes.
    pub fn cube_count(&self) -> u32 {
        self.cube_count
    }

    /// The point sampler the maps must be read with.
    pub fn sampler(&self) -> vk::Sampler {
        self.nearest.raw
    }

    /// Texels per side of a cube face.
    pub fn resolution(&self) -> u32 {
        self.cubes.desc.width
    }

    /// The five bindings of glsl/common/impostors.glsl from `first` on, and the min pyramid's
    /// ([`PYRAMID_BINDING`]).
    pub fn bindings(first: u32) -> [Binding; 6] {
        [
            Binding::sampled(first, 1),
            Binding::sampled(first + 1, 1),
            Binding::storage_buffer(first + 2),
            Binding::sampled(first + 3, 1),
            Binding::sampled(first + 4, 1),
            Binding::storage_buffer(PYRAMID_BINDING),
        ]
    }

    /// Binds the maps as glsl/common/impostors.glsl reads them (IMPOSTOR_BINDING = `first`); they must be
    /// ComputeSampled.
    pub fn bind(&self, writes: DescriptorWrites, first: u32) -> DescriptorWrites {
        let s = self.nearest.raw;
        writes
            .sampled(first, &[(self.cube_array, s)])
            .sampled(first + 1, &[(self.cube_surface_array, s)])
            .storage_buffer(first + 2, &self.centres)
            .sampled(first + 3, &[(self.ortho_array, s)])
            .sampled(first + 4, &[(self.ortho_surface_array, s)])
            .storage_buffer(PYRAMID_BINDING, &self.pyramid.buffer)
    }

    /// Makes every map readable by compute shaders after [`Impostors::record`] (as [`Impostors::bind`] needs).
    pub fn make_sampled(&self, cmd: vk::CommandBuffer) {
        let pyramid = self.pyramid.is_built();
        if pyramid {
            buffer_barrier(
                &self.ctx,
                cmd,
                &self.pyramid.buffer,
                Access::ComputeWrite,
                Access::ComputeRead,
            );
        }
        for image in self.images() {
            // The pyramid's build left the cubes readable already.
            if pyramid && std::ptr::eq(image, &self.cubes) {
                continue;
            }
            image_barrier(
                &self.ctx,
                cmd,
                image,
                Access::ColorAttachmentWrite,
                Access::ComputeSampled,
            );
        }
    }

    /// Readies the maps for binding without rendering them, for shaders that never read them.
    pub fn make_sampled_unrendered(&self, cmd: vk::CommandBuffer) {
        for image in self.images() {
            image_barrier(
                &self.ctx,
                cmd,
                image,
                Access::Undefined,
                Access::ComputeSampled,
            );
        }
    }

    /// All map images: distances and surfaces, cubes and directional.
    pub fn images(&self) -> [&Image; 4] {
        [
            &self.cubes,
            &self.orthos,
            &self.cube_surfaces,
            &self.ortho_surfaces,
        ]
    }

    /// Renders every map, then builds the min pyramid from the cubes if [`Impostors::with_pyramid`] asked for
    /// it. Leaves all of [`Impostors::images`] in ColorAttachmentWrite (also when unused), except the cubes that
    /// the pyramid was built from: ComputeSampled.
    pub fn record(&self, cmd: vk::CommandBuffer, timer: &mut GpuTimer, scene: &SceneGpu) {
        timer.begin(cmd, self.timer_scope);
        let ctx = &self.ctx;
        for image in self.images() {
            image_barrier(
                ctx,
                cmd,
                image,
                Access::Undefined,
                Access::ColorAttachmentWrite,
            );
        }
        let radius = scene.bounds.radius().max(1e-3);
        let cube = |index: u32, centre: Vec3| {
            let far = 2.0 * ((centre - scene.bounds.center()).length() + radius) + 1e-3;
            let push = Push {
                centre_near: [centre.x, centre.y, centre.z, far * 1e-5],
                dir_half: [0.0; 4],
                far_plane: far,
                ortho: 0,
                face: 0,
                first_triangle: 0,
            };
            (
                &self.cube_targets[6 * index as usize..6 * index as usize + 6],
                &self.cube_depth,
                push,
            )
        };
        let light_cubes = scene.cube_count();
        let maps = scene
            .light_maps
            .iter()
            .map(|map| match *map {
                LightMap::Cube { index, centre } => cube(index, centre),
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
                        first_triangle: 0,
                    };
                    (
                        std::slice::from_ref(&self.ortho_targets[index as usize]),
                        &self.ortho_depth,
                        push,
                    )
                }
            })
            .chain(
                self.probes
                    .iter()
                    .enumerate()
                    .map(|(i, &centre)| cube(light_cubes + i as u32, centre)),
            );
        let (mut cube_depth_used, mut ortho_depth_used) = (false, false);
        for (targets, depth, mut push) in maps {
            let depth_used = if push.ortho == 0 {
                &mut cube_depth_used
            } else {
                &mut ortho_depth_used
            };
            for (face, target) in targets.iter().enumerate() {
                // The depth buffer is reused from face to face: order the previous depth writes first.
                let prev = if *depth_used {
                    Access::DepthAttachmentWrite
                } else {
                    Access::Undefined
                };
                image_barrier(ctx, cmd, depth, prev, Access::DepthAttachmentWrite);
                *depth_used = true;
                push.face = face as u32;
                // A cube face sees only the chunks in its pyramid; an orthographic map sees them all.
                let centre = Vec3::from_slice(&push.centre_near[..3]);
                let sees = |chunk: &TriangleChunk| {
                    push.ortho == 1
                        || face_may_see(face, chunk.bounds.min - centre, chunk.bounds.max - centre)
                };
                self.draw(cmd, target, depth, &push, scene, sees);
            }
        }
        if self.pyramid.is_built() {
            image_barrier(
                ctx,
                cmd,
                &self.cubes,
                Access::ColorAttachmentWrite,
                Access::ComputeSampled,
            );
            self.pyramid.record(cmd, self.cube_array, self.nearest.raw);
        }
        timer.end(cmd);
    }

    /// Draws the chunks of `scene` that `sees` keeps (consecutive ones as one draw).
    fn draw(
        &self,
        cmd: vk::CommandBuffer,
        target: &[vk::ImageView; 2],
        depth: &Image,
        push: &Push,
        scene: &SceneGpu,
        sees: impl Fn(&TriangleChunk) -> bool,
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
                &[
                    (target[0], Some([EMPTY_DISTANCE; 4])),
                    (target[1], Some(EMPTY_SURFACE)),
                ],
                Some((depth.view, Some(1.0))),
            );
            let t = &scene.texture_arrays;
            self.pipeline.bind(
                cmd,
                &DescriptorWrites::new()
                    .storage_buffer(0, &scene.materials)
                    .sampled(1, &[(t.srgb_view, t.sampler.raw)])
                    .sampled(2, &[(t.linear_view, t.sampler.raw)]),
                bytemuck::bytes_of(push),
                extent,
            );
            device.cmd_bind_vertex_buffers(cmd, 0, &[scene.vertices.raw], &[0]);
            device.cmd_bind_index_buffer(cmd, scene.indices.raw, 0, vk::IndexType::UINT32);
            let draw_run = |first: u32, count: u32| {
                let push = Push {
                    first_triangle: first / 3,
                    ..*push
                };
                self.pipeline.push_constants(cmd, bytemuck::bytes_of(&push));
                device.cmd_draw_indexed(cmd, count, 1, first, 0, 0);
            };
            let mut run: Option<(u32, u32)> = None;
            for chunk in scene.chunks.iter().filter(|c| sees(c)) {
                run = match run {
                    Some((first, count)) if first + count == chunk.first_index => {
                        Some((first, count + chunk.index_count))
                    }
                    Some((first, count)) => {
                        draw_run(first, count);
                        Some((chunk.first_index, chunk.index_count))
                    }
                    None => Some((chunk.first_index, chunk.index_count)),
                };
            }
            if let Some((first, count)) = run {
                draw_run(first, count);
            }
            device.cmd_end_rendering(cmd);
        }
    }
}

/// Whether cube face `face` (+x, -x, +y, -y, +z, -z, as cube_face_of in distance_map.glsl) may see part of the box
/// `lo`..`hi` (relative to the cube's centre): its pyramid holds the points whose coordinate along the face's axis
/// is at least the absolute value of the other two, so a box whose farthest reach along the axis falls short of
/// its nearest approach to the axis in either other coordinate is outside (a conservative test).
fn face_may_see(face: usize, lo: Vec3, hi: Vec3) -> bool {
    let axis = face / 2;
    let reach = if face.is_multiple_of(2) {
        hi[axis]
    } else {
        -lo[axis]
    };
    let nearest = |j: usize| {
        if lo[j] <= 0.0 && hi[j] >= 0.0 {
            0.0
        } else {
            lo[j].abs().min(hi[j].abs())
        }
    };
    (0..3).filter(|&j| j != axis).all(|j| reach >= nearest(j))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_face_sees_the_boxes_in_its_pyramid_and_not_those_behind_or_beside() {
        let unit = |c: Vec3| (c - Vec3::splat(0.1), c + Vec3::splat(0.1));
        for face in 0..6usize {
            let axis = face / 2;
            let sign = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
            let mut ahead = Vec3::ZERO;
            ahead[axis] = 2.0 * sign;
            let (lo, hi) = unit(ahead);
            assert!(face_may_see(face, lo, hi), "face {face} sees the box ahead");
            let (lo, hi) = unit(-ahead);
            assert!(
                !face_may_see(face, lo, hi),
                "face {face} does not see the box behind"
            );
            let mut beside = Vec3::ZERO;
            beside[(axis + 1) % 3] = 2.0;
            let (lo, hi) = unit(beside + 0.5 * ahead);
            assert!(
                !face_may_see(face, lo, hi),
                "face {face} does not see a box beside it"
            );
            // A box around the centre is seen by every face.
            assert!(face_may_see(face, Vec3::splat(-1.0), Vec3::splat(1.0)));
        }
        // Brute force: a box holding a point of the face's pyramid is never culled.
        let mut rng = 1u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((rng >> 33) as f32 / (1u64 << 31) as f32) * 4.0 - 2.0
        };
        for _ in 0..2000 {
            let p = Vec3::new(next(), next(), next());
            let a = p.abs();
            let face = if a.x >= a.y && a.x >= a.z {
                if p.x >= 0.0 {
                    0
                } else {
                    1
                }
            } else if a.y >= a.z {
                if p.y >= 0.0 {
                    2
                } else {
                    3
                }
            } else if p.z >= 0.0 {
                4
            } else {
                5
            };
            let extent = Vec3::new(next().abs(), next().abs(), next().abs()) * 0.25;
            assert!(
                face_may_see(face, p - extent, p + extent),
                "{p:?} in face {face}"
            );
        }
    }
}
