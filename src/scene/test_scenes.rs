//! Small scenes built in code for the library's unit tests.

use super::{Bounds, Light, LightKind, Material, Scene, Vertex};
use glam::Vec3;

/// A scene of `quads` (corner, edge u, edge v), each two triangles with the normal u x v.
pub fn scene_of(quads: &[(Vec3, Vec3, Vec3)]) -> Scene {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    for &(o, u, v) in quads {
        let n = u.cross(v).normalize();
        let base = vertices.len() as u32;
        for p in [o, o + u, o + u + v, o + v] {
            vertices.push(Vertex {
                position: p.into(),
                normal: n.into(),
                uv: [0.0; 2],
                material: 0,
                color: [1.0; 4],
                tangent: [1.0, 0.0, 0.0, 1.0],
                uv1: [0.0; 2],
            });
        }
        indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
    }
    let points: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(v.position)).collect();
    Scene {
        source: "test".into(),
        vertices,
        indices,
        materials: vec![Material::default()],
        textures: vec![],
        lights: vec![],
        environment: None,
        cameras: vec![],
        bounds: Bounds {
            min: points.iter().copied().fold(Vec3::MAX, Vec3::min),
            max: points.iter().copied().fold(Vec3::MIN, Vec3::max),
        },
        extensions_used: vec![],
        warnings: vec![],
        animations: vec![],
    }
}

/// The six faces (corner, edge u, edge v) of the cube of side `side` with its least corner at `o`.
pub fn cube(o: Vec3, side: f32) -> Vec<(Vec3, Vec3, Vec3)> {
    let (x, y, z) = (side * Vec3::X, side * Vec3::Y, side * Vec3::Z);
    vec![
        (o, x, z),
        (o + y, z, x),
        (o, y, x),
        (o + z, x, y),
        (o, z, y),
        (o + x, y, z),
    ]
}

/// A white light of unit intensity.
pub fn light(kind: LightKind, position: Vec3, direction: Vec3) -> Light {
    Light {
        name: "test".into(),
        kind,
        position,
        direction,
        intensity: Vec3::ONE,
        range: None,
    }
}
