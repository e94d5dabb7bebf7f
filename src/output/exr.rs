//! OpenEXR files through the `exr` crate.
//!
//! Written files have one part, f32 samples, lossless ZIP compression (blocks of 16 scan lines,
//! written in increasing order so equal images give equal bytes; no timestamps or other varying
//! attributes), and channels named by the EXR layer convention: the main layer as plain `R`, `G`,
//! `B`, every other layer as `layer.channel` (`direct.R`, `normal.X`, `depth.Z`), which Nuke, OIIO,
//! tev and Blender show as layers.

use std::collections::BTreeMap;
use std::path::Path;

use ::exr::prelude::{
    read_all_flat_layers_from_file, AnyChannel, AnyChannels, Encoding, FlatSamples,
    Image as ExrImage, Layer as ExrLayer, LayerAttributes, SmallVec, Text, WritableImage,
};
use anyhow::{bail, ensure, Context, Result};

use super::{Image, Layer};

/// Writes `image` to `path` (see the module documentation for the format). Nothing is written when
/// [`Image::validate`] fails, e.g. on a NaN or infinite sample.
pub fn write_exr(path: impl AsRef<Path>, image: &Image) -> Result<()> {
    let path = path.as_ref();
    let context = || format!("writing {}", path.display());
    image.validate().with_context(context)?;
    let mut channels = SmallVec::new();
    for layer in &image.layers {
        for (c, channel) in layer.channels.iter().enumerate() {
            let name = if layer.name.is_empty() {
                channel.clone()
            } else {
                format!("{}.{channel}", layer.name)
            };
            let text = Text::new_or_none(&name)
                .with_context(|| format!("channel name `{name}` has characters EXR cannot store"))
                .with_context(context)?;
            let plane = layer
                .data
                .iter()
                .skip(c)
                .step_by(layer.channels.len())
                .copied()
                .collect();
            channels.push(AnyChannel::new(text, FlatSamples::F32(plane)));
        }
    }
    let size = (image.width as usize, image.height as usize);
    let layer = ExrLayer::new(
        size,
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    ExrImage::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(cause_once)
        .with_context(context)
}

/// exr's I/O error shows its cause and gives it again as its source: keep the cause alone, said once.
fn cause_once(e: ::exr::error::Error) -> anyhow::Error {
    match e {
        ::exr::error::Error::Io(io) => io.into(),
        e => e.into(),
    }
}

/// Reads every channel of every part of an EXR file (all parts must have the same size) as f32,
/// grouping channel `a.b` into layer `a` (split at the last `.`) and bare channels into the main
/// layer `""`. Layers come in name order (main first), channels in the order R, G, B, A, X, Y, Z,
/// then by name.
pub fn read_exr(path: impl AsRef<Path>) -> Result<Image> {
    let path = path.as_ref();
    let context = || format!("reading {}", path.display());
    let file = read_all_flat_layers_from_file(path)
        .map_err(cause_once)
        .with_context(context)?;
    let Some(first) = file.layer_data.first() else {
        bail!("{} has no image parts", path.display());
    };
    let size = first.size;
    let mut planes: BTreeMap<String, Vec<(String, Vec<f32>)>> = BTreeMap::new();
    for part in &file.layer_data {
        ensure!(
            part.size == size,
            "{}: parts differ in size ({}x{} and {}x{})",
            path.display(),
            size.width(),
            size.height(),
            part.size.width(),
            part.size.height()
        );
        for channel in &part.channel_data.list {
            let full = channel.name.to_string();
            let (layer, name) = full.rsplit_once('.').unwrap_or(("", &full));
            let plane: Vec<f32> = channel.sample_data.values_as_f32().collect();
            ensure!(
                plane.len() == size.area(),
                "{}: channel {full} is subsampled (unsupported)",
                path.display()
            );
            let layer = planes.entry(layer.to_owned()).or_default();
            ensure!(
                layer.iter().all(|(n, _)| n != name),
                "{}: channel {full} appears twice",
                path.display()
            );
            layer.push((name.to_owned(), plane));
        }
    }
    let layers = planes.into_iter().map(|(name, mut channels)| {
        channels.sort_by(|(a, _), (b, _)| channel_order(a).cmp(&channel_order(b)));
        let data = (0..size.area())
            .flat_map(|i| channels.iter().map(move |(_, plane)| plane[i]))
            .collect();
        Layer {
            name,
            channels: channels.into_iter().map(|(name, _)| name).collect(),
            data,
        }
    });
    Ok(Image {
        width: u32::try_from(size.width()).with_context(context)?,
        height: u32::try_from(size.height()).with_context(context)?,
        layers: layers.collect(),
    })
}

/// Sort key putting colour and vector components in their natural order rather than alphabetical.
fn channel_order(name: &str) -> (usize, &str) {
    const NATURAL: [&str; 7] = ["R", "G", "B", "A", "X", "Y", "Z"];
    (
        NATURAL
            .iter()
            .position(|&n| n == name)
            .unwrap_or(NATURAL.len()),
        name,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::mean_luminance;
    use ::exr::meta::{attribute::SampleType, MetaData};
    use ::exr::prelude::Compression;

    /// A 3x2 image with a main layer and AOVs whose samples are all distinct, including awkward
    /// floats.
    fn layered_image() -> Image {
        let (w, h) = (3, 2);
        let ramp = |channels: usize, offset: f32| -> Vec<f32> {
            (0..w * h * channels)
                .map(|i| offset + i as f32 * 0.1 - 0.25)
                .collect()
        };
        let mut main = ramp(3, 0.0);
        main[0] = f32::MIN_POSITIVE / 4.0; // subnormal
        main[1] = -0.0;
        main[2] = 1.0e30;
        Image {
            width: w as u32,
            height: h as u32,
            layers: vec![
                Layer::new("", &["R", "G", "B"], main),
                Layer::new("depth", &["Z"], ramp(1, 10.0)),
                Layer::new("direct", &["R", "G", "B"], ramp(3, 20.0)),
                Layer::new("normal", &["X", "Y", "Z"], ramp(3, 30.0)),
            ],
        }
    }

    fn bits(image: &Image) -> Vec<(String, Vec<String>, Vec<u32>)> {
        let layers = image.layers.iter();
        layers
            .map(|l| {
                (
                    l.name.clone(),
                    l.channels.clone(),
                    l.data.iter().map(|v| v.to_bits()).collect(),
                )
            })
            .collect()
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("layers.exr");
        let image = layered_image();
        write_exr(&path, &image).unwrap();
        let back = read_exr(&path).unwrap();
        assert_eq!((back.width, back.height), (3, 2));
        assert_eq!(bits(&back), bits(&image));
    }

    #[test]
    fn written_file_is_one_zip_part_with_layer_convention_names() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("names.exr");
        write_exr(&path, &layered_image()).unwrap();
        let meta = MetaData::read_from_file(&path, false).unwrap();
        assert_eq!(meta.headers.len(), 1);
        let header = &meta.headers[0];
        assert_eq!(header.compression, Compression::ZIP16);
        assert!(header
            .channels
            .list
            .iter()
            .all(|c| c.sample_type == SampleType::F32));
        let names: Vec<String> = header
            .channels
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        // The EXR channel list is stored sorted by name.
        let expected = [
            "B", "G", "R", "depth.Z", "direct.B", "direct.G", "direct.R", "normal.X", "normal.Y",
            "normal.Z",
        ];
        assert_eq!(names, expected);
    }

    #[test]
    fn equal_images_give_equal_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.exr"), dir.path().join("b.exr"));
        write_exr(&a, &layered_image()).unwrap();
        write_exr(&b, &layered_image()).unwrap();
        assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    }

    #[test]
    fn non_finite_image_is_not_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nan.exr");
        let mut image = layered_image();
        image.layers[2].data[4] = f32::NAN;
        let message = format!("{:#}", write_exr(&path, &image).unwrap_err());
        assert!(
            message.contains("nan.exr") && message.contains("`direct`, channel G, pixel (1, 0)"),
            "{message}"
        );
        assert!(!path.exists());
    }

    #[test]
    fn reads_mitsuba_reference() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/reference/CornellBox-Point/direct.exr"
        );
        let image = read_exr(path).unwrap();
        assert_eq!((image.width, image.height), (256, 256));
        assert_eq!(image.layers.len(), 1);
        assert_eq!(image.layers[0].channels, ["R", "G", "B"]);
        // mean_luminance from the reference's direct.json
        let y = mean_luminance(&image.rgb("").unwrap());
        assert!((y - 0.6765531301498413).abs() < 1e-4, "mean luminance {y}");
    }

    #[test]
    fn read_and_write_errors_name_the_file_and_the_cause_once() {
        let message = format!("{:#}", read_exr("/nonexistent/missing.exr").unwrap_err());
        assert!(message.contains("/nonexistent/missing.exr"), "{message}");
        // The cause once, not again as its own source.
        assert_eq!(message.matches("os error").count(), 1, "{message}");
        let message = format!(
            "{:#}",
            write_exr("/nonexistent/out.exr", &layered_image()).unwrap_err()
        );
        assert!(
            message.starts_with("writing /nonexistent/out.exr: "),
            "{message}"
        );
        assert_eq!(message.matches("os error").count(), 1, "{message}");
    }
}
