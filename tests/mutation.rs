//! Hostile input never crashes photongi (issue 15): seeded mutations of the test scenes (byte flips and
//! truncations; JSON values of the wrong type, huge or negative counts and indices, non-finite numbers in
//! transforms, cameras, lights and materials, NaN and infinite floats in the binary data, node cycles, missing
//! buffers, image bombs). Every case is loaded and prepared for rendering as `render` does (camera, analysis,
//! BVH, emitters, probes' surface samples) and must end in a scene the renderer can trust or in an error that
//! names the file: never a panic, never a hang. A seeded sample of the scenes that load is rendered on a
//! validated device: a finite image or a clean error, and no validation message.
//!
//! PHOTONGI_MUTATION_CASES=N, PHOTONGI_MUTATION_RENDERS=N and PHOTONGI_MUTATION_SEED=S change the run;
//! PHOTONGI_MUTATION_CASE=I runs case I alone, keeps its files and prints its panic.

mod common;

use common::gpu::{context, shared};
use glam::Vec3;
use photongi::frame::{frame_bytes, FrameSettings, Gather, GiSettings, ProbePlan, Renderer};
use photongi::passes::lgv::{flux_bound, LgvSettings};
use photongi::passes::photons::PhotonSettings;
use photongi::passes::splat::default_radius;
use photongi::random::SplitMix64;
use photongi::scene::{self, Camera, Light, LightKind, Scene, MAX_COORDINATE};
use serde_json::{json, Value};
use std::cell::{Cell, RefCell};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

const CASES: u64 = 5000;
const SEED: u64 = 15;
/// Scenes that load rendered on the device, chosen by the seed.
const RENDERS: usize = 20;
/// A case slower than this counts as a hang (debug build on 2 CPU cores; a case takes milliseconds).
const CASE_LIMIT: Duration = Duration::from_secs(20);
/// A render slower than this counts as a hang (lavapipe, 8x8 pixels, 512 photons).
const RENDER_LIMIT: Duration = Duration::from_secs(120);

/// The scenes mutated, under tests/data/scenes. (assets/CornellBox-Point is the same file as the first.)
const ORIGINALS: &[&str] = &[
    "CornellBox-Point/CornellBox-Point.gltf",
    "CornellBox-Bevy/CornellBox.glb",
    "CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf",
    "khronos/Box.glb",
    "khronos/BoxInterleaved.glb",
    "khronos/BoxTextured.glb",
    "khronos/BoxTexturedNonPowerOfTwo.glb",
    "khronos/BoxVertexColors.glb",
    "animated/AnimatedMorphCube/AnimatedMorphCube.glb",
    "animated/BoxAnimated/BoxAnimated.glb",
    "animated/InterpolationTest/InterpolationTest.glb",
    "animated/RiggedSimple/RiggedSimple.glb",
];

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().map(|v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{name}={v} is not a number"))
    })
}

// ---------------------------------------------------------------------------------------------------------
// Random choices

struct Rng(SplitMix64);

