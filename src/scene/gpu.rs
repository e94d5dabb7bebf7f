//! The scene on the GPU: vertex and index buffers (triangles grouped by material for per-material draws),
//! materials, lights and textures, in the std430 layouts of `glsl/common/scene.glsl`.

use super::alpha::alpha_triangles;
use super::bvh::Bvh;
use super::emitters::{emitter_lights, emitter_table, emitter_triangles};
use super::mipmaps::mip_chain;
use super::texture_arrays::TextureArrays;
use super::{AlphaMode, LightKind, Scene, TextureRef};
use crate::vk::{vk, Binding, Buffer, Context, DescriptorWrites, Image, ImageDesc, Sampler};
use anyhow::Result;
use glam::Vec3;
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuMaterial {
    base_color: [f32; 4],
    emission_transmission: [f32; 4],
    params: [f32; 4],
    specular_color: [f32; 4],
    textures: [i32; 4],
    /// The normal map: layer (-1: none), sampler bits (as a slot's in `textures.w`), scale (f32 bits); w: the slots
    /// (bit k for slot k: base colour, metallic-roughness, emissive, normal) that read TEXCOORD_1.
    normal_texture: [i32; 4],
    uv_transform: [[f32; 4]; 8],
    /// Alpha mode (0 opaque, 1 MASK, 2 BLEND: scene.glsl's ALPHA_*), MASK's cutoff; z: 1 where unlit (its
    /// emission is times COLOR_0).
    alpha: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuLight {
    position_type: [f32; 4],
    direction_range: [f32; 4],
    intensity_map: [f32; 4],
    cone_ortho: [f32; 4],
}

/// Where glsl/common/environment.glsl reads the environment, in every pass that does.
pub const ENVIRONMENT_BINDING: u32 = 30;
/// Where glsl/common/bvh.glsl reads the alpha triangles (`alpha::AlphaTriangle`), in every pass that traces rays.
pub const ALPHA_TRIANGLES_BINDING: u32 = 31;
/// Where glsl/common/brdf.glsl reads the rough specular lobe's albedo table (src/brdf_albedo.rs), in every pass
/// that reflects gathered or environment light through the lobe.
pub const BRDF_ALBEDO_BINDING: u32 = 32;
/// That table, computed by build.rs.
const BRDF_ALBEDO_TABLE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/brdf_albedo.bin"));

/// Light type codes of scene.glsl.
const LIGHT_POINT: f32 = 0.0;
const LIGHT_SPOT: f32 = 1.0;
const LIGHT_DIRECTIONAL: f32 = 2.0;

/// A run of triangles of one material in the index buffer.
#[derive(Clone, Copy, Debug)]
pub struct DrawRange {
    pub material: u32,
    /// MASK or BLEND: the raster passes test its alpha.
    pub alpha_tested: bool,
    pub first_index: u32,
    pub index_count: u32,
}

/// Where a light's distance map is: cube `index` (point, spot) or orthographic layer `index` (directional).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightMap {
    Cube {
        index: u32,
        centre: Vec3,
    },
    Ortho {
        index: u32,
        dir: Vec3,
        centre: Vec3,
        half_size: f32,
    },
}

