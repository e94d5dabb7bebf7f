//! Image error metrics of a render against a reference, as `photongi compare`, `bench` and the
//! tests use them. Images are linear RGB, one `[R, G, B]` per pixel, row-major; per-pixel metrics
//! are averaged over all pixels and the three channels, in f64.

use anyhow::{ensure, Result};
use serde::Serialize;

use crate::output::mean_luminance;

/// The `eps` of relMSE that [`compare`] uses: it keeps black reference pixels from dominating.
pub const REL_MSE_EPS: f64 = 0.01;

/// The range of log10(per-pixel relMSE) that [`error_image`] spans, low to high.
pub const ERROR_LOG10_RANGE: (f64, f64) = (-4.0, 0.0);

/// The colour ramp of [`error_image`]: viridis (matplotlib) sampled at 0, 1/4, 1/2, 3/4 and 1, in
/// sRGB. Over [`ERROR_LOG10_RANGE`] each stop is one decade: 1e-4 dark purple, 1e-3 blue, 1e-2
/// teal, 1e-1 green, 1 (or more) yellow.
const VIRIDIS: [[u8; 3]; 5] = [
    [68, 1, 84],
    [59, 82, 139],
    [33, 145, 140],
    [94, 201, 98],
    [253, 231, 37],
];

/// The error summary that `compare` prints and writes as JSON.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// [`rel_mse`] with [`REL_MSE_EPS`].
    pub rel_mse: f64,
    pub smape: f64,
    pub rmse: f64,
    /// Mean Rec.709 luminance of the image and of the reference.
    pub mean_luminance_image: f64,
    pub mean_luminance_reference: f64,
    /// `mean_luminance_image / mean_luminance_reference`: 1 when the image has the right overall
    /// energy (infinite or NaN, serialised as JSON `null`, for a black reference).
    pub luminance_ratio: f64,
}

