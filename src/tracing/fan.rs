//! The fan of the poster's tracer. For a ray from origin o along unit r, seen from a probe centre c, the
//! directions from c that see the ray sweep the plane of c and the ray:
//! u(a) = cos a q^ + sin a w^, a in [0, Theta), q = o - c, Theta = angle(q^, r^), w^ = normalise(r^ - (q^.r^) q^).
//! The ray point seen along u(a) is at ray parameter s(a) = |q| sin a / sin(Theta - a), at distance
//! lambda(a) = |q| sin Theta / sin(Theta - a) from c (law of sines in the triangle c, o, x). An impostor texel along
//! u(a) stores D(u(a)); the ray meets the surface where lambda(a) = D(u(a)).

use glam::Vec3;

/// Below this sine the fan degenerates (origin at the centre, ray through the centre): callers take the
/// closed-form special cases instead.
pub const MIN_SIN: f32 = 1e-6;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fan {
    /// |o - c|.
    pub q_len: f32,
    pub q_hat: Vec3,
    pub w_hat: Vec3,
    /// Angle between q^ and r^, in [0, pi].
    pub theta: f32,
}

impl Fan {
    /// The fan of the ray (o, r) around c; None when it degenerates: o at c, or the ray on the line through c.
    pub fn new(origin: Vec3, dir: Vec3, centre: Vec3) -> Option<Self> {
        let q = origin - centre;
        let q_len = q.length();
        if q_len <= f32::EPSILON * origin.abs().max_element().max(1.0) {
            return None;
        }
        let (q_hat, r_hat) = (q / q_len, dir.normalize());
        let along = r_hat - q_hat * q_hat.dot(r_hat);
        if along.length() < MIN_SIN {
            return None;
        }
        let theta = q_hat.dot(r_hat).clamp(-1.0, 1.0).acos();
        Some(Self {
            q_len,
            q_hat,
            w_hat: along.normalize(),
            theta,
        })
    }

    /// u(a): the direction from the centre at fan angle a.
    pub fn direction(&self, a: f32) -> Vec3 {
        self.q_hat * a.cos() + self.w_hat * a.sin()
    }

    /// s(a): ray parameter of the ray point seen along u(a), for a in [0, Theta).
    pub fn ray_param(&self, a: f32) -> f32 {
        self.q_len * a.sin() / (self.theta - a).sin()
    }

    /// lambda(a): distance from the centre to the ray point seen along u(a).
    pub fn distance(&self, a: f32) -> f32 {
        self.q_len * self.theta.sin() / (self.theta - a).sin()
    }

    /// The fan angle at which the centre sees the ray point at parameter s >= 0 (inverse of `ray_param`).
    pub fn angle_of(&self, s: f32) -> f32 {
        // tan a = s sin Theta / (|q| + s cos Theta), from the triangle c, o, x.
        (s * self.theta.sin()).atan2(self.q_len + s * self.theta.cos())
    }
}

/// The poster's energy of a test point p for the ray (o, unit r): d(p) = |p - o| - <p - o, r>, zero exactly on the
/// ray (ahead of o) and growing with the distance from it.
pub fn energy(p: Vec3, origin: Vec3, r_hat: Vec3) -> f32 {
    let d = p - origin;
    (d.length() - d.dot(r_hat)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SplitMix64;

    fn cases() -> impl Iterator<Item = (Vec3, Vec3, Vec3, Fan)> {
        let mut rng = SplitMix64(7);
        let (min, max) = (Vec3::splat(-2.0), Vec3::splat(2.0));
        (0..2000).filter_map(move |_| {
            let (o, r, c) = (rng.in_box(min, max), rng.direction(), rng.in_box(min, max));
            Fan::new(o, r, c).map(|f| (o, r, c, f))
        })
    }

    #[test]
    fn the_ray_point_at_s_of_a_is_seen_along_u_of_a_at_distance_lambda() {
        for (o, r, c, fan) in cases() {
            for k in 0..8 {
                let a = fan.theta * k as f32 / 8.0;
                let x = o + r * fan.ray_param(a);
                let seen = x - c;
                let scale = 1.0 + seen.length();
                assert!(
                    (seen.length() - fan.distance(a)).abs() < 2e-4 * scale,
                    "lambda at a = {a}"
                );
                assert!(
                    (seen.normalize() - fan.direction(a)).length() < 2e-4 * scale,
                    "u at a = {a}"
                );
                assert!(
                    (fan.angle_of(fan.ray_param(a)) - a).abs() < 1e-3,
                    "angle_of inverts ray_param"
                );
            }
        }
    }

    #[test]
    fn brute_force_search_along_the_ray_finds_the_same_point_as_the_fan() {
        // For a direction u(a), march along the ray and keep the point whose direction from c is closest to u(a).
        for (o, r, c, fan) in cases().take(200) {
            let a = fan.theta * 0.37;
            let target = fan.direction(a);
            let best = (0..20000)
                .map(|i| i as f32 * 1e-3 * fan.ray_param(a) * 2.0 / 20.0)
                .min_by(|s, t| {
                    let e = |s: f32| ((o + r * s - c).normalize() - target).length();
                    e(*s).total_cmp(&e(*t))
                })
                .unwrap();
            assert!(
                (best - fan.ray_param(a)).abs() < 2e-3 * (1.0 + fan.ray_param(a)),
                "{best} vs {}",
                fan.ray_param(a)
            );
        }
    }

    #[test]
    fn energy_is_zero_on_the_ray_and_grows_quadratically_off_it() {
        let (o, r) = (
            Vec3::new(0.3, -0.2, 1.0),
            Vec3::new(1.0, 2.0, -0.5).normalize(),
        );
        let side = r.cross(Vec3::Y).normalize();
        for s in [0.1f32, 1.0, 5.0] {
            assert!(energy(o + r * s, o, r) < 1e-5);
            // Off the ray by delta at parameter s: d ~ delta^2 / (2 s) for small delta.
            for delta in [1e-2f32, 2e-2] {
                let d = energy(o + r * s + side * delta, o, r);
                let approx = delta * delta / (2.0 * s);
                assert!(
                    (d - approx).abs() < 0.05 * approx + 1e-6,
                    "s {s} delta {delta}: {d} vs {approx}"
                );
            }
        }
        assert!(
            energy(o - r, o, r) > 1.9,
            "behind the origin the energy is 2|p - o|"
        );
    }

    #[test]
    fn degenerate_fans_are_refused() {
        let c = Vec3::new(1.0, 2.0, 3.0);
        assert!(Fan::new(c, Vec3::X, c).is_none(), "origin at the centre");
        assert!(
            Fan::new(c + Vec3::X, -Vec3::X, c).is_none(),
            "ray through the centre"
        );
        assert!(
            Fan::new(c + Vec3::X, Vec3::X, c).is_none(),
            "ray away from the centre along q"
        );
        assert!(Fan::new(c + Vec3::X, Vec3::Y, c).is_some());
    }
}