pub struct SceneGpu {
    pub vertices: Buffer,
    pub indices: Buffer,
    /// The BVH over the triangles of `indices` (layouts of `glsl/common/bvh.glsl`).
    pub bvh_nodes: Buffer,
    pub bvh_triangles: Buffer,
    pub materials: Buffer,
    pub lights: Buffer,
    pub light_count: u32,
    /// Emissive triangles with the cumulative power shares that choose them (`emitters::Emitter`).
    pub emitters: Buffer,
    pub emitter_count: u32,
    /// Sum of area x luminance over the emitters: normalises the choice probabilities.
    pub emitter_total: f32,
    /// Virtual point lights on the emitters for the direct pass (`emitters::EmitterLight`), in
    /// `emitter_light_sets` sets of `emitter_light_count` lights, one set per sub-pixel sample.
    pub emitter_lights: Buffer,
    pub emitter_light_count: u32,
    pub emitter_light_sets: u32,
    /// The emissive triangles for the direct pass's exact unshadowed irradiance (`emitters::EmitterTriangle`);
    /// none where there are too many, and the emitter lights alone light the scene.
    pub emitter_triangles: Buffer,
    pub emitter_triangle_count: u32,
    /// The environment map with its sampling tables (`environment::Environment::gpu_data`; a header saying
    /// there is none without one), at [`ENVIRONMENT_BINDING`].
    pub environment: Buffer,
    /// The MASK and BLEND triangles' alpha test (`alpha::AlphaTriangle`; one zeroed record where there are none),
    /// at [`ALPHA_TRIANGLES_BINDING`].
    pub alpha_triangles: Buffer,
    /// The rough specular lobe's albedo table, at [`BRDF_ALBEDO_BINDING`].
    pub brdf_albedo: Buffer,
    /// Whether some material is BLEND: its coverage is stochastic, so every pixel takes every sub-pixel sample.
    pub has_blend: bool,
    pub light_maps: Vec<LightMap>,
    pub draws: Vec<DrawRange>,
    /// The triangles in spatially compact runs with their boxes (distance maps cull them per cube face).
    pub chunks: Vec<TriangleChunk>,
    pub textures: Vec<Image>,
    /// One sampler per texture (glTF sampler state), parallel to `textures`.
    pub samplers: Vec<Sampler>,
    /// Per material: texture of its base colour, metallic-roughness, emissive and normal slots.
    pub material_textures: Vec<[Option<u32>; 4]>,
    /// The same textures as array layers, for compute passes (`GpuMaterial::textures` holds the layers).
    pub texture_arrays: TextureArrays,
    pub bounds: super::Bounds,
}

/// What moves when the scene does, computed on the host: the triangles in draw order with their BVH and alpha
/// records, the lights with their maps, the emitters' tables; [`SceneGpu`] uploads it and
/// [`SceneGpu::update`] rewrites it.
pub struct Geometry {
    triangles: Vec<[u32; 3]>,
    vertices: Vec<super::Vertex>,
    draws: Vec<DrawRange>,
    bvh: Bvh,
    alpha_records: Vec<super::alpha::AlphaTriangle>,
    lights: Vec<GpuLight>,
    light_maps: Vec<LightMap>,
    emitters: Vec<super::emitters::Emitter>,
    emitter_total: f32,
    emitter_lights: Vec<super::emitters::EmitterLight>,
    emitter_light_sets: u32,
    emitter_triangles: Vec<super::emitters::EmitterTriangle>,
    chunks: Vec<TriangleChunk>,
}

