//! L1 spherical harmonics as the light gathering volume uses them (glsl/common/sh.glsl mirrors this), and the
//! geometry of its propagation step: the 30 faces through which a cell sends light to its 6 neighbours.
//! Unit tests check the constants by numerical integration.

use glam::{IVec3, Vec3, Vec4};

pub const Y0: f32 = 0.282_094_8;
pub const Y1: f32 = 0.488_602_5;
/// Projection of max(0, <n, w>): pi Y00 and 2 pi / 3 Y1m.
pub const C0: f32 = 0.886_226_9;
pub const C1: f32 = 1.023_326_7;
/// Solid angle, seen from a cell's centre, of the far face of its neighbour (a unit square 1.5 cells away):
/// 4 asin(1/10) (Kaplanyan & Dachsbacher 2010).
pub const FRONT_SOLID_ANGLE: f32 = 0.400_669_7;
/// Solid angle of each of the neighbour's four side faces, seen from the same centre. The five faces together
/// subtend 2 pi / 3, the shared face's solid angle: what enters the neighbour leaves through them.
pub const SIDE_SOLID_ANGLE: f32 = 0.423_431_35;

/// The SH basis at unit direction `w`.
pub fn basis(w: Vec3) -> Vec4 {
    Vec4::new(Y0, -Y1 * w.y, Y1 * w.z, -Y1 * w.x)
}

/// The SH projection of the clamped cosine lobe max(0, <n, w>) about unit `n`.
pub fn clamped_cosine(n: Vec3) -> Vec4 {
    Vec4::new(C0, -C1 * n.y, C1 * n.z, -C1 * n.x)
}

/// The integral of an SH function over the sphere: its DC coefficient times 4 pi Y00.
pub fn integral(f: Vec4) -> f32 {
    f.x * 4.0 * std::f32::consts::PI * Y0
}

/// One face a cell sends light through, from the point of view of the sending cell.
#[derive(Clone, Copy, Debug)]
pub struct Face {
    /// Unit direction from the sender's centre to the face's centre: the axis of the lobe the light is re-emitted
    /// in (glsl/lgv_propagate.comp).
    pub direction: Vec3,
    pub solid_angle: f32,
}

/// The 30 faces of the 6 neighbours (5 each) that light from a cell crosses, in the order
/// glsl/lgv_propagate.comp visits them.
pub fn propagation_faces() -> Vec<Face> {
    let mut faces = Vec::with_capacity(30);
    for axis in 0..6 {
        let mut d = IVec3::ZERO;
        d[axis >> 1] = if axis & 1 == 0 { 1 } else { -1 };
        let dir = d.as_vec3();
        faces.push(Face {
            direction: dir,
            solid_angle: FRONT_SOLID_ANGLE,
        });
        for face in 1..5 {
            let mut side = IVec3::ZERO;
            side[((axis >> 1) + 1 + ((face - 1) >> 1)) % 3] = if face & 1 == 0 { 1 } else { -1 };
            faces.push(Face {
                direction: (2.0 * dir + side.as_vec3()) / 5f32.sqrt(),
                solid_angle: SIDE_SOLID_ANGLE,
            });
        }
    }
    faces
}

/// The flux a cell of intensity SH `light` (W/sr) sends through the 30 faces with negative evaluations clamped
/// to 0 (Kaplanyan's Phi_f = dw_f max(0, I(w_f))). For a fresh VPL's clamped-cosine lobe that is 13.8% more
/// than it holds (the lobe's SH goes negative behind it; 11.9% for a lobe between axes); [`send_normaliser`] takes that back.
pub fn clamped_sent_flux(light: Vec4) -> f32 {
    propagation_faces()
        .iter()
        .map(|f| f.solid_angle * light.dot(basis(f.direction)).max(0.0))
        .sum()
}

