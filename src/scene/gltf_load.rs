//! glTF 2.0 (`.gltf` with external or `data:` buffers and images, or `.glb`) -> [`Scene`].
//!
//! gltf parses and checks index references; buffers and images are resolved here, so that each failure names
//! the file and the problem, and every accessor is range- and type-checked before gltf's reader touches it
//! (the reader panics on some malformed input).

use super::animation::{
    self, Animation, AnimationRange, Channel, Interpolation, Pose, Property, Trs,
};
use super::light_power::ScenePower;
use super::{
    AlphaMode, Bounds, Camera, Light, LightKind, Material, SamplerDesc, Scene, Texture, TextureRef,
    Vertex, MAX_COORDINATE,
};
use anyhow::{anyhow, bail, Context, Result};
use base64::Engine as _;
use glam::{Mat3, Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::util::ReadOutputs;
use gltf::mesh::{Mode, Semantic};
use std::borrow::Cow;
use std::collections::hash_map::Entry;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::Path;

/// The name [`load_default`] gives as [`Scene::source`].
pub const DEFAULT_SCENE_NAME: &str = "CornellBox-Point (embedded)";
const DEFAULT_GLTF: &[u8] = include_bytes!("../../assets/CornellBox-Point/CornellBox-Point.gltf");
const DEFAULT_BIN_URI: &str = "CornellBox-Point.bin";
const DEFAULT_BIN: &[u8] = include_bytes!("../../assets/CornellBox-Point/CornellBox-Point.bin");

/// The extensions whose data the loader reads; a file that requires any other one is refused.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_volume",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "EXT_mesh_gpu_instancing",
    "KHR_materials_unlit",
    "KHR_texture_transform",
];

/// Largest image side (texels) read: what Vulkan devices commonly hold. A header that claims more is refused
/// before anything is allocated.
const MAX_IMAGE_SIDE: u32 = 16384;

const VEC3_F32: &[(DataType, Dimensions)] = &[(DataType::F32, Dimensions::Vec3)];
/// Animated rotations and weights may be normalised integers (glTF 3.11, animation samplers).
const ROTATION: &[(DataType, Dimensions)] = &[
    (DataType::F32, Dimensions::Vec4),
    (DataType::I8, Dimensions::Vec4),
    (DataType::U8, Dimensions::Vec4),
    (DataType::I16, Dimensions::Vec4),
    (DataType::U16, Dimensions::Vec4),
];
const WEIGHTS: &[(DataType, Dimensions)] = &[
    (DataType::F32, Dimensions::Scalar),
    (DataType::I8, Dimensions::Scalar),
    (DataType::U8, Dimensions::Scalar),
    (DataType::I16, Dimensions::Scalar),
    (DataType::U16, Dimensions::Scalar),
];
const JOINTS: &[(DataType, Dimensions)] = &[
    (DataType::U8, Dimensions::Vec4),
    (DataType::U16, Dimensions::Vec4),
];
const SKIN_WEIGHTS: &[(DataType, Dimensions)] = &[
    (DataType::F32, Dimensions::Vec4),
    (DataType::U8, Dimensions::Vec4),
    (DataType::U16, Dimensions::Vec4),
];
const TEXCOORD: &[(DataType, Dimensions)] = &[
    (DataType::F32, Dimensions::Vec2),
    (DataType::U8, Dimensions::Vec2),
    (DataType::U16, Dimensions::Vec2),
];
const COLOR: &[(DataType, Dimensions)] = &[
    (DataType::F32, Dimensions::Vec3),
    (DataType::F32, Dimensions::Vec4),
    (DataType::U8, Dimensions::Vec3),
    (DataType::U8, Dimensions::Vec4),
    (DataType::U16, Dimensions::Vec3),
    (DataType::U16, Dimensions::Vec4),
];
const INDEX: &[(DataType, Dimensions)] = &[
    (DataType::U8, Dimensions::Scalar),
    (DataType::U16, Dimensions::Scalar),
    (DataType::U32, Dimensions::Scalar),
];

/// The most triangles a scene may have once meshes are instanced (u32 indices, GPU memory).
const MAX_TRIANGLES: usize = 1 << 24;

/// Reads what a relative (still percent-encoded) URI names: a file beside the glTF, or an embedded asset.
type UriReader<'a> = &'a dyn Fn(&str) -> Result<Vec<u8>>;
/// The [`UriReader`] a [`SceneFile`] keeps.
type BoxedUriReader = Box<dyn Fn(&str) -> Result<Vec<u8>> + Send>;

/// Loads a `.gltf` or `.glb` file with its nodes as the file places them; errors start with the path and name
/// the problem.
pub fn load(path: &Path) -> Result<Scene> {
    load_posed(path, None)
}

/// [`load`] with the nodes posed by one of the file's animations at a time.
pub fn load_posed(path: &Path, pose: Option<&Pose>) -> Result<Scene> {
    SceneFile::open(path)?.scene(pose)
}

/// The embedded default scene (assets/CornellBox-Point), resolved from memory.
pub fn load_default() -> Result<Scene> {
    SceneFile::embedded_default()?.scene(None)
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| {
        let shown = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        match e.kind() {
            std::io::ErrorKind::NotFound => anyhow!("file not found at {}", shown.display()),
            _ => anyhow!("cannot read {}: {e}", shown.display()),
        }
    })
}

/// What a pose moves: the triangles' vertices (in the order of [`Scene::vertices`]), the file's lights and
/// cameras, and the bounds of the posed triangles.
#[derive(Clone, Debug)]
pub struct Motion {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    pub lights: Vec<Light>,
    pub cameras: Vec<Camera>,
    pub bounds: Bounds,
}

/// A glTF file read once and posed as often as asked (`photongi animate` poses it per frame): what no pose
/// changes (buffers, materials, decoded textures, meshes' own vertices) is read once and kept.
pub struct SceneFile {
    source: String,
    document: gltf::Document,
    loader: Loader,
    animations: Vec<Animation>,
    extensions_used: Vec<String>,
    /// glTF mesh index -> its primitives, read at the first pose that places the mesh.
    meshes: HashMap<usize, Vec<LocalPrimitive>>,
}

impl SceneFile {
    /// Reads and checks `path`. An animation that cannot be read is a warning, and an error where it is chosen.
    pub fn open(path: &Path) -> Result<Self> {
        let source = path.display().to_string();
        let bytes = read_file(path).map_err(|e| anyhow!("{source}: {e}"))?;
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let read_uri = Box::new(move |uri: &str| {
            read_file(&dir.join(String::from_utf8_lossy(&percent_decode(uri)).as_ref()))
        });
        Self::parse(&source, &bytes, read_uri).map_err(|e| anyhow!("{source}: {e:#}"))
    }

    /// The embedded default scene (assets/CornellBox-Point): no animations.
    pub fn embedded_default() -> Result<Self> {
        let read_uri = Box::new(|uri: &str| match uri {
            DEFAULT_BIN_URI => Ok(DEFAULT_BIN.to_vec()),
            _ => bail!("'{uri}' is not embedded"),
        });
        let name = DEFAULT_SCENE_NAME;
        Self::parse(name, DEFAULT_GLTF, read_uri).map_err(|e| anyhow!("{name}: {e:#}"))
    }

    /// First and last key times (seconds) of the animation `pose` names (its time unused), or `None` when the
    /// file has no animations.
    pub fn animation_range(&self, pose: &Pose) -> Result<Option<(f32, f32)>> {
        if self.animations.is_empty() {
            return Ok(None);
        }
        let animation = animation::choose(&self.animations, pose)
            .map_err(|e| anyhow!("{}: {e:#}", self.source))?;
        Ok(Some(animation.range))
    }