impl Geometry {
    /// With a set of emitter lights for each of `samples` sub-pixel samples; `layer_of`: the texture arrays'
    /// layer of each texture.
    pub fn of(scene: &Scene, samples: u32, layer_of: &[u32]) -> Self {
        let triangles = triangles_by_material(scene);
        let material_of = |t: &[u32; 3]| scene.vertices[t[0] as usize].material;
        let mut draws: Vec<DrawRange> = Vec::new();
        for (i, t) in triangles.iter().enumerate() {
            let material = material_of(t);
            match draws.last_mut() {
                Some(d) if d.material == material => d.index_count += 3,
                _ => draws.push(DrawRange {
                    material,
                    alpha_tested: scene.materials[material as usize].alpha_mode.is_tested(),
                    first_index: i as u32 * 3,
                    index_count: 3,
                }),
            }
        }

        let (centre, half_size) = (
            scene.bounds.center(),
            super::light_power::footprint_radius(&scene.bounds),
        );
        let (mut cubes, mut orthos) = (0u32, 0u32);
        let mut light_maps = Vec::new();
        let lights: Vec<GpuLight> = scene
            .lights
            .iter()
            .map(|l| {
                let (kind, map, cone_ortho) = match l.kind {
                    LightKind::Directional => {
                        light_maps.push(LightMap::Ortho {
                            index: orthos,
                            dir: l.direction,
                            centre,
                            half_size,
                        });
                        orthos += 1;
                        (
                            LIGHT_DIRECTIONAL,
                            orthos - 1,
                            [centre.x, centre.y, centre.z, half_size],
                        )
                    }
                    LightKind::Point | LightKind::Spot { .. } => {
                        light_maps.push(LightMap::Cube {
                            index: cubes,
                            centre: l.position,
                        });
                        cubes += 1;
                        match l.kind {
                            LightKind::Spot {
                                inner_cone,
                                outer_cone,
                            } => {
                                let (ci, co) = (inner_cone.cos(), outer_cone.cos());
                                (
                                    LIGHT_SPOT,
                                    cubes - 1,
                                    [co, 1.0 / (ci - co).max(1e-3), 0.0, 0.0],
                                )
                            }
                            _ => (LIGHT_POINT, cubes - 1, [0.0; 4]),
                        }
                    }
                };
                GpuLight {
                    position_type: [l.position.x, l.position.y, l.position.z, kind],
                    direction_range: [
                        l.direction.x,
                        l.direction.y,
                        l.direction.z,
                        l.range.unwrap_or(0.0),
                    ],
                    intensity_map: [l.intensity.x, l.intensity.y, l.intensity.z, map as f32],
                    cone_ortho,
                }
            })
            .collect();

        let mut bvh = Bvh::build(&scene.vertices, &triangles);
        let (mut alpha_records, alpha_slots) = alpha_triangles(scene, &triangles, layer_of);
        for record in bvh.triangles.chunks_exact_mut(3) {
            record[1][3] = f32::from_bits(alpha_slots[record[0][3].to_bits() as usize]);
        }
        if alpha_records.is_empty() {
            alpha_records.push(bytemuck::Zeroable::zeroed());
        }
        let (emitters, emitter_total) =
            emitter_table(&scene.vertices, &triangles, &scene.materials);
        let radius = scene.bounds.radius().max(1e-3);
        let emitter_lights = emitter_lights(
            &scene.vertices,
            &triangles,
            &scene.materials,
            radius,
            1e-4 * radius,
            samples as usize,
        );
        let emitter_triangles = emitter_triangles(&scene.vertices, &triangles, &scene.materials);
        Self {
            chunks: triangle_chunks(scene, &triangles),
            vertices: scene.vertices.clone(),
            triangles,
            draws,
            bvh,
            alpha_records,
            lights,
            light_maps,
            emitters,
            emitter_total,
            emitter_lights,
            emitter_light_sets: samples.max(1),
            emitter_triangles,
        }
    }