impl Rng {
    /// Case `case` of the run seeded `seed`: its own stream, so that any case can be rerun alone.
    fn for_case(seed: u64, case: u64) -> Self {
        let mut mix = SplitMix64(seed ^ case.wrapping_mul(0xd1b5_4a32_d192_ed03));
        Rng(SplitMix64(mix.next_u64()))
    }
    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, p: f32) -> bool {
        self.0.next_f32() < p
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// A JSON token serde_json cannot write (NaN, Infinity, numbers beyond f64): marked in a string, unquoted by
/// [`Gltf::json_text`].
fn raw(token: &str) -> Value {
    Value::String(format!("\u{1}{token}\u{1}"))
}

/// A float that breaks arithmetic: non-finite (in JSON, or beyond f32), huge, tiny or negative.
fn bad_float(rng: &mut Rng) -> Value {
    let values = [
        raw("NaN"),
        raw("Infinity"),
        raw("1e999"),
        json!(1e39),
        json!(-1e39),
        json!(f32::MAX),
        json!(-f32::MAX),
        json!(1e20),
        json!(-1e20),
        json!(1e-45),
        json!(-1.0),
        json!(0.0),
    ];
    rng.pick(&values).clone()
}

/// A count or index just beyond `len` items, huge, or negative.
fn bad_count(rng: &mut Rng, len: usize) -> Value {
    let values = [
        json!(len),
        json!(len + 1),
        json!(u32::MAX),
        json!(1u64 << 32),
        json!(-1),
        json!(i32::MAX),
        json!(1_000_000_000),
        json!(u64::MAX),
        raw("18446744073709551616"),
        json!(0),
    ];
    rng.pick(&values).clone()
}

/// Anything in place of a JSON value: another type, a bad number, or the value itself nudged.
fn hostile_value(rng: &mut Rng, old: &Value) -> Value {
    match rng.below(10) {
        0 => json!("x"),
        1 => json!(true),
        2 => Value::Null,
        3 => json!({}),
        4 => json!([]),
        5 => json!([old.clone(), old.clone()]),
        6 | 7 => bad_float(rng),
        8 => bad_count(rng, 3),
        _ => match old.as_f64() {
            Some(v) => json!(*rng.pick(&[v + 1.0, v - 1.0, -v, v * 1e6, v + 0.5])),
            None => bad_float(rng),
        },
    }
}

// ---------------------------------------------------------------------------------------------------------
// A glTF file taken apart and put together again

/// The files of a case: names relative to the case's folder, the main file first.
type Files = Vec<(String, Vec<u8>)>;

/// A scene file as JSON and its binary data (the GLB BIN chunk, or the buffer file beside a .gltf).
#[derive(Clone)]
struct Gltf {
    json: Value,
    bin: Vec<u8>,
    /// The main file's name, and the .bin's for a .gltf.
    main: String,
    bin_name: Option<String>,
}

const GLB_JSON: u32 = 0x4e4f_534a;
const GLB_BIN: u32 = 0x004e_4942;

fn u32_at(bytes: &[u8], at: usize) -> usize {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize
}

impl Gltf {
    fn read(path: &Path) -> Gltf {
        let bytes = std::fs::read(path).unwrap();
        let main = path.file_name().unwrap().to_string_lossy().into_owned();
        if bytes.starts_with(b"glTF") {
            let json_len = u32_at(&bytes, 12);
            let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
            let rest = &bytes[20 + json_len..];
            let bin = match rest.len() >= 8 && u32_at(rest, 4) == GLB_BIN as usize {
                true => rest[8..8 + u32_at(rest, 0)].to_vec(),
                false => Vec::new(),
            };
            return Gltf {
                json,
                bin,
                main,
                bin_name: None,
            };
        }
        let json: Value = serde_json::from_slice(&bytes).unwrap();
        let bin_name = json["buffers"][0]["uri"].as_str().unwrap().to_string();
        Gltf {
            bin: std::fs::read(path.with_file_name(&bin_name)).unwrap(),
            json,
            main,
            bin_name: Some(bin_name),
        }
    }

    /// The JSON as text, with the [`raw`] tokens unquoted.
    fn json_text(&self) -> Vec<u8> {
        serde_json::to_string(&self.json)
            .unwrap()
            .replace("\"\\u0001", "")
            .replace("\\u0001\"", "")
            .into_bytes()
    }

    fn files(&self) -> Files {
        let json = self.json_text();
        match &self.bin_name {
            Some(bin_name) => vec![
                (self.main.clone(), json),
                (bin_name.clone(), self.bin.clone()),
            ],
            None => vec![(self.main.clone(), glb(json, self.bin.clone()))],
        }
    }

    /// `json[key]` as an array, made one if missing or of another type.
    fn array(&mut self, key: &str) -> &mut Vec<Value> {
        let value = &mut self.json[key];
        if !value.is_array() {
            *value = json!([]);
        }
        value.as_array_mut().unwrap()
    }

    fn len(&self, key: &str) -> usize {
        self.json[key].as_array().map_or(0, Vec::len)
    }

    /// A random element of `json[key]`, if there is one.
    fn any(&mut self, rng: &mut Rng, key: &str) -> Option<&mut Value> {
        let n = self.len(key);
        (n > 0).then(|| &mut self.json[key][rng.below(n)])
    }

    /// Adds node `node` to the roots of the scene that is shown.
    fn show(&mut self, node: usize) {
        let scene = self.json["scene"].as_u64().unwrap_or(0);
        if let Some(Value::Array(roots)) = self.json.pointer_mut(&format!("/scenes/{scene}/nodes"))
        {
            roots.push(json!(node));
        }
    }

    /// A random material, made (and given to every primitive) when the file has none.
    fn any_material(&mut self, rng: &mut Rng) -> &mut Value {
        if self.len("materials") == 0 {
            self.array("materials").push(json!({}));
            for mesh in self.array("meshes") {
                for p in mesh["primitives"].as_array_mut().into_iter().flatten() {
                    p["material"] = json!(0);
                }
            }
        }
        self.any(rng, "materials").unwrap()
    }

    /// Where accessor `a`'s elements lie in the binary data.
    fn accessor_layout(&self, a: usize) -> Option<Layout> {
        let accessor = &self.json["accessors"][a];
        let view = &self.json["bufferViews"][accessor["bufferView"].as_u64()? as usize];
        let size = match accessor["componentType"].as_u64()? {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            _ => 4,
        };
        let components = match accessor["type"].as_str()? {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" | "MAT2" => 4,
            "MAT3" => 9,
            _ => 16,
        };
        let offset = |v: &Value| v["byteOffset"].as_u64().unwrap_or(0) as usize;
        Some(Layout {
            start: offset(view).saturating_add(offset(accessor)),
            stride: view["byteStride"]
                .as_u64()
                .map_or(size * components, |s| s as usize),
            count: accessor["count"].as_u64()? as usize,
            size,
            components,
        })
    }
}

/// Where an accessor's elements lie: from `start`, `count` elements `stride` bytes apart, each `components`
/// components of `size` bytes.
struct Layout {
    start: usize,
    stride: usize,
    count: usize,
    size: usize,
    components: usize,
}

/// A GLB container: header, JSON chunk, BIN chunk (each padded to 4 bytes).
fn glb(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let mut out = Vec::new();
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    for word in [0x4654_6c67, 2, total as u32, json.len() as u32, GLB_JSON] {
        out.extend_from_slice(&u32::to_le_bytes(word));
    }
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&GLB_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    out
}

/// CRC-32 (ISO-HDLC, PNG's): bitwise, the images here are a few bytes.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xedb8_8320 & (crc & 1).wrapping_neg());
        }
    }
    !crc
}

/// A PNG that claims `width` x `height` RGBA texels and holds an empty image: a decoder that trusts the header
/// allocates it all.
fn png_bomb(width: u32, height: u32) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let body = [kind, data].concat();
        [
            &(data.len() as u32).to_be_bytes()[..],
            &body,
            &crc32(&body).to_be_bytes(),
        ]
        .concat()
    };
    let ihdr = [
        &width.to_be_bytes()[..],
        &height.to_be_bytes(),
        &[8, 6, 0, 0, 0],
    ]
    .concat();
    // An empty zlib stream.
    let idat = [0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01];
    [
        &b"\x89PNG\r\n\x1a\n"[..],
        &chunk(b"IHDR", &ihdr),
        &chunk(b"IDAT", &idat),
        &chunk(b"IEND", &[]),
    ]
    .concat()
}

