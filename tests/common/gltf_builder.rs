//! Builds small synthetic glTF files for tests:
//!
//! ```ignore
//! let path = GltfBuilder::new()
//!     .material(Material::diffuse([1.0; 3]).specular(0.0)) // material 0
//!     .mesh(plane(2.0), Some(0))                            // mesh 0
//!     .node(Node::new().mesh(0))
//!     .node(Node::new().light(Light::point(1.0)).translation([0.0, 1.0, 0.0]))
//!     .write(dir, "plane");
//! ```
//!
//! Materials, textures, meshes and nodes get indices in the order they are added; nodes that are no node's
//! child are the scene's roots. Nothing is validated, so tests can write broken files on purpose (see also
//! [`GltfBuilder::edit_json`]).

use serde_json::{json, Map, Value};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The vertices of one mesh primitive. glTF modes: 4 triangles (default), 5 strip, 6 fan, 1 lines, 0 points.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    pub positions: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
    pub uvs: Option<Vec<[f32; 2]>>,
    /// TEXCOORD_1.
    pub uvs1: Option<Vec<[f32; 2]>>,
    /// COLOR_0, linear RGB.
    pub colors: Option<Vec<[f32; 3]>>,
    pub indices: Option<Vec<u32>>,
    pub mode: u32,
}

impl Geometry {
    pub fn indexed(positions: Vec<[f32; 3]>, indices: Vec<u32>) -> Self {
        Self {
            positions,
            normals: None,
            uvs: None,
            uvs1: None,
            colors: None,
            indices: Some(indices),
            mode: 4,
        }
    }
    pub fn unindexed(positions: Vec<[f32; 3]>) -> Self {
        Self {
            positions,
            normals: None,
            uvs: None,
            uvs1: None,
            colors: None,
            indices: None,
            mode: 4,
        }
    }
    pub fn normals(mut self, normals: Vec<[f32; 3]>) -> Self {
        self.normals = Some(normals);
        self
    }
    pub fn without_normals(mut self) -> Self {
        self.normals = None;
        self
    }
    pub fn uvs(mut self, uvs: Vec<[f32; 2]>) -> Self {
        self.uvs = Some(uvs);
        self
    }
    pub fn uvs1(mut self, uvs: Vec<[f32; 2]>) -> Self {
        self.uvs1 = Some(uvs);
        self
    }
    pub fn colors(mut self, colors: Vec<[f32; 3]>) -> Self {
        self.colors = Some(colors);
        self
    }
    pub fn mode(mut self, mode: u32) -> Self {
        self.mode = mode;
        self
    }
}

/// A `size` x `size` square in the XZ plane at y = 0, centred on the origin, facing +Y, with uvs over [0, 1]^2.
pub fn plane(size: f32) -> Geometry {
    let h = size / 2.0;
    Geometry::indexed(
        vec![[-h, 0.0, h], [h, 0.0, h], [h, 0.0, -h], [-h, 0.0, -h]],
        vec![0, 1, 2, 0, 2, 3],
    )
    .normals(vec![[0.0, 1.0, 0.0]; 4])
    .uvs(vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
}

/// [`plane`] of `n` x `n` squares (2 n^2 triangles), with the same corners, normals and uvs.
pub fn grid(size: f32, n: u32) -> Geometry {
    let corners =
        (0..=n).flat_map(|j| (0..=n).map(move |i| (i as f32 / n as f32, j as f32 / n as f32)));
    let positions = corners
        .clone()
        .map(|(u, v)| [(u - 0.5) * size, 0.0, (0.5 - v) * size])
        .collect::<Vec<_>>();
    let uvs = corners.map(|(u, v)| [u, 1.0 - v]).collect();
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let indices = (0..n)
        .flat_map(|j| {
            (0..n).flat_map(move |i| {
                [
                    at(i, j),
                    at(i + 1, j),
                    at(i + 1, j + 1),
                    at(i, j),
                    at(i + 1, j + 1),
                    at(i, j + 1),
                ]
            })
        })
        .collect();
    let count = positions.len();
    Geometry::indexed(positions, indices)
        .normals(vec![[0.0, 1.0, 0.0]; count])
        .uvs(uvs)
}

/// The unit cube [-0.5, 0.5]^3: 6 faces of 4 vertices with outward normals, CCW seen from outside.
pub fn cube() -> Geometry {
    // (normal, u, v) with u x v = normal, so that the corners (-u-v, +u-v, +u+v, -u+v) run CCW.
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    let (mut positions, mut normals, mut uvs, mut indices) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (n, u, v) in faces {
        let base = positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            positions.push(std::array::from_fn(|k| {
                0.5 * (n[k] + su * u[k] + sv * v[k])
            }));
            normals.push(n);
            uvs.push([(su + 1.0) / 2.0, (1.0 - sv) / 2.0]);
        }
        indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
    }
    Geometry::indexed(positions, indices)
        .normals(normals)
        .uvs(uvs)
}

