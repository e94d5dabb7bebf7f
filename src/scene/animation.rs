//! glTF animation: translation, rotation, scale and morph-target weight channels with STEP, LINEAR and
//! CUBICSPLINE samplers (glTF 2.0 section 3.11 and Appendix C), sampled at a time to give each animated node its
//! local transform and its mesh's weights. Meshes, cameras and lights all hang off nodes, so sampling the nodes
//! moves them all.

use anyhow::{bail, Result};
use glam::{Mat4, Quat, Vec3, Vec4};

/// A sampler's interpolation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    /// Hermite spline: each key has an in-tangent, a value and an out-tangent.
    CubicSpline,
}

/// What a channel animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    Translation,
    /// A unit quaternion (x, y, z, w).
    Rotation,
    Scale,
    /// The weights of the node's mesh's morph targets, one per target.
    Weights,
}

/// One animated property of one node: key times (seconds, increasing) and values, `width` numbers each (3 for
/// translation and scale, 4 for a rotation's xyzw, the target count for weights); three per key for
/// CUBICSPLINE: in-tangent, value, out-tangent.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub node: usize,
    pub property: Property,
    pub interpolation: Interpolation,
    pub times: Vec<f32>,
    pub values: Vec<f32>,
    pub width: usize,
}

/// A glTF animation: channels played together.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    pub name: String,
    pub channels: Vec<Channel>,
    /// First and last key times over all its channels (those not read too: morph target weights).
    pub range: (f32, f32),
    /// Why it could not be read (then it has no channels): an error only where it is chosen, so that one
    /// broken animation leaves the file's others usable.
    pub broken: Option<String>,
}

/// What a scene says of each of its file's animations (`info`, and the range `--time` reads).
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationRange {
    pub name: String,
    /// First and last key times, seconds.
    pub start: f32,
    pub end: f32,
    /// It could not be read (a warning says why).
    pub broken: bool,
}

/// Which of a file's animations poses its nodes (a name or an index; the first without one), and when
/// (seconds): `--animation`, `--time`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pose {
    pub animation: Option<String>,
    pub time: f32,
}

/// A node's local transform as glTF decomposes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl Trs {
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

impl Channel {
    /// A channel checked as glTF requires: at least one key, finite times strictly increasing (glTF asks for
    /// increasing; equal times would make a zero-length interval), as many values as the interpolation needs, all
    /// finite.
    pub fn new(
        (node, property): (usize, Property),
        interpolation: Interpolation,
        times: Vec<f32>,
        values: Vec<f32>,
        width: usize,
    ) -> Result<Self> {
        if times.is_empty() {
            bail!("the sampler has no keyframes");
        }
        if let Some(w) = times
            .windows(2)
            .find(|w| !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1]))
        {
            bail!(
                "keyframe times must be finite and increasing: {} then {}",
                w[0],
                w[1]
            );
        }
        if !times[0].is_finite() {
            bail!("keyframe time {} is not finite", times[0]);
        }
        let per_key = match interpolation {
            Interpolation::CubicSpline => 3,
            _ => 1,
        };
        if width == 0 || values.len() != per_key * times.len() * width {
            bail!(
                "{} keyframes need {} values of {width}, the sampler has {} numbers",
                times.len(),
                per_key * times.len(),
                values.len()
            );
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            bail!("keyframe value {v} is not finite");
        }
        Ok(Self {
            node,
            property,
            interpolation,
            times,
            values,
            width,
        })
    }

    /// Element e of the sampler's output (key k's value, or one of its tangents for CUBICSPLINE).
    fn element(&self, e: usize) -> &[f32] {
        &self.values[e * self.width..(e + 1) * self.width]
    }

    /// The key value k (the middle of a CUBICSPLINE triple).
    fn value(&self, k: usize) -> &[f32] {
        match self.interpolation {
            Interpolation::CubicSpline => self.element(3 * k + 1),
            _ => self.element(k),
        }
    }

    /// The value at time `t` (before the first key: the first; after the last: the last).
    pub fn sample(&self, t: f32) -> Vec<f32> {
        let last = self.times.len() - 1;
        if t <= self.times[0] {
            return self.value(0).to_vec();
        }
        if t >= self.times[last] {
            return self.value(last).to_vec();
        }
        // The interval [t_k, t_k+1) holding t.
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        let rotation = self.property == Property::Rotation;
        let quat = |v: &[f32]| Quat::from_slice(v).normalize();
        match self.interpolation {
            Interpolation::Step => self.value(k).to_vec(),
            Interpolation::Linear if rotation => {
                let q = quat(self.value(k)).slerp(quat(self.value(k + 1)), s);
                q.to_array().to_vec()
            }
            Interpolation::Linear => {
                let (a, b) = (self.value(k), self.value(k + 1));
                a.iter().zip(b).map(|(a, b)| a + (b - a) * s).collect()
            }
            Interpolation::CubicSpline => {
                let (p0, m0) = (self.element(3 * k + 1), self.element(3 * k + 2));
                let (p1, m1) = (self.element(3 * k + 4), self.element(3 * k + 3));
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10) = (2.0 * s3 - 3.0 * s2 + 1.0, (s3 - 2.0 * s2 + s) * dt);
                let (h01, h11) = (-2.0 * s3 + 3.0 * s2, (s3 - s2) * dt);
                let p: Vec<f32> = (0..self.width)
                    .map(|c| h00 * p0[c] + h10 * m0[c] + h01 * p1[c] + h11 * m1[c])
                    .collect();
                match rotation {
                    true => Vec4::from_slice(&p)
                        .normalize_or(Vec4::W)
                        .to_array()
                        .to_vec(),
                    false => p,
                }
            }
        }
    }
}