// ---------------------------------------------------------------------------------------------------------
// Mutations

/// Every JSON pointer into `value` (the root excluded).
fn pointers(value: &Value, at: String, out: &mut Vec<String>) {
    let children: Vec<(String, &Value)> = match value {
        Value::Object(map) => map
            .iter()
            .map(|(k, v)| (k.replace('~', "~0").replace('/', "~1"), v))
            .collect(),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .map(|(i, v)| (i.to_string(), v))
            .collect(),
        _ => Vec::new(),
    };
    for (key, child) in children {
        let pointer = format!("{at}/{key}");
        out.push(pointer.clone());
        pointers(child, pointer, out);
    }
}

/// Any JSON value replaced by a hostile one, or removed. It can break the structure the targeted mutations
/// expect, so a case applies it after them.
fn any_value(g: &mut Gltf, rng: &mut Rng) -> String {
    let mut all = Vec::new();
    pointers(&g.json, String::new(), &mut all);
    let pointer = rng.pick(&all).clone();
    if rng.chance(0.2) {
        let (parent, key) = pointer.rsplit_once('/').unwrap();
        match g.json.pointer_mut(parent) {
            Some(Value::Object(map)) => {
                map.remove(&key.replace("~1", "/").replace("~0", "~"));
            }
            Some(Value::Array(items)) => {
                items.remove(key.parse::<usize>().unwrap());
            }
            _ => unreachable!("a parent is an object or an array"),
        }
        return format!("remove {pointer}");
    }
    let target = g.json.pointer_mut(&pointer).unwrap();
    *target = hostile_value(rng, target);
    format!("{pointer} = {target}")
}

/// A node's children gain an ancestor or the node itself (a cycle), or another node (maybe a second parent).
fn node_cycle(g: &mut Gltf, rng: &mut Rng) -> String {
    let n = g.len("nodes");
    if n == 0 {
        return "no nodes".into();
    }
    let node = rng.below(n);
    let mut parents = vec![None; n];
    for (p, v) in g.json["nodes"].as_array().unwrap().iter().enumerate() {
        for c in v["children"].as_array().into_iter().flatten() {
            if let Some(c) = c.as_u64().filter(|&c| (c as usize) < n) {
                parents[c as usize] = Some(p);
            }
        }
    }
    let mut ancestors = vec![node];
    while let Some(p) = parents[*ancestors.last().unwrap()].filter(|p| !ancestors.contains(p)) {
        ancestors.push(p);
    }
    let child = if rng.chance(0.7) {
        *rng.pick(&ancestors)
    } else {
        rng.below(n)
    };
    let children = &mut g.json["nodes"][node]["children"];
    if !children.is_array() {
        *children = json!([]);
    }
    children.as_array_mut().unwrap().push(json!(child));
    format!("nodes[{node}].children += {child}")
}

/// A chain of nodes whose transforms multiply up to overflow (or down to nothing), the last with a mesh.
fn node_chain(g: &mut Gltf, rng: &mut Rng) -> String {
    let scale = *rng.pick(&[4.0, 0.25, 1e10]);
    let depth = *rng.pick(&[2, 70, 3000]);
    let first = g.len("nodes");
    let mesh = g.len("meshes") > 0;
    for i in 0..depth {
        let mut node = json!({"scale": [scale, scale, scale]});
        if i + 1 < depth {
            node["children"] = json!([first + i + 1]);
        } else if mesh {
            node["mesh"] = json!(0);
        }
        g.array("nodes").push(node);
    }
    g.show(first);
    format!("a chain of {depth} nodes scaled {scale}")
}

/// A node's matrix, rotation, scale or translation with a bad number, or singular.
fn node_transform(g: &mut Gltf, rng: &mut Rng) -> String {
    let bad = bad_float(rng);
    let Some(node) = g.any(rng, "nodes") else {
        return "no nodes".into();
    };
    let (field, value) = match rng.below(5) {
        0 => {
            let mut m = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1].map(|v| json!(v));
            m[rng.below(16)] = bad;
            ("matrix", json!(m))
        }
        1 => ("matrix", json!(vec![0.0; 16])),
        2 => (
            "rotation",
            json!(*rng.pick(&[[0.0; 4], [0.0, 0.0, 0.0, 1e30]])),
        ),
        3 => ("scale", json!([bad, 1.0, 0.0])),
        _ => ("translation", json!([bad, 0.0, 0.0])),
    };
    node[field] = value;
    format!("node {field} = {}", node[field])
}

/// A camera with a bad number, added if the file has none.
fn camera(g: &mut Gltf, rng: &mut Rng) -> String {
    if g.len("cameras") == 0 {
        g.array("cameras")
            .push(json!({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}));
        let node = g.len("nodes");
        g.array("nodes")
            .push(json!({"camera": 0, "translation": [0.0, 0.0, 5.0]}));
        g.show(node);
    }
    let field = *rng.pick(&["yfov", "znear", "zfar", "aspectRatio"]);
    let value = match rng.below(3) {
        0 => bad_float(rng),
        1 => json!(*rng.pick(&[0.0, -1.0, 3.2, 1e-9, 7.0])),
        _ => hostile_value(rng, &Value::Null),
    };
    let camera = g.any(rng, "cameras").unwrap();
    camera["perspective"][field] = value.clone();
    format!("camera {field} = {value}")
}