    fn parse(source: &str, bytes: &[u8], read_uri: BoxedUriReader) -> Result<Self> {
        let gltf::Gltf { document, blob } = parse(bytes)?;
        let buffers = resolve_buffers(&document, blob, &*read_uri)?;
        // Sorted, each once (a file may list one twice).
        let extensions_used: Vec<String> = document
            .extensions_used()
            .map(str::to_owned)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let mut loader = Loader {
            read_uri,
            buffers,
            warnings: extensions_used
                .iter()
                .filter(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str()))
                .map(|e| format!("extension {e} is not supported: ignored"))
                .collect(),
            materials: Vec::new(),
            material_slots: HashMap::new(),
            textures: Vec::new(),
            texture_slots: HashMap::new(),
        };
        // A broken animation only matters to a render that poses the file with it (`animation::choose`).
        let animations = read_animations(&document, &loader.buffers);
        for error in animations.iter().filter_map(|a| a.broken.as_ref()) {
            loader.warnings.push(format!(
                "{error}: this animation is ignored (an error where --animation chooses it)"
            ));
        }
        Ok(Self {
            source: source.into(),
            document,
            loader,
            animations,
            extensions_used,
            meshes: HashMap::new(),
        })
    }

    /// The scene posed by `pose` (None: as the file places its nodes).
    pub fn scene(&mut self, pose: Option<&Pose>) -> Result<Scene> {
        let source = self.source.clone();
        let with_source = |e: anyhow::Error| anyhow!("{source}: {e:#}");
        let motion = self.pose(pose).map_err(with_source)?;
        let scene = Scene {
            source: self.source.clone(),
            vertices: motion.vertices,
            indices: motion.indices,
            materials: self.loader.materials.clone(),
            textures: self.loader.textures.clone(),
            lights: motion.lights,
            environment: None,
            cameras: motion.cameras,
            bounds: motion.bounds,
            extensions_used: self.extensions_used.clone(),
            warnings: self.loader.warnings.clone(),
            animations: self
                .animations
                .iter()
                .map(|a| {
                    let (start, end) = a.range;
                    AnimationRange {
                        name: a.name.clone(),
                        start,
                        end,
                        broken: a.broken.is_some(),
                    }
                })
                .collect(),
        };
        // Photon emission divides this power among the photons.
        let power = ScenePower::of(&scene).total();
        if !power.is_finite() {
            return Err(with_source(anyhow!(
                "the lights and emissive surfaces emit {power} W, more than f32 holds"
            )));
        }
        Ok(scene)
    }

    /// What `pose` moves, for a scene made by [`SceneFile::scene`] of this file.
    pub fn motion(&mut self, pose: &Pose) -> Result<Motion> {
        let source = self.source.clone();
        self.pose(Some(pose))
            .map_err(|e| anyhow!("{source}: {e:#}"))
    }

    fn pose(&mut self, pose: Option<&Pose>) -> Result<Motion> {
        let Self {
            document,
            loader,
            animations,
            meshes,
            ..
        } = self;
        let posed = match pose {
            Some(pose) => Some((animation::choose(animations, pose)?, pose.time)),
            None => None,
        };
        let nodes = walk(document, |node| local_transform(node, posed))?;
        // Where a node's scale is 0 (an animation hiding it), its world matrix has no direction; the limit as
        // the scale goes to 0 is its rotations' (and a light's or camera's scale is not used otherwise).
        let turns = walk(document, |node| local_rotation(node, posed))?;

        let mut lights = Vec::new();
        let mut cameras = Vec::new();
        let (mut vertices, mut indices) = (Vec::new(), Vec::new());
        for ((node, world), (_, turn)) in nodes.iter().zip(&turns) {
            let label = label("node", node.index(), node.name());
            let frames = [world, turn];
            if let Some(light) = node.light() {
                lights.push(convert_light(node, &light, frames).with_context(|| label.clone())?);
            }
            if let Some(camera) = node.camera() {
                match convert_camera(node, &camera, frames, cameras.len())
                    .with_context(|| label.clone())?
                {
                    Some(camera) => cameras.push(camera),
                    None => {
                        let warning = format!(
                            "{label}: orthographic camera {} skipped (only perspective)",
                            camera.index()
                        );
                        // Once, however often the file is posed.
                        if !loader.warnings.contains(&warning) {
                            loader.warnings.push(warning);
                        }
                    }
                }
            }
            if let Some(mesh) = node.mesh() {
                let primitives = match meshes.entry(mesh.index()) {
                    Entry::Occupied(read) => read.into_mut(),
                    Entry::Vacant(slot) => slot.insert(loader.read_mesh(&mesh)?),
                };
                let instances = instance_transforms(document, node, &loader.buffers)
                    .with_context(|| format!("{label}: EXT_mesh_gpu_instancing"))?;
                // Morph weights: the animation's for this node, else the node's, else the mesh's (glTF 3.7.2.2).
                let weights = posed
                    .and_then(|(a, t)| a.weights(node.index(), t))
                    .or_else(|| node.weights().map(<[f32]>::to_vec))
                    .or_else(|| mesh.weights().map(<[f32]>::to_vec))
                    .unwrap_or_default();
                // A skinned mesh is placed by its joints alone (glTF 3.7.3: its node's transform is not used).
                let joints = match node.skin() {
                    Some(skin) => Some(
                        joint_matrices(&skin, &nodes, &loader.buffers)
                            .with_context(|| format!("{label}: skin {}", skin.index()))?,
                    ),
                    None => None,
                };
                // Morphed and skinned once for all instances, each with the transform that places it (a skinned
                // one is in world space already).
                let mut prepared = Vec::with_capacity(primitives.len());
                for primitive in primitives.iter() {
                    let morphed = primitive.morphed(&weights);
                    let skinned = match &joints {
                        Some(joints) => morphed.skinned(joints).with_context(|| label.clone())?,
                        None => None,
                    };
                    prepared.push(match skinned {
                        Some(skinned) => (Cow::Owned(skinned), Mat4::IDENTITY),
                        None => (morphed, *world),
                    });
                }
                for instance in &instances {
                    for (primitive, place) in &prepared {
                        if indices.len() / 3 + primitive.triangles.len() > MAX_TRIANGLES {
                            bail!("{label}: the scene has more than {MAX_TRIANGLES} triangles");
                        }
                        emit(primitive, *place * *instance, &mut vertices, &mut indices)
                            .with_context(|| label.clone())?;
                    }
                }
            }
        }
        if indices.is_empty() {
            bail!("no triangles to render");
        }

        let mut bounds = Bounds::empty();
        for &i in &indices {
            bounds.grow(Vec3::from(vertices[i as usize].position));
        }
        // glTF's infinite projection (no zfar): keep its near plane, take a far plane that holds the scene.
        for camera in cameras.iter_mut().filter(|c| c.zfar.is_infinite()) {
            let znear = camera.znear;
            camera.fit_clip_planes(&bounds);
            camera.znear = znear;
            camera.zfar = camera.zfar.max(2.0 * znear);
        }
        Ok(Motion {
            vertices,
            indices,
            lights,
            cameras,
            bounds,
        })
    }
}

/// KHR_texture_transform as `T * R * S` (the extension's order), the columns of the 3x2 matrix that maps (u, v, 1).
fn uv_transform(scale: [f32; 2], rotation: f32, offset: [f32; 2]) -> Result<[[f32; 2]; 3]> {
    // The extension's rotation matrix [[cos, sin], [-sin, cos]] is glam's 2D rotation by -rotation.
    let m = Mat3::from_scale_angle_translation(scale.into(), -rotation, offset.into());
    if !m.is_finite() {
        bail!("KHR_texture_transform is not finite");
    }
    Ok([
        m.x_axis.truncate().into(),
        m.y_axis.truncate().into(),
        m.z_axis.truncate().into(),
    ])
}

/// Fails unless `value` is finite and `valid`; `expected` says which values are.
fn ensure_value(name: &str, value: f32, valid: bool, expected: &str) -> Result<()> {
    if !(value.is_finite() && valid) {
        bail!("{name} is {value}, expected {expected}");
    }
    Ok(())
}

/// KHR_materials_unlit: the surface shows its base colour (factor x texture x COLOR_0) whatever the light, so in a renderer
/// of light it emits that radiance and reflects and transmits nothing. Emitting, it also lights the scene, as an
/// emissive surface of that colour would.
fn unlit(material: Material) -> Material {
    let [r, g, b, a] = material.base_color;
    Material {
        emissive: [r, g, b],
        emissive_texture: material.base_color_texture,
        base_color: [0.0, 0.0, 0.0, a],
        metallic: 0.0,
        specular: 0.0,
        transmission: 0.0,
        unlit: true,
        ..material
    }
}

/// Fails unless `value` is finite and in [min, max] (an infinite max: no upper bound).
fn ensure_in(name: &str, value: f32, min: f32, max: f32) -> Result<()> {
    let expected = match max.is_finite() {
        true => format!("in [{min}, {max}]"),
        false => format!(">= {min}"),
    };
    ensure_value(name, value, (min..=max).contains(&value), &expected)
}

/// Fails for a point that is not finite or lies beyond [`MAX_COORDINATE`].
fn ensure_near(what: &str, p: Vec3) -> Result<()> {
    if !(p.is_finite() && p.abs().max_element() <= MAX_COORDINATE) {
        bail!("{what} {p} lies beyond +-{MAX_COORDINATE:e} m");
    }
    Ok(())
}

/// Parses and validates; extensionsRequired is checked against what this loader reads (not gltf's own list).
fn parse(bytes: &[u8]) -> Result<gltf::Gltf> {
    // gltf 1.4.1 subtracts the 12-byte header from a GLB's length unchecked (a panic in debug builds).
    if let Some(length) = bytes.strip_prefix(b"glTF").and_then(|b| b.get(4..8)) {
        let length = u32::from_le_bytes(length.try_into().expect("4 bytes"));
        if length < 12 {
            bail!("invalid GLB: its length {length} is less than its 12-byte header");
        }
    }
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| match e {
            gltf::Error::Binary(e) => anyhow!("invalid GLB: {e}"),
            e => anyhow!("invalid glTF JSON: {e}"),
        })?;
    let mut json = document.into_json();
    let unsupported: Vec<&str> = json
        .extensions_required
        .iter()
        .map(String::as_str)
        .filter(|e| !SUPPORTED_EXTENSIONS.contains(e))
        .collect();
    if !unsupported.is_empty() {
        bail!(
            "requires unsupported extension(s) {} (photongi reads {})",
            unsupported.join(", "),
            SUPPORTED_EXTENSIONS.join(", ")
        );
    }
    // gltf's own validation would refuse extensions it does not parse itself (KHR_materials_volume, ...).
    json.extensions_required.clear();
    check_what_gltf_assumes(&json)?;
    let document = gltf::Document::from_json(json).map_err(|e| match e {
        gltf::Error::Validation(errors) => {
            let list: Vec<String> = errors
                .iter()
                .map(|(path, e)| format!("{path}: {}", e.to_string().to_lowercase()))
                .collect();
            anyhow!("invalid glTF: {}", list.join("; "))
        }
        e => anyhow!("invalid glTF: {e}"),
    })?;
    Ok(gltf::Gltf { document, blob })
}