/// All metrics of `img` against `reference`; errors when their pixel counts differ or they are
/// empty.
pub fn compare(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<Metrics> {
    ensure!(
        img.len() == reference.len(),
        "image and reference differ in size: {} and {} pixels",
        img.len(),
        reference.len()
    );
    ensure!(!img.is_empty(), "cannot compare empty images");
    let (mean_luminance_image, mean_luminance_reference) =
        (mean_luminance(img), mean_luminance(reference));
    Ok(Metrics {
        rel_mse: rel_mse(img, reference, REL_MSE_EPS),
        smape: smape(img, reference),
        rmse: rmse(img, reference),
        mean_luminance_image,
        mean_luminance_reference,
        luminance_ratio: mean_luminance_image / mean_luminance_reference,
    })
}

/// Relative mean squared error: the mean of (x - y)^2 / (y^2 + eps), y the reference.
pub fn rel_mse(img: &[[f32; 3]], reference: &[[f32; 3]], eps: f64) -> f64 {
    mean_over_samples(img, reference, |x, y| rel_se(x, y, eps))
}

/// Symmetric mean absolute percentage error, without the factor 2 (so in [0, 1]): the mean of
/// |x - y| / (|x| + |y|), where 0/0 counts as 0.
pub fn smape(img: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    mean_over_samples(img, reference, |x, y| {
        let sum = x.abs() + y.abs();
        if sum == 0.0 {
            0.0
        } else {
            (x - y).abs() / sum
        }
    })
}

/// Root mean squared error, in radiance units.
pub fn rmse(img: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    mean_over_samples(img, reference, |x, y| (x - y).powi(2)).sqrt()
}

/// A false-colour map of the per-pixel relMSE (mean over R, G, B, with [`REL_MSE_EPS`]): log10 of
/// it over [`ERROR_LOG10_RANGE`], clamped, through a viridis ramp (see `VIRIDIS`); a NaN error
/// shows black.
pub fn error_image(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Vec<[u8; 3]> {
    assert_same_size(img, reference);
    let (lo, hi) = ERROR_LOG10_RANGE;
    let colour = |t: f64| -> [u8; 3] {
        let s = t * (VIRIDIS.len() - 1) as f64;
        let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
        let f = s - i as f64;
        std::array::from_fn(|c| {
            (VIRIDIS[i][c] as f64 * (1.0 - f) + VIRIDIS[i + 1][c] as f64 * f).round() as u8
        })
    };
    let pixel_error = |p: &[f32; 3], q: &[f32; 3]| -> f64 {
        p.iter()
            .zip(q)
            .map(|(&x, &y)| rel_se(x as f64, y as f64, REL_MSE_EPS))
            .sum::<f64>()
            / 3.0
    };
    img.iter()
        .zip(reference)
        .map(|(p, q)| {
            let e = pixel_error(p, q);
            if e.is_nan() {
                [0; 3]
            } else {
                colour(((e.log10() - lo) / (hi - lo)).clamp(0.0, 1.0))
            }
        })
        .collect()
}

/// Mean R, G, B over the pixels x0 <= x < x1, y0 <= y < y1 of an image `width` pixels wide.
///
/// Panics when the region is empty or reaches outside the image.
pub fn region_mean(rgb: &[[f32; 3]], width: u32, x0: u32, y0: u32, x1: u32, y1: u32) -> [f64; 3] {
    let (width, x0, y0, x1, y1) = (
        width as usize,
        x0 as usize,
        y0 as usize,
        x1 as usize,
        y1 as usize,
    );
    assert!(
        x0 < x1 && x1 <= width && y0 < y1 && y1 * width <= rgb.len(),
        "region [{x0}, {x1}) x [{y0}, {y1}) is empty or outside the image ({width} wide, {} pixels)",
        rgb.len()
    );
    let mut sum = [0.0; 3];
    for row in rgb.chunks_exact(width).take(y1).skip(y0) {
        for p in &row[x0..x1] {
            for (s, &v) in sum.iter_mut().zip(p) {
                *s += v as f64;
            }
        }
    }
    sum.map(|s| s / ((x1 - x0) * (y1 - y0)) as f64)
}

/// Squared error relative to the squared reference, the per-sample term of relMSE.
/// A reference pixel is on an edge (a silhouette, a crease, a shadow boundary) where its luminance and a
/// 4-neighbour's differ by more than this share of the brighter one.
pub const EDGE_CONTRAST: f64 = 0.2;

/// relMSE split between the reference's edge pixels ([`EDGE_CONTRAST`], luminance above [`REL_MSE_EPS`]'s
/// square root so that noise in the dark does not count) and the rest.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EdgeSplit {
    /// Share of the pixels on edges.
    pub edge_share: f64,
    /// Mean relMSE (as [`rel_mse`]) over the edge pixels, and over the others.
    pub edge_rel_mse: f64,
    pub interior_rel_mse: f64,
    /// Share of the image's summed relMSE that sits on the edge pixels.
    pub edge_error_share: f64,
}

/// [`EdgeSplit`] of `img` against `reference`, both `width` pixels wide.
pub fn edge_split(img: &[[f32; 3]], reference: &[[f32; 3]], width: u32) -> EdgeSplit {
    assert_same_size(img, reference);
    let (w, n) = (width as usize, reference.len());
    let luminance: Vec<f64> = reference
        .iter()
        .map(|&p| crate::scene::emitters::luminance(p) as f64)
        .collect();
    let floor = REL_MSE_EPS.sqrt();
    let is_edge = |i: usize| {
        let (x, y) = (i % w, i / w);
        let neighbours = [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (i + w < n).then(|| i + w),
        ];
        neighbours.into_iter().flatten().any(|j| {
            let (a, b) = (luminance[i], luminance[j]);
            a.max(b) > floor && (a - b).abs() > EDGE_CONTRAST * a.max(b)
        })
    };
    let (mut sums, mut counts) = ([0.0f64; 2], [0usize; 2]);
    for (i, (p, q)) in img.iter().zip(reference).enumerate() {
        let e: f64 = (0..3)
            .map(|c| rel_se(p[c] as f64, q[c] as f64, REL_MSE_EPS))
            .sum::<f64>()
            / 3.0;
        let k = is_edge(i) as usize;
        sums[k] += e;
        counts[k] += 1;
    }
    let mean = |k: usize| sums[k] / counts[k].max(1) as f64;
    EdgeSplit {
        edge_share: counts[1] as f64 / n.max(1) as f64,
        edge_rel_mse: mean(1),
        interior_rel_mse: mean(0),
        edge_error_share: sums[1] / (sums[0] + sums[1]).max(f64::MIN_POSITIVE),
    }
}

fn rel_se(x: f64, y: f64, eps: f64) -> f64 {
    (x - y).powi(2) / (y * y + eps)
}

fn mean_over_samples(
    img: &[[f32; 3]],
    reference: &[[f32; 3]],
    term: impl Fn(f64, f64) -> f64,
) -> f64 {
    assert_same_size(img, reference);
    let samples = img.as_flattened().iter().zip(reference.as_flattened());
    samples
        .map(|(&x, &y)| term(x as f64, y as f64))
        .sum::<f64>()
        / (3 * img.len()) as f64
}

fn assert_same_size(img: &[[f32; 3]], reference: &[[f32; 3]]) {
    assert_eq!(
        img.len(),
        reference.len(),
        "image and reference differ in pixel count"
    );
}

/// Which FLIP [`flip_ldr`] computes, for reports.
pub const FLIP_VARIANT: &str =
    "LDR-FLIP (NVlabs FLIP via the nv-flip crate) of the PNG-preview tone mapping at exposure 0, 67 pixels per degree";

/// Mean LDR-FLIP error of `img` against `reference` (both `width` x `height`), each first mapped to 8-bit
/// sRGB by the PNG preview transform at exposure 0. HDR-FLIP has no maintained Rust crate; see [`FLIP_VARIANT`].
pub fn flip_ldr(img: &[[f32; 3]], reference: &[[f32; 3]], width: u32, height: u32) -> Result<f64> {
    let pixels = width as usize * height as usize;
    ensure!(
        img.len() == pixels && reference.len() == pixels,
        "FLIP needs two {width}x{height} images, got {} and {} pixels",
        img.len(),
        reference.len()
    );
    let to_flip = |rgb: &[[f32; 3]]| {
        let codes = crate::output::preview_rgb8(rgb, 0.0);
        nv_flip::FlipImageRgb8::with_data(width, height, codes.as_flattened())
    };
    let error = nv_flip::flip(
        to_flip(reference),
        to_flip(img),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    Ok(nv_flip::FlipPool::from_image(&error).mean() as f64)
}

/// `rgb` (rows of `width` pixels) averaged over blocks of `factor` x `factor` pixels; partial blocks at the
/// right and bottom edges are dropped.
pub fn box_downsample(rgb: &[[f32; 3]], width: u32, factor: u32) -> Vec<[f32; 3]> {
    let height = rgb.len() as u32 / width.max(1);
    let (w, h) = (width / factor, height / factor);
    (0..h * w)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let mut sum = [0.0f32; 3];
            for dy in 0..factor {
                for dx in 0..factor {
                    let p = rgb[((y * factor + dy) * width + x * factor + dx) as usize];
                    (0..3).for_each(|c| sum[c] += p[c]);
                }
            }
            sum.map(|s| s / (factor * factor) as f32)
        })
        .collect()
}