/// The unit sphere (radius 0.5) as `rings` x 2 `rings` quads in latitude and longitude, smooth normals, CCW seen
/// from outside.
pub fn sphere(rings: u32) -> Geometry {
    let (mut positions, mut normals, mut indices) = (Vec::new(), Vec::new(), Vec::new());
    let segments = 2 * rings;
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let n = [
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            ];
            positions.push(n.map(|c| 0.5 * c));
            normals.push(n);
        }
    }
    for i in 0..rings {
        for j in 0..segments {
            let (a, b) = (i * (segments + 1) + j, (i + 1) * (segments + 1) + j);
            indices.extend([a, b, b + 1, a, b + 1, a + 1]);
        }
    }
    Geometry::indexed(positions, indices).normals(normals)
}

/// A reference from a material to a texture of the builder, with an optional KHR_texture_transform.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureRef {
    pub texture: usize,
    pub tex_coord: u32,
    /// (offset, rotation in radians, scale).
    pub transform: Option<([f32; 2], f32, [f32; 2])>,
}

impl TextureRef {
    pub fn new(texture: usize) -> Self {
        Self {
            texture,
            tex_coord: 0,
            transform: None,
        }
    }
    pub fn transform(mut self, offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Self {
        self.transform = Some((offset, rotation, scale));
        self
    }
    pub fn tex_coord(mut self, set: u32) -> Self {
        self.tex_coord = set;
        self
    }
}

/// A glTF metallic-roughness material with the extensions photongi reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub base_color: [f32; 4],
    pub metallic: f32,
    pub roughness: f32,
    pub emissive: [f32; 3],
    /// KHR_materials_emissive_strength (written when not 1).
    pub emissive_strength: f32,
    /// KHR_materials_specular factor and colour.
    pub specular: Option<(f32, [f32; 3])>,
    pub transmission: Option<f32>,
    pub ior: Option<f32>,
    /// KHR_materials_volume thickness.
    pub volume: Option<f32>,
    pub double_sided: bool,
    pub base_color_texture: Option<TextureRef>,
    pub metallic_roughness_texture: Option<TextureRef>,
    pub emissive_texture: Option<TextureRef>,
}

impl Material {
    /// A smooth solid glass (KHR_materials_volume) of tint `rgb`.
    pub fn solid_glass(rgb: [f32; 3]) -> Self {
        Self::diffuse(rgb)
            .roughness(0.0)
            .transmission(1.0)
            .volume(1.0)
    }

    /// A smooth thin-walled glass of tint `rgb`.
    pub fn thin_glass(rgb: [f32; 3]) -> Self {
        Self::diffuse(rgb).roughness(0.0).transmission(1.0)
    }

    /// A metal of colour `rgb` and roughness 0.3.
    pub fn rough_metal(rgb: [f32; 3]) -> Self {
        Self::diffuse(rgb).metallic(1.0).roughness(0.3)
    }

