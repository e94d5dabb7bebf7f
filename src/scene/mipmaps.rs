//! Mip chains of the colour textures (base colour, emission: sRGB), made at load for the raster passes (the
//! G-buffer samples them by the pixel footprint, trilinearly). Each level is the area average of the one before
//! (a box filter that also handles odd sides), in linear light (alpha as stored). A MASK
//! material's base colour keeps its alpha-tested coverage at every level (Castano 2010, "Computing alpha
//! mipmaps"): averaged alpha alone makes cut-out foliage and fences thin out and vanish with distance.

/// The sRGB transfer function's inverse: 8-bit encoded value to linear.
pub(super) fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

pub(super) fn linear_to_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let e = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0).round() as u8
}

/// One texture level as linear RGBA floats.
#[derive(Clone, Debug, PartialEq)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<[f32; 4]>,
}

/// For each texel of a row of `to` texels, the source texels of a row of `from` it covers and their weights (the
/// overlap of its span, `from / to` source texels wide, with theirs).
fn footprints(from: u32, to: u32) -> Vec<Vec<(usize, f32)>> {
    let scale = from as f64 / to as f64;
    (0..to)
        .map(|i| {
            let (a, b) = (i as f64 * scale, (i + 1) as f64 * scale);
            (a.floor() as u32..(b.ceil() as u32).min(from))
                .map(|k| {
                    let overlap = b.min(k as f64 + 1.0) - a.max(k as f64);
                    (k as usize, (overlap / scale) as f32)
                })
                .filter(|&(_, w)| w > 0.0)
                .collect()
        })
        .collect()
}

/// The next level: half the size (at least 1), each texel the area average of what it covers.
fn half(level: &Level) -> Level {
    let (width, height) = ((level.width / 2).max(1), (level.height / 2).max(1));
    let (xs, ys) = (
        footprints(level.width, width),
        footprints(level.height, height),
    );
    let mut texels = Vec::with_capacity((width * height) as usize);
    for y in &ys {
        for x in &xs {
            let mut sum = [0.0f32; 4];
            for &(j, wy) in y {
                for &(i, wx) in x {
                    let t = level.texels[j * level.width as usize + i];
                    for c in 0..4 {
                        sum[c] += wx * wy * t[c];
                    }
                }
            }
            texels.push(sum);
        }
    }
    Level {
        width,
        height,
        texels,
    }
}

/// The share of `level`'s texels whose alpha x `scale` reaches `cutoff`.
fn coverage(level: &Level, cutoff: f32, scale: f32) -> f32 {
    let covered = level
        .texels
        .iter()
        .filter(|t| t[3] * scale >= cutoff)
        .count();
    covered as f32 / level.texels.len() as f32
}

/// `level`'s alpha scaled so that its coverage at `cutoff` is `target` (as near as its texels allow).
fn keep_coverage(level: &mut Level, cutoff: f32, target: f32) {
    let (mut lo, mut hi) = (0.0f32, 4.0f32);
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        if coverage(level, cutoff, mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    for t in &mut level.texels {
        t[3] = (t[3] * hi).min(1.0);
    }
}

/// Every level of the `width` x `height` RGBA8 texture `rgba8` (sRGB colour, linear alpha), level 0 first (a copy
/// of it), each tightly packed; `mask_cutoff`: the alpha cutoff of the MASK material that reads it as base colour.
pub fn mip_chain(rgba8: &[u8], width: u32, height: u32, mask_cutoff: Option<f32>) -> Vec<Vec<u8>> {
    let decode = |c: u8, channel: usize| match channel < 3 {
        true => srgb_to_linear(c),
        false => f32::from(c) / 255.0,
    };
    let encode = |c: f32, channel: usize| match channel < 3 {
        true => linear_to_srgb(c),
        false => (c.clamp(0.0, 1.0) * 255.0).round() as u8,
    };
    let mut level = Level {
        width,
        height,
        texels: rgba8
            .chunks_exact(4)
            .map(|t| [0, 1, 2, 3].map(|c| decode(t[c], c)))
            .collect(),
    };
    let target = mask_cutoff.map(|cutoff| (cutoff, coverage(&level, cutoff, 1.0)));
    let mut levels = vec![rgba8.to_vec()];
    while level.width > 1 || level.height > 1 {
        level = half(&level);
        let mut stored = level.clone();
        if let Some((cutoff, target)) = target {
            keep_coverage(&mut stored, cutoff, target);
        }
        levels.push(
            stored
                .texels
                .iter()
                .flat_map(|t| [0, 1, 2, 3].map(|c| encode(t[c], c)))
                .collect(),
        );
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_halve_down_to_one_texel() {
        assert_eq!(mip_chain(&[0; 4], 1, 1, None).len(), 1);
        assert_eq!(mip_chain(&[0; 4 * 4 * 4], 4, 4, None).len(), 3);
        let chain = mip_chain(&[0; 5 * 3 * 4], 5, 3, None);
        let sizes: Vec<usize> = chain.iter().map(Vec::len).collect();
        assert_eq!(sizes, vec![5 * 3 * 4, 2 * 4, 4]);
    }

    #[test]
    fn odd_sides_average_by_area() {
        // 3 texels of 0, 30, 90 into 1: each weighs a third.
        let f = footprints(3, 1);
        assert_eq!(f[0].len(), 3);
        assert!(f[0].iter().all(|&(_, w)| (w - 1.0 / 3.0).abs() < 1e-6));
        // 5 into 2: 2.5 texels each, the middle one shared.
        let f = footprints(5, 2);
        assert_eq!(f[0], vec![(0, 0.4), (1, 0.4), (2, 0.2)]);
        assert_eq!(f[1], vec![(2, 0.2), (3, 0.4), (4, 0.4)]);
    }

    #[test]
    fn srgb_averages_in_linear_light() {
        // Black and white average to linear 0.5, which sRGB encodes as 188, not 128.
        let chain = mip_chain(&[0, 0, 0, 0, 255, 255, 255, 255], 2, 1, None);
        assert_eq!(chain[1], vec![188, 188, 188, 128]);
    }

    #[test]
    fn masked_alpha_keeps_its_coverage() {
        // A 4 x 4 fence: one column in four is there (alpha 1), the rest cut away. Averaged, level 1 has alpha
        // 0.5 everywhere and level 2 0.25: under a cutoff of 0.6 the fence would vanish.
        let rgba: Vec<u8> = (0..16)
            .flat_map(|i| [255, 255, 255, if i % 4 == 0 { 255 } else { 0 }])
            .collect();
        let plain = mip_chain(&rgba, 4, 4, None);
        assert!(plain[2][3] < 153, "averaged: {}", plain[2][3]);
        let kept = mip_chain(&rgba, 4, 4, Some(0.6));
        let covered = |level: &[u8]| {
            let n = level.len() / 4;
            level.chunks_exact(4).filter(|t| t[3] >= 153).count() as f32 / n as f32
        };
        assert_eq!(covered(&kept[0]), 0.25);
        // Level 1 is 2 x 2 of equal alphas: all or nothing; level 2 is one texel. The coverage target (a
        // quarter) rounds to the nearest the level can hold, and the texture stays visible.
        assert!(covered(&kept[2]) > 0.0, "{:?}", kept[2]);
    }
}