/// The layers that say whether the motion reaches a pixel between two frames: what surface it sees (depth,
/// normal, albedo) and the direct light there.
const MOTION_LAYERS: [&str; 4] = ["depth", "normal", "albedo", "direct"];

/// The flicker of frame `b` after frame `a` (two images of `render`'s layers): the relative change of the
/// radiance, sum |L_b - L_a| / sum L_a over the luminance of the pixels the motion does not reach (each of
/// [`MOTION_LAYERS`] the same in both), and the share of pixels that are such. The indirect light there may
/// change a little as things move elsewhere; anything beyond that is shimmer. `None` where no pixel is
/// untouched.
pub fn flicker(a: &crate::output::Image, b: &crate::output::Image) -> Result<Option<Flicker>> {
    ensure!(
        (a.width, a.height) == (b.width, b.height),
        "frames of {}x{} and {}x{}",
        a.width,
        a.height,
        b.width,
        b.height
    );
    let pixels = a.width as usize * a.height as usize;
    let mut still = vec![true; pixels];
    for name in MOTION_LAYERS {
        let (Some(la), Some(lb)) = (a.layer(name), b.layer(name)) else {
            anyhow::bail!("a frame without its '{name}' layer");
        };
        let n = la.channels.len();
        for (p, s) in still.iter_mut().enumerate() {
            *s &= la.data[p * n..(p + 1) * n] == lb.data[p * n..(p + 1) * n];
        }
    }
    let (ra, rb) = (a.rgb("")?, b.rgb("")?);
    let luminance =
        |c: &[f32; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
    let (mut change, mut total, mut count) = (0.0, 0.0, 0usize);
    for ((x, y), _) in ra.iter().zip(&rb).zip(&still).filter(|(_, &s)| s) {
        change += (luminance(y) - luminance(x)).abs();
        total += luminance(x);
        count += 1;
    }
    Ok((count > 0).then(|| Flicker {
        relative_change: match total > 0.0 {
            true => change / total,
            false => 0.0,
        },
        still_share: count as f64 / pixels as f64,
    }))
}

/// What [`flicker`] measures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Flicker {
    /// sum |L_b - L_a| / sum L_a over the untouched pixels.
    pub relative_change: f64,
    /// Their share of the image.
    pub still_share: f64,
}