    /// A rough dielectric (metallic 0, roughness 1) of this linear base colour.
    pub fn diffuse(rgb: [f32; 3]) -> Self {
        Self {
            name: "diffuse".into(),
            base_color: [rgb[0], rgb[1], rgb[2], 1.0],
            metallic: 0.0,
            roughness: 1.0,
            emissive: [0.0; 3],
            emissive_strength: 1.0,
            specular: None,
            transmission: None,
            ior: None,
            volume: None,
            double_sided: false,
            base_color_texture: None,
            metallic_roughness_texture: None,
            emissive_texture: None,
        }
    }
    pub fn name(mut self, name: &str) -> Self {
        self.name = name.into();
        self
    }
    pub fn metallic(mut self, metallic: f32) -> Self {
        self.metallic = metallic;
        self
    }
    pub fn roughness(mut self, roughness: f32) -> Self {
        self.roughness = roughness;
        self
    }
    /// Emitted radiance = `rgb` x `strength`.
    pub fn emissive(mut self, rgb: [f32; 3], strength: f32) -> Self {
        self.emissive = rgb;
        self.emissive_strength = strength;
        self
    }
    /// KHR_materials_specular factor with a white specular colour (0 removes the dielectric specular lobe).
    pub fn specular(mut self, factor: f32) -> Self {
        self.specular = Some((factor, [1.0; 3]));
        self
    }
    pub fn specular_color(mut self, factor: f32, rgb: [f32; 3]) -> Self {
        self.specular = Some((factor, rgb));
        self
    }
    pub fn transmission(mut self, factor: f32) -> Self {
        self.transmission = Some(factor);
        self
    }
    pub fn ior(mut self, ior: f32) -> Self {
        self.ior = Some(ior);
        self
    }
    pub fn volume(mut self, thickness: f32) -> Self {
        self.volume = Some(thickness);
        self
    }
    pub fn double_sided(mut self) -> Self {
        self.double_sided = true;
        self
    }
    pub fn base_color_texture(mut self, t: TextureRef) -> Self {
        self.base_color_texture = Some(t);
        self
    }
    pub fn metallic_roughness_texture(mut self, t: TextureRef) -> Self {
        self.metallic_roughness_texture = Some(t);
        self
    }
    pub fn emissive_texture(mut self, t: TextureRef) -> Self {
        self.emissive_texture = Some(t);
        self
    }
}

/// An image (stored in the buffer) with its sampler: GL wrap codes and whether it magnifies with nearest.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub image: Vec<u8>,
    pub wrap: [u32; 2],
    pub nearest: bool,
}

impl Texture {
    /// Encoded image bytes (PNG or JPEG, or anything, to test decoding errors), repeat wrap, linear filter.
    pub fn encoded(image: Vec<u8>) -> Self {
        Self {
            image,
            wrap: [10497; 2],
            nearest: false,
        }
    }
    /// A PNG of `width` x `height` RGBA8 pixels.
    pub fn rgba(width: u32, height: u32, rgba8: &[u8]) -> Self {
        let image = image::RgbaImage::from_raw(width, height, rgba8.to_vec())
            .expect("width * height * 4 bytes");
        let mut png = std::io::Cursor::new(Vec::new());
        image
            .write_to(&mut png, image::ImageFormat::Png)
            .expect("PNG encodes");
        Self::encoded(png.into_inner())
    }
    /// A 2x2 tangent-space normal map whose every texel tilts the normal by `tilt` radians toward +u, and that
    /// texel (RGB, as stored).
    pub fn tilted_normals(tilt: f32) -> (Self, [u8; 3]) {
        let texel = [0.5 * (tilt.sin() + 1.0), 0.5, 0.5 * (tilt.cos() + 1.0)]
            .map(|c| (c * 255.0).round() as u8);
        let rgba: Vec<u8> = (0..4)
            .flat_map(|_| [texel[0], texel[1], texel[2], 255])
            .collect();
        (Self::rgba(2, 2, &rgba), texel)
    }
    /// GL wrap codes: 33071 clamp-to-edge, 33648 mirrored repeat, 10497 repeat.
    pub fn wrap(mut self, s: u32, t: u32) -> Self {
        self.wrap = [s, t];
        self
    }
    pub fn nearest(mut self) -> Self {
        self.nearest = true;
        self
    }
}

/// A KHR_lights_punctual light; its node gives position and direction (-Z).
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub kind: &'static str,
    pub intensity: f32,
    pub color: [f32; 3],
    pub range: Option<f32>,
    /// Spot cone angles (inner, outer) in radians.
    pub cones: Option<(f32, f32)>,
}