/// The factor glsl/lgv_propagate.comp scales a cell's clamped face fluxes by, so that a step sends on exactly the
/// flux the cell holds ([`integral`]): no negative light, and no flux gained by clamping. 0 for a cell whose SH
/// holds no positive flux.
pub fn send_normaliser(light: Vec4) -> f32 {
    let sent = clamped_sent_flux(light);
    if integral(light) > 0.0 && sent > 0.0 {
        integral(light) / sent
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Integrates `f` over the unit sphere on an equal-area grid (n x 2n cells in cos(theta) and phi).
    fn sphere_integral(n: usize, f: impl Fn(Vec3) -> f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..n {
            let z = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            for j in 0..2 * n {
                let phi = PI * (j as f64 + 0.5) / n as f64;
                sum += f(Vec3::new(
                    (r * phi.cos()) as f32,
                    (r * phi.sin()) as f32,
                    z as f32,
                ));
            }
        }
        sum * 4.0 * PI / (2 * n * n) as f64
    }

    #[test]
    fn basis_is_orthonormal() {
        for a in 0..4 {
            for b in 0..4 {
                let g = sphere_integral(400, |w| (basis(w)[a] * basis(w)[b]) as f64);
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((g - want).abs() < 1e-4, "<Y{a}, Y{b}> = {g}");
            }
        }
    }

    #[test]
    fn clamped_cosine_is_the_projection_of_max_0_cos() {
        for n in [Vec3::X, Vec3::new(0.3, -0.5, 0.8).normalize(), -Vec3::Y] {
            let projected = clamped_cosine(n);
            for k in 0..4 {
                let want = sphere_integral(600, |w| (n.dot(w).max(0.0) * basis(w)[k]) as f64);
                assert!(
                    (projected[k] as f64 - want).abs() < 2e-4,
                    "{n:?} coefficient {k}: {want}"
                );
            }
            // A lobe of peak 1 carries pi.
            assert!((integral(projected) as f64 - PI).abs() < 1e-5);
        }
    }

    #[test]
    fn face_solid_angles_match_the_faces_seen_from_the_neighbour() {
        // Solid angles of the far face (z = 1.5) and a side face (x = 0.5) of the unit cell centred at (0, 0, 1),
        // seen from the origin (the sender's centre): the directions whose ray crosses that face.
        let front = sphere_integral(2000, |w| {
            let t = 1.5 / w.z;
            (w.z > 0.0 && (t * w.x).abs() < 0.5 && (t * w.y).abs() < 0.5) as u8 as f64
        });
        let side = sphere_integral(2000, |w| {
            let t = 0.5 / w.x;
            let z = t * w.z;
            (w.x > 0.0 && (t * w.y).abs() < 0.5 && (0.5..1.5).contains(&z)) as u8 as f64
        });
        assert!(
            (front - FRONT_SOLID_ANGLE as f64).abs() < 2e-3,
            "front {front}"
        );
        assert!((side - SIDE_SOLID_ANGLE as f64).abs() < 2e-3, "side {side}");
        let total: f32 = propagation_faces().iter().map(|f| f.solid_angle).sum();
        assert!(
            (total as f64 - 4.0 * PI).abs() < 1e-4,
            "the 30 faces tile the sphere: {total}"
        );
    }

    #[test]
    fn propagation_conserves_flux() {
        // An isotropic cell and a weak lobe evaluate non-negative everywhere: clamping changes nothing.
        for light in [
            Vec4::new(1.0, 0.0, 0.0, 0.0),
            Vec4::new(1.0, 0.3, -0.2, 0.1),
        ] {
            assert!((clamped_sent_flux(light) / integral(light) - 1.0).abs() < 1e-5);
            assert!((send_normaliser(light) - 1.0).abs() < 1e-5);
        }
        // A VPL's clamped-cosine lobe goes negative behind it: clamping alone would add 13.8% per step for a lobe
        // along an axis, 11.9% for one between axes.
        let gain = |n: Vec3| clamped_sent_flux(clamped_cosine(n)) / PI as f32 - 1.0;
        assert!((gain(Vec3::Y) - 0.138).abs() < 1e-3, "{}", gain(Vec3::Y));
        assert!((gain(Vec3::new(0.6, -0.8, 0.0)) - 0.119).abs() < 1e-3);
        let vpl = clamped_cosine(Vec3::new(0.6, -0.8, 0.0));
        assert!((send_normaliser(vpl) * clamped_sent_flux(vpl) / integral(vpl) - 1.0).abs() < 1e-6);
        assert_eq!(send_normaliser(-vpl), 0.0, "no positive flux, nothing sent");
        // Every face's lobe re-emits exactly its flux.
        for f in propagation_faces() {
            assert!(
                (integral(clamped_cosine(f.direction)) / std::f32::consts::PI - 1.0).abs() < 1e-6
            );
        }
    }
}
