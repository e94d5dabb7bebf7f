//! Reproducible random numbers on the CPU (probe placement, test cases): SplitMix64 (Steele, Lea and Flood
//! 2014), tiny and well mixed. GPU passes use their own PCG streams (glsl/common/random.glsl).

use glam::Vec3;

pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Uniform over all 64-bit values.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), 24 bits.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in the box [min, max).
    pub fn in_box(&mut self, min: Vec3, max: Vec3) -> Vec3 {
        min + (max - min) * Vec3::new(self.next_f32(), self.next_f32(), self.next_f32())
    }

    /// Uniform on the unit sphere.
    pub fn direction(&mut self) -> Vec3 {
        let z = 2.0 * self.next_f32() - 1.0;
        let phi = std::f32::consts::TAU * self.next_f32();
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_reproducible_in_range_and_directions_unit() {
        let (mut a, mut b) = (SplitMix64(3), SplitMix64(3));
        for _ in 0..1000 {
            let x = a.next_f32();
            assert!((0.0..1.0).contains(&x) && x == b.next_f32());
            let (d, e) = (a.direction(), b.direction());
            assert!((d.length() - 1.0).abs() < 1e-5 && d == e);
        }
        let mean: f32 = (0..10_000).map(|_| a.next_f32()).sum::<f32>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
    }
}