/// A punctual light with a bad number or type, added (a spot light) if the file has none.
fn light(g: &mut Gltf, rng: &mut Rng) -> String {
    let lights = &g.json["extensions"]["KHR_lights_punctual"]["lights"];
    let n = lights.as_array().map_or(0, Vec::len);
    if n == 0 {
        g.json["extensions"]["KHR_lights_punctual"] =
            json!({"lights": [{"type": "spot", "intensity": 10.0, "spot": {}}]});
        g.array("extensionsUsed").push(json!("KHR_lights_punctual"));
        let node = g.len("nodes");
        g.array("nodes").push(
            json!({"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0.0, 2.0, 0.0]}),
        );
        g.show(node);
    }
    let bad = bad_float(rng);
    let light = &mut g.json["extensions"]["KHR_lights_punctual"]["lights"][rng.below(n.max(1))];
    let (field, value) = match rng.below(6) {
        0 => ("/intensity", bad),
        1 => ("/color", json!([bad, 1.0, 1.0])),
        2 => ("/range", bad),
        3 => ("/type", json!(*rng.pick(&["spot", "area", "directional"]))),
        4 => ("/spot/innerConeAngle", bad),
        _ => (
            "/spot/outerConeAngle",
            json!(*rng.pick(&[2.0, 0.0, -0.5, 1e39])),
        ),
    };
    set_pointer(light, field, value.clone());
    format!("light {field} = {value}")
}

/// A material factor (or an extension's) with a bad or out-of-range number, or of another type.
fn material(g: &mut Gltf, rng: &mut Rng) -> String {
    let value = match rng.below(3) {
        0 => bad_float(rng),
        1 => json!(*rng.pick(&[-1.0, 2.0, 0.0, 0.5, 100.0])),
        _ => hostile_value(rng, &Value::Null),
    };
    // Where, and how many numbers it holds: 0 for a scalar, else an array with one of them replaced.
    let (field, len) = *rng.pick(&[
        ("/pbrMetallicRoughness/baseColorFactor", 4),
        ("/pbrMetallicRoughness/metallicFactor", 0),
        ("/pbrMetallicRoughness/roughnessFactor", 0),
        ("/emissiveFactor", 3),
        (
            "/extensions/KHR_materials_emissive_strength/emissiveStrength",
            0,
        ),
        ("/extensions/KHR_materials_ior/ior", 0),
        (
            "/extensions/KHR_materials_transmission/transmissionFactor",
            0,
        ),
        ("/extensions/KHR_materials_specular/specularFactor", 0),
        ("/extensions/KHR_materials_specular/specularColorFactor", 3),
        ("/extensions/KHR_materials_volume/thicknessFactor", 0),
        (
            "/pbrMetallicRoughness/baseColorTexture/extensions/KHR_texture_transform/scale",
            2,
        ),
        (
            "/pbrMetallicRoughness/baseColorTexture/extensions/KHR_texture_transform/rotation",
            0,
        ),
        ("/alphaCutoff", 0),
    ]);
    let value = match len {
        0 => value,
        _ => {
            let mut items = vec![json!(1.0); len];
            items[rng.below(len)] = value;
            json!(items)
        }
    };
    set_pointer(g.any_material(rng), field, value.clone());
    format!("material {field} = {value}")
}

/// An image bomb (a PNG header claiming absurd dimensions), an empty or a truncated image, as a material's base
/// colour texture.
fn image(g: &mut Gltf, rng: &mut Rng) -> String {
    let (what, bytes) = match rng.below(4) {
        0 | 1 => {
            let (w, h) = *rng.pick(&[
                (100_000, 100_000),
                (0, 0),
                (0, 1),
                (16_385, 1),
                (u32::MAX, u32::MAX),
                (65_535, 65_535),
                (1, 1),
                (256, 256),
            ]);
            (format!("a PNG claiming {w}x{h}"), png_bomb(w, h))
        }
        2 => ("an empty image".into(), Vec::new()),
        _ => ("a truncated PNG".into(), png_bomb(4, 4)[..20].to_vec()),
    };
    use base64::Engine as _;
    let uri = format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    );
    let image = g.len("images");
    g.array("images").push(json!({ "uri": uri }));
    let texture = g.len("textures");
    g.array("textures").push(json!({ "source": image }));
    g.any_material(rng)["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": texture });
    format!("base colour texture: {what}")
}

/// A buffer without its uri, with a missing or malformed one, or with a bad byteLength.
fn buffer(g: &mut Gltf, rng: &mut Rng) -> String {
    let uri = *rng.pick(&[
        "missing.bin",
        "",
        "data:application/octet-stream;base64,@@@",
        "data:,",
        "https://example.com/x.bin",
        "%ZZ%00.bin",
    ]);
    let length = bad_count(rng, 1 << 20);
    let Some(buffer) = g.any(rng, "buffers") else {
        return "no buffers".into();
    };
    match rng.below(3) {
        0 => {
            buffer.as_object_mut().unwrap().remove("uri");
            "buffer without uri".into()
        }
        1 => {
            buffer["byteLength"] = length;
            format!("buffer byteLength = {}", buffer["byteLength"])
        }
        _ => {
            buffer["uri"] = json!(uri);
            format!("buffer uri = {uri:?}")
        }
    }
}