/// What gltf 1.4.1 takes for granted and panics on otherwise: its validation reads a primitive's POSITION
/// accessor before checking the index, and an image's source needs a uri or a bufferView with a mimeType.
fn check_what_gltf_assumes(json: &gltf::json::Root) -> Result<()> {
    let position = gltf::json::validation::Checked::Valid(gltf::json::mesh::Semantic::Positions);
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive.attributes.get(&position) {
                if index.value() >= json.accessors.len() {
                    bail!(
                        "invalid glTF: meshes[{m}].primitives[{p}].attributes.POSITION: index {} out of \
                         range ({} accessors)",
                        index.value(),
                        json.accessors.len()
                    );
                }
            }
        }
    }
    // gltf 1.4.1 unwraps animation targets and samplers, and skins' joints, as if validation had checked them.
    let index = |what: String, i: usize, len: usize, of: &str| match i < len {
        true => Ok(()),
        false => Err(anyhow!(
            "invalid glTF: {what}: index {i} out of range ({len} {of})"
        )),
    };
    let (nodes, accessors) = (json.nodes.len(), json.accessors.len());
    for (a, animation) in json.animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let at = format!("animations[{a}].channels[{c}]");
            index(
                format!("{at}.sampler"),
                channel.sampler.value(),
                animation.samplers.len(),
                "samplers",
            )?;
            index(
                format!("{at}.target.node"),
                channel.target.node.value(),
                nodes,
                "nodes",
            )?;
            if !matches!(
                channel.target.path,
                gltf::json::validation::Checked::Valid(_)
            ) {
                bail!("invalid glTF: {at}.target.path: not a property glTF animates");
            }
        }
        for (s, sampler) in animation.samplers.iter().enumerate() {
            let at = format!("animations[{a}].samplers[{s}]");
            index(
                format!("{at}.input"),
                sampler.input.value(),
                accessors,
                "accessors",
            )?;
            index(
                format!("{at}.output"),
                sampler.output.value(),
                accessors,
                "accessors",
            )?;
            if !matches!(
                sampler.interpolation,
                gltf::json::validation::Checked::Valid(_)
            ) {
                bail!("invalid glTF: {at}.interpolation: not STEP, LINEAR or CUBICSPLINE");
            }
        }
    }
    for (s, skin) in json.skins.iter().enumerate() {
        if let Some(m) = skin.inverse_bind_matrices {
            index(
                format!("skins[{s}].inverseBindMatrices"),
                m.value(),
                accessors,
                "accessors",
            )?;
        }
        for (j, joint) in skin.joints.iter().enumerate() {
            index(
                format!("skins[{s}].joints[{j}]"),
                joint.value(),
                nodes,
                "nodes",
            )?;
        }
    }
    for (n, node) in json.nodes.iter().enumerate() {
        if let Some(skin) = node.skin {
            index(
                format!("nodes[{n}].skin"),
                skin.value(),
                json.skins.len(),
                "skins",
            )?;
        }
    }
    for (i, image) in json.images.iter().enumerate() {
        match (&image.uri, &image.buffer_view, &image.mime_type) {
            (Some(_), None, _) | (None, Some(_), Some(_)) => {}
            (None, Some(_), None) => {
                bail!("invalid glTF: images[{i}]: a bufferView without a mimeType")
            }
            _ => bail!("invalid glTF: images[{i}]: needs a uri or a bufferView (one of them)"),
        }
    }
    Ok(())
}

/// Every buffer's bytes (at least its byteLength), with every buffer view checked to lie inside its buffer.
fn resolve_buffers(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    read_uri: UriReader,
) -> Result<Vec<Vec<u8>>> {
    let buffers = doc
        .buffers()
        .map(|buffer| {
            let (label, data) = match buffer.source() {
                gltf::buffer::Source::Bin => {
                    let label = format!("buffer {} (GLB BIN chunk)", buffer.index());
                    let data = blob
                        .take()
                        .ok_or_else(|| anyhow!("{label}: the file has no BIN chunk"))?;
                    (label, data)
                }
                gltf::buffer::Source::Uri(uri) => {
                    let label = format!("buffer {} '{}'", buffer.index(), uri_label(uri));
                    let data = resolve_uri(uri, read_uri).with_context(|| label.clone())?;
                    (label, data)
                }
            };
            if data.len() < buffer.length() {
                bail!(
                    "{label}: truncated: byteLength is {} but it holds {} bytes",
                    buffer.length(),
                    data.len()
                );
            }
            Ok(data)
        })
        .collect::<Result<Vec<_>>>()?;
    for view in doc.views() {
        let buffer = view.buffer();
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > buffer.length())
        {
            bail!(
                "bufferView {}: bytes {}..+{} lie outside buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                buffer.index(),
                buffer.length()
            );
        }
    }
    Ok(buffers)
}

fn resolve_uri(uri: &str, read_uri: UriReader) -> Result<Vec<u8>> {
    match uri.strip_prefix("data:") {
        Some(data) => {
            let (header, payload) = data
                .split_once(',')
                .context("malformed data: URI (no ',')")?;
            if header.ends_with(";base64") {
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| anyhow!("bad base64 in data: URI: {e}"))
            } else {
                Ok(percent_decode(payload))
            }
        }
        None if uri.contains("://") => {
            bail!("unsupported URI scheme (only relative paths and data: URIs)")
        }
        None => read_uri(uri),
    }
}

/// A URI for messages: data: URIs are too long to print.
fn uri_label(uri: &str) -> &str {
    if uri.starts_with("data:") {
        "data: URI"
    } else {
        uri
    }
}

/// glTF URIs are percent-encoded (a space is `%20`).
fn percent_decode(s: &str) -> Vec<u8> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .filter(|h| bytes[i] == b'%' && h.iter().all(u8::is_ascii_hexdigit))
            .and_then(|h| u8::from_str_radix(std::str::from_utf8(h).ok()?, 16).ok());
        match hex {
            Some(byte) => {
                out.push(byte);
                i += 3;
            }
            None => {
                out.push(bytes[i]);
                i += 1;
            }
        }
    }
    out
}

/// `kind index 'name'`, how messages name a glTF object.
fn label(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(name) => format!("{kind} {index} '{name}'"),
        None => format!("{kind} {index}"),
    }
}

/// Each joint's world matrix times its inverse bind matrix (identity where the skin has none).
fn joint_matrices(
    skin: &gltf::Skin,
    nodes: &[(gltf::Node, Mat4)],
    buffers: &[Vec<u8>],
) -> Result<Vec<Mat4>> {
    if let Some(m) = skin.inverse_bind_matrices() {
        check_accessor(&m, &[(DataType::F32, Dimensions::Mat4)]).context("inverseBindMatrices")?;
    }
    let reader = skin.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
    let inverse_binds: Vec<Mat4> = match reader.read_inverse_bind_matrices() {
        Some(m) => m.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
        None => vec![Mat4::IDENTITY; skin.joints().len()],
    };
    if inverse_binds.len() < skin.joints().len() {
        bail!(
            "{} inverse bind matrices for {} joints",
            inverse_binds.len(),
            skin.joints().len()
        );
    }
    skin.joints()
        .zip(inverse_binds)
        .map(|(joint, inverse_bind)| {
            let world = nodes
                .iter()
                .find(|(n, _)| n.index() == joint.index())
                .map(|(_, w)| *w)
                .with_context(|| format!("joint node {} is not in the scene", joint.index()))?;
            let m = world * inverse_bind;
            if !m.is_finite() {
                bail!("joint node {}: its matrix is not finite", joint.index());
            }
            Ok(m)
        })
        .collect()
}

/// Node `node`'s own translation, rotation and scale as `posed`'s animation moves them at that time; `None`
/// where it does not move the node.
fn posed_trs(node: &gltf::Node, posed: Option<(&Animation, f32)>) -> Option<Trs> {
    let (animation, time) = posed.filter(|(animation, _)| animation.moves(node.index()))?;
    let (translation, rotation, scale) = node.transform().decomposed();
    let rest = Trs {
        translation: translation.into(),
        rotation: Quat::from_array(rotation),
        scale: scale.into(),
    };
    Some(animation.pose(node.index(), rest, time))
}

/// A node's transform relative to its parent: its own, or `posed`'s animation of it at that time.
fn local_transform(node: &gltf::Node, posed: Option<(&Animation, f32)>) -> Mat4 {
    posed_trs(node, posed).map_or_else(
        || Mat4::from_cols_array_2d(&node.transform().matrix()),
        |trs| trs.matrix(),
    )
}

/// The rotation of [`local_transform`] alone.
fn local_rotation(node: &gltf::Node, posed: Option<(&Animation, f32)>) -> Mat4 {
    let rotation = posed_trs(node, posed).map_or_else(
        || Quat::from_array(node.transform().decomposed().1),
        |trs| trs.rotation,
    );
    Mat4::from_quat(rotation)
}

/// Every animation of the file, each read on its own: one that cannot be read is kept, without channels, with
/// its error.
fn read_animations(doc: &gltf::Document, buffers: &[Vec<u8>]) -> Vec<Animation> {
    doc.animations()
        .map(|animation| {
            let name = animation
                .name()
                .map_or_else(|| format!("animation {}", animation.index()), str::to_owned);
            read_animation(&animation, buffers).unwrap_or_else(|e| Animation {
                name,
                channels: Vec::new(),
                range: (0.0, 0.0),
                broken: Some(format!("{e:#}")),
            })
        })
        .collect()
}