#[cfg(test)]
mod tests {
    fn frame(radiance: [f32; 2], direct: [f32; 2]) -> crate::output::Image {
        use crate::output::Layer;
        let rgb = |v: [f32; 2]| v.iter().flat_map(|&x| [x; 3]).collect::<Vec<f32>>();
        crate::output::Image {
            width: 2,
            height: 1,
            layers: vec![
                Layer::new("", &["R", "G", "B"], rgb(radiance)),
                Layer::new("direct", &["R", "G", "B"], rgb(direct)),
                Layer::new("albedo", &["R", "G", "B"], vec![0.5; 6]),
                Layer::new("normal", &["X", "Y", "Z"], vec![0.0; 6]),
                Layer::new("depth", &["Z"], vec![1.0; 2]),
            ],
        }
    }

    #[test]
    fn flicker_is_the_change_where_the_motion_does_not_reach() {
        use super::flicker;
        // Pixel 1's direct light changes: it is the motion's, and left out.
        let (a, b) = (frame([1.0, 2.0], [0.5, 1.0]), frame([1.1, 5.0], [0.5, 3.0]));
        let f = flicker(&a, &b).unwrap().unwrap();
        assert!(
            (f.relative_change - 0.1).abs() < 1e-6 && f.still_share == 0.5,
            "{f:?}"
        );
        assert_eq!(flicker(&a, &a).unwrap().unwrap().relative_change, 0.0);
        // Everything moved: nothing to measure.
        let c = frame([1.0, 2.0], [0.7, 0.1]);
        assert_eq!(flicker(&a, &c).unwrap(), None);
    }

    #[test]
    fn edge_split_finds_a_step_and_weighs_its_error() {
        // 8 x 4: left half 1, right half 0.1; the image is right except one edge pixel.
        let reference: Vec<[f32; 3]> = (0..32)
            .map(|i| [if i % 8 < 4 { 1.0 } else { 0.1 }; 3])
            .collect();
        let mut img = reference.clone();
        img[3] = [0.5; 3];
        let split = edge_split(&img, &reference, 8);
        // Columns 3 and 4 of each row are on the step.
        assert!((split.edge_share - 0.25).abs() < 1e-12, "{split:?}");
        assert_eq!(split.interior_rel_mse, 0.0);
        assert!(
            (split.edge_rel_mse - 0.25 / 1.01 / 8.0).abs() < 1e-12,
            "{split:?}"
        );
        assert_eq!(split.edge_error_share, 1.0);
    }

    #[test]
    fn flip_is_zero_for_equal_images_and_grows_with_the_difference() {
        let a: Vec<[f32; 3]> = (0..64).map(|i| [i as f32 / 64.0, 0.5, 0.2]).collect();
        let b: Vec<[f32; 3]> = a.iter().map(|p| [p[0] * 0.9, p[1], p[2] * 1.3]).collect();
        let c: Vec<[f32; 3]> = a.iter().map(|p| [p[2], p[0], 1.0]).collect();
        assert_eq!(flip_ldr(&a, &a, 8, 8).unwrap(), 0.0);
        let (small, large) = (
            flip_ldr(&b, &a, 8, 8).unwrap(),
            flip_ldr(&c, &a, 8, 8).unwrap(),
        );
        assert!(
            0.0 < small && small < large && large <= 1.0,
            "{small} {large}"
        );
        assert!(flip_ldr(&a, &a[..32], 8, 8).is_err());
    }
    use super::*;