/// An accessor's count, offset, component type or type changed, a sparse part added, or its bufferView removed.
fn accessor(g: &mut Gltf, rng: &mut Rng) -> String {
    let (field, value) = match rng.below(6) {
        0 => ("count", bad_count(rng, g.len("accessors"))),
        1 => (
            "byteOffset",
            json!(*rng.pick(&[1, 2, 3, 1 << 30, u32::MAX as u64])),
        ),
        2 => (
            "componentType",
            json!(*rng.pick(&[5120, 5121, 5122, 5123, 5125, 5126, 5130, 0])),
        ),
        3 => (
            "type",
            json!(*rng.pick(&["SCALAR", "VEC2", "VEC3", "VEC4", "MAT4", "VEC5"])),
        ),
        4 => (
            "sparse",
            json!({"count": bad_count(rng, 4), "indices": {"bufferView": 0, "componentType": 5125},
                   "values": {"bufferView": 0}}),
        ),
        _ => ("bufferView", Value::Null),
    };
    let Some(accessor) = g.any(rng, "accessors") else {
        return "no accessors".into();
    };
    match value {
        Value::Null => {
            accessor.as_object_mut().unwrap().remove(field);
        }
        _ => accessor[field] = value,
    }
    format!("accessor {field} = {}", accessor[field])
}

/// A bufferView's stride, length, offset or buffer changed.
fn buffer_view(g: &mut Gltf, rng: &mut Rng) -> String {
    let (field, value) = match rng.below(4) {
        0 => (
            "byteStride",
            json!(*rng.pick(&[0, 1, 3, 4, 252, 255, 256, 1 << 31])),
        ),
        1 => ("byteLength", bad_count(rng, 1 << 20)),
        2 => ("byteOffset", bad_count(rng, 1 << 20)),
        _ => ("buffer", bad_count(rng, g.len("buffers"))),
    };
    let Some(view) = g.any(rng, "bufferViews") else {
        return "no bufferViews".into();
    };
    view[field] = value;
    format!("bufferView {field} = {}", view[field])
}

/// A primitive's mode, indices, attributes or material pointing elsewhere.
fn primitive(g: &mut Gltf, rng: &mut Rng) -> String {
    let accessor = json!(rng.below(g.len("accessors") + 1));
    let (field, value) = match rng.below(6) {
        0 => ("/mode", json!(*rng.pick(&[0, 1, 2, 3, 4, 5, 6, 7, 255]))),
        1 => ("/indices", accessor),
        2 => ("/attributes/POSITION", accessor),
        3 => ("/attributes/NORMAL", accessor),
        4 => ("/attributes/TEXCOORD_0", accessor),
        _ => ("/material", bad_count(rng, g.len("materials"))),
    };
    let Some(mesh) = g.any(rng, "meshes") else {
        return "no meshes".into();
    };
    let n = mesh["primitives"].as_array().map_or(0, Vec::len);
    if n == 0 {
        return "no primitives".into();
    }
    set_pointer(&mut mesh["primitives"][rng.below(n)], field, value.clone());
    format!("primitive {field} = {value}")
}

/// NaN, infinities and huge values in an accessor's elements: positions, normals, uvs, indices.
fn binary_values(g: &mut Gltf, rng: &mut Rng) -> String {
    let a = rng.below(g.len("accessors"));
    let Some(layout) = g.accessor_layout(a) else {
        return "no accessor layout".into();
    };
    let bits = *rng.pick(&[
        f32::NAN.to_bits(),
        f32::INFINITY.to_bits(),
        f32::NEG_INFINITY.to_bits(),
        f32::MAX.to_bits(),
        1e30f32.to_bits(),
        u32::MAX,
        0x8000_0000,
        layout.count as u32,
    ]);
    let (element, component) = (rng.below(layout.count), rng.below(layout.components));
    // In u128: earlier mutations may have made the offsets huge.
    let at = layout.start as u128
        + element as u128 * layout.stride as u128
        + (component * layout.size) as u128;
    let slot = usize::try_from(at)
        .ok()
        .and_then(|at| g.bin.get_mut(at..at.checked_add(layout.size)?));
    if let Some(slot) = slot {
        slot.copy_from_slice(&bits.to_le_bytes()[..layout.size]);
    }
    format!("accessor {a} element {element} = {bits:#x}")
}

/// The mutations aimed at one part of a file; [`any_value`] is picked as often as [`ANY_VALUE`] of them.
const TARGETED: &[fn(&mut Gltf, &mut Rng) -> String] = &[
    node_cycle,
    node_chain,
    node_transform,
    camera,
    light,
    material,
    image,
    buffer,
    accessor,
    buffer_view,
    primitive,
    binary_values,
];
const ANY_VALUE: usize = 4;

/// Sets `value` at `pointer` (object keys only) below `target`, making objects on the way.
fn set_pointer(target: &mut Value, pointer: &str, value: Value) {
    let mut at = target;
    for key in pointer.trim_start_matches('/').split('/') {
        if !at.is_object() {
            *at = json!({});
        }
        at = &mut at[key];
    }
    *at = value;
}

/// Byte-level damage to one of the files: bit flips, bytes overwritten, or a truncation.
fn damage(files: &mut Files, rng: &mut Rng) -> String {
    let f = rng.below(files.len());
    let (name, bytes) = &mut files[f];
    if bytes.is_empty() {
        return format!("{name}: empty");
    }
    match rng.below(4) {
        0 => {
            let flips = 1 + rng.below(16);
            for _ in 0..flips {
                let at = rng.below(bytes.len());
                bytes[at] ^= 1 << rng.below(8);
            }
            format!("{name}: {flips} bit flips")
        }
        1 => {
            // A 32-bit word (a GLB length, an index, a float) set to a value that breaks it.
            let at = rng.below(bytes.len()) & !3;
            let word = *rng.pick(&[
                0,
                1,
                0x7fff_ffff,
                u32::MAX,
                0x8000_0000,
                bytes.len() as u32 + 1,
            ]);
            let end = (at + 4).min(bytes.len());
            bytes[at..end].copy_from_slice(&word.to_le_bytes()[..end - at]);
            format!("{name}: word at {at} = {word:#x}")
        }
        _ => {
            let len = match rng.below(3) {
                0 => bytes.len() - 1,
                1 => rng.below(32),
                _ => rng.below(bytes.len()),
            };
            bytes.truncate(len);
            format!("{name}: truncated to {len} bytes")
        }
    }
}

