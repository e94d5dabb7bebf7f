//! In-memory multi-layer float images and the files made from them: OpenEXR (the renderer's output,
//! linear HDR radiance plus AOV layers) and an 8-bit PNG preview.

mod exr;
mod png;

pub use self::exr::{read_exr, write_exr};
pub use self::png::{preview_rgb8, write_png_preview, write_png_rgb8};

use anyhow::{bail, ensure, Context, Result};

/// One layer of an [`Image`]: a set of channels sharing the image's pixel grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Layer name; `""` is the main radiance layer. In EXR files a layer's channels are named
    /// `name.channel` (the plain `channel` for the main layer).
    pub name: String,
    /// Channel names in storage order, e.g. `["R", "G", "B"]`, `["X", "Y", "Z"]` or `["Z"]`.
    pub channels: Vec<String>,
    /// Samples interleaved by channel, pixels row-major, top row first.
    pub data: Vec<f32>,
}

/// A float image of one or more layers of the same size.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub layers: Vec<Layer>,
}

impl Layer {
    pub fn new(name: &str, channels: &[&str], data: Vec<f32>) -> Self {
        Self {
            name: name.to_owned(),
            channels: channels.iter().map(|&c| c.to_owned()).collect(),
            data,
        }
    }

    /// The samples of pixel (x, y), one per channel, in an image `width` pixels wide.
    pub fn pixel(&self, width: u32, x: u32, y: u32) -> &[f32] {
        let n = self.channels.len();
        let start = (y as usize * width as usize + x as usize) * n;
        &self.data[start..start + n]
    }

    fn channel_index(&self, channel: &str) -> Option<usize> {
        self.channels.iter().position(|c| c == channel)
    }
}

impl Image {
    pub fn layer(&self, name: &str) -> Option<&Layer> {
        self.layers.iter().find(|layer| layer.name == name)
    }

    /// The R, G, B channels of layer `name` (`""` for the main layer), one triple per pixel.
    pub fn rgb(&self, name: &str) -> Result<Vec<[f32; 3]>> {
        let Some(layer) = self.layer(name) else {
            bail!(
                "the image has no {}; it has {}",
                describe_layer(name),
                self.describe_layers()
            );
        };
        let index = |channel| {
            layer.channel_index(channel).with_context(|| {
                format!(
                    "the {} has no channel {channel}; it has {}",
                    describe_layer(name),
                    layer.channels.join(",")
                )
            })
        };
        let (r, g, b) = (index("R")?, index("G")?, index("B")?);
        Ok(layer
            .data
            .chunks_exact(layer.channels.len())
            .map(|p| [p[r], p[g], p[b]])
            .collect())
    }

    /// Checks what a file writer relies on: a non-empty size, layers with unique names whose data
    /// matches the size, unique channel names free of `.` (the EXR layer separator), and only
    /// finite samples.
    pub fn validate(&self) -> Result<()> {
        ensure!(
            self.width > 0 && self.height > 0,
            "the image is empty ({}x{})",
            self.width,
            self.height
        );
        let pixels = self.width as usize * self.height as usize;
        for (i, layer) in self.layers.iter().enumerate() {
            let what = describe_layer(&layer.name);
            ensure!(
                self.layers[..i].iter().all(|l| l.name != layer.name),
                "the {what} appears twice"
            );
            ensure!(!layer.channels.is_empty(), "the {what} has no channels");
            for (c, channel) in layer.channels.iter().enumerate() {
                ensure!(
                    !channel.is_empty() && !channel.contains('.'),
                    "the {what} has channel name `{channel}`: it must be non-empty and contain no `.`"
                );
                ensure!(
                    !layer.channels[..c].contains(channel),
                    "the {what} has channel {channel} twice"
                );
            }
            ensure!(
                layer.data.len() == pixels * layer.channels.len(),
                "the {what} has {} samples; {}x{} pixels of {} channels need {}",
                layer.data.len(),
                self.width,
                self.height,
                layer.channels.len(),
                pixels * layer.channels.len()
            );
            if let Some(s) = layer.data.iter().position(|v| !v.is_finite()) {
                let (pixel, c) = (s / layer.channels.len(), s % layer.channels.len());
                let (x, y) = (pixel % self.width as usize, pixel / self.width as usize);
                let channel = &layer.channels[c];
                bail!(
                    "the {what}, channel {channel}, pixel ({x}, {y}) is {}",
                    layer.data[s]
                );
            }
        }
        Ok(())
    }