    // Sample pairs (x, y): (2, 1), (0, 0), (1, 1) | (0, 0), (0, 0), (0, 2).
    const IMG: [[f32; 3]; 2] = [[2.0, 0.0, 1.0], [0.0, 0.0, 0.0]];
    const REF: [[f32; 3]; 2] = [[1.0, 0.0, 1.0], [0.0, 0.0, 2.0]];

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn metrics_by_hand() {
        let m = compare(&IMG, &REF).unwrap();
        // Non-zero terms: (2-1)^2 / (1 + 0.01) and (0-2)^2 / (4 + 0.01), over 6 samples.
        assert!(
            close(m.rel_mse, (1.0 / 1.01 + 4.0 / 4.01) / 6.0),
            "{}",
            m.rel_mse
        );
        // |2-1| / 3 and |0-2| / 2; the two 0/0 samples count as 0.
        assert!(close(m.smape, (1.0 / 3.0 + 1.0) / 6.0), "{}", m.smape);
        // Squared errors 1 and 4.
        assert!(close(m.rmse, (5.0f64 / 6.0).sqrt()), "{}", m.rmse);
        // Y = 0.2126 R + 0.7152 G + 0.0722 B per pixel, then the mean.
        let (y_img, y_ref) = (
            (0.2126 * 2.0 + 0.0722) / 2.0,
            (0.2126 + 0.0722 + 0.0722 * 2.0) / 2.0,
        );
        assert!(close(m.mean_luminance_image, y_img) && close(m.mean_luminance_reference, y_ref));
        assert!(close(m.luminance_ratio, y_img / y_ref));
    }

    #[test]
    fn identical_images_have_zero_error() {
        let m = compare(&REF, &REF).unwrap();
        assert_eq!(
            (m.rel_mse, m.smape, m.rmse, m.luminance_ratio),
            (0.0, 0.0, 0.0, 1.0)
        );
    }

    #[test]
    fn size_mismatch_and_empty_are_errors() {
        let message = compare(&IMG, &REF[..1]).unwrap_err().to_string();
        assert!(message.contains("2 and 1 pixels"), "{message}");
        assert!(compare(&[], &[]).is_err());
    }

    #[test]
    fn metrics_serialise_to_json() {
        let json = serde_json::to_value(compare(&IMG, &REF).unwrap()).unwrap();
        for key in [
            "rel_mse",
            "smape",
            "rmse",
            "mean_luminance_image",
            "mean_luminance_reference",
            "luminance_ratio",
        ] {
            assert!(json[key].is_f64(), "{key} in {json}");
        }
    }

    #[test]
    fn error_image_spans_the_ramp() {
        let reference = [[1.0; 3]; 5];
        // Against y = 1 the relMSE of x is (x - 1)^2 / 1.01.
        let with_error = |e: f64| [(1.0 + (1.01 * e).sqrt()) as f32; 3];
        let img = [
            [1.0; 3],
            with_error(1e-3),
            with_error(1e-2),
            with_error(1e-1),
            with_error(100.0),
        ];
        assert_eq!(
            error_image(&img, &reference),
            [VIRIDIS[0], VIRIDIS[1], VIRIDIS[2], VIRIDIS[3], VIRIDIS[4]]
        );
        assert_eq!(error_image(&[[f32::NAN; 3]], &[[1.0; 3]]), [[0; 3]]);
    }

    #[test]
    fn region_mean_averages_the_window() {
        // 3x2 image, pixel value = index.
        let rgb: Vec<[f32; 3]> = (0..6).map(|i| [i as f32, 2.0 * i as f32, 1.0]).collect();
        // Pixels (1,0), (2,0), (1,1), (2,1) = indices 1, 2, 4, 5.
        assert_eq!(region_mean(&rgb, 3, 1, 0, 3, 2), [3.0, 6.0, 1.0]);
        assert_eq!(region_mean(&rgb, 3, 0, 1, 1, 2), [3.0, 6.0, 1.0]);
    }

    #[test]
    #[should_panic(expected = "outside")]
    fn region_mean_rejects_regions_outside() {
        region_mean(&[[0.0; 3]; 6], 3, 0, 0, 4, 1);
    }
}