impl Light {
    /// `candela` cd (W/sr at efficacy 1).
    pub fn point(candela: f32) -> Self {
        Self {
            kind: "point",
            intensity: candela,
            color: [1.0; 3],
            range: None,
            cones: None,
        }
    }
    pub fn spot(candela: f32, inner_cone: f32, outer_cone: f32) -> Self {
        Self {
            kind: "spot",
            cones: Some((inner_cone, outer_cone)),
            ..Self::point(candela)
        }
    }
    /// `lux` lx (W/m2 at efficacy 1).
    pub fn directional(lux: f32) -> Self {
        Self {
            kind: "directional",
            ..Self::point(lux)
        }
    }
    pub fn color(mut self, rgb: [f32; 3]) -> Self {
        self.color = rgb;
        self
    }
    pub fn range(mut self, range: f32) -> Self {
        self.range = Some(range);
        self
    }
}

/// A perspective camera; its node gives the eye and the view direction (-Z, +Y up).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: Option<String>,
    pub yfov: f32,
    pub znear: f32,
    /// None = glTF's infinite projection.
    pub zfar: Option<f32>,
}

impl Camera {
    pub fn perspective(yfov: f32) -> Self {
        Self {
            name: None,
            yfov,
            znear: 0.01,
            zfar: Some(100.0),
        }
    }
    pub fn name(mut self, name: &str) -> Self {
        self.name = Some(name.into());
        self
    }
    pub fn clip(mut self, znear: f32, zfar: Option<f32>) -> Self {
        self.znear = znear;
        self.zfar = zfar;
        self
    }
}

/// A scene node: TRS or a column-major matrix, and what it carries.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Node {
    pub name: Option<String>,
    pub mesh: Option<usize>,
    pub light: Option<Light>,
    pub camera: Option<Camera>,
    pub children: Vec<usize>,
    pub translation: Option<[f32; 3]>,
    /// Unit quaternion [x, y, z, w].
    pub rotation: Option<[f32; 4]>,
    pub scale: Option<[f32; 3]>,
    /// Column-major, as glTF.
    pub matrix: Option<[f32; 16]>,
}

impl Node {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn name(mut self, name: &str) -> Self {
        self.name = Some(name.into());
        self
    }
    pub fn mesh(mut self, mesh: usize) -> Self {
        self.mesh = Some(mesh);
        self
    }
    pub fn light(mut self, light: Light) -> Self {
        self.light = Some(light);
        self
    }
    pub fn camera(mut self, camera: Camera) -> Self {
        self.camera = Some(camera);
        self
    }
    pub fn children(mut self, children: impl IntoIterator<Item = usize>) -> Self {
        self.children.extend(children);
        self
    }
    pub fn translation(mut self, t: [f32; 3]) -> Self {
        self.translation = Some(t);
        self
    }
    pub fn rotation(mut self, xyzw: [f32; 4]) -> Self {
        self.rotation = Some(xyzw);
        self
    }
    pub fn scale(mut self, s: [f32; 3]) -> Self {
        self.scale = Some(s);
        self
    }
    pub fn matrix(mut self, column_major: [f32; 16]) -> Self {
        self.matrix = Some(column_major);
        self
    }
}

/// A mesh primitive: its geometry and material (None = the glTF default material).
pub type Primitive = (Geometry, Option<usize>);

/// A change to the JSON made just before writing.
type JsonEdit = Box<dyn Fn(&mut Value)>;

/// Collects a glTF document; `write*` serialise it. See the module docs.
#[derive(Default)]
pub struct GltfBuilder {
    materials: Vec<Material>,
    textures: Vec<Texture>,
    meshes: Vec<Vec<Primitive>>,
    nodes: Vec<Node>,
    required: Vec<String>,
    edits: Vec<JsonEdit>,
}