    fn describe_layers(&self) -> String {
        if self.layers.is_empty() {
            return "no layers".to_owned();
        }
        let layers = self.layers.iter();
        let described: Vec<_> = layers
            .map(|l| format!("{} ({})", describe_layer(&l.name), l.channels.join(",")))
            .collect();
        described.join(", ")
    }
}

fn describe_layer(name: &str) -> String {
    if name.is_empty() {
        "main layer".to_owned()
    } else {
        format!("layer `{name}`")
    }
}

/// Mean Rec.709 luminance Y = 0.2126 R + 0.7152 G + 0.0722 B over the pixels (NaN when there are
/// none).
pub fn mean_luminance(rgb: &[[f32; 3]]) -> f64 {
    let sum: f64 = rgb
        .iter()
        .map(|&[r, g, b]| 0.2126 * r as f64 + 0.7152 * g as f64 + 0.0722 * b as f64)
        .sum();
    sum / rgb.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_by_one() -> Image {
        Image {
            width: 2,
            height: 1,
            layers: vec![
                Layer::new("", &["R", "G", "B"], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
                Layer::new("depth", &["Z"], vec![7.0, 8.0]),
            ],
        }
    }

    #[test]
    fn pixel_and_rgb_access() {
        let image = two_by_one();
        assert_eq!(image.layer("depth").unwrap().pixel(2, 1, 0), &[8.0]);
        assert_eq!(image.layer("").unwrap().pixel(2, 1, 0), &[4.0, 5.0, 6.0]);
        assert_eq!(
            image.rgb("").unwrap(),
            vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
        );
        assert!(image.layer("direct").is_none());
    }

    #[test]
    fn rgb_errors_name_the_layers() {
        let image = two_by_one();
        let missing = image.rgb("direct").unwrap_err().to_string();
        assert!(
            missing.contains("no layer `direct`; it has main layer (R,G,B), layer `depth` (Z)"),
            "{missing}"
        );
        let no_rgb = image.rgb("depth").unwrap_err().to_string();
        assert!(
            no_rgb.contains("no channel R") && no_rgb.contains("has Z"),
            "{no_rgb}"
        );
    }

    #[test]
    fn validate_rejects_non_finite_naming_layer_channel_pixel() {
        let mut image = two_by_one();
        assert!(image.validate().is_ok());
        image.layers[0].data[5] = f32::NAN;
        let message = image.validate().unwrap_err().to_string();
        assert!(
            message.contains("main layer, channel B, pixel (1, 0) is NaN"),
            "{message}"
        );
        image.layers[0].data[5] = 0.0;
        image.layers[1].data[0] = f32::INFINITY;
        let message = image.validate().unwrap_err().to_string();
        assert!(
            message.contains("layer `depth`, channel Z, pixel (0, 0) is inf"),
            "{message}"
        );
    }

    #[test]
    fn validate_rejects_bad_shapes_and_names() {
        let mut image = two_by_one();
        image.layers[1].data.pop();
        assert!(image
            .validate()
            .unwrap_err()
            .to_string()
            .contains("has 1 samples"));
        let mut image = two_by_one();
        image.layers[1].channels[0] = "a.Z".into();
        assert!(image.validate().is_err());
        let mut image = two_by_one();
        image.layers[1].name = String::new();
        assert!(image.validate().unwrap_err().to_string().contains("twice"));
    }

    #[test]
    fn mean_luminance_uses_rec709_weights() {
        let y = mean_luminance(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!((y - 1.0 / 3.0).abs() < 1e-12);
        assert!((mean_luminance(&[[2.0, 2.0, 2.0]]) - 2.0).abs() < 1e-12);
    }
}