fn read_animation(animation: &gltf::Animation, buffers: &[Vec<u8>]) -> Result<Animation> {
    let label = label("animation", animation.index(), animation.name());
    let mut channels = Vec::new();
    let mut range = (f32::INFINITY, f32::NEG_INFINITY);
    for (k, channel) in animation.channels().enumerate() {
        let what = || format!("{label}: channel {k}");
        let output: &[(DataType, Dimensions)] = match channel.target().property() {
            gltf::animation::Property::Translation | gltf::animation::Property::Scale => VEC3_F32,
            gltf::animation::Property::Rotation => ROTATION,
            gltf::animation::Property::MorphTargetWeights => WEIGHTS,
        };
        let sampler = channel.sampler();
        check_accessor(&sampler.input(), &[(DataType::F32, Dimensions::Scalar)])
            .with_context(|| format!("{}: input", what()))?;
        check_accessor(&sampler.output(), output).with_context(|| format!("{}: output", what()))?;
        let reader = channel.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let times: Vec<f32> = reader
            .read_inputs()
            .with_context(|| format!("{}: its input times cannot be read", what()))?
            .collect();
        if let (Some(&first), Some(&last)) = (times.first(), times.last()) {
            range = (range.0.min(first), range.1.max(last));
        }
        let property = match channel.target().property() {
            gltf::animation::Property::Translation => Property::Translation,
            gltf::animation::Property::Rotation => Property::Rotation,
            gltf::animation::Property::Scale => Property::Scale,
            gltf::animation::Property::MorphTargetWeights => Property::Weights,
        };
        let interpolation = match channel.sampler().interpolation() {
            gltf::animation::Interpolation::Step => Interpolation::Step,
            gltf::animation::Interpolation::Linear => Interpolation::Linear,
            gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
        };
        let (values, width): (Vec<f32>, usize) = match reader.read_outputs() {
            Some(ReadOutputs::Translations(v)) | Some(ReadOutputs::Scales(v)) => {
                (v.flatten().collect(), 3)
            }
            Some(ReadOutputs::Rotations(r)) => (r.into_f32().flatten().collect(), 4),
            Some(ReadOutputs::MorphTargetWeights(w)) => {
                // One weight per target of the node's mesh, for every output element.
                let target = channel.target().node();
                let targets = target
                    .mesh()
                    .and_then(|m| m.primitives().next())
                    .map_or(0, |p| p.morph_targets().len());
                if targets == 0 {
                    bail!(
                        "{}: animates weights of a node without morph targets",
                        what()
                    );
                }
                (w.into_f32().collect(), targets)
            }
            None => bail!("{}: its output values cannot be read", what()),
        };
        let node = channel.target().node().index();
        channels.push(
            Channel::new((node, property), interpolation, times, values, width)
                .with_context(what)?,
        );
    }
    Ok(Animation {
        name: animation
            .name()
            .map_or_else(|| format!("animation {}", animation.index()), str::to_owned),
        channels,
        range: if range.0 <= range.1 {
            range
        } else {
            (0.0, 0.0)
        },
        broken: None,
    })
}

/// The nodes of the default scene (else scene 0, else every root node) in depth-first pre-order, with their
/// world transforms (each its parent's times `local`'s). glTF nodes form trees, so a node met twice (a cycle, a
/// second parent) is an error.
fn walk<'a>(
    doc: &'a gltf::Document,
    local: impl Fn(&gltf::Node) -> Mat4,
) -> Result<Vec<(gltf::Node<'a>, Mat4)>> {
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let children: HashSet<usize> = doc
                .nodes()
                .flat_map(|n| n.children())
                .map(|c| c.index())
                .collect();
            doc.nodes()
                .filter(|n| !children.contains(&n.index()))
                .collect()
        }
    };
    let mut seen = vec![false; doc.nodes().len()];
    let mut stack: Vec<(gltf::Node, Mat4)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, Mat4::IDENTITY))
        .collect();
    let mut out = Vec::new();
    while let Some((node, parent)) = stack.pop() {
        let label = label("node", node.index(), node.name());
        if std::mem::replace(&mut seen[node.index()], true) {
            bail!("{label}: met twice in the node hierarchy (a cycle, or a second parent)");
        }
        let world = parent * local(&node);
        if !world.is_finite() {
            bail!("{label}: transform is not finite");
        }
        let children: Vec<gltf::Node> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
        out.push((node, world));
    }
    Ok(out)
}

/// `frames`: the node's world transform, then its rotations' alone (the direction where the first is singular).
fn convert_light(
    node: &gltf::Node,
    light: &gltf::khr_lights_punctual::Light,
    [world, turn]: [&Mat4; 2],
) -> Result<Light> {
    use gltf::khr_lights_punctual::Kind;
    let kind = match light.kind() {
        Kind::Point => LightKind::Point,
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => LightKind::Spot {
            inner_cone: inner_cone_angle,
            outer_cone: outer_cone_angle,
        },
        Kind::Directional => LightKind::Directional,
    };
    let position = world.transform_point3(Vec3::ZERO);
    check_light(light, kind, position).with_context(|| format!("light {}", light.index()))?;
    let direction = [world, turn]
        .into_iter()
        .find_map(|m| unit_vector(m.transform_vector3(Vec3::NEG_Z)));
    let direction = match (direction, kind) {
        (Some(direction), _) => direction,
        // A point light has no use for a direction; the others need one.
        (None, LightKind::Point) => Vec3::NEG_Z,
        (None, _) => bail!(
            "light {}: the node's transform is singular, so it has no direction",
            light.index()
        ),
    };
    Ok(Light {
        name: light
            .name()
            .or(node.name())
            .map_or_else(|| format!("light {}", light.index()), str::to_owned),
        kind,
        position,
        direction,
        intensity: Vec3::from(light.color()) * light.intensity(),
        range: light.range(),
    })
}

/// KHR_lights_punctual's ranges, except that a spot's inner cone may equal its outer one (a hard edge, as
/// exporters write it); colours above 1 are read too.
fn check_light(
    light: &gltf::khr_lights_punctual::Light,
    kind: LightKind,
    position: Vec3,
) -> Result<()> {
    for c in light.color() {
        ensure_in("color", c, 0.0, f32::INFINITY)?;
    }
    ensure_in("intensity", light.intensity(), 0.0, f32::INFINITY)?;
    if let Some(range) = light.range() {
        ensure_value("range", range, range > 0.0, "> 0")?;
    }
    if let LightKind::Spot {
        inner_cone,
        outer_cone,
    } = kind
    {
        let outer_valid = outer_cone > 0.0 && outer_cone <= std::f32::consts::FRAC_PI_2;
        ensure_value("outerConeAngle", outer_cone, outer_valid, "in (0, pi/2]")?;
        let inner_valid = (0.0..=outer_cone).contains(&inner_cone);
        ensure_value(
            "innerConeAngle",
            inner_cone,
            inner_valid,
            "in [0, outerConeAngle]",
        )?;
    }
    ensure_near("position", position)
}

/// A perspective camera (zfar infinite where glTF gives none), or None for an orthographic one.
/// `frames` as [`convert_light`]'s.
fn convert_camera(
    node: &gltf::Node,
    camera: &gltf::Camera,
    [world, turn]: [&Mat4; 2],
    slot: usize,
) -> Result<Option<Camera>> {
    let gltf::camera::Projection::Perspective(p) = camera.projection() else {
        return Ok(None);
    };
    let frame = [world, turn].into_iter().find_map(|m| {
        let forward = unit_vector(m.transform_vector3(Vec3::NEG_Z))?;
        let up = unit_vector(m.transform_vector3(Vec3::Y))?;
        Some((forward, unit_vector(up - forward * up.dot(forward))?))
    });
    let Some((forward, up)) = frame else {
        bail!(
            "camera {}: the node's transform is singular, so it has no view direction",
            camera.index()
        );
    };
    let (yfov, znear) = (p.yfov(), p.znear());
    let eye = world.transform_point3(Vec3::ZERO);
    let check = || {
        ensure_value(
            "yfov",
            yfov,
            yfov > 0.0 && yfov < std::f32::consts::PI,
            "in (0, pi)",
        )?;
        let znear_valid = znear > 0.0 && znear <= MAX_COORDINATE;
        ensure_value(
            "znear",
            znear,
            znear_valid,
            &format!("in (0, {MAX_COORDINATE:e}]"),
        )?;
        if let Some(zfar) = p.zfar() {
            ensure_value("zfar", zfar, zfar > znear, "> znear")?;
        }
        ensure_near("position", eye)
    };
    check().with_context(|| format!("camera {}", camera.index()))?;
    Ok(Some(Camera {
        name: camera
            .name()
            .or(node.name())
            .map_or_else(|| format!("camera {slot}"), str::to_owned),
        eye,
        forward,
        up,
        yfov,
        znear,
        zfar: p.zfar().unwrap_or(f32::INFINITY),
    }))
}

/// A morph target's displacements of a primitive's vertices.
#[derive(Clone)]
struct MorphTarget {
    positions: Option<Vec<Vec3>>,
    normals: Option<Vec<Vec3>>,
}

/// A triangle primitive in its mesh's frame, validated: indices in range, finite attributes.
#[derive(Clone)]
struct LocalPrimitive {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Vec<Vec2>,
    /// TEXCOORD_1 (zero without it).
    uvs1: Vec<Vec2>,
    /// COLOR_0 (opaque white without one).
    colors: Vec<Vec4>,
    /// Per vertex, where the material has a normal map: TANGENT, or MikkTSpace's.
    tangents: Option<Vec<Vec4>>,
    triangles: Vec<[u32; 3]>,
    material: u32,
    /// Its morph targets (their TANGENT displacements are not read: tangents stay the base shape's).
    targets: Vec<MorphTarget>,
    /// JOINTS_0 and WEIGHTS_0 per vertex, where it is skinned.
    skin_weights: Option<Vec<([u16; 4], Vec4)>>,
}