/// The binary buffer being written, with its views and accessors.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn view(&mut self, data: &[u8]) -> usize {
        self.bytes.resize(self.bytes.len().next_multiple_of(4), 0);
        self.views
            .push(json!({ "buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len() }));
        self.bytes.extend_from_slice(data);
        self.views.len() - 1
    }

    fn accessor(&mut self, data: &[u8], component_type: u32, ty: &str, count: usize) -> usize {
        let view = self.view(data);
        self.accessors.push(json!({ "bufferView": view, "componentType": component_type, "type": ty, "count": count }));
        self.accessors.len() - 1
    }

    /// FLOAT VEC2/VEC3; with `bounds`, min and max of the finite values (POSITION must have them).
    fn floats<const N: usize>(&mut self, values: &[[f32; N]], bounds: bool) -> usize {
        let bytes: Vec<u8> = values
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let index = self.accessor(&bytes, 5126, &format!("VEC{N}"), values.len());
        if bounds {
            let fold = |pick: fn(f32, f32) -> f32| -> Vec<f32> {
                (0..N)
                    .map(|k| {
                        values
                            .iter()
                            .map(|v| v[k])
                            .filter(|x| x.is_finite())
                            .reduce(pick)
                            .unwrap_or(0.0)
                    })
                    .collect()
            };
            self.accessors[index]["min"] = json!(fold(f32::min));
            self.accessors[index]["max"] = json!(fold(f32::max));
        }
        index
    }
}

impl GltfBuilder {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn material(mut self, material: Material) -> Self {
        self.materials.push(material);
        self
    }
    pub fn texture(mut self, texture: Texture) -> Self {
        self.textures.push(texture);
        self
    }
    /// A mesh of one primitive; `material` None = the glTF default material.
    pub fn mesh(self, geometry: Geometry, material: Option<usize>) -> Self {
        self.mesh_of(vec![(geometry, material)])
    }
    /// A mesh of several primitives.
    pub fn mesh_of(mut self, primitives: Vec<Primitive>) -> Self {
        self.meshes.push(primitives);
        self
    }
    pub fn node(mut self, node: Node) -> Self {
        self.nodes.push(node);
        self
    }
    /// Adds to extensionsRequired (and extensionsUsed).
    pub fn require_extension(mut self, name: &str) -> Self {
        self.required.push(name.into());
        self
    }
    /// Edits the JSON just before it is written, e.g. to break it: `|j| j["accessors"][0]["count"] = 99.into()`.
    pub fn edit_json(mut self, edit: impl Fn(&mut Value) + 'static) -> Self {
        self.edits.push(Box::new(edit));
        self
    }

    /// `dir/name.gltf` with its buffer in `dir/name.bin`.
    pub fn write(&self, dir: &Path, name: &str) -> PathBuf {
        let (json, bin) = self.build(Some(format!("{name}.bin")));
        write_file(&dir.join(format!("{name}.bin")), &bin);
        let path = dir.join(format!("{name}.gltf"));
        write_file(&path, &serde_json::to_vec_pretty(&json).unwrap());
        path
    }

    /// `dir/name.gltf` with its buffer in a base64 data: URI.
    pub fn write_embedded(&self, dir: &Path, name: &str) -> PathBuf {
        use base64::Engine as _;
        let (_, bin) = self.build(None);
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bin)
        );
        let (json, _) = self.build(Some(uri));
        let path = dir.join(format!("{name}.gltf"));
        write_file(&path, &serde_json::to_vec_pretty(&json).unwrap());
        path
    }

    /// `dir/name.glb`: the JSON chunk and the buffer as its BIN chunk.
    pub fn write_glb(&self, dir: &Path, name: &str) -> PathBuf {
        let (json, mut bin) = self.build(None);
        let mut json = serde_json::to_vec(&json).unwrap();
        // Chunks are 4-byte aligned: JSON padded with spaces, BIN with zeros.
        json.resize(json.len().next_multiple_of(4), b' ');
        bin.resize(bin.len().next_multiple_of(4), 0);
        let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
        let mut glb = Vec::with_capacity(total);
        glb.extend(b"glTF");
        glb.extend(2u32.to_le_bytes());
        glb.extend((total as u32).to_le_bytes());
        glb.extend((json.len() as u32).to_le_bytes());
        glb.extend(b"JSON");
        glb.extend(&json);
        if !bin.is_empty() {
            glb.extend((bin.len() as u32).to_le_bytes());
            glb.extend(b"BIN\0");
            glb.extend(&bin);
        }
        let path = dir.join(format!("{name}.glb"));
        write_file(&path, &glb);
        path
    }

    /// The document and its buffer; `uri` None = the GLB BIN chunk.
    fn build(&self, uri: Option<String>) -> (Value, Vec<u8>) {
        let mut bin = Bin::default();
        let meshes: Vec<Value> = self
            .meshes
            .iter()
            .map(|primitives| {
                let primitives: Vec<Value> = primitives
                    .iter()
                    .map(|(g, material)| g.to_json(&mut bin, *material))
                    .collect();
                json!({ "primitives": primitives })
            })
            .collect();
        let materials: Vec<Value> = self.materials.iter().map(Material::to_json).collect();
        let (mut images, mut samplers, mut textures) = (Vec::new(), Vec::new(), Vec::new());
        for (i, t) in self.textures.iter().enumerate() {
            images.push(json!({ "bufferView": bin.view(&t.image), "mimeType": "image/png" }));
            let filter = if t.nearest { 9728 } else { 9729 };
            samplers.push(json!({ "wrapS": t.wrap[0], "wrapT": t.wrap[1], "magFilter": filter, "minFilter": filter }));
            textures.push(json!({ "source": i, "sampler": i }));
        }

        let (mut lights, mut cameras) = (Vec::new(), Vec::new());
        let nodes: Vec<Value> = self
            .nodes
            .iter()
            .map(|n| {
                let mut out = json!({
                    "name": n.name, "mesh": n.mesh, "translation": n.translation, "rotation": n.rotation,
                    "scale": n.scale, "matrix": n.matrix, "children": n.children,
                });
                if let Some(light) = &n.light {
                    out["extensions"] = json!({ "KHR_lights_punctual": { "light": lights.len() } });
                    lights.push(light.to_json());
                }
                if let Some(camera) = &n.camera {
                    out["camera"] = cameras.len().into();
                    cameras.push(camera.to_json());
                }
                out
            })
            .collect();

        let children: BTreeSet<usize> = self
            .nodes
            .iter()
            .flat_map(|n| n.children.iter().copied())
            .collect();
        let roots: Vec<usize> = (0..self.nodes.len())
            .filter(|i| !children.contains(i))
            .collect();
        let mut root = json!({
            "asset": { "version": "2.0", "generator": "photongi tests/common/gltf_builder.rs" },
            "scene": 0,
            "scenes": [{ "nodes": roots }],
        });
        let buffers = match bin.bytes.len() {
            0 => vec![],
            len => vec![json!({ "byteLength": len, "uri": uri })],
        };
        let required = self.required.iter().map(|e| json!(e)).collect();
        for (key, list) in [
            ("nodes", nodes),
            ("meshes", meshes),
            ("materials", materials),
            ("textures", textures),
            ("images", images),
            ("samplers", samplers),
            ("cameras", cameras),
            ("accessors", bin.accessors),
            ("bufferViews", bin.views),
            ("buffers", buffers),
            ("extensionsRequired", required),
        ] {
            if !list.is_empty() {
                root[key] = list.into();
            }
        }
        if !lights.is_empty() {
            root["extensions"] = json!({ "KHR_lights_punctual": { "lights": lights } });
        }
        drop_nulls_and_empty_lists(&mut root);
        let mut used: BTreeSet<String> = self.required.iter().cloned().collect();
        collect_extensions(&root, &mut used);
        if !used.is_empty() {
            root["extensionsUsed"] = json!(used);
        }
        for edit in &self.edits {
            edit(&mut root);
        }
        (root, bin.bytes)
    }
}