/// Case `case`: the mutated files of one of the originals and what was done to them.
fn case_files(originals: &[Gltf], seed: u64, case: u64) -> (Files, String) {
    let mut rng = Rng::for_case(seed, case);
    let original = &originals[case as usize % originals.len()];
    let mut g = original.clone();
    let mut done = vec![original.main.clone()];
    let mut kinds: Vec<usize> = (0..*rng.pick(&[1, 1, 1, 1, 1, 1, 2, 2, 3]))
        .map(|_| rng.below(TARGETED.len() + ANY_VALUE))
        .collect();
    kinds.sort_by_key(|&k| k >= TARGETED.len());
    for kind in kinds {
        let mutation = TARGETED.get(kind).copied().unwrap_or(any_value);
        done.push(mutation(&mut g, &mut rng));
    }
    let mut files = g.files();
    if rng.chance(0.2) {
        done.push(damage(&mut files, &mut rng));
    }
    (files, done.join("; "))
}

// ---------------------------------------------------------------------------------------------------------
// Running a case

/// How a case that did not load ended. Panics and broken promises fail the test.
enum Failure {
    /// Refused with this message (naming the file).
    Refused(String),
    Panicked(String),
    /// Ended without a panic, but not as promised (an error that names no file, a scene with NaN).
    Broken(String),
}

thread_local! {
    /// Inside [`catching`]: the panic hook notes where a panic happens instead of printing it.
    static CATCHING: Cell<bool> = const { Cell::new(false) };
    static PANIC_AT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Panics inside [`catching`] are reported per case, not printed (there could be thousands).
fn install_panic_hook() {
    let default_hook = panic::take_hook();
    panic::set_hook(Box::new(move |info| match CATCHING.get() {
        true => PANIC_AT.set(info.location().map(|l| l.to_string()).unwrap_or_default()),
        false => default_hook(info),
    }));
}

/// `f()` with a panic caught and described (message and place).
fn catching<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    CATCHING.set(true);
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    CATCHING.set(false);
    result.map_err(|payload| {
        let message = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        format!("{message} at {}", PANIC_AT.take())
    })
}

/// What the loader promises (src/scene/mod.rs): every index in range and every float finite and sane.
fn broken_promise(s: &Scene) -> Option<String> {
    let sane = |v: Vec3| v.is_finite() && v.abs().max_element() <= MAX_COORDINATE;
    let unit = |v: Vec3| v.is_finite() && (v.length() - 1.0).abs() < 1e-3;
    if s.indices.is_empty() || !s.indices.len().is_multiple_of(3) {
        return Some(format!("{} indices", s.indices.len()));
    }
    if let Some(i) = s.indices.iter().find(|&&i| i as usize >= s.vertices.len()) {
        return Some(format!("index {i} of {} vertices", s.vertices.len()));
    }
    for (i, v) in s.vertices.iter().enumerate() {
        let ok = sane(v.position.into())
            && unit(v.normal.into())
            && v.uv.iter().all(|c| c.is_finite())
            && (v.material as usize) < s.materials.len();
        if !ok {
            return Some(format!("vertex {i}: {v:?}"));
        }
    }
    for m in &s.materials {
        let scalars = [m.metallic, m.roughness, m.transmission, m.ior, m.specular];
        let mut floats = m
            .base_color
            .iter()
            .chain(&m.emissive)
            .chain(&m.specular_color)
            .chain(&scalars);
        let textures = [
            &m.base_color_texture,
            &m.metallic_roughness_texture,
            &m.emissive_texture,
        ];
        let texture_ok = textures.iter().filter_map(|t| t.as_ref()).all(|t| {
            (t.texture as usize) < s.textures.len()
                && t.transform.iter().flatten().all(|v| v.is_finite())
        });
        if !floats.all(|v| v.is_finite() && *v >= 0.0) || !texture_ok {
            return Some(format!("material {m:?}"));
        }
    }
    for t in &s.textures {
        if t.width == 0
            || t.height == 0
            || t.rgba8.len() != 4 * t.width as usize * t.height as usize
        {
            return Some(format!("texture {} of {}x{}", t.name, t.width, t.height));
        }
    }
    for l in &s.lights {
        let cones = match l.kind {
            LightKind::Spot {
                inner_cone,
                outer_cone,
            } => {
                (0.0..=outer_cone).contains(&inner_cone)
                    && outer_cone > 0.0
                    && outer_cone <= std::f32::consts::FRAC_PI_2
            }
            _ => true,
        };
        let ok = sane(l.position)
            && unit(l.direction)
            && l.intensity.is_finite()
            && l.intensity.min_element() >= 0.0
            && l.range.is_none_or(|r| r.is_finite() && r > 0.0)
            && cones;
        if !ok {
            return Some(format!("light {l:?}"));
        }
    }
    for c in &s.cameras {
        let ok = sane(c.eye)
            && unit(c.forward)
            && unit(c.up)
            && c.yfov > 0.0
            && c.yfov < std::f32::consts::PI
            && c.znear > 0.0
            && c.zfar.is_finite()
            && c.zfar > c.znear;
        if !ok {
            return Some(format!("camera {c:?}"));
        }
    }
    None
}