    /// Triangles it holds (those of the scene it was made from).
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Name, bytes and usage of each buffer, in [`SceneGpu::update`]'s order.
    fn buffers(&self) -> [(&'static str, &[u8], vk::BufferUsageFlags); 9] {
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        [
            (
                "vertices",
                bytemuck::cast_slice(&self.vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER | storage,
            ),
            (
                "indices (by material)",
                bytemuck::cast_slice(&self.triangles),
                vk::BufferUsageFlags::INDEX_BUFFER | storage,
            ),
            ("bvh nodes", bytemuck::cast_slice(&self.bvh.nodes), storage),
            (
                "bvh triangles",
                bytemuck::cast_slice(&self.bvh.triangles),
                storage,
            ),
            (
                "alpha triangles",
                bytemuck::cast_slice(&self.alpha_records),
                storage,
            ),
            ("lights", bytemuck::cast_slice(&self.lights), storage),
            ("emitters", bytemuck::cast_slice(&self.emitters), storage),
            (
                "emitter lights",
                bytemuck::cast_slice(&self.emitter_lights),
                storage,
            ),
            (
                "emitter triangles",
                bytemuck::cast_slice(&self.emitter_triangles),
                storage,
            ),
        ]
    }
}

fn texture_slot(slot: &Option<TextureRef>) -> (i32, [[f32; 4]; 2]) {
    match slot {
        Some(t) => {
            let m = t.transform;
            (
                t.texture as i32,
                [
                    [m[0][0], m[0][1], m[1][0], m[1][1]],
                    [m[2][0], m[2][1], 0.0, 0.0],
                ],
            )
        }
        None => (-1, [[1.0, 0.0, 0.0, 1.0], [0.0; 4]]),
    }
}

fn sampler_for(ctx: &Arc<Context>, name: &str, desc: &super::SamplerDesc) -> Result<Sampler> {
    let wrap = |w: u32| match w {
        0 => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        1 => vk::SamplerAddressMode::MIRRORED_REPEAT,
        _ => vk::SamplerAddressMode::REPEAT,
    };
    let filter = if desc.nearest {
        vk::Filter::NEAREST
    } else {
        vk::Filter::LINEAR
    };
    // Filtered textures are trilinear over their mip levels; nearest ones stay crisp at level 0, as glTF's
    // NEAREST (no mipmap) filters ask.
    let info = vk::SamplerCreateInfo::default()
        .mag_filter(filter)
        .min_filter(filter)
        .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
        .address_mode_u(wrap(desc.wrap_s))
        .address_mode_v(wrap(desc.wrap_t))
        .address_mode_w(vk::SamplerAddressMode::REPEAT)
        .max_lod(if desc.nearest {
            0.0
        } else {
            vk::LOD_CLAMP_NONE
        });
    Sampler::new(ctx, name, &info)
}

/// The alpha cutoff of texture `texture`'s own texels where a MASK material reads it as its base colour: factor
/// alpha x texel alpha >= cutoff, so cutoff / factor alpha; none where no texel could pass (or no MASK reads it).
fn texel_mask_cutoff(materials: &[super::Material], texture: u32) -> Option<f32> {
    materials.iter().find_map(|m| match m.alpha_mode {
        AlphaMode::Mask { cutoff }
            if m.base_color_texture.is_some_and(|b| b.texture == texture) =>
        {
            let texel_cutoff = cutoff / m.base_color[3];
            (texel_cutoff <= 1.0).then_some(texel_cutoff)
        }
        _ => None,
    })
}

/// The scene's triangles grouped by material, in the order of [`SceneGpu::indices`]: one draw per material keeps
/// texture indices dynamically uniform. Within a material they follow the Morton order of their centroids, so
/// that runs of them are compact in space ([`SceneGpu::chunks`]). BVH hits name triangles by their position in
/// this list.
pub fn triangles_by_material(scene: &Scene) -> Vec<[u32; 3]> {
    let mut triangles = scene.triangles();
    let size = (scene.bounds.max - scene.bounds.min).max(Vec3::splat(1e-30));
    triangles.sort_by_cached_key(|t| {
        let centroid = t
            .iter()
            .map(|&v| Vec3::from(scene.vertices[v as usize].position))
            .sum::<Vec3>()
            / 3.0;
        let unit = ((centroid - scene.bounds.min) / size).clamp(Vec3::ZERO, Vec3::ONE);
        (scene.vertices[t[0] as usize].material, morton(unit))
    });
    triangles
}

/// The 30-bit Morton code of a point of the unit cube (10 bits per axis, interleaved).
fn morton(unit: Vec3) -> u32 {
    let spread = |x: f32| {
        let mut v = (x * 1023.0) as u32;
        v = (v | (v << 16)) & 0x030000ff;
        v = (v | (v << 8)) & 0x0300f00f;
        v = (v | (v << 4)) & 0x030c30c3;
        (v | (v << 2)) & 0x09249249
    };
    spread(unit.x) | (spread(unit.y) << 1) | (spread(unit.z) << 2)
}

/// Triangles of [`SceneGpu::chunks`] at most.
const CHUNK_TRIANGLES: usize = 256;

/// A run of consecutive triangles of [`SceneGpu::indices`] and the box around them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleChunk {
    pub first_index: u32,
    pub index_count: u32,
    pub bounds: super::Bounds,
}

/// The triangles in runs of [`CHUNK_TRIANGLES`], for draws that skip what a view cannot see.
fn triangle_chunks(scene: &Scene, triangles: &[[u32; 3]]) -> Vec<TriangleChunk> {
    triangles
        .chunks(CHUNK_TRIANGLES)
        .enumerate()
        .map(|(i, run)| {
            let mut bounds = super::Bounds::empty();
            for &v in run.iter().flatten() {
                bounds.grow(Vec3::from(scene.vertices[v as usize].position));
            }
            TriangleChunk {
                first_index: (i * CHUNK_TRIANGLES * 3) as u32,
                index_count: run.len() as u32 * 3,
                bounds,
            }
        })
        .collect()
}

/// Most sets of emitter lights whose (ray-less) specular light every pixel sums.
pub const SPECULAR_EMITTER_SETS: u32 = 4;

impl SceneGpu {
    /// The scene's buffers, textures and BVH, with one set of emitter lights.
    pub fn upload(ctx: &Arc<Context>, scene: &Scene) -> Result<Self> {
        Self::upload_for_samples(ctx, scene, 1)
    }