impl Geometry {
    /// The primitive, its data appended to `bin`.
    fn to_json(&self, bin: &mut Bin, material: Option<usize>) -> Value {
        let mut attributes = Map::new();
        attributes.insert("POSITION".into(), bin.floats(&self.positions, true).into());
        if let Some(normals) = &self.normals {
            attributes.insert("NORMAL".into(), bin.floats(normals, false).into());
        }
        if let Some(uvs) = &self.uvs {
            attributes.insert("TEXCOORD_0".into(), bin.floats(uvs, false).into());
        }
        if let Some(uvs) = &self.uvs1 {
            attributes.insert("TEXCOORD_1".into(), bin.floats(uvs, false).into());
        }
        if let Some(colors) = &self.colors {
            attributes.insert("COLOR_0".into(), bin.floats(colors, false).into());
        }
        let indices = self.indices.as_ref().map(|indices| {
            let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            bin.accessor(&bytes, 5125, "SCALAR", indices.len())
        });
        json!({ "attributes": attributes, "indices": indices, "material": material, "mode": self.mode })
    }
}

impl TextureRef {
    fn to_json(&self) -> Value {
        let transform = self.transform.map(|(offset, rotation, scale)| {
            json!({ "KHR_texture_transform": { "offset": offset, "rotation": rotation, "scale": scale } })
        });
        json!({ "index": self.texture, "texCoord": self.tex_coord, "extensions": transform })
    }
}