/// Frame settings of the renders: tiny and cheap, with every pass the scene gets.
fn tiny_settings(gather: Gather) -> FrameSettings {
    FrameSettings {
        width: 8,
        height: 8,
        shadow_resolution: 16,
        gi: Some(GiSettings {
            photons: PhotonSettings {
                photons: 512,
                max_bounces: 4,
                ..PhotonSettings::default()
            },
            lgv: LgvSettings {
                resolution: Some(8),
                ..LgvSettings::default()
            },
            probes: ProbePlan {
                extra: 1,
                ..ProbePlan::default()
            },
            impostor_resolution: 16,
            gather,
            ..GiSettings::default()
        }),
        samples_per_pixel: 4,
        ..FrameSettings::default()
    }
}

/// What `render` does with a scene before the GPU: a light where there is none (as `--light` would add), the
/// camera, the analysis, and the CPU side of the renderer's set-up (memory estimate, BVH, emitters, probes'
/// surface samples, the gatherers' bounds).
fn prepare(mut scene: Scene) -> anyhow::Result<(Scene, Camera)> {
    let camera = scene::choose_camera(&scene.cameras, &Default::default(), &scene.bounds)?;
    if scene.lights.is_empty() && scene.emissive_triangle_count() == 0 {
        let r = scene.bounds.radius().max(1e-3);
        scene.lights.push(Light {
            name: "added".into(),
            kind: LightKind::Point,
            position: camera.eye,
            direction: Vec3::NEG_Z,
            intensity: Vec3::splat(r * r),
            range: None,
        });
    }
    let settings = tiny_settings(Gather::Lgv);
    photongi::scene::analysis::analyse(&scene, &settings, Some(1 << 27))?;
    frame_bytes(&scene, &settings, 1 << 27);
    let triangles = scene::gpu::triangles_by_material(&scene);
    scene::bvh::Bvh::build(&scene.vertices, &triangles);
    let radius = scene.bounds.radius().max(1e-3);
    scene::emitters::emitter_lights(
        &scene.vertices,
        &triangles,
        &scene.materials,
        radius,
        1e-4 * radius,
        4,
    );
    scene::probes::refractor_probes(&scene);
    scene::probes::surface_samples(&scene, scene::probes::PLACEMENT_SAMPLES, 1);
    flux_bound(
        photongi::scene::light_power::ScenePower::of(&scene)
            .total()
            .max_element(),
        4,
    );
    default_radius(&scene, 512);
    Ok((scene, camera))
}

/// Writes the case's files into `dir` and loads and prepares its main file.
fn run_case(dir: &Path, files: &Files) -> Result<(Scene, Camera), Failure> {
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    let path = dir.join(&files[0].0);
    let result =
        catching(|| scene::load(&path).map(|scene| (broken_promise(&scene), prepare(scene))));
    let prefix = format!("{}: ", path.display());
    match result {
        Err(panic) => Err(Failure::Panicked(panic)),
        Ok(Err(e)) => {
            let message = format!("{e:#}");
            match message.strip_prefix(&prefix) {
                Some(problem) if !problem.trim().is_empty() => {
                    Err(Failure::Refused(problem.into()))
                }
                _ => Err(Failure::Broken(format!(
                    "the error does not name the file: {message}"
                ))),
            }
        }
        Ok(Ok((Some(broken), _))) => Err(Failure::Broken(format!(
            "the scene breaks a promise: {broken}"
        ))),
        // Past loading, the CLI prints errors as they are (e.g. "the scene's lights emit no power").
        Ok(Ok((None, ready))) => ready.map_err(|e| Failure::Refused(format!("{e:#}"))),
    }
}

/// Runs `work(0..jobs)` on a thread of its own, and fails the test when one job takes longer than `limit`: a
/// hang must not hang CI. `label(i)` says which job to rerun.
fn watched<T: Send + 'static>(
    jobs: usize,
    limit: Duration,
    label: impl Fn(usize) -> String,
    mut work: impl FnMut(usize) -> T + Send + 'static,
) -> Vec<T> {
    let (tx, rx) = mpsc::channel();
    let worker = std::thread::spawn(move || {
        for i in 0..jobs {
            if tx.send(work(i)).is_err() {
                return;
            }
        }
    });
    let results = (0..jobs)
        .map(|i| {
            rx.recv_timeout(limit).unwrap_or_else(|e| {
                panic!(
                    "{}: no result after {limit:?} ({e}): it hangs or died",
                    label(i)
                )
            })
        })
        .collect();
    // The worker owns what `work` captured (a Vulkan device): it must be dropped before the test returns, not
    // while the process exits and the driver unloads (a SIGSEGV after "ok" otherwise).
    worker.join().expect("the worker thread ended cleanly");
    results
}

// ---------------------------------------------------------------------------------------------------------