impl LocalPrimitive {
    /// The primitive with its morph targets blended in by `weights` (glTF 3.7.2.2: each attribute plus the sum of
    /// weight x displacement; normals renormalised).
    fn morphed(&self, weights: &[f32]) -> Cow<'_, LocalPrimitive> {
        if self.targets.is_empty() || weights.iter().all(|&w| w == 0.0) {
            return Cow::Borrowed(self);
        }
        let mut out = self.clone();
        for (target, &w) in self.targets.iter().zip(weights) {
            if let Some(d) = &target.positions {
                out.positions
                    .iter_mut()
                    .zip(d)
                    .for_each(|(p, d)| *p += w * *d);
            }
            if let (Some(normals), Some(d)) = (&mut out.normals, &target.normals) {
                normals.iter_mut().zip(d).for_each(|(n, d)| *n += w * *d);
            }
        }
        Cow::Owned(out)
    }

    /// The primitive in world space, each vertex moved by the blend of `joints` (joint world matrix x inverse
    /// bind matrix) its weights give (glTF 3.7.3, linear blend skinning); `None` where it has no JOINTS_0.
    fn skinned(&self, joints: &[Mat4]) -> Result<Option<LocalPrimitive>> {
        let Some(skin) = &self.skin_weights else {
            return Ok(None);
        };
        let mut out = self.clone();
        for (i, (j, w)) in skin.iter().enumerate() {
            let mut m = Mat4::ZERO;
            for k in 0..4 {
                if w[k] != 0.0 {
                    let joint = joints.get(usize::from(j[k])).with_context(|| {
                        format!(
                            "JOINTS_0 names joint {} of a skin of {}",
                            j[k],
                            joints.len()
                        )
                    })?;
                    m += *joint * w[k];
                }
            }
            // Weights sum to 1 (glTF); quantised ones nearly: normalised by their sum.
            let sum = w.x + w.y + w.z + w.w;
            let m = if sum > 0.0 {
                m * (1.0 / sum)
            } else {
                Mat4::IDENTITY
            };
            out.positions[i] = m.transform_point3(self.positions[i]);
            if let Some(n) = &mut out.normals {
                n[i] = Mat3::from_mat4(m).inverse().transpose() * self.normals.as_ref().unwrap()[i];
            }
            if let Some(t) = &mut out.tangents {
                let along = m.transform_vector3(t[i].truncate());
                t[i] = along.extend(t[i].w);
            }
        }
        Ok(Some(out))
    }
}

/// Appends a primitive instance in world space. Normals go through the inverse transpose; a mirroring transform
/// gets its winding reversed so that CCW stays front-facing; missing normals become flat face normals.
fn emit(
    primitive: &LocalPrimitive,
    world: Mat4,
    vertices: &mut Vec<Vertex>,
    indices: &mut Vec<u32>,
) -> Result<()> {
    let linear = Mat3::from_mat4(world);
    let normal_matrix = linear.inverse().transpose();
    let mirrored = linear.determinant() < 0.0;
    let positions: Vec<Vec3> = primitive
        .positions
        .iter()
        .map(|&p| world.transform_point3(p))
        .collect();
    for &p in &positions {
        ensure_near("a vertex at", p)?;
    }
    let triangles: Vec<[u32; 3]> = primitive
        .triangles
        .iter()
        .map(|&[a, b, c]| if mirrored { [a, c, b] } else { [a, b, c] })
        .collect();
    // Unnormalised: its length is twice the area, which weights the averages below.
    let face_normal = |[a, b, c]: [u32; 3]| {
        let [a, b, c] = [a, b, c].map(|i| positions[i as usize]);
        (b - a).cross(c - a)
    };
    // Zero-area triangles have no normal; any unit vector keeps the Vertex contract.
    let unit = |n: Vec3| unit_vector(n).unwrap_or(Vec3::Y);
    // A tangent turns as a direction; mirroring reverses the bitangent's sense relative to normal x tangent.
    let tangent = |i: u32| match &primitive.tangents {
        Some(t) => {
            let t = t[i as usize];
            let along = unit_vector(world.transform_vector3(t.truncate())).unwrap_or(Vec3::X);
            let sign = if (t.w < 0.0) != mirrored { -1.0 } else { 1.0 };
            along.extend(sign)
        }
        None => Vec4::new(1.0, 0.0, 0.0, 1.0),
    };
    let vertex = |i: u32, normal: Vec3| Vertex {
        position: positions[i as usize].into(),
        normal: normal.into(),
        uv: primitive.uvs[i as usize].into(),
        material: primitive.material,
        color: primitive.colors[i as usize].into(),
        tangent: tangent(i).into(),
        uv1: primitive.uvs1[i as usize].into(),
    };
    match &primitive.normals {
        None => {
            for t in triangles {
                let normal = unit(face_normal(t));
                for i in t {
                    indices.push(vertices.len() as u32);
                    vertices.push(vertex(i, normal));
                }
            }
        }
        Some(normals) => {
            let mut normals: Vec<Vec3> = normals
                .iter()
                .map(|&n| unit_vector(normal_matrix * n).unwrap_or(Vec3::ZERO))
                .collect();
            // Zero normals (in the data, or from a singular transform) take the normal of the faces around them.
            let broken: Vec<bool> = normals.iter().map(|&n| n == Vec3::ZERO).collect();
            if broken.contains(&true) {
                for &t in &triangles {
                    for i in t.into_iter().filter(|&i| broken[i as usize]) {
                        normals[i as usize] += face_normal(t);
                    }
                }
            }
            let base = vertices.len() as u32;
            vertices
                .extend((0..positions.len() as u32).map(|i| vertex(i, unit(normals[i as usize]))));
            indices.extend(triangles.iter().flatten().map(|&i| base + i));
        }
    }
    Ok(())
}

/// The node's EXT_mesh_gpu_instancing transforms (each applied before the node's own: world = node x instance),
/// or the identity alone without the extension. Every instance is flattened into world-space triangles.
fn instance_transforms(
    document: &gltf::Document,
    node: &gltf::Node,
    buffers: &[Vec<u8>],
) -> Result<Vec<Mat4>> {
    let Some(extension) = node.extension_value("EXT_mesh_gpu_instancing") else {
        return Ok(vec![Mat4::IDENTITY]);
    };
    let attributes = extension
        .get("attributes")
        .and_then(|a| a.as_object())
        .context("no attributes")?;
    let read = |name: &str, allowed: &[(DataType, Dimensions)]| -> Result<Option<Vec<Vec<f32>>>> {
        let Some(index) = attributes.get(name) else {
            return Ok(None);
        };
        let accessor = index
            .as_u64()
            .and_then(|i| document.accessors().nth(i as usize))
            .with_context(|| format!("{name}: {index} is not an accessor"))?;
        check_accessor(&accessor, allowed)
            .with_context(|| format!("{name} (accessor {})", accessor.index()))?;
        if accessor.data_type() != DataType::F32 && !accessor.normalized() {
            bail!(
                "{name} (accessor {}) is integer but not normalized",
                accessor.index()
            );
        }
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(Vec::as_slice);
        // Normalized signed integers (ROTATION may be) as glTF reads them: max(c / (2^(bits-1) - 1), -1).
        let values: Vec<Vec<f32>> = match (accessor.dimensions(), accessor.data_type()) {
            (Dimensions::Vec3, _) => gltf::accessor::Iter::<[f32; 3]>::new(accessor, get)
                .context(name.to_string())?
                .map(|v| v.to_vec())
                .collect(),
            (_, DataType::I8) => gltf::accessor::Iter::<[i8; 4]>::new(accessor, get)
                .context(name.to_string())?
                .map(|v| v.map(|c| (f32::from(c) / 127.0).max(-1.0)).to_vec())
                .collect(),
            (_, DataType::I16) => gltf::accessor::Iter::<[i16; 4]>::new(accessor, get)
                .context(name.to_string())?
                .map(|v| v.map(|c| (f32::from(c) / 32767.0).max(-1.0)).to_vec())
                .collect(),
            _ => gltf::accessor::Iter::<[f32; 4]>::new(accessor, get)
                .context(name.to_string())?
                .map(|v| v.to_vec())
                .collect(),
        };
        if let Some(bad) = values.iter().find(|v| !v.iter().all(|x| x.is_finite())) {
            bail!("{name} holds {bad:?}");
        }
        Ok(Some(values))
    };
    let translations = read("TRANSLATION", VEC3_F32)?;
    // Floats, or normalized bytes or shorts (EXT_mesh_gpu_instancing).
    let rotations = read(
        "ROTATION",
        &[
            (DataType::F32, Dimensions::Vec4),
            (DataType::I8, Dimensions::Vec4),
            (DataType::I16, Dimensions::Vec4),
        ],
    )?;
    let scales = read("SCALE", VEC3_F32)?;
    let counts: Vec<usize> = [&translations, &rotations, &scales]
        .iter()
        .filter_map(|v| v.as_ref().map(Vec::len))
        .collect();
    let Some(&count) = counts.first() else {
        bail!("none of TRANSLATION, ROTATION, SCALE");
    };
    if counts.iter().any(|&c| c != count) {
        bail!("its attributes have different counts {counts:?}");
    }
    Ok((0..count)
        .map(|i| {
            let t = translations
                .as_ref()
                .map_or(Vec3::ZERO, |t| Vec3::from_slice(&t[i]));
            let r = rotations.as_ref().map_or(Quat::IDENTITY, |r| {
                let q = Vec4::from_slice(&r[i]);
                Quat::from_vec4(q.try_normalize().unwrap_or(Vec4::W))
            });
            let s = scales
                .as_ref()
                .map_or(Vec3::ONE, |s| Vec3::from_slice(&s[i]));
            Mat4::from_scale_rotation_translation(s, r, t)
        })
        .collect())
}