    /// What the direct light of sub-pixel sample `sample` takes of the emitters (glsl/common/direct_light.glsl
    /// `direct_light`'s `emitters`): the first of its set of emitter lights (the sets cycle), the lights per set,
    /// the lights of the unshadowed specular estimate (the first [`SPECULAR_EMITTER_SETS`] sets, the same for every
    /// sample) and the emissive triangles.
    pub fn emitter_sampling(&self, sample: u32) -> [u32; 4] {
        [
            (sample % self.emitter_light_sets) * self.emitter_light_count,
            self.emitter_light_count,
            self.emitter_light_sets.min(SPECULAR_EMITTER_SETS) * self.emitter_light_count,
            self.emitter_triangle_count,
        ]
    }

    /// The same with a set of emitter lights for each of `samples` sub-pixel samples.
    pub fn upload_for_samples(ctx: &Arc<Context>, scene: &Scene, samples: u32) -> Result<Self> {
        let texture_arrays = TextureArrays::upload(ctx, &scene.source, &scene.textures)?;
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| {
                let slots = [
                    texture_slot(&m.base_color_texture),
                    texture_slot(&m.metallic_roughness_texture),
                    texture_slot(&m.emissive_texture),
                    texture_slot(&m.normal_texture),
                ];
                let mut uv_transform = [[0.0; 4]; 8];
                for (i, (_, t)) in slots.iter().enumerate() {
                    uv_transform[2 * i] = t[0];
                    uv_transform[2 * i + 1] = t[1];
                }
                // Array layers for compute passes, and each slot's sampler: wrap s, wrap t (2 bits each), nearest.
                let layer = |slot: &(i32, [[f32; 4]; 2])| {
                    if slot.0 < 0 {
                        -1
                    } else {
                        texture_arrays.layer_of[slot.0 as usize] as i32
                    }
                };
                let wraps = [
                    &m.base_color_texture,
                    &m.metallic_roughness_texture,
                    &m.emissive_texture,
                    &m.normal_texture,
                ]
                .iter()
                .enumerate()
                .filter_map(|(i, t)| t.map(|t| (i, scene.textures[t.texture as usize].sampler)))
                .fold(0u32, |bits, (i, s)| bits | s.shader_bits() << (5 * i));
                GpuMaterial {
                    base_color: m.base_color,
                    emission_transmission: [
                        m.emissive[0],
                        m.emissive[1],
                        m.emissive[2],
                        m.transmission,
                    ],
                    params: [m.metallic, m.roughness, m.ior, m.specular],
                    specular_color: [
                        m.specular_color[0],
                        m.specular_color[1],
                        m.specular_color[2],
                        f32::from(u8::from(m.volume)),
                    ],
                    textures: [
                        layer(&slots[0]),
                        layer(&slots[1]),
                        layer(&slots[2]),
                        (wraps & 0x7fff) as i32,
                    ],
                    normal_texture: [
                        layer(&slots[3]),
                        (wraps >> 15) as i32,
                        m.normal_scale.to_bits() as i32,
                        [
                            &m.base_color_texture,
                            &m.metallic_roughness_texture,
                            &m.emissive_texture,
                            &m.normal_texture,
                        ]
                        .iter()
                        .enumerate()
                        .filter(|(_, t)| t.is_some_and(|t| t.tex_coord == 1))
                        .fold(0, |sets, (k, _)| sets | 1 << k),
                    ],
                    uv_transform,
                    alpha: {
                        let (mode, cutoff) = match m.alpha_mode {
                            AlphaMode::Opaque => (0.0, 0.0),
                            AlphaMode::Mask { cutoff } => (1.0, cutoff),
                            AlphaMode::Blend => (2.0, 0.0),
                        };
                        [mode, cutoff, f32::from(u8::from(m.unlit)), 0.0]
                    },
                }
            })
            .collect();