impl Material {
    fn to_json(&self) -> Value {
        let texture = |t: &Option<TextureRef>| t.as_ref().map(TextureRef::to_json);
        let extensions = json!({
            "KHR_materials_emissive_strength": (self.emissive_strength != 1.0)
                .then(|| json!({ "emissiveStrength": self.emissive_strength })),
            "KHR_materials_specular": self.specular
                .map(|(factor, color)| json!({ "specularFactor": factor, "specularColorFactor": color })),
            "KHR_materials_transmission": self.transmission.map(|t| json!({ "transmissionFactor": t })),
            "KHR_materials_ior": self.ior.map(|ior| json!({ "ior": ior })),
            "KHR_materials_volume": self.volume.map(|t| json!({ "thicknessFactor": t })),
        });
        json!({
            "name": self.name,
            "pbrMetallicRoughness": {
                "baseColorFactor": self.base_color,
                "metallicFactor": self.metallic,
                "roughnessFactor": self.roughness,
                "baseColorTexture": texture(&self.base_color_texture),
                "metallicRoughnessTexture": texture(&self.metallic_roughness_texture),
            },
            "emissiveFactor": self.emissive,
            "emissiveTexture": texture(&self.emissive_texture),
            "doubleSided": self.double_sided,
            "extensions": extensions,
        })
    }
}

impl Light {
    fn to_json(&self) -> Value {
        let spot = self
            .cones
            .map(|(inner, outer)| json!({ "innerConeAngle": inner, "outerConeAngle": outer }));
        json!({ "type": self.kind, "intensity": self.intensity, "color": self.color, "range": self.range, "spot": spot })
    }
}

impl Camera {
    fn to_json(&self) -> Value {
        json!({
            "name": self.name,
            "type": "perspective",
            "perspective": { "yfov": self.yfov, "znear": self.znear, "zfar": self.zfar },
        })
    }
}

/// Optional fields are written as null above; glTF wants them absent (and no empty arrays or objects).
fn drop_nulls_and_empty_lists(value: &mut Value) {
    match value {
        Value::Object(map) => {
            map.values_mut().for_each(drop_nulls_and_empty_lists);
            map.retain(|_, v| match v {
                Value::Null => false,
                Value::Array(items) => !items.is_empty(),
                Value::Object(fields) => !fields.is_empty(),
                _ => true,
            });
        }
        Value::Array(items) => items.iter_mut().for_each(drop_nulls_and_empty_lists),
        _ => {}
    }
}

/// Every extension a document uses: the keys of all its "extensions" objects.
fn collect_extensions(value: &Value, out: &mut BTreeSet<String>) {
    match value {
        Value::Object(map) => {
            if let Some(Value::Object(extensions)) = map.get("extensions") {
                out.extend(extensions.keys().cloned());
            }
            map.values().for_each(|v| collect_extensions(v, out));
        }
        Value::Array(items) => items.iter().for_each(|v| collect_extensions(v, out)),
        _ => {}
    }
}

fn write_file(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}