/// MikkTSpace tangents (the mikktspace crate) of a primitive's triangles, averaged per vertex where its faces
/// share it. Without normals each face's own is used, as `emit` does. The bitangent's sign follows glTF (below).
fn mikktspace_tangents(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    uvs: &[Vec2],
    triangles: &[[u32; 3]],
) -> Vec<Vec4> {
    struct Faces<'a> {
        positions: &'a [Vec3],
        normals: Option<&'a [Vec3]>,
        uvs: &'a [Vec2],
        triangles: &'a [[u32; 3]],
        sums: Vec<Vec4>,
    }
    impl Faces<'_> {
        fn index(&self, face: usize, vert: usize) -> usize {
            self.triangles[face][vert] as usize
        }
    }
    impl mikktspace::Geometry for Faces<'_> {
        fn num_faces(&self) -> usize {
            self.triangles.len()
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            self.positions[self.index(face, vert)].into()
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            let n = match self.normals {
                Some(normals) => normals[self.index(face, vert)],
                None => {
                    let [a, b, c] = self.triangles[face].map(|i| self.positions[i as usize]);
                    (b - a).cross(c - a)
                }
            };
            unit_vector(n).unwrap_or(Vec3::Y).into()
        }
        // glTF's v runs down the image, and its bitangent (w x normal x tangent) points up it, toward decreasing v:
        // the TANGENTs of the Khronos samples all do (AnisotropyRotationTest, AnisotropyStrengthTest: every
        // triangle). MikkTSpace's points toward increasing v, so it is given v flipped.
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            let uv = self.uvs[self.index(face, vert)];
            [uv.x, 1.0 - uv.y]
        }
        fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
            let i = self.index(face, vert);
            let t = Vec4::from(tangent);
            self.sums[i] = (self.sums[i].truncate() + t.truncate()).extend(t.w);
        }
    }
    let mut faces = Faces {
        positions,
        normals,
        uvs,
        triangles,
        sums: vec![Vec4::ZERO; positions.len()],
    };
    // Degenerate uvs leave tangents at zero: they get +x below.
    mikktspace::generate_tangents(&mut faces);
    faces
        .sums
        .iter()
        .map(|s| {
            let along = unit_vector(s.truncate()).unwrap_or(Vec3::X);
            along.extend(if s.w < 0.0 { -1.0 } else { 1.0 })
        })
        .collect()
}

/// `n` at unit length, or None for a zero or non-finite vector. Divided by its largest component first: the
/// squared length of a tiny (or huge) vector would underflow (or overflow) f32.
fn unit_vector(n: Vec3) -> Option<Vec3> {
    (n / n.abs().max_element()).try_normalize()
}

/// Fails unless the accessor has one of the `allowed` layouts and every element it reads (including sparse
/// indices and values) lies inside its buffer view: what gltf's reader assumes.
fn check_accessor(accessor: &gltf::Accessor, allowed: &[(DataType, Dimensions)]) -> Result<()> {
    check_accessor_of(accessor, allowed, None)
}

/// [`check_accessor`] for an accessor that must have `vertices` elements, the count of its primitive's POSITION
/// (a vertex attribute or a morph target's): then it may also have no bufferView (zeros, which its sparse values
/// replace: glTF 2.0 3.6.2.3, what exporters write for morph targets that move a few vertices), since that
/// count is bounded by POSITION's bufferView.
fn check_accessor_of(
    accessor: &gltf::Accessor,
    allowed: &[(DataType, Dimensions)],
    vertices: Option<usize>,
) -> Result<()> {
    let layout = (accessor.data_type(), accessor.dimensions());
    if !allowed.contains(&layout) {
        let names: Vec<String> = allowed
            .iter()
            .map(|(t, d)| format!("{t:?} {d:?}"))
            .collect();
        bail!(
            "is {:?} {:?}, allowed: {}",
            layout.0,
            layout.1,
            names.join(", ")
        );
    }
    match (accessor.view(), vertices) {
        (Some(view), _) => {
            check_elements(&view, accessor.offset(), accessor.size(), accessor.count())?
        }
        (None, Some(vertices)) if accessor.count() != vertices => bail!(
            "has {} elements but POSITION has {vertices}",
            accessor.count()
        ),
        (None, Some(_)) => {}
        // Its `count` zeros would be bounded by nothing else in the file (a huge count is an allocation bomb).
        (None, None) => {
            bail!("has no bufferView, which only a vertex attribute other than POSITION may lack")
        }
    }
    if let Some(sparse) = accessor.sparse() {
        let (indices, values) = (sparse.indices(), sparse.values());
        let index_size = match indices.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        check_elements(
            &indices.view(),
            indices.offset(),
            index_size,
            sparse.count(),
        )
        .context("sparse indices")?;
        check_elements(
            &values.view(),
            values.offset(),
            accessor.size(),
            sparse.count(),
        )
        .context("sparse values")?;
    }
    Ok(())
}

/// `count` elements of `size` bytes from `offset`, at the view's stride, lie inside the view.
fn check_elements(
    view: &gltf::buffer::View,
    offset: usize,
    size: usize,
    count: usize,
) -> Result<()> {
    if count == 0 {
        bail!("count is 0");
    }
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        bail!(
            "bufferView {}: byteStride {stride} is less than an element ({size} bytes)",
            view.index()
        );
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(offset)?.checked_add(size));
    if end.is_none_or(|end| end > view.length()) {
        bail!(
            "{count} elements of {size} bytes (stride {stride}) from byte {offset} overrun bufferView {} ({} bytes)",
            view.index(),
            view.length()
        );
    }
    Ok(())
}

fn ensure_finite<T: Copy + std::fmt::Debug>(
    name: &str,
    values: &[T],
    finite: impl Fn(T) -> bool,
) -> Result<()> {
    match values.iter().position(|&v| !finite(v)) {
        Some(i) => bail!("{name}[{i}] is not finite: {:?}", values[i]),
        None => Ok(()),
    }
}

/// Turns a primitive's vertex sequence into a triangle list.
type Triangulate = fn(&[u32]) -> Vec<[u32; 3]>;

/// How a triangle mode makes triangles of its vertex sequence; None for points and lines.
fn triangulator(mode: Mode) -> Option<Triangulate> {
    match mode {
        Mode::Triangles => Some(|s| s.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()),
        // glTF 2.0 spec 3.7.2.1: every odd strip triangle swaps its last two corners to keep the winding.
        Mode::TriangleStrip => Some(|s| {
            s.windows(3)
                .enumerate()
                .map(|(i, w)| {
                    if i % 2 == 0 {
                        [w[0], w[1], w[2]]
                    } else {
                        [w[0], w[2], w[1]]
                    }
                })
                .collect()
        }),
        Mode::TriangleFan => Some(|s| s.windows(2).skip(1).map(|w| [w[0], w[1], s[0]]).collect()),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => None,
    }
}

/// State shared while converting meshes and materials.
struct Loader {
    read_uri: BoxedUriReader,
    buffers: Vec<Vec<u8>>,
    warnings: Vec<String>,
    materials: Vec<Material>,
    /// glTF material index (None = the default material) -> index in `materials`.
    material_slots: HashMap<Option<usize>, u32>,
    textures: Vec<Texture>,
    /// (glTF texture index, sRGB) -> index in `textures`.
    texture_slots: HashMap<(usize, bool), u32>,
}

impl Loader {
    fn read_mesh(&mut self, mesh: &gltf::Mesh) -> Result<Vec<LocalPrimitive>> {
        let mut out = Vec::new();
        for primitive in mesh.primitives() {
            let label = format!(
                "{} primitive {}",
                label("mesh", mesh.index(), mesh.name()),
                primitive.index()
            );
            if primitive.get(&Semantic::Joints(1)).is_some() {
                self.warnings.push(format!(
                    "{label}: JOINTS_1 and WEIGHTS_1 (joint influences past the fourth) are not read"
                ));
            }
            match triangulator(primitive.mode()) {
                Some(triangulate) => out.push(
                    self.read_primitive(&primitive, triangulate)
                        .with_context(|| label.clone())?,
                ),
                None => self.warnings.push(format!(
                    "{label}: mode {:?} is not triangles: skipped",
                    primitive.mode()
                )),
            }
        }
        Ok(out)
    }