/// Renders a case that loads: Ok(None) for a finite image, Ok(Some(error)) for a clean error, Err for a
/// failure (a panic, NaN or Inf in the image, a validation message).
fn render_case(
    ctx: &Arc<photongi::vk::Context>,
    dir: &Path,
    files: &Files,
    gather: Gather,
) -> Result<Option<String>, String> {
    let (scene, camera) =
        run_case(dir, files).map_err(|_| "does not load a second time".to_string())?;
    let result = catching(|| {
        Renderer::new(ctx, &scene, &tiny_settings(gather)).and_then(|mut r| r.render(&camera))
    });
    let m = ctx.messages();
    if m.errors() + m.warnings() > 0 {
        return Err(format!(
            "{} validation errors and {} warnings (printed above)",
            m.errors(),
            m.warnings()
        ));
    }
    match result.map_err(|panic| format!("panicked: {panic}"))? {
        Err(e) => Ok(Some(format!("{e:#}"))),
        Ok(frame)
            if frame
                .image
                .layers
                .iter()
                .all(|l| l.data.iter().all(|v| v.is_finite())) =>
        {
            Ok(None)
        }
        Ok(_) => Err("the image has NaN or Inf".into()),
    }
}

#[test]
fn hostile_input_never_crashes_the_loader_or_the_renderer() {
    let seed = env_u64("PHOTONGI_MUTATION_SEED").unwrap_or(SEED);
    let only = env_u64("PHOTONGI_MUTATION_CASE");
    let cases: Arc<Vec<u64>> = Arc::new(match only {
        Some(case) => vec![case],
        None => (0..env_u64("PHOTONGI_MUTATION_CASES").unwrap_or(CASES)).collect(),
    });
    let originals: Arc<Vec<Gltf>> = Arc::new(
        ORIGINALS
            .iter()
            .map(|f| Gltf::read(&shared(&format!("scenes/{f}"))))
            .collect(),
    );
    let tmp = tempfile::tempdir().unwrap();
    // One folder per original: a case writes all of its files there, over the last case's.
    let dirs: Arc<Vec<PathBuf>> = Arc::new(
        (0..originals.len())
            .map(|i| {
                let dir = tmp.path().join(ORIGINALS[i].replace('/', "_"));
                std::fs::create_dir(&dir).unwrap();
                dir
            })
            .collect(),
    );
    let dir_of = move |case: u64| dirs[case as usize % dirs.len()].clone();
    let describe = {
        let originals = originals.clone();
        move |case: u64| {
            let (_, what) = case_files(&originals, seed, case);
            format!("case {case} (rerun: PHOTONGI_MUTATION_SEED={seed} PHOTONGI_MUTATION_CASE={case}): {what}")
        }
    };
    // A case run alone prints its panic as usual (with RUST_BACKTRACE, where it happened).
    if only.is_none() {
        install_panic_hook();
    }

    let started = Instant::now();
    let outcomes = {
        let (originals, todo, dir_of) = (originals.clone(), cases.clone(), dir_of.clone());
        watched(
            cases.len(),
            CASE_LIMIT,
            |i| describe(cases[i]),
            move |i| {
                let (files, _) = case_files(&originals, seed, todo[i]);
                let begun = Instant::now();
                // The scene itself is dropped: thousands would not fit in memory.
                let outcome = run_case(&dir_of(todo[i]), &files).map(drop);
                (outcome, begun.elapsed())
            },
        )
    };
    let load_time = started.elapsed();

    let mut failures = Vec::new();
    let (mut ready, mut refused) = (Vec::new(), Vec::new());
    let mut slowest = (Duration::ZERO, 0);
    for (&case, (outcome, took)) in cases.iter().zip(&outcomes) {
        slowest = slowest.max((*took, case));
        match outcome {
            Ok(()) => ready.push(case),
            Err(Failure::Refused(m)) => refused.push(m),
            Err(Failure::Panicked(m)) => {
                failures.push(format!("{}\n    panicked: {m}", describe(case)))
            }
            Err(Failure::Broken(m)) => failures.push(format!("{}\n    {m}", describe(case))),
        }
    }
    eprintln!(
        "mutation: {} cases of {} scenes in {:.1} s: {} refused with an error naming the file, {} ready to \
         render, {} failures; slowest: case {} ({:.0} ms)",
        cases.len(),
        originals.len(),
        load_time.as_secs_f64(),
        refused.len(),
        ready.len(),
        failures.len(),
        slowest.1,
        slowest.0.as_secs_f64() * 1e3
    );
    if let Some(case) = only {
        eprintln!("{}\n  refused: {refused:?}", describe(case));
        eprintln!("  its files are kept in {}", dir_of(case).display());
        let _ = tmp.keep();
    }

    // A seeded sample of the scenes that loaded, rendered on one validated device.
    let mut rng = Rng::for_case(seed, u64::MAX);
    for i in (1..ready.len()).rev() {
        ready.swap(i, rng.below(i + 1));
    }
    ready.truncate(env_u64("PHOTONGI_MUTATION_RENDERS").map_or(RENDERS, |n| n as usize));
    let started = Instant::now();
    let renders = {
        let (originals, todo, ctx) = (originals.clone(), ready.clone(), context());
        watched(
            ready.len(),
            RENDER_LIMIT,
            |i| format!("rendering {}", describe(ready[i])),
            move |i| {
                let (files, _) = case_files(&originals, seed, todo[i]);
                // Every other render gathers by splatting.
                let gather = [Gather::Lgv, Gather::Splat][i % 2];
                render_case(&ctx, &dir_of(todo[i]), &files, gather)
            },
        )
    };
    let mut images = 0;
    for (&case, result) in ready.iter().zip(&renders) {
        match result {
            Ok(None) => images += 1,
            Ok(Some(e)) => eprintln!("  render of case {case} refused: {e}"),
            Err(e) => failures.push(format!("rendering {}\n    {e}", describe(case))),
        }
    }
    eprintln!(
        "mutation: {} renders in {:.1} s: {images} finite images, {} clean errors",
        renders.len(),
        started.elapsed().as_secs_f64(),
        renders.iter().filter(|r| matches!(r, Ok(Some(_)))).count()
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
