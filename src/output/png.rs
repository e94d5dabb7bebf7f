//! 8-bit PNG files through the `image` crate: the tonemapped preview of a render and plain RGB
//! images such as error maps.

use std::path::Path;

use anyhow::{ensure, Context, Result};
use image::{ExtendedColorType, ImageFormat};

use super::{Image, Layer};

/// Writes an 8-bit sRGB preview of linear Rec.709 radiance `rgb` (row-major, top row first).
///
/// The preview transform, per channel, from a linear value `v` to an 8-bit code:
/// 1. exposure: `x = max(0, v * 2^exposure_ev)` (negative radiance shows black);
/// 2. tone map with the ACES filmic fit of K. Narkowicz ("ACES Filmic Tone Mapping Curve", 2016):
///    `t = clamp(x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14), 0, 1)`; it is pre-exposed so that
///    `x = 1` maps to about 0.8 (`exposure_ev = log2(0.6)` gives the original ACES RRT+ODT curve),
///    and it saturates to white from `x` of about 7.24;
/// 3. encode with the exact piecewise sRGB OETF: `s = 12.92 t` for `t <= 0.0031308`, else
///    `s = 1.055 t^(1/2.4) - 0.055`;
/// 4. quantise: `round(255 s)`.
///
/// Channels are mapped independently (no luminance-preserving step), in f64 so huge values cannot
/// overflow. Errors on a NaN or infinite sample (naming the pixel) or a size mismatch.
pub fn write_png_preview(
    path: impl AsRef<Path>,
    rgb: &[[f32; 3]],
    width: u32,
    height: u32,
    exposure_ev: f32,
) -> Result<()> {
    let path = path.as_ref();
    let layer = Layer::new("", &["R", "G", "B"], rgb.as_flattened().to_vec());
    let image = Image {
        width,
        height,
        layers: vec![layer],
    };
    image
        .validate()
        .with_context(|| format!("writing {}", path.display()))?;
    write_png_rgb8(path, &preview_rgb8(rgb, exposure_ev), width, height)
}

/// The 8-bit sRGB codes of the preview transform of [`write_png_preview`], without writing a file.
pub fn preview_rgb8(rgb: &[[f32; 3]], exposure_ev: f32) -> Vec<[u8; 3]> {
    let scale = 2f64.powf(exposure_ev as f64);
    rgb.iter()
        .map(|p| p.map(|v| preview_code(v as f64 * scale)))
        .collect()
}

/// Writes 8-bit RGB pixels (row-major, top row first) as a PNG, unchanged.
pub fn write_png_rgb8(
    path: impl AsRef<Path>,
    pixels: &[[u8; 3]],
    width: u32,
    height: u32,
) -> Result<()> {
    let path = path.as_ref();
    ensure!(
        pixels.len() == width as usize * height as usize,
        "writing {}: {} pixels given for {width}x{height}",
        path.display(),
        pixels.len()
    );
    image::save_buffer_with_format(
        path,
        pixels.as_flattened(),
        width,
        height,
        ExtendedColorType::Rgb8,
        ImageFormat::Png,
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Steps 2 to 4 of the preview transform on an exposed value `x`.
fn preview_code(x: f64) -> u8 {
    let x = x.max(0.0);
    let t = (x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0);
    let s = if t <= 0.0031308 {
        12.92 * t
    } else {
        1.055 * t.powf(1.0 / 2.4) - 0.055
    };
    (255.0 * s).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preview_transform_known_values() {
        assert_eq!(preview_code(0.0), 0);
        assert_eq!(preview_code(-5.0), 0);
        // t(1) = 2.54 / 3.16 = 0.80380; sRGB 0.90823; 255 s = 231.6
        assert_eq!(preview_code(1.0), 232);
        // t(0.001) = 3.2510e-5 / 0.1405924 = 2.3124e-4, in the linear sRGB segment: 255 * 12.92 t =
        // 0.76
        assert_eq!(preview_code(0.001), 1);
        assert_eq!(preview_code(7.3), 255);
        assert_eq!(preview_code(f32::MAX as f64), 255);
    }

    #[test]
    fn preview_transform_is_monotone() {
        let codes: Vec<u8> = (0..4000).map(|i| preview_code(i as f64 * 0.0025)).collect();
        assert!(codes.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!((codes[0], codes[3999]), (0, 255));
    }

    #[test]
    fn writes_preview_with_exposure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("preview.png");
        // One stop up: 0.5 shows as 1.0 would at exposure 0.
        write_png_preview(&path, &[[0.0, 0.5, 1e6], [0.5, 0.5, 0.5]], 2, 1, 1.0).unwrap();
        let png = image::open(&path).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (2, 1));
        assert_eq!(png.as_raw(), &[0, 232, 255, 232, 232, 232]);
    }

    #[test]
    fn rejects_non_finite_and_wrong_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.png");
        let nan = write_png_preview(&path, &[[0.0; 3], [0.0, f32::NAN, 0.0]], 2, 1, 0.0);
        let message = format!("{:#}", nan.unwrap_err());
        assert!(
            message.contains("bad.png") && message.contains("channel G, pixel (1, 0) is NaN"),
            "{message}"
        );
        assert!(write_png_preview(&path, &[[0.0; 3]], 2, 1, 0.0).is_err());
        assert!(!path.exists());
    }
}