        let mut textures = Vec::with_capacity(scene.textures.len());
        let mut samplers = Vec::with_capacity(scene.textures.len());
        for (i, t) in scene.textures.iter().enumerate() {
            let name = format!("texture {i} '{}'", t.name);
            let format = if t.srgb {
                vk::Format::R8G8B8A8_SRGB
            } else {
                vk::Format::R8G8B8A8_UNORM
            };
            // The alpha test of a MASK material that reads it as base colour keeps its coverage at every level.
            let mask_cutoff = texel_mask_cutoff(&scene.materials, i as u32);
            // Only colours are mipmapped: light is linear in them, so a level's average is what the pixel's
            // area averages. Roughness and normals shade non-linearly (an averaged mirror is a glossy lobe):
            // their textures stay at full resolution, filtered by the sub-pixel samples.
            let levels = match t.srgb {
                true => mip_chain(&t.rgba8, t.width, t.height, mask_cutoff),
                false => vec![t.rgba8.to_vec()],
            };
            let image = Image::with_levels(
                ctx,
                ImageDesc {
                    name: name.clone(),
                    format,
                    width: t.width,
                    height: t.height,
                    layers: 1,
                    usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                },
                levels.len() as u32,
            )?;
            let levels: Vec<&[u8]> = levels.iter().map(Vec::as_slice).collect();
            image.upload_levels(&levels)?;
            textures.push(image);
            samplers.push(sampler_for(ctx, &name, &t.sampler)?);
        }

        let g = Geometry::of(scene, samples, &texture_arrays.layer_of);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let upload = |name: &str, data: &[u8], usage| Buffer::with_data(ctx, name, data, usage);
        let [vertices, indices, bvh_nodes, bvh_triangles, alpha_triangles, lights, emitters, emitter_lights, emitter_triangles] =
            g.buffers()
                .map(|(name, data, usage)| upload(name, data, usage));
        Ok(Self {
            vertices: vertices?,
            indices: indices?,
            bvh_nodes: bvh_nodes?,
            bvh_triangles: bvh_triangles?,
            alpha_triangles: alpha_triangles?,
            lights: lights?,
            emitters: emitters?,
            emitter_lights: emitter_lights?,
            emitter_triangles: emitter_triangles?,
            environment: Buffer::with_data(
                ctx,
                "environment",
                bytemuck::cast_slice(&scene.environment.as_ref().map_or_else(
                    super::environment::Environment::absent_gpu_data,
                    super::environment::Environment::gpu_data,
                )),
                storage,
            )?,
            brdf_albedo: Buffer::with_data(ctx, "brdf albedo", BRDF_ALBEDO_TABLE, storage)?,
            has_blend: scene
                .materials
                .iter()
                .any(|m| m.alpha_mode == AlphaMode::Blend),
            materials: Buffer::with_data(
                ctx,
                "materials",
                bytemuck::cast_slice(&materials),
                storage,
            )?,
            material_textures: scene
                .materials
                .iter()
                .map(|m| {
                    [
                        &m.base_color_texture,
                        &m.metallic_roughness_texture,
                        &m.emissive_texture,
                        &m.normal_texture,
                    ]
                    .map(|t| t.map(|t| t.texture))
                })
                .collect(),
            textures,
            samplers,
            texture_arrays,
            light_count: g.lights.len() as u32,
            emitter_count: g.emitters.len() as u32,
            emitter_total: g.emitter_total,
            emitter_light_count: g.emitter_lights.len() as u32 / g.emitter_light_sets,
            emitter_light_sets: g.emitter_light_sets,
            emitter_triangle_count: g.emitter_triangles.len() as u32,
            light_maps: g.light_maps,
            draws: g.draws,
            chunks: g.chunks,
            bounds: scene.bounds,
        })
    }

    /// Moves the scene to where `g` (of the scene this was uploaded from, posed otherwise: the same triangles,
    /// materials and lights; by [`Geometry::of`] with this one's [`SceneGpu::emitter_light_sets`] and texture
    /// layers) has its vertices and lights: rewrites the buffers that depend on them (vertices, triangle order,
    /// BVH, lights, emitters) in one transfer, in place where they still fit. Waits for it; call it between
    /// frames.
    pub fn update(&mut self, ctx: &Arc<Context>, g: Geometry) -> Result<()> {
        let buffers = [
            &mut self.vertices,
            &mut self.indices,
            &mut self.bvh_nodes,
            &mut self.bvh_triangles,
            &mut self.alpha_triangles,
            &mut self.lights,
            &mut self.emitters,
            &mut self.emitter_lights,
            &mut self.emitter_triangles,
        ];
        let mut fitting = Vec::new();
        for (buffer, (name, data, usage)) in buffers.into_iter().zip(g.buffers()) {
            match data.len() as u64 <= buffer.size {
                true => fitting.push((&*buffer, data)),
                false => *buffer = Buffer::with_data(ctx, name, data, usage)?,
            }
        }
        Buffer::overwrite(ctx, "scene update", &fitting)?;
        self.light_count = g.lights.len() as u32;
        self.emitter_count = g.emitters.len() as u32;
        self.emitter_total = g.emitter_total;
        self.emitter_light_count = g.emitter_lights.len() as u32 / g.emitter_light_sets;
        self.emitter_triangle_count = g.emitter_triangles.len() as u32;
        self.light_maps = g.light_maps;
        self.draws = g.draws;
        self.chunks = g.chunks;
        Ok(())
    }

