//! glTF 2.0 -> a flat, GPU-ready [`Scene`]: world-space triangles, materials, textures, lights, cameras.
//!
//! Loading validates what it reads and fails with an error that names the file and the problem; the renderer
//! can then trust every index and every float in a `Scene`.

pub mod alpha;
pub mod analysis;
pub mod animation;
pub mod bvh;
mod camera;
mod describe;
pub mod emitters;
pub mod environment;
mod gltf_load;
pub mod gpu;
pub mod landing;
pub mod light_power;
mod lights_cli;
mod mipmaps;
pub mod probes;
#[cfg(test)]
pub mod test_scenes;
pub mod texture_arrays;

pub use camera::{auto_camera, choose_camera, Camera, CameraOverride};
pub use describe::describe;
pub use gltf_load::{load, load_default, load_posed, Motion, SceneFile, DEFAULT_SCENE_NAME};
pub use lights_cli::{parse_light, parse_sun};

use glam::Vec3;

/// The largest coordinate (m) a scene, a light or a camera may have (100 000 km). A triangle's cross product
/// (twice its area) and its squared length, which areas, normals and emitters are computed from, then stay far
/// from f32 overflow: (12 x 1e16)^2 = 1.4e34 of 3.4e38.
pub const MAX_COORDINATE: f32 = 1e8;

/// One vertex of the flattened scene, in world space (node transforms applied).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    /// Unit shading normal (flat face normal where the primitive has none, as glTF requires).
    pub normal: [f32; 3],
    pub uv: [f32; 2],
    /// Index into [`Scene::materials`].
    pub material: u32,
    /// Linear RGBA multiplying the material's base colour and alpha (glTF COLOR_0; white and opaque without it).
    pub color: [f32; 4],
    /// Unit tangent (xyz, along +u of the normal map) and bitangent sign (w: bitangent = w x normal x tangent), for
    /// normal maps: glTF TANGENT, else MikkTSpace's; (1, 0, 0, 1) where the material has no normal map.
    pub tangent: [f32; 4],
    /// TEXCOORD_1 (zero without it), for the textures that ask for it.
    pub uv1: [f32; 2],
}

/// How a texture is sampled: glTF wrap modes (`gltf::texture::WrappingMode` as u32: 0 clamp, 1 mirrored, 2 repeat)
/// and whether magnification/minification is nearest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    pub wrap_s: u32,
    pub wrap_t: u32,
    pub nearest: bool,
}

impl SamplerDesc {
    /// The 5 bits glsl/common/textures.glsl filters a texture by: wrap s, wrap t (2 bits each), nearest.
    pub fn shader_bits(&self) -> u32 {
        self.wrap_s | self.wrap_t << 2 | u32::from(self.nearest) << 4
    }
}

/// A decoded image, RGBA8, with the colour space it is read in (base colour and emissive are sRGB).
#[derive(Clone, Debug)]
pub struct Texture {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Shared: posing a scene for every frame of a sequence copies its textures by reference.
    pub rgba8: std::sync::Arc<[u8]>,
    pub srgb: bool,
    pub sampler: SamplerDesc,
}

/// A texture reference of a material: texture index and the KHR_texture_transform as a 2x3 matrix (column-major,
/// uv' = M * (u, v, 1)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    pub texture: u32,
    /// The texture coordinates it reads: TEXCOORD_0 or TEXCOORD_1.
    pub tex_coord: u32,
    pub transform: [[f32; 2]; 3],
}

/// A glTF metallic-roughness material with the extensions photongi reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear RGBA base colour factor.
    pub base_color: [f32; 4],
    pub base_color_texture: Option<TextureRef>,
    pub metallic: f32,
    pub roughness: f32,
    /// Metallic in B, roughness in G (glTF layout).
    pub metallic_roughness_texture: Option<TextureRef>,
    /// Emitted radiance: emissiveFactor x KHR_materials_emissive_strength (W/(m2 sr) at efficacy 1).
    pub emissive: [f32; 3],
    pub emissive_texture: Option<TextureRef>,
    /// Tangent-space normal map (linear) and its scale (the x and y of its normals).
    pub normal_texture: Option<TextureRef>,
    pub normal_scale: f32,
    /// KHR_materials_transmission factor (0 = opaque).
    pub transmission: f32,
    /// KHR_materials_ior (1.5 by default).
    pub ior: f32,
    /// KHR_materials_specular: specular factor and colour (1 and white by default).
    pub specular: f32,
    pub specular_color: [f32; 3],
    /// KHR_materials_volume with a thickness above 0: transmission is through a solid (refracting) body, else
    /// thin-walled.
    pub volume: bool,
    pub double_sided: bool,
    /// KHR_materials_unlit: its emission is its base colour, which COLOR_0 multiplies (as it does a base colour).
    pub unlit: bool,
    /// How the base colour's alpha (factor x texture x COLOR_0) covers the surface.
    pub alpha_mode: AlphaMode,
}