/// The animation `pose` names among `animations`, or why there is none.
pub fn choose<'a>(animations: &'a [Animation], pose: &Pose) -> Result<&'a Animation> {
    let listed = || {
        animations
            .iter()
            .enumerate()
            .map(|(i, a)| format!("{i} '{}'", a.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if animations.is_empty() {
        bail!("--time/--animation: the file has no animations");
    }
    let chosen = match &pose.animation {
        None => &animations[0],
        Some(wanted) => {
            let by_index = wanted.parse::<usize>().ok().and_then(|i| animations.get(i));
            by_index
                .or_else(|| animations.iter().find(|a| &a.name == wanted))
                .ok_or_else(|| {
                    anyhow::anyhow!("no animation '{wanted}' (the file has {})", listed())
                })?
        }
    };
    match &chosen.broken {
        Some(error) => bail!("{error}"),
        None => Ok(chosen),
    }
}

impl Animation {
    /// Whether it animates node `node`'s transform.
    pub fn moves(&self, node: usize) -> bool {
        self.channels
            .iter()
            .any(|c| c.node == node && c.property != Property::Weights)
    }

    /// `rest` (node `node`'s own transform) with this animation's channels for it sampled at `t`.
    pub fn pose(&self, node: usize, rest: Trs, t: f32) -> Trs {
        self.channels
            .iter()
            .filter(|c| c.node == node)
            .fold(rest, |trs, c| {
                let v = c.sample(t);
                match c.property {
                    Property::Translation => Trs {
                        translation: Vec3::from_slice(&v),
                        ..trs
                    },
                    Property::Rotation => Trs {
                        rotation: Quat::from_slice(&v).normalize(),
                        ..trs
                    },
                    Property::Scale => Trs {
                        scale: Vec3::from_slice(&v),
                        ..trs
                    },
                    Property::Weights => trs,
                }
            })
    }

    /// Node `node`'s morph target weights at `t`, where this animation has them.
    pub fn weights(&self, node: usize, t: f32) -> Option<Vec<f32>> {
        self.channels
            .iter()
            .find(|c| c.node == node && c.property == Property::Weights)
            .map(|c| c.sample(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A channel of node 0 with Vec4 values (rotations; the first three numbers otherwise).
    fn channel(
        property: Property,
        interpolation: Interpolation,
        times: &[f32],
        values: &[Vec4],
    ) -> Channel {
        let width = if property == Property::Rotation { 4 } else { 3 };
        let flat = values
            .iter()
            .flat_map(|v| v.to_array()[..width].to_vec())
            .collect();
        Channel::new((0, property), interpolation, times.to_vec(), flat, width).unwrap()
    }

    fn v3(v: Vec<f32>) -> Vec4 {
        Vec3::from_slice(&v).extend(0.0)
    }

    #[test]
    fn step_and_linear_hold_and_blend_between_keys() {
        let keys = [Vec4::ZERO, Vec4::new(2.0, 4.0, 6.0, 0.0)];
        let step = channel(
            Property::Translation,
            Interpolation::Step,
            &[1.0, 3.0],
            &keys,
        );
        let linear = channel(
            Property::Translation,
            Interpolation::Linear,
            &[1.0, 3.0],
            &keys,
        );
        assert_eq!(
            v3(step.sample(0.0)),
            keys[0],
            "before the first key: the first"
        );
        assert_eq!(v3(step.sample(2.9)), keys[0]);
        assert_eq!(v3(step.sample(3.0)), keys[1]);
        assert_eq!(v3(linear.sample(2.0)), Vec4::new(1.0, 2.0, 3.0, 0.0));
        assert_eq!(
            v3(linear.sample(9.0)),
            keys[1],
            "after the last key: the last"
        );
    }

    #[test]
    fn linear_rotations_slerp_along_the_short_arc() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        // -b is the same rotation: the short arc still passes 45 degrees at the middle.
        let c = channel(
            Property::Rotation,
            Interpolation::Linear,
            &[0.0, 1.0],
            &[a.into(), (-b).into()],
        );
        let mid = Quat::from_slice(&c.sample(0.5));
        assert!(mid.angle_between(Quat::from_rotation_y(std::f32::consts::FRAC_PI_4)) < 1e-5);
    }

    #[test]
    fn cubic_splines_follow_their_tangents() {
        // p(t) = t^3 on [0, 2]: values 0 and 8, derivatives 0 and 12 (tangents are per second; scaled by dt).
        let v = |x: f32| Vec4::new(x, 0.0, 0.0, 0.0);
        let c = channel(
            Property::Translation,
            Interpolation::CubicSpline,
            &[0.0, 2.0],
            &[v(0.0), v(0.0), v(0.0), v(12.0), v(8.0), v(0.0)],
        );
        for t in [0.0f32, 0.5, 1.0, 1.5, 2.0] {
            let x = c.sample(t)[0];
            assert!((x - t * t * t).abs() < 1e-5, "t = {t}: {x}");
        }
    }

    #[test]
    fn bad_samplers_are_refused() {
        let v = [0.0; 6];
        let new = |times: &[f32], values: &[f32], i| {
            Channel::new((0, Property::Scale), i, times.to_vec(), values.to_vec(), 3)
        };
        assert!(new(&[], &[], Interpolation::Linear).is_err());
        assert!(new(&[1.0, 1.0], &v, Interpolation::Linear).is_err());
        assert!(new(&[1.0, f32::NAN], &v, Interpolation::Linear).is_err());
        assert!(new(&[0.0, 1.0], &v, Interpolation::CubicSpline).is_err());
        assert!(new(&[0.0, 1.0], &v[..5], Interpolation::Step).is_err());
        let nan = [0.0, 0.0, 0.0, 0.0, f32::NAN, 0.0];
        assert!(new(&[0.0, 1.0], &nan, Interpolation::Step).is_err());
    }

    #[test]
    fn a_pose_overrides_only_the_animated_properties() {
        let rest = Trs {
            translation: Vec3::X,
            rotation: Quat::IDENTITY,
            scale: Vec3::splat(2.0),
        };
        let animation = Animation {
            name: "a".into(),
            broken: None,
            range: (0.0, 4.0),
            channels: vec![channel(
                Property::Translation,
                Interpolation::Linear,
                &[0.0, 4.0],
                &[Vec4::ZERO, Vec4::new(0.0, 4.0, 0.0, 0.0)],
            )],
        };
        let posed = animation.pose(0, rest, 1.0);
        assert_eq!(posed.translation, Vec3::Y);
        assert_eq!((posed.rotation, posed.scale), (rest.rotation, rest.scale));
        assert_eq!(
            animation.pose(1, rest, 1.0),
            rest,
            "another node keeps its own"
        );
        assert!(animation.moves(0) && !animation.moves(1));
        assert_eq!(animation.weights(0, 1.0), None);
    }

    #[test]
    fn weights_interpolate_each_target() {
        // Two targets: weights (0, 1) at 0 s and (1, 0) at 2 s.
        let values = vec![0.0, 1.0, 1.0, 0.0];
        let c = Channel::new(
            (0, Property::Weights),
            Interpolation::Linear,
            vec![0.0, 2.0],
            values,
            2,
        )
        .unwrap();
        assert_eq!(c.sample(0.5), vec![0.25, 0.75]);
    }
}