    /// `writes` plus the scene as compute shaders read it: scene_hits.glsl's buffers at bindings 0-4, the BVH
    /// at 5-6 (with the alpha triangles at [`ALPHA_TRIANGLES_BINDING`]), the texture arrays at 9-10 and the
    /// environment at [`ENVIRONMENT_BINDING`], the lobe albedo at [`BRDF_ALBEDO_BINDING`] (the pass's own resources
    /// take 7-8 and 11 on).
    pub fn bind(&self, writes: DescriptorWrites) -> DescriptorWrites {
        let t = &self.texture_arrays;
        writes
            .storage_buffer(0, &self.vertices)
            .storage_buffer(1, &self.indices)
            .storage_buffer(2, &self.materials)
            .storage_buffer(3, &self.lights)
            .storage_buffer(4, &self.emitters)
            .storage_buffer(5, &self.bvh_nodes)
            .storage_buffer(6, &self.bvh_triangles)
            .sampled(9, &[(t.srgb_view, t.sampler.raw)])
            .sampled(10, &[(t.linear_view, t.sampler.raw)])
            .storage_buffer(ENVIRONMENT_BINDING, &self.environment)
            .storage_buffer(ALPHA_TRIANGLES_BINDING, &self.alpha_triangles)
            .storage_buffer(BRDF_ALBEDO_BINDING, &self.brdf_albedo)
    }

    /// The bindings of [`SceneGpu::bind`] with the pass's own storage buffers `own`.
    pub fn bindings(own: &[u32]) -> Vec<Binding> {
        (0..7)
            .chain(own.iter().copied())
            .chain([
                ENVIRONMENT_BINDING,
                ALPHA_TRIANGLES_BINDING,
                BRDF_ALBEDO_BINDING,
            ])
            .map(Binding::storage_buffer)
            .chain([Binding::sampled(9, 1), Binding::sampled(10, 1)])
            .collect()
    }

    /// Centres of the light cubes, in cube order (point and spot lights as they come).
    pub fn light_cube_centres(&self) -> Vec<Vec3> {
        self.light_maps
            .iter()
            .filter_map(|m| match *m {
                LightMap::Cube { centre, .. } => Some(centre),
                LightMap::Ortho { .. } => None,
            })
            .collect()
    }

    /// Whether some material is MASK or BLEND (the passes that test alpha only where there is any).
    pub fn has_alpha_tested(&self) -> bool {
        self.draws.iter().any(|d| d.alpha_tested)
    }

    pub fn cube_count(&self) -> u32 {
        self.light_maps
            .iter()
            .filter(|m| matches!(m, LightMap::Cube { .. }))
            .count() as u32
    }

    pub fn ortho_count(&self) -> u32 {
        self.light_maps.len() as u32 - self.cube_count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, TextureRef};

    #[test]
    fn a_mask_texture_keeps_coverage_at_the_cutoff_its_factor_alpha_leaves() {
        let mask = |alpha: f32| Material {
            base_color: [1.0, 1.0, 1.0, alpha],
            base_color_texture: Some(TextureRef {
                texture: 0,
                tex_coord: 0,
                transform: [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
            }),
            alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
            ..Material::default()
        };
        assert_eq!(texel_mask_cutoff(&[mask(1.0)], 0), Some(0.5));
        // Half the factor: a texel needs twice the alpha.
        assert_eq!(texel_mask_cutoff(&[mask(0.5)], 0), Some(1.0));
        // No texel passes under a factor below the cutoff; another texture is not this one.
        assert_eq!(texel_mask_cutoff(&[mask(0.25)], 0), None);
        assert_eq!(texel_mask_cutoff(&[mask(1.0)], 1), None);
    }
}