/// glTF alphaMode. Every pass (camera, impostors, shadows, photons, path tracer) reads it the same way: where the
/// surface is not there, light passes straight through it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha is not read.
    Opaque,
    /// The surface is there where alpha >= the cutoff, and absent elsewhere.
    Mask { cutoff: f32 },
    /// The surface is there with probability alpha (stochastic transparency): its light is alpha x the surface's
    /// plus (1 - alpha) x what lies behind it, unrefracted.
    Blend,
}

impl AlphaMode {
    /// Whether some of the surface may be missing: rays and rasterisation must test its alpha.
    pub fn is_tested(self) -> bool {
        self != AlphaMode::Opaque
    }
}

impl Default for Material {
    /// The glTF default material: white, fully rough, dielectric.
    fn default() -> Self {
        Self {
            name: "default".into(),
            base_color: [1.0; 4],
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            emissive: [0.0; 3],
            emissive_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            transmission: 0.0,
            ior: 1.5,
            specular: 1.0,
            specular_color: [1.0; 3],
            volume: false,
            double_sided: false,
            unlit: false,
            alpha_mode: AlphaMode::Opaque,
        }
    }
}

impl Material {
    pub fn is_emissive(&self) -> bool {
        self.emissive.iter().any(|&e| e > 0.0)
    }
    /// Mirror-like or refracting: a material that makes caustic paths (L S+ D).
    pub fn is_specular(&self) -> bool {
        self.transmission > 0.0 || (self.metallic > 0.5 && self.roughness < 0.2)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Point,
    /// Cone angles in radians, as KHR_lights_punctual.
    Spot {
        inner_cone: f32,
        outer_cone: f32,
    },
    Directional,
}

/// A punctual light in world space. `intensity` is linear RGB colour x glTF intensity, read radiometrically:
/// W/sr for point and spot (cd), W/m2 for directional (lux).
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub name: String,
    pub kind: LightKind,
    pub position: Vec3,
    /// Unit direction the light travels in (the node's -Z), for spot and directional lights.
    pub direction: Vec3,
    pub intensity: Vec3,
    /// KHR_lights_punctual range (None = infinite).
    pub range: Option<f32>,
}

/// Axis-aligned bounds of the scene's triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub fn empty() -> Self {
        Self {
            min: Vec3::splat(f32::INFINITY),
            max: Vec3::splat(f32::NEG_INFINITY),
        }
    }
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    /// Radius of the bounding sphere around [`Bounds::center`].
    pub fn radius(&self) -> f32 {
        (self.max - self.min).length() * 0.5
    }
}

/// The flattened scene the renderer consumes.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Where it came from (a path, or the name of the embedded default scene), for messages.
    pub source: String,
    pub vertices: Vec<Vertex>,
    /// Three per triangle, each < vertices.len().
    pub indices: Vec<u32>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    /// Light from infinitely far away (`--env`, `--sky`): none from a glTF file.
    pub environment: Option<environment::Environment>,
    pub cameras: Vec<Camera>,
    pub bounds: Bounds,
    pub extensions_used: Vec<String>,
    /// Things skipped or defaulted while loading (non-triangle primitives, ...), printed by the CLI.
    pub warnings: Vec<String>,
    /// The file's animations (`--animation`, `--time` pose the scene with one of them at load).
    pub animations: Vec<animation::AnimationRange>,
}

impl Scene {
    /// The triangles as corner indices into `vertices`, in file order (BVH hits name them by this position).
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        self.indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect()
    }
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
    /// Total area of the triangles (m2).
    pub fn surface_area(&self) -> f64 {
        self.indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] =
                    [0, 1, 2].map(|k| Vec3::from(self.vertices[t[k] as usize].position));
                0.5 * f64::from((b - a).cross(c - a).length())
            })
            .sum()
    }
    /// Triangles whose material emits light.
    pub fn emissive_triangle_count(&self) -> usize {
        self.indices
            .chunks_exact(3)
            .filter(|t| {
                self.materials[self.vertices[t[0] as usize].material as usize].is_emissive()
            })
            .count()
    }
}