    fn read_primitive(
        &mut self,
        primitive: &gltf::Primitive,
        triangulate: Triangulate,
    ) -> Result<LocalPrimitive> {
        let accessors = [
            ("POSITION", primitive.get(&Semantic::Positions), VEC3_F32),
            ("NORMAL", primitive.get(&Semantic::Normals), VEC3_F32),
            (
                "TEXCOORD_0",
                primitive.get(&Semantic::TexCoords(0)),
                TEXCOORD,
            ),
            (
                "TEXCOORD_1",
                primitive.get(&Semantic::TexCoords(1)),
                TEXCOORD,
            ),
            ("COLOR_0", primitive.get(&Semantic::Colors(0)), COLOR),
            (
                "TANGENT",
                primitive.get(&Semantic::Tangents),
                &[(DataType::F32, Dimensions::Vec4)],
            ),
            ("indices", primitive.indices(), INDEX),
            ("JOINTS_0", primitive.get(&Semantic::Joints(0)), JOINTS),
            (
                "WEIGHTS_0",
                primitive.get(&Semantic::Weights(0)),
                SKIN_WEIGHTS,
            ),
        ];
        let targets = primitive.morph_targets().flat_map(|t| {
            [
                ("morph target POSITION", t.positions(), VEC3_F32),
                ("morph target NORMAL", t.normals(), VEC3_F32),
                ("morph target TANGENT", t.tangents(), VEC3_F32),
            ]
        });
        // POSITION first: the other attributes' counts are bounded by its.
        let mut vertices = None;
        for (name, accessor, allowed) in accessors.into_iter().chain(targets) {
            if let Some(accessor) = accessor {
                let bound = if name == "indices" { None } else { vertices };
                check_accessor_of(&accessor, allowed, bound)
                    .with_context(|| format!("{name} (accessor {})", accessor.index()))?;
                if name == "POSITION" {
                    vertices = Some(accessor.count());
                }
            }
        }

        let buffers = &self.buffers;
        let reader = primitive.reader(|buffer| buffers.get(buffer.index()).map(Vec::as_slice));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .context("POSITION is missing")?
            .map(Vec3::from)
            .collect();
        let normals: Option<Vec<Vec3>> = reader.read_normals().map(|n| n.map(Vec3::from).collect());
        let uvs: Option<Vec<Vec2>> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().map(Vec2::from).collect());
        let uvs1: Option<Vec<Vec2>> = reader
            .read_tex_coords(1)
            .map(|t| t.into_f32().map(Vec2::from).collect());
        // Linear RGBA (alpha 1 where the file has RGB).
        let colors: Option<Vec<Vec4>> = reader
            .read_colors(0)
            .map(|c| c.into_rgba_f32().map(Vec4::from).collect());
        let tangents: Option<Vec<Vec4>> =
            reader.read_tangents().map(|t| t.map(Vec4::from).collect());
        let skin_weights = match (reader.read_joints(0), reader.read_weights(0)) {
            (Some(j), Some(w)) => {
                let joints: Vec<[u16; 4]> = j.into_u16().collect();
                let weights: Vec<Vec4> = w.into_f32().map(Vec4::from).collect();
                if joints.len() != positions.len() || weights.len() != positions.len() {
                    bail!(
                        "JOINTS_0 and WEIGHTS_0 have {} and {} elements but POSITION has {}",
                        joints.len(),
                        weights.len(),
                        positions.len()
                    );
                }
                ensure_finite("WEIGHTS_0", &weights, Vec4::is_finite)?;
                Some(joints.into_iter().zip(weights).collect())
            }
            _ => None,
        };
        let targets: Vec<MorphTarget> = reader
            .read_morph_targets()
            .map(|(p, n, _)| MorphTarget {
                positions: p.map(|p| p.map(Vec3::from).collect()),
                normals: n.map(|n| n.map(Vec3::from).collect()),
            })
            .collect();
        for (k, target) in targets.iter().enumerate() {
            for (what, data) in [("POSITION", &target.positions), ("NORMAL", &target.normals)] {
                let Some(data) = data else { continue };
                if data.len() != positions.len() {
                    bail!(
                        "morph target {k}: {what} has {} elements but POSITION has {}",
                        data.len(),
                        positions.len()
                    );
                }
                ensure_finite(&format!("morph target {k} {what}"), data, Vec3::is_finite)?;
            }
        }
        let sequence: Vec<u32> = match reader.read_indices() {
            Some(indices) => indices.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };

        ensure_finite("POSITION", &positions, Vec3::is_finite)?;
        for (name, len) in [
            ("NORMAL", normals.as_ref().map(Vec::len)),
            ("TEXCOORD_0", uvs.as_ref().map(Vec::len)),
            ("TEXCOORD_1", uvs1.as_ref().map(Vec::len)),
            ("COLOR_0", colors.as_ref().map(Vec::len)),
            ("TANGENT", tangents.as_ref().map(Vec::len)),
        ] {
            if let Some(len) = len.filter(|&len| len != positions.len()) {
                bail!(
                    "{name} has {len} elements but POSITION has {}",
                    positions.len()
                );
            }
        }
        if let Some(normals) = &normals {
            ensure_finite("NORMAL", normals, Vec3::is_finite)?;
        }
        if let Some(uvs) = &uvs {
            ensure_finite("TEXCOORD_0", uvs, Vec2::is_finite)?;
        }
        if let Some(uvs) = &uvs1 {
            ensure_finite("TEXCOORD_1", uvs, Vec2::is_finite)?;
        }
        if let Some(colors) = &colors {
            ensure_finite("COLOR_0", colors, Vec4::is_finite)?;
        }
        if let Some(tangents) = &tangents {
            ensure_finite("TANGENT", tangents, Vec4::is_finite)?;
        }
        if let Some(&bad) = sequence.iter().find(|&&i| i as usize >= positions.len()) {
            bail!("index {bad} >= vertex count {}", positions.len());
        }
        let triangles = triangulate(&sequence);
        let uvs = uvs.unwrap_or_else(|| vec![Vec2::ZERO; positions.len()]);
        let uvs1 = uvs1.unwrap_or_else(|| vec![Vec2::ZERO; positions.len()]);
        // glTF's colours lie in [0, 1]; float data outside is clamped.
        let colors = colors.map_or_else(
            || vec![Vec4::ONE; positions.len()],
            |c| c.iter().map(|c| c.clamp(Vec4::ZERO, Vec4::ONE)).collect(),
        );
        let material = self.material_slot(primitive.material())?;
        // Tangents only matter under a normal map; without TANGENT they are MikkTSpace's, as glTF asks, along the
        // texture coordinates the normal map reads (its set, its KHR_texture_transform applied).
        let tangents = self.materials[material as usize].normal_texture.map(|map| {
            tangents.unwrap_or_else(|| {
                let [c0, c1, c2] = map.transform.map(Vec2::from);
                let set = if map.tex_coord == 1 { &uvs1 } else { &uvs };
                let mapped: Vec<Vec2> = set.iter().map(|uv| c0 * uv.x + c1 * uv.y + c2).collect();
                mikktspace_tangents(&positions, normals.as_deref(), &mapped, &triangles)
            })
        });
        Ok(LocalPrimitive {
            positions,
            normals,
            uvs,
            uvs1,
            colors,
            tangents,
            triangles,
            material,
            targets,
            skin_weights,
        })
    }

    /// The scene material for a glTF material (or the default one), converted on first use.
    fn material_slot(&mut self, material: gltf::Material) -> Result<u32> {
        if let Some(&slot) = self.material_slots.get(&material.index()) {
            return Ok(slot);
        }
        let converted = match material.index() {
            None => Material::default(),
            Some(index) => {
                let label = label("material", index, material.name());
                self.convert_material(&material, index)
                    .with_context(|| label.clone())?
            }
        };
        let slot = self.materials.len() as u32;
        self.materials.push(converted);
        self.material_slots.insert(material.index(), slot);
        Ok(slot)
    }

    fn convert_material(&mut self, m: &gltf::Material, index: usize) -> Result<Material> {
        let pbr = m.pbr_metallic_roughness();
        let default = Material::default();
        // Textures of the extensions read whose factors alone are used.
        let unread = [
            (
                "transmissionTexture",
                m.transmission()
                    .and_then(|t| t.transmission_texture())
                    .is_some(),
            ),
            (
                "thicknessTexture",
                m.volume().and_then(|v| v.thickness_texture()).is_some(),
            ),
            (
                "specularTexture",
                m.specular().and_then(|s| s.specular_texture()).is_some(),
            ),
            (
                "specularColorTexture",
                m.specular()
                    .and_then(|s| s.specular_color_texture())
                    .is_some(),
            ),
        ];
        for (texture, _) in unread.iter().filter(|(_, present)| *present) {
            self.warnings.push(format!(
                "{}: its {texture} is not read (its factor is)",
                label("material", index, m.name())
            ));
        }
        let mut material = Material {
            name: m
                .name()
                .map_or_else(|| format!("material {index}"), str::to_owned),
            base_color: pbr.base_color_factor(),
            base_color_texture: self.texture_ref(
                pbr.base_color_texture(),
                true,
                "baseColorTexture",
            )?,
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            metallic_roughness_texture: self.texture_ref(
                pbr.metallic_roughness_texture(),
                false,
                "metallicRoughnessTexture",
            )?,
            emissive: (Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0))
                .into(),
            emissive_texture: self.texture_ref(m.emissive_texture(), true, "emissiveTexture")?,
            normal_texture: match m.normal_texture() {
                Some(normal) => Some(self.normal_texture_ref(&normal)?),
                None => None,
            },
            normal_scale: m.normal_texture().map_or(1.0, |n| n.scale()),
            transmission: m.transmission().map_or(0.0, |t| t.transmission_factor()),
            ior: m.ior().unwrap_or(default.ior),
            specular: m
                .specular()
                .map_or(default.specular, |s| s.specular_factor()),
            specular_color: m
                .specular()
                .map_or(default.specular_color, |s| s.specular_color_factor()),
            // A thickness of 0 (the default) is a thin wall (KHR_materials_volume).
            volume: m.volume().is_some_and(|v| v.thickness_factor() > 0.0),
            double_sided: m.double_sided(),
            // Set by `unlit` where the material has KHR_materials_unlit.
            unlit: false,
            alpha_mode: match m.alpha_mode() {
                gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                    cutoff: m.alpha_cutoff().unwrap_or(0.5),
                },
                gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            },
        };
        if let AlphaMode::Mask { cutoff } = material.alpha_mode {
            ensure_in("alphaCutoff", cutoff, 0.0, f32::INFINITY)?;
        }
        // The schema's ranges, where the shading needs them; emission and specular colour only >= 0.
        let checks: [(&str, &[f32], f32, f32); 8] = [
            ("baseColorFactor", &material.base_color, 0.0, 1.0),
            ("metallicFactor", &[material.metallic], 0.0, 1.0),
            ("roughnessFactor", &[material.roughness], 0.0, 1.0),
            (
                "emissiveFactor x emissiveStrength",
                &material.emissive,
                0.0,
                f32::INFINITY,
            ),
            ("transmissionFactor", &[material.transmission], 0.0, 1.0),
            // KHR_materials_ior's 0 (Fresnel 1 everywhere) is not supported.
            ("ior", &[material.ior], 1.0, f32::INFINITY),
            ("specularFactor", &[material.specular], 0.0, 1.0),
            (
                "specularColorFactor",
                &material.specular_color,
                0.0,
                f32::INFINITY,
            ),
        ];
        for (name, values, min, max) in checks {
            for &v in values {
                ensure_in(name, v, min, max)?;
            }
        }
        if m.unlit() {
            material = unlit(material);
        }
        Ok(material)
    }

    /// A material's texture reference with its KHR_texture_transform as `T * R * S` (the extension's order).
    fn texture_ref(
        &mut self,
        info: Option<gltf::texture::Info>,
        srgb: bool,
        slot: &str,
    ) -> Result<Option<TextureRef>> {
        let Some(info) = info else {
            return Ok(None);
        };
        let transform = info.texture_transform();
        let set = transform
            .as_ref()
            .and_then(|t| t.tex_coord())
            .unwrap_or(info.tex_coord());
        let tex_coord = self.tex_coord(set, slot);
        let transform = match transform {
            Some(t) => uv_transform(t.scale(), t.rotation(), t.offset()),
            None => uv_transform([1.0; 2], 0.0, [0.0; 2]),
        }
        .with_context(|| slot.to_owned())?;
        let texture = self
            .texture_slot(&info.texture(), srgb)
            .with_context(|| slot.to_owned())?;
        Ok(Some(TextureRef {
            texture,
            tex_coord,
            transform,
        }))
    }

    /// A material's normal map (linear), with its KHR_texture_transform.
    fn normal_texture_ref(&mut self, normal: &gltf::material::NormalTexture) -> Result<TextureRef> {
        // The gltf crate reads KHR_texture_transform on texture infos only: this one from its JSON. A file's
        // TANGENT is kept as it is; generated tangents follow this map's coordinates, transformed (read_mesh).
        let extension = normal.extension_value("KHR_texture_transform");
        let field = |name: &str| extension.and_then(|e| e.get(name));
        let pair = |name: &str, default: [f32; 2]| -> Result<[f32; 2]> {
            field(name).map_or(Ok(default), |v| {
                serde_json::from_value(v.clone()).with_context(|| {
                    format!("normalTexture: KHR_texture_transform {name} is not two numbers")
                })
            })
        };
        let rotation = match field("rotation") {
            Some(v) => v
                .as_f64()
                .context("normalTexture: KHR_texture_transform rotation is not a number")?
                as f32,
            None => 0.0,
        };
        let transform = uv_transform(
            pair("scale", [1.0; 2])?,
            rotation,
            pair("offset", [0.0; 2])?,
        )
        .context("normalTexture")?;
        let set = match field("texCoord") {
            Some(v) => v.as_u64().context(
                "normalTexture: KHR_texture_transform texCoord is not an unsigned integer",
            )? as u32,
            None => normal.tex_coord(),
        };
        let tex_coord = self.tex_coord(set, "normalTexture");
        if !normal.scale().is_finite() {
            bail!("normalTexture: scale {} is not finite", normal.scale());
        }
        let texture = self
            .texture_slot(&normal.texture(), false)
            .context("normalTexture")?;
        Ok(TextureRef {
            texture,
            tex_coord,
            transform,
        })
    }

    /// The texture coordinate set a texture slot reads: 0 or 1 (the sets read); a later one is warned about and
    /// TEXCOORD_0 read instead.
    fn tex_coord(&mut self, set: u32, slot: &str) -> u32 {
        if set > 1 {
            self.warnings.push(format!(
                "{slot} reads TEXCOORD_{set}: TEXCOORD_0 used instead (TEXCOORD_0 and TEXCOORD_1 are read)"
            ));
            return 0;
        }
        set
    }

    /// The scene texture for a glTF texture in a colour space, decoded on first use.
    fn texture_slot(&mut self, texture: &gltf::Texture, srgb: bool) -> Result<u32> {
        if let Some(&slot) = self.texture_slots.get(&(texture.index(), srgb)) {
            return Ok(slot);
        }
        let image = texture.source();
        let (image_label, bytes) = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let bytes = &self.buffers[view.buffer().index()]
                    [view.offset()..view.offset() + view.length()];
                (
                    label("image", image.index(), image.name()),
                    Cow::Borrowed(bytes),
                )
            }
            gltf::image::Source::Uri { uri, .. } => {
                let label = format!("image {} '{}'", image.index(), uri_label(uri));
                let bytes = resolve_uri(uri, &*self.read_uri).with_context(|| label.clone())?;
                (label, Cow::Owned(bytes))
            }
        };
        let cannot_decode = |e: image::ImageError| anyhow!("{image_label}: cannot decode: {e}");
        let (width, height) = image::ImageReader::new(std::io::Cursor::new(&bytes[..]))
            .with_guessed_format()
            .map_err(|e| cannot_decode(e.into()))?
            .into_dimensions()
            .map_err(cannot_decode)?;
        if width == 0 || height == 0 || width.max(height) > MAX_IMAGE_SIDE {
            bail!("{image_label}: {width}x{height} texels (photongi reads 1 to {MAX_IMAGE_SIDE} per side)");
        }
        let rgba = image::load_from_memory(&bytes)
            .map_err(cannot_decode)?
            .into_rgba8();
        let sampler = texture.sampler();
        let wrap = |mode| match mode {
            gltf::texture::WrappingMode::ClampToEdge => 0,
            gltf::texture::WrappingMode::MirroredRepeat => 1,
            gltf::texture::WrappingMode::Repeat => 2,
        };
        let slot = self.textures.len() as u32;
        self.textures.push(Texture {
            name: texture
                .name()
                .or(image.name())
                .map_or_else(|| format!("texture {}", texture.index()), str::to_owned),
            width: rgba.width(),
            height: rgba.height(),
            rgba8: rgba.into_raw().into(),
            srgb,
            sampler: SamplerDesc {
                wrap_s: wrap(sampler.wrap_s()),
                wrap_t: wrap(sampler.wrap_t()),
                nearest: sampler.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
            },
        });
        self.texture_slots.insert((texture.index(), srgb), slot);
        Ok(slot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_keep_the_winding_of_their_first_triangle() {
        let list = |mode, sequence: &[u32]| triangulator(mode).unwrap()(sequence);
        assert_eq!(
            list(Mode::TriangleStrip, &[0, 1, 2, 3, 4]),
            [[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(
            list(Mode::TriangleFan, &[0, 1, 2, 3]),
            [[1, 2, 0], [2, 3, 0]]
        );
        assert_eq!(list(Mode::Triangles, &[0, 1, 2, 3]), [[0, 1, 2]]);
        assert!(list(Mode::TriangleFan, &[0]).is_empty());
        assert!(triangulator(Mode::Lines).is_none());
    }

    #[test]
    fn unit_vectors_of_tiny_and_huge_vectors() {
        for n in [
            Vec3::new(-1e-22, 0.0, 0.0),
            Vec3::new(1e30, 2e30, 0.0),
            Vec3::Z,
        ] {
            let u = unit_vector(n).unwrap();
            assert!(
                (u.length() - 1.0).abs() < 1e-6 && u.dot(n) > 0.0,
                "{n} -> {u}"
            );
        }
        assert!(unit_vector(Vec3::ZERO).is_none() && unit_vector(Vec3::NAN).is_none());
        assert!(unit_vector(Vec3::new(f32::INFINITY, 0.0, 0.0)).is_none());
    }

    #[test]
    fn percent_decoding_of_uris() {
        assert_eq!(percent_decode("a%20b%2Fc.bin"), b"a b/c.bin");
        assert_eq!(percent_decode("100%.bin%2"), b"100%.bin%2");
    }

    #[test]
    fn data_uris_decode_base64_and_plain() {
        let no_files: UriReader = &|uri| bail!("unexpected read of {uri}");
        assert_eq!(
            resolve_uri("data:application/octet-stream;base64,AAEC", no_files).unwrap(),
            [0, 1, 2]
        );
        assert_eq!(resolve_uri("data:,a%20b", no_files).unwrap(), b"a b");
        assert!(resolve_uri("data:;base64,***", no_files)
            .unwrap_err()
            .to_string()
            .contains("bad base64"));
        assert!(resolve_uri("https://example.com/x.bin", no_files)
            .unwrap_err()
            .to_string()
            .contains("scheme"));
    }
}
