//! Environment light: radiance arriving from infinitely far away, read from an equirectangular map, with its
//! importance sampling and the tables the renderer uploads.
//!
//! Convention (Mitsuba 3's `envmap` emitter with identity transform): a local direction d maps to
//! u = atan2(d.x, -d.z) / 2pi (mod 1), v = acos(d.y) / pi. Row 0 (the top) is +Y, the image centre (u = 0.5) is
//! seen looking along +Z and u = 0.25 along +X. A world direction becomes a local one by undoing
//! [`Environment::rotation`]. Texel (i, j) of a W x H map covers the solid angle (2pi / W)(pi / H) sin(theta_j),
//! theta_j = pi (j + 0.5) / H.
//!
//! Sampling chooses texel t with probability w_t / W, w_t = luminance(L_t) sin(theta_j) and W the sum over
//! all texels, then a direction uniform in (u, v) within the texel, so the solid-angle pdf at d is
//! (w_t / W) W_px H_px / (2 pi^2 sin(theta(d))). The renderer splits the texels into a short list of bright
//! ones (a sun, softboxes: more than [`BRIGHT_FACTOR`] x the mean luminance) and the rest, sampled by a
//! marginal CDF over the rows and a conditional one within each; the mixture of the two is the same
//! distribution ([`Environment::sample`]).
//! [`Environment::gpu_data`] describes the buffer the shaders read.

use std::f32::consts::{PI, TAU};
use std::io::Cursor;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, ensure, Result};
use exr::prelude::{ReadChannels, ReadLayers};
use glam::Vec3;

use crate::scene::emitters::luminance;

/// Size of the irradiance map and of each prefiltered level.
pub const IRRADIANCE_WIDTH: u32 = 64;
pub const IRRADIANCE_HEIGHT: u32 = 32;
/// Prefiltered levels: level k for roughness (k + 1) / PREFILTER_LEVELS.
pub const PREFILTER_LEVELS: u32 = 4;
/// A texel is bright where its luminance exceeds this many times the map's (solid-angle-weighted) mean.
pub const BRIGHT_FACTOR: f32 = 10.0;
/// At most this share of the texels (by count, the brightest) goes to the bright list.
pub const BRIGHT_MAX_SHARE: f32 = 0.01;
/// Wider maps are halved on loading until they fit, so that the GPU buffer stays small.
pub const MAX_WIDTH: u32 = 2048;

/// Size of the rest radiance that the irradiance map and prefiltered level 0 are computed from (levels 1 and
/// up use IRRADIANCE_WIDTH x IRRADIANCE_HEIGHT).
const CONVOLUTION_WIDTH: usize = 128;
const CONVOLUTION_HEIGHT: usize = 64;
/// Size of the map of [`Environment::uniform`].
const SKY_WIDTH: u32 = 64;
const SKY_HEIGHT: u32 = 32;
/// pdfs divide by sin(theta) clamped to this, so that the poles get a finite density.
const MIN_SIN_THETA: f32 = 1e-6;
/// The largest f32 below 1: rescaled random numbers stay in [0, 1).
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;
/// vec4s before the data region of [`Environment::gpu_data`].
const HEADER_LEN: usize = 4;

/// An equirectangular environment map (see the module documentation for its convention).
#[derive(Clone, Debug)]
pub struct Environment {
    /// Where it came from, for messages: the file's path, or "sky R,G,B".
    pub source: String,
    pub width: u32,
    pub height: u32,
    /// Linear radiance, row-major, row 0 = +Y, already multiplied by the intensity.
    pub radiance: Vec<Vec3>,
    /// Rotation about +Y in radians: world direction d is looked up at local direction R_y(-rotation) d, i.e. the
    /// map turned by +rotation (right-handed, as Mitsuba's `to_world = rotate([0,1,0], deg)`).
    pub rotation: f32,
    /// Whether the camera sees it where rays miss the scene (else black).
    pub background: bool,
    /// What loading changed (negative texels moved into their neighbours), for the CLI to print.
    pub warnings: Vec<String>,
    /// The sampling tables, built on first use from `width`, `height` and `radiance`: change those by making
    /// a new `Environment`. (`rotation` and `background` may change at any time.)
    tables: OnceLock<Tables>,
}

/// What sampling needs, in the local frame: the same numbers [`Environment::gpu_data`] packs.
#[derive(Clone, Debug)]
struct Tables {
    /// W, and its parts W_rest and W_bright.
    total: f32,
    rest: f32,
    bright_total: f32,
    /// P_b = W_bright / W.
    p_bright: f32,
    /// Inclusive CDF of the rest weights within each row, row-major like the texels.
    row_cdf: Vec<f32>,
    /// Inclusive CDF over the rows of their rest weight, and each row's rest weight.
    marginal_cdf: Vec<f32>,
    row_weight: Vec<f32>,
    /// The bright texels (ascending index), their inclusive CDF by w_t, and w_t.
    bright: Vec<u32>,
    bright_cdf: Vec<f32>,
    bright_weight: Vec<f32>,
}

impl Environment {
    /// Reads an OpenEXR (`.exr`: the first layer's R, G, B) or Radiance (`.hdr`) map, scales it by
    /// `intensity` and turns it by `rotate_deg` about +Y. Errors start with the path and name the problem
    /// (NaN and infinite texels are errors; negative components are moved into the neighbours, with a
    /// warning: see `fold_negatives`).
    pub fn load(path: &Path, intensity: f32, rotate_deg: f32) -> Result<Self> {
        let source = path.display().to_string();
        let (width, height, radiance, warnings) =
            read_map(path, intensity, rotate_deg).map_err(|e| anyhow!("{source}: {e:#}"))?;
        let mut environment = Self::from_texels(source, width, height, radiance);
        environment.rotation = rotate_deg.to_radians();
        environment.warnings = warnings;
        Ok(environment)
    }

    /// A uniform sky of `radiance` (finite and non-negative: the caller checks) as a constant map.
    pub fn uniform(radiance: Vec3) -> Self {
        Self::from_texels(
            format!("sky {},{},{}", radiance.x, radiance.y, radiance.z),
            SKY_WIDTH,
            SKY_HEIGHT,
            vec![radiance; (SKY_WIDTH * SKY_HEIGHT) as usize],
        )
    }

    fn from_texels(source: String, width: u32, height: u32, radiance: Vec<Vec3>) -> Self {
        Self {
            source,
            width,
            height,
            radiance,
            rotation: 0.0,
            background: true,
            warnings: Vec::new(),
            tables: OnceLock::new(),
        }
    }

    /// The local direction (the map's frame) of world direction `d`: R_y(-rotation) d.
    pub fn local_direction(&self, d: Vec3) -> Vec3 {
        let (s, c) = self.rotation.sin_cos();
        Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
    }

    fn world_direction(&self, local: Vec3) -> Vec3 {
        let (s, c) = self.rotation.sin_cos();
        Vec3::new(
            c * local.x + s * local.z,
            local.y,
            c * local.z - s * local.x,
        )
    }

    /// Map coordinates (u, v) in [0, 1] of world direction `d` (any length; zero reads as +Y).
    pub fn uv(&self, d: Vec3) -> (f32, f32) {
        uv_of_local(self.local_direction(d))
    }

    /// The unit world direction of map coordinates (u, v): the inverse of [`Environment::uv`].
    pub fn direction(&self, u: f32, v: f32) -> Vec3 {
        self.world_direction(local_of_uv(u, v))
    }

    /// Solid angle (sr) of each texel in `row`.
    pub fn texel_solid_angle(&self, row: u32) -> f32 {
        TAU / self.width as f32 * PI / self.height as f32
            * row_sin(row as usize, self.height as usize)
    }

    /// Radiance of the texel seen along world direction `d` (nearest texel: the map is piecewise constant).
    pub fn radiance_toward(&self, d: Vec3) -> Vec3 {
        self.radiance[self.texel_of_local(self.local_direction(d))]
    }

    /// The integral of the radiance over the sphere (W/m2): sum over texels of L x solid angle.
    pub fn integral(&self) -> Vec3 {
        let mut sum = [0f64; 3];
        for (row, texels) in self.radiance.chunks_exact(self.width as usize).enumerate() {
            let omega = f64::from(self.texel_solid_angle(row as u32));
            for l in texels {
                for (s, c) in sum.iter_mut().zip(l.to_array()) {
                    *s += f64::from(c) * omega;
                }
            }
        }
        Vec3::from(sum.map(|s| s as f32))
    }

    /// Flux (W) through a disc of radius `footprint_radius` facing any direction, the disc photons start on:
    /// pi r^2 x [`Environment::integral`].
    pub fn power(&self, footprint_radius: f32) -> Vec3 {
        PI * footprint_radius * footprint_radius * self.integral()
    }

    /// Share of the luminance power (luminance x solid angle) held by the brightest `fraction` of the texels by
    /// count (at least one). Texels of equal luminance share their power equally, so that the answer does not
    /// depend on their order (a uniform sky gives `fraction`).
    pub fn brightest_share(&self, fraction: f32) -> f32 {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut texels: Vec<(f32, f64)> = (self.radiance.iter().enumerate())
            .map(|(t, l)| {
                let lum = luminance(l.to_array());
                let omega = self.texel_solid_angle((t / w) as u32);
                (lum, f64::from(lum) * f64::from(omega))
            })
            .collect();
        let total: f64 = texels.iter().map(|t| t.1).sum();
        if total <= 0.0 {
            return 0.0;
        }
        texels.sort_by(|a, b| b.0.total_cmp(&a.0));
        let wanted = ((w * h) as f32 * fraction).clamp(1.0, (w * h) as f32) as usize;
        let (mut taken, mut power) = (0, 0.0);
        for group in texels.chunk_by(|a, b| a.0 == b.0) {
            let group_power: f64 = group.iter().map(|t| t.1).sum();
            let share = (wanted - taken).min(group.len());
            power += group_power * share as f64 / group.len() as f64;
            taken += share;
            if taken == wanted {
                break;
            }
        }
        (power / total) as f32
    }

    /// A world direction and its solid-angle pdf for `u` uniform in [0, 1)^3, drawn as the renderer does: if
    /// u0 < P_b a bright texel by its CDF with u0 / P_b and (u1, u2) within it, else a row by the marginal CDF
    /// with (u0 - P_b) / (1 - P_b), a column by the row's CDF with u1, and within the texel the remainder of
    /// the column search horizontally and u2 vertically. A black map gives (+Y, 0).
    pub fn sample(&self, u: [f32; 3]) -> (Vec3, f32) {
        let t = self.tables();
        if t.total <= 0.0 {
            return (Vec3::Y, 0.0);
        }
        let w = self.width as usize;
        let (texel, across) = if u[0] < t.p_bright {
            let x = (u[0] / t.p_bright).min(ONE_MINUS_EPSILON);
            let k = search(t.bright.len(), |k| t.bright_cdf[k], x);
            (t.bright[k] as usize, u[1])
        } else {
            let x = ((u[0] - t.p_bright) / (1.0 - t.p_bright)).min(ONE_MINUS_EPSILON);
            let row = search(self.height as usize, |j| t.marginal_cdf[j], x);
            let cdf = &t.row_cdf[row * w..(row + 1) * w];
            let column = search(w, |i| cdf[i], u[1]);
            let below = if column > 0 { cdf[column - 1] } else { 0.0 };
            let remainder = (u[1] - below) / (cdf[column] - below);
            (row * w + column, remainder.min(ONE_MINUS_EPSILON))
        };
        let u_map = ((texel % w) as f32 + across) / self.width as f32;
        let v_map = ((texel / w) as f32 + u[2]) / self.height as f32;
        let local = local_of_uv(u_map, v_map);
        (self.world_direction(local), self.texel_pdf(t, texel, local))
    }

    /// The solid-angle pdf of [`Environment::sample`] at world direction `d`.
    pub fn pdf(&self, d: Vec3) -> f32 {
        let t = self.tables();
        if t.total <= 0.0 {
            return 0.0;
        }
        let local = self.local_direction(d).normalize_or(Vec3::Y);
        self.texel_pdf(t, self.texel_of_local(local), local)
    }

    /// (w_t / W) W_px H_px / (2 pi^2 sin(theta)) at unit local direction `local` in `texel`, with w_t computed
    /// from the radiance as the shader does.
    fn texel_pdf(&self, t: &Tables, texel: usize, local: Vec3) -> f32 {
        let (w, h) = (self.width as usize, self.height as usize);
        let weight = luminance(self.radiance[texel].to_array()) * row_sin(texel / w, h);
        let sin_theta = local.x.hypot(local.z).max(MIN_SIN_THETA);
        weight / t.total * (w * h) as f32 / (2.0 * PI * PI * sin_theta)
    }

    fn texel_of_local(&self, local: Vec3) -> usize {
        let (u, v) = uv_of_local(local);
        let column = ((u * self.width as f32) as usize).min(self.width as usize - 1);
        let row = ((v * self.height as f32) as usize).min(self.height as usize - 1);
        row * self.width as usize + column
    }

    fn tables(&self) -> &Tables {
        self.tables.get_or_init(|| Tables::new(self))
    }

    /// The buffer the shaders read, as vec4s; integers are stored as their bits (`f32::from_bits`, read with
    /// floatBitsToUint), marked (bits).
    ///
    /// - `[0]` (bits): width, height, bright_count, present (1).
    /// - `[1]`: cos(rotation), sin(rotation), P_b (= W_bright / W), W (the total weight).
    /// - `[2]`: W_rest, W_bright, background (1.0 or 0.0), the dimmest bright texel's luminance (inf: none).
    /// - `[3]` (bits): offsets of the marginal table, the bright list, the irradiance map and the prefiltered
    ///   levels, in vec4s from the start of the data region (element `[4]`).
    ///
    /// The data region:
    /// - texels `[0, width x height)`: rgb = radiance (row-major, row 0 = +Y), a = the inclusive CDF of the
    ///   rest weights within the row (1.0 at the row's last texel; (i + 1) / width in a row of no rest weight).
    ///   Bright texels have no rest weight: their CDF step is flat.
    /// - marginal table (height entries): x = inclusive CDF over the rows of their rest weight (uniform when
    ///   all are 0), y = the row's rest weight, z = w = 0.
    /// - bright list (bright_count entries): x (bits) = texel index, y = inclusive CDF by w_t, z = w_t, w = 0.
    /// - irradiance map (64 x 32, same local frame and convention, texel centres as normals n):
    ///   rgb = E_rest(n) = sum over the rest texels of L max(n . omega, 0) dOmega, a = 0.
    /// - prefiltered levels (4 x 64 x 32; level k for roughness (k + 1) / 4, alpha = roughness^2): rgb = the
    ///   average of the rest radiance weighted by D_GGX(R . h) max(R . omega, 0) dOmega, R the texel's
    ///   direction and h = normalize(R + omega) (the split sum's n = v = R), a = 0.
    /// - the bright texels' irradiance map (64 x 32, right after the levels): rgb = E_bright(n), summed over
    ///   each bright texel at full resolution, a = 0.
    ///
    /// The irradiance map and level 0 are computed from the rest radiance averaged down to 128 x 64, levels 1
    /// to 3 from it at 64 x 32 (bright texels count as black in the rest: the renderer samples them).
    pub fn gpu_data(&self) -> Vec<[f32; 4]> {
        let t = self.tables();
        let (w, h) = (self.width as usize, self.height as usize);
        let bits = |x: usize| f32::from_bits(x as u32);
        let marginal_at = w * h;
        let bright_at = marginal_at + h;
        let irradiance_at = bright_at + t.bright.len();
        let output_texels = (IRRADIANCE_WIDTH * IRRADIANCE_HEIGHT) as usize;
        let prefiltered_at = irradiance_at + output_texels;
        let (sin_r, cos_r) = self.rotation.sin_cos();

        let mut data = Vec::with_capacity(
            HEADER_LEN + prefiltered_at + (PREFILTER_LEVELS as usize + 1) * output_texels,
        );
        data.push([bits(w), bits(h), bits(t.bright.len()), bits(1)]);
        data.push([cos_r, sin_r, t.p_bright, t.total]);
        // The shader tells a bright texel by its luminance: every texel as bright as the dimmest bright one is one.
        let bright_luminance = (t.bright.iter())
            .map(|&k| luminance(self.radiance[k as usize].to_array()))
            .fold(f32::INFINITY, f32::min);
        data.push([
            t.rest,
            t.bright_total,
            f32::from(u8::from(self.background)),
            bright_luminance,
        ]);
        data.push([marginal_at, bright_at, irradiance_at, prefiltered_at].map(bits));
        data.extend((self.radiance.iter().zip(&t.row_cdf)).map(|(l, &c)| [l.x, l.y, l.z, c]));
        data.extend((t.marginal_cdf.iter().zip(&t.row_weight)).map(|(&c, &s)| [c, s, 0.0, 0.0]));
        data.extend(
            (t.bright.iter().zip(&t.bright_cdf).zip(&t.bright_weight))
                .map(|((&k, &c), &wt)| [f32::from_bits(k), c, wt, 0.0]),
        );

        let mut rest = self.radiance.clone();
        for &k in &t.bright {
            rest[k as usize] = Vec3::ZERO;
        }
        let rest_fine = Texels::new(CONVOLUTION_WIDTH, CONVOLUTION_HEIGHT, &rest, w, h);
        let (out_w, out_h) = (IRRADIANCE_WIDTH as usize, IRRADIANCE_HEIGHT as usize);
        let rest_coarse = Texels::new(out_w, out_h, &rest, w, h);
        // The output texels are the coarse map's: their centres are the normals and reflected directions.
        let normals = &rest_coarse.direction;
        let rgb0 = |c: Vec3| [c.x, c.y, c.z, 0.0];
        data.extend(normals.iter().map(|&n| rgb0(rest_fine.irradiance(n))));
        for level in 0..PREFILTER_LEVELS {
            let roughness = (level + 1) as f32 / PREFILTER_LEVELS as f32;
            let source = if level == 0 { &rest_fine } else { &rest_coarse };
            data.extend(
                normals
                    .iter()
                    .map(|&r| rgb0(source.prefiltered(r, roughness * roughness))),
            );
        }
        // The bright texels' irradiance, summed over each of them (they are few).
        let texel = |k: u32| (k as usize % w, k as usize / w);
        let bright = Texels {
            direction: (t.bright.iter().map(|&k| texel(k)))
                .map(|(i, j)| local_of_uv((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32))
                .collect(),
            solid_angle: (t.bright.iter())
                .map(|&k| self.texel_solid_angle(texel(k).1 as u32))
                .collect(),
            radiance: t
                .bright
                .iter()
                .map(|&k| self.radiance[k as usize])
                .collect(),
        };
        data.extend(normals.iter().map(|&n| rgb0(bright.irradiance(n))));
        data
    }

    /// The buffer when there is no environment: a header of zeros (present = 0) and one zero vec4 of data, so
    /// that the buffer is never empty.
    pub fn absent_gpu_data() -> Vec<[f32; 4]> {
        vec![[0.0; 4]; HEADER_LEN + 1]
    }
}

impl Tables {
    fn new(env: &Environment) -> Self {
        let (w, h) = (env.width as usize, env.height as usize);
        let lum: Vec<f32> = env
            .radiance
            .iter()
            .map(|l| luminance(l.to_array()))
            .collect();
        let weight: Vec<f64> = (lum.iter().enumerate())
            .map(|(t, &l)| f64::from(l) * f64::from(row_sin(t / w, h)))
            .collect();
        let bright = bright_texels(env, &lum);
        let mut rest_weight = weight.clone();
        for &k in &bright {
            rest_weight[k as usize] = 0.0;
        }
        let mut row_cdf = Vec::with_capacity(w * h);
        let row_sums: Vec<f64> = (rest_weight.chunks_exact(w))
            .map(|row| extend_cdf(&mut row_cdf, row))
            .collect();
        let mut marginal_cdf = Vec::with_capacity(h);
        let rest = extend_cdf(&mut marginal_cdf, &row_sums);
        let bright_weight: Vec<f64> = bright.iter().map(|&k| weight[k as usize]).collect();
        let mut bright_cdf = Vec::with_capacity(bright.len());
        let bright_total = extend_cdf(&mut bright_cdf, &bright_weight);
        let total = rest + bright_total;
        Self {
            total: total as f32,
            rest: rest as f32,
            bright_total: bright_total as f32,
            p_bright: if total > 0.0 {
                (bright_total / total) as f32
            } else {
                0.0
            },
            row_cdf,
            marginal_cdf,
            row_weight: row_sums.iter().map(|&s| s as f32).collect(),
            bright,
            bright_cdf,
            bright_weight: bright_weight.iter().map(|&s| s as f32).collect(),
        }
    }
}

/// The texels brighter than BRIGHT_FACTOR x the solid-angle-weighted mean luminance, at most the brightest
/// BRIGHT_MAX_SHARE of all by count (but one if any qualifies, and all tied with the dimmest chosen), in ascending
/// order.
fn bright_texels(env: &Environment, lum: &[f32]) -> Vec<u32> {
    let w = env.width as usize;
    let (mut power, mut solid_angle) = (0f64, 0f64);
    for (t, &l) in lum.iter().enumerate() {
        let omega = f64::from(env.texel_solid_angle((t / w) as u32));
        power += f64::from(l) * omega;
        solid_angle += omega;
    }
    let threshold = f64::from(BRIGHT_FACTOR) * power / solid_angle;
    let mut bright: Vec<u32> = (0..lum.len() as u32)
        .filter(|&t| f64::from(lum[t as usize]) > threshold)
        .collect();
    let most = ((lum.len() as f32 * BRIGHT_MAX_SHARE) as usize).max(1);
    if bright.len() > most {
        bright.sort_by(|&a, &b| lum[b as usize].total_cmp(&lum[a as usize]).then(a.cmp(&b)));
        bright.truncate(most);
        // Texels tied with the dimmest one chosen are bright too: the shader tells them by luminance.
        let dimmest = lum[*bright.last().expect("one at least") as usize];
        bright = (0..lum.len() as u32)
            .filter(|&t| lum[t as usize] >= dimmest)
            .collect();
    }
    bright
}

/// Appends the inclusive CDF of `weights` to `cdf` (uniform if they sum to 0) and returns their sum. The
/// prefix sums reach the sum exactly (the same additions in the same order), so every entry after the last
/// positive weight is exactly 1 and a search never lands on a zero weight.
fn extend_cdf(cdf: &mut Vec<f32>, weights: &[f64]) -> f64 {
    // From +0.0: an empty sum is -0.0 in Rust.
    let sum = weights.iter().fold(0.0, |s, w| s + w);
    let mut prefix = 0.0;
    for (i, &w) in weights.iter().enumerate() {
        prefix += w;
        cdf.push(match sum > 0.0 {
            true => (prefix / sum) as f32,
            false => (i + 1) as f32 / weights.len() as f32,
        });
    }
    sum
}

/// The first index whose inclusive CDF value exceeds `x` (binary search, as the shader does), at most
/// `len - 1`.
fn search(len: usize, cdf: impl Fn(usize) -> f32, x: f32) -> usize {
    let (mut lo, mut hi) = (0, len - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if cdf(mid) > x {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo
}

/// sin(theta) at the centre of `row` of a map `height` rows tall.
fn row_sin(row: usize, height: usize) -> f32 {
    (PI * (row as f32 + 0.5) / height as f32).sin()
}

fn uv_of_local(d: Vec3) -> (f32, f32) {
    let d = d.normalize_or(Vec3::Y);
    let u = (d.x.atan2(-d.z) / TAU).rem_euclid(1.0);
    (u, d.y.clamp(-1.0, 1.0).acos() / PI)
}

fn local_of_uv(u: f32, v: f32) -> Vec3 {
    let (sin_phi, cos_phi) = (TAU * u).sin_cos();
    let (sin_theta, cos_theta) = (PI * v).sin_cos();
    Vec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi)
}

/// A small map's texels as directions (their centres, local frame), solid angles and radiance: the sources of
/// the irradiance and prefilter convolutions.
struct Texels {
    direction: Vec<Vec3>,
    solid_angle: Vec<f32>,
    radiance: Vec<Vec3>,
}

impl Texels {
    /// `radiance` (a `w` x `h` map) brought down to `out_w` x `out_h`: each output texel the solid-angle-weighted
    /// average of the texels it holds (texel (i, j) goes to (i out_w / w, j out_h / h)), or where the map is
    /// smaller, the texel at the output texel's centre.
    fn new(out_w: usize, out_h: usize, radiance: &[Vec3], w: usize, h: usize) -> Self {
        let averaged = if w >= out_w && h >= out_h {
            let mut sum = vec![Vec3::ZERO; out_w * out_h];
            let mut weight = vec![0f32; out_w * out_h];
            for (j, row) in radiance.chunks_exact(w).enumerate() {
                let sin = row_sin(j, h);
                let out_row = j * out_h / h * out_w;
                for (i, &l) in row.iter().enumerate() {
                    sum[out_row + i * out_w / w] += l * sin;
                    weight[out_row + i * out_w / w] += sin;
                }
            }
            sum.iter().zip(&weight).map(|(&s, &wt)| s / wt).collect()
        } else {
            (0..out_w * out_h)
                .map(|t| {
                    let i = ((t % out_w) as f32 + 0.5) / out_w as f32 * w as f32;
                    let j = ((t / out_w) as f32 + 0.5) / out_h as f32 * h as f32;
                    radiance[(j as usize).min(h - 1) * w + (i as usize).min(w - 1)]
                })
                .collect()
        };
        let solid_angle_unit = TAU / out_w as f32 * PI / out_h as f32;
        Self {
            direction: (0..out_w * out_h)
                .map(|t| {
                    let u = ((t % out_w) as f32 + 0.5) / out_w as f32;
                    local_of_uv(u, ((t / out_w) as f32 + 0.5) / out_h as f32)
                })
                .collect(),
            solid_angle: (0..out_w * out_h)
                .map(|t| solid_angle_unit * row_sin(t / out_w, out_h))
                .collect(),
            radiance: averaged,
        }
    }

    /// Irradiance on a surface of normal `n`: sum of L max(n . omega, 0) dOmega.
    fn irradiance(&self, n: Vec3) -> Vec3 {
        let mut e = Vec3::ZERO;
        for ((&omega, &d), &l) in self
            .solid_angle
            .iter()
            .zip(&self.direction)
            .zip(&self.radiance)
        {
            e += l * (n.dot(d).max(0.0) * omega);
        }
        e
    }

    /// The radiance averaged over the GGX lobe of `alpha` about `r` (n = v = r): weights
    /// D(r . h) max(r . omega, 0) dOmega with h = normalize(r + omega), so (r . h)^2 = (1 + r . omega) / 2. D's
    /// factor alpha^2 / pi cancels in the average.
    fn prefiltered(&self, r: Vec3, alpha: f32) -> Vec3 {
        let a2 = alpha * alpha;
        let (mut sum, mut weight) = (Vec3::ZERO, 0.0);
        for ((&omega, &d), &l) in self
            .solid_angle
            .iter()
            .zip(&self.direction)
            .zip(&self.radiance)
        {
            let cos = r.dot(d);
            if cos > 0.0 {
                let q = 0.5 * (1.0 + cos) * (a2 - 1.0) + 1.0;
                let wt = cos * omega / (q * q);
                sum += l * wt;
                weight += wt;
            }
        }
        sum / weight
    }
}

/// The texels of the map at `path`, checked, times `intensity`, without negative components, and halved until
/// at most MAX_WIDTH wide; and the warnings.
fn read_map(
    path: &Path,
    intensity: f32,
    rotate_deg: f32,
) -> Result<(u32, u32, Vec<Vec3>, Vec<String>)> {
    ensure!(
        intensity.is_finite() && intensity >= 0.0,
        "the intensity {intensity} is not a finite number >= 0"
    );
    ensure!(
        rotate_deg.is_finite(),
        "the rotation {rotate_deg} is not finite"
    );
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let exr = match extension.as_deref() {
        Some("exr") => true,
        Some("hdr") => false,
        _ => bail!(
            "unsupported format: an environment map is an OpenEXR (.exr) or Radiance (.hdr) file"
        ),
    };
    let bytes = std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => anyhow!("file not found"),
        _ => anyhow!("cannot read: {e}"),
    })?;
    let (width, height, mut texels) = if exr {
        decode_exr(bytes)?
    } else {
        decode_hdr(&bytes)?
    };
    ensure!(
        width > 0 && height > 0,
        "the image is empty ({width}x{height})"
    );
    for (t, l) in texels.iter_mut().enumerate() {
        let (x, y) = (t % width, t / width);
        ensure!(
            l.is_finite(),
            "texel ({x}, {y}) is {l}: radiance must be finite"
        );
        *l *= intensity;
        ensure!(
            l.is_finite(),
            "texel ({x}, {y}) times the intensity {intensity} overflows f32"
        );
    }
    let folded = fold_negatives(width, height, &mut texels);
    let warnings = match folded {
        0 => vec![],
        n => vec![format!(
            "{n} texels have negative components (ringing of lossy compression?): moved into their \
             neighbours, which keeps the map's integral"
        )],
    };
    let (width, height, texels) = shrink(width, height, texels);
    Ok((width as u32, height as u32, texels, warnings))
}

/// Lossy EXR compression (DWAA/DWAB) rings around small bright sources and leaves texels with negative
/// components beside them: clamping the 11 beside the sun of tests/data/env/sky.exr to 0 would add 13% to
/// the map's luminance power. Instead each negative component is taken from the positive ones of its channel
/// among the texel's 8 neighbours (wrapping around in longitude), in proportion to their power, so that the
/// integral stays (as in Mitsuba's `envmap`, which keeps negative texels). What the neighbours cannot cover
/// is dropped. Returns how many texels had a negative component.
fn fold_negatives(w: usize, h: usize, texels: &mut [Vec3]) -> usize {
    let mut count = 0;
    for t in 0..texels.len() {
        if texels[t].min_element() >= 0.0 {
            continue;
        }
        count += 1;
        let (x, y) = (t % w, t / w);
        let mut neighbours: Vec<usize> = (y.saturating_sub(1)..(y + 2).min(h))
            .flat_map(|row| [w - 1, 0, 1].map(|dx| row * w + (x + dx) % w))
            .filter(|&n| n != t)
            .collect();
        // Narrow maps wrap onto the same neighbour more than once.
        neighbours.sort_unstable();
        neighbours.dedup();
        for c in [0, 1, 2] {
            let deficit = -texels[t][c] * row_sin(y, h);
            if deficit <= 0.0 {
                continue;
            }
            texels[t][c] = 0.0;
            let available: f32 = (neighbours.iter())
                .map(|&n| texels[n][c].max(0.0) * row_sin(n / w, h))
                .sum();
            let keep = (1.0 - deficit / available).max(0.0);
            for &n in &neighbours {
                if texels[n][c] > 0.0 {
                    texels[n][c] *= keep;
                }
            }
        }
    }
    count
}

fn decode_exr(bytes: Vec<u8>) -> Result<(usize, usize, Vec<Vec3>)> {
    type Pixels = (usize, Vec<Vec3>);
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size, _| (size.width(), vec![Vec3::ZERO; size.area()]),
            |(width, texels): &mut Pixels, at, (r, g, b): (f32, f32, f32)| {
                texels[at.y() * *width + at.x()] = Vec3::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| anyhow!("not a readable OpenEXR image with R, G and B channels: {e}"))?;
    let (width, texels) = image.layer_data.channel_data.pixels;
    Ok((width, image.layer_data.size.height(), texels))
}

fn decode_hdr(bytes: &[u8]) -> Result<(usize, usize, Vec<Vec3>)> {
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Hdr)
        .map_err(|e| anyhow!("not a readable Radiance HDR image: {e}"))?
        .into_rgb32f();
    let (width, height) = (image.width() as usize, image.height() as usize);
    Ok((
        width,
        height,
        image.pixels().map(|p| Vec3::from(p.0)).collect(),
    ))
}

/// Halves the map (2x2 box average; an odd last column or row is dropped; a single row stays one) until it is
/// at most MAX_WIDTH wide.
fn shrink(mut w: usize, mut h: usize, mut texels: Vec<Vec3>) -> (usize, usize, Vec<Vec3>) {
    while w > MAX_WIDTH as usize {
        let rows = if h >= 2 { 2 } else { 1 };
        let (half_w, half_h) = (w / 2, h / rows);
        // Each term scaled before the sum, which then cannot overflow.
        let scale = 1.0 / (2 * rows) as f32;
        texels = (0..half_w * half_h)
            .map(|t| {
                let (i, j) = (2 * (t % half_w), rows * (t / half_w));
                (j..j + rows)
                    .flat_map(|y| [texels[y * w + i], texels[y * w + i + 1]])
                    .map(|l| l * scale)
                    .sum()
            })
            .collect();
        (w, h) = (half_w, half_h);
    }
    (w, h, texels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SplitMix64;
    use std::collections::HashSet;
    use std::path::PathBuf;

    const SHIPPED: [&str; 4] = ["studio.exr", "sky.exr", "apartment.exr", "sunset.exr"];

    fn shipped(name: &str) -> Environment {
        let path: PathBuf = [env!("CARGO_MANIFEST_DIR"), "tests/data/env", name]
            .iter()
            .collect();
        Environment::load(&path, 1.0, 0.0).unwrap()
    }

    /// Local directions of the texel centres of a `w` x `h` map.
    fn centres(w: usize, h: usize) -> Vec<Vec3> {
        (0..w * h)
            .map(|t| {
                let u = ((t % w) as f32 + 0.5) / w as f32;
                local_of_uv(u, ((t / w) as f32 + 0.5) / h as f32)
            })
            .collect()
    }

    /// A map of `f` (local direction -> radiance) at its texel centres.
    fn map(w: u32, h: u32, f: impl Fn(Vec3) -> Vec3) -> Environment {
        let radiance = centres(w as usize, h as usize).into_iter().map(f).collect();
        Environment::from_texels("test".into(), w, h, radiance)
    }

    fn close(a: f32, b: f32, rel: f32) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    fn close3(a: Vec3, b: Vec3, rel: f32) -> bool {
        (a - b).abs().max_element() <= rel * b.abs().max_element()
    }

    fn rgb(v: &[f32; 4]) -> Vec3 {
        Vec3::new(v[0], v[1], v[2])
    }

    /// The header of a [`Environment::gpu_data`] buffer; offsets made absolute.
    struct Layout {
        width: usize,
        height: usize,
        bright_count: usize,
        present: u32,
        offsets: [usize; 4],
    }

    impl Layout {
        fn of(data: &[[f32; 4]]) -> Self {
            let [width, height, bright_count, present] = data[0].map(f32::to_bits);
            Self {
                width: width as usize,
                height: height as usize,
                bright_count: bright_count as usize,
                present,
                offsets: data[3].map(|o| o.to_bits() as usize + HEADER_LEN),
            }
        }
        fn texels<'a>(&self, data: &'a [[f32; 4]]) -> &'a [[f32; 4]] {
            &data[HEADER_LEN..HEADER_LEN + self.width * self.height]
        }
        fn marginal<'a>(&self, data: &'a [[f32; 4]]) -> &'a [[f32; 4]] {
            &data[self.offsets[0]..self.offsets[0] + self.height]
        }
        fn bright<'a>(&self, data: &'a [[f32; 4]]) -> &'a [[f32; 4]] {
            &data[self.offsets[1]..self.offsets[1] + self.bright_count]
        }
        fn irradiance(&self, data: &[[f32; 4]]) -> Vec<Vec3> {
            let n = (IRRADIANCE_WIDTH * IRRADIANCE_HEIGHT) as usize;
            data[self.offsets[2]..self.offsets[2] + n]
                .iter()
                .map(rgb)
                .collect()
        }
        fn prefiltered(&self, data: &[[f32; 4]], level: usize) -> Vec<Vec3> {
            let n = (IRRADIANCE_WIDTH * IRRADIANCE_HEIGHT) as usize;
            let start = self.offsets[3] + level * n;
            data[start..start + n].iter().map(rgb).collect()
        }
    }

    /// Sampling as the shader does it, from the packed buffer alone.
    fn sample_packed(data: &[[f32; 4]], u: [f32; 3]) -> (Vec3, f32) {
        let layout = Layout::of(data);
        let (w, h) = (layout.width, layout.height);
        let [cos_r, sin_r, p_b, total] = data[1];
        let texels = layout.texels(data);
        let (texel, across) = if u[0] < p_b {
            let bright = layout.bright(data);
            let x = (u[0] / p_b).min(ONE_MINUS_EPSILON);
            let k = search(bright.len(), |k| bright[k][1], x);
            (bright[k][0].to_bits() as usize, u[1])
        } else {
            let marginal = layout.marginal(data);
            let x = ((u[0] - p_b) / (1.0 - p_b)).min(ONE_MINUS_EPSILON);
            let row = search(h, |j| marginal[j][0], x);
            let cdf = &texels[row * w..(row + 1) * w];
            let column = search(w, |i| cdf[i][3], u[1]);
            let below = if column > 0 { cdf[column - 1][3] } else { 0.0 };
            let remainder = (u[1] - below) / (cdf[column][3] - below);
            (row * w + column, remainder.min(ONE_MINUS_EPSILON))
        };
        let u_map = ((texel % w) as f32 + across) / w as f32;
        let local = local_of_uv(u_map, ((texel / w) as f32 + u[2]) / h as f32);
        let world = Vec3::new(
            cos_r * local.x + sin_r * local.z,
            local.y,
            cos_r * local.z - sin_r * local.x,
        );
        let weight = luminance(rgb(&texels[texel]).to_array()) * row_sin(texel / w, h);
        let sin_theta = local.x.hypot(local.z).max(MIN_SIN_THETA);
        (
            world,
            weight / total * (w * h) as f32 / (2.0 * PI * PI * sin_theta),
        )
    }

    fn random3(rng: &mut SplitMix64) -> [f32; 3] {
        [rng.next_f32(), rng.next_f32(), rng.next_f32()]
    }

    #[test]
    fn directions_follow_mitsubas_envmap_convention() {
        let mut env = Environment::uniform(Vec3::ONE);
        let (u, v) = env.uv(Vec3::Z);
        assert!(
            (u - 0.5).abs() < 1e-6 && (v - 0.5).abs() < 1e-6,
            "+Z at ({u}, {v})"
        );
        assert!((env.uv(Vec3::X).0 - 0.25).abs() < 1e-6);
        assert!((env.uv(-Vec3::X).0 - 0.75).abs() < 1e-6);
        assert_eq!((env.uv(Vec3::Y).1, env.uv(-Vec3::Y).1), (0.0, 1.0));
        assert!(env.direction(0.5, 0.5).distance(Vec3::Z) < 1e-6);
        env.rotation = 0.7;
        let mut rng = SplitMix64(1);
        for _ in 0..1000 {
            let d = rng.direction();
            let (u, v) = env.uv(d);
            assert!((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v));
            assert!(env.direction(u, v).distance(d) < 1e-5, "{d} -> ({u}, {v})");
            let (u, v) = (
                0.001 + 0.998 * rng.next_f32(),
                0.001 + 0.998 * rng.next_f32(),
            );
            let (u2, v2) = env.uv(env.direction(u, v));
            assert!(
                (u2 - u).abs() < 1e-4 && (v2 - v).abs() < 1e-4,
                "({u}, {v}) -> ({u2}, {v2})"
            );
        }
    }

    #[test]
    fn rotation_turns_the_map_right_handed_about_y() {
        let indexed = |degrees: f32| {
            let texels = (0..64 * 32).map(|t| Vec3::splat(t as f32)).collect();
            let mut env = Environment::from_texels("indexed".into(), 64, 32, texels);
            env.rotation = degrees.to_radians();
            env
        };
        let (still, turned) = (indexed(0.0), indexed(90.0));
        assert!(turned.local_direction(Vec3::X).distance(Vec3::Z) < 1e-6);
        // R_y(+90 deg) takes (0.1, 0.3, 1) to (1, 0.3, -0.1): what was seen along +Z is now seen along +X.
        let near_z = Vec3::new(0.1, 0.3, 1.0);
        let near_x = Vec3::new(1.0, 0.3, -0.1);
        assert_eq!(
            turned.radiance_toward(near_x),
            still.radiance_toward(near_z)
        );
        assert_ne!(
            turned.radiance_toward(-near_x),
            still.radiance_toward(near_z)
        );
        assert_ne!(still.radiance_toward(near_x), still.radiance_toward(near_z));
        assert!(
            turned
                .direction(0.5, 0.4)
                .distance(still.direction(0.5, 0.4))
                > 1.0
        );
    }

    #[test]
    fn a_uniform_sky_integrates_to_4_pi_l_and_filters_to_itself() {
        let l = Vec3::new(0.5, 1.0, 2.0);
        let sky = Environment::uniform(l);
        assert_eq!(sky.source, "sky 0.5,1,2");
        assert!(
            close3(sky.integral(), 4.0 * PI * l, 1e-3),
            "{}",
            sky.integral()
        );
        assert!(close3(sky.power(2.0), PI * 4.0 * 4.0 * PI * l, 1e-3));
        let data = sky.gpu_data();
        let layout = Layout::of(&data);
        assert_eq!((layout.bright_count, data[1][2]), (0, 0.0));
        for e in layout.irradiance(&data) {
            assert!(
                close3(e, PI * l, 0.01),
                "irradiance {e}, expected {}",
                PI * l
            );
        }
        for level in 0..PREFILTER_LEVELS as usize {
            for p in layout.prefiltered(&data, level) {
                assert!(close3(p, l, 0.01), "level {level}: {p}");
            }
        }
        let share = sky.brightest_share(0.01);
        assert!((share - 0.01).abs() < 1e-3, "{share}");
    }

    #[test]
    fn a_hot_texel_is_the_bright_list_and_left_out_of_the_rest() {
        let mut radiance = vec![Vec3::splat(0.1); 64 * 32];
        let hot = 12 * 64 + 20;
        radiance[hot] = Vec3::splat(1000.0);
        let env = Environment::from_texels("hot".into(), 64, 32, radiance);
        let data = env.gpu_data();
        let layout = Layout::of(&data);
        assert_eq!(layout.bright_count, 1);
        let entry = layout.bright(&data)[0];
        assert_eq!((entry[0].to_bits() as usize, entry[1]), (hot, 1.0));
        let weight = 1000.0 * row_sin(12, 32);
        assert!(close(entry[2], weight, 1e-5) && close(data[1][2], weight / data[1][3], 1e-5));
        // The rest is the background alone, facing the hot texel too (which would add ~9 there).
        for e in layout.irradiance(&data) {
            assert!(close3(e, Vec3::splat(0.1 * PI), 0.02), "{e}");
        }
        for p in layout.prefiltered(&data, 0) {
            assert!(p.max_element() <= 0.101, "{p}");
        }
    }

    #[test]
    fn irradiance_and_prefilter_of_a_smooth_map_match_closed_forms() {
        // L = 1 + y: E(n) = pi + (2 pi / 3) n.y; at alpha = 1, D is constant and the prefilter is E(R) / pi.
        let env = map(256, 128, |d| Vec3::splat(1.0 + d.y));
        let data = env.gpu_data();
        let layout = Layout::of(&data);
        assert_eq!(layout.bright_count, 0);
        let normals = centres(IRRADIANCE_WIDTH as usize, IRRADIANCE_HEIGHT as usize);
        let irradiance = layout.irradiance(&data);
        let (sharpest, roughest) = (layout.prefiltered(&data, 0), layout.prefiltered(&data, 3));
        for (k, n) in normals.iter().enumerate() {
            let expected = PI + 2.0 * PI / 3.0 * n.y;
            assert!(
                close(irradiance[k].x, expected, 0.01),
                "E({n}) {} != {expected}",
                irradiance[k]
            );
            let expected = 1.0 + 2.0 / 3.0 * n.y;
            assert!(
                close(roughest[k].x, expected, 0.01),
                "level 3 at {n}: {}",
                roughest[k]
            );
            // The sharpest lobe stays near R.
            assert!(
                (sharpest[k].x - (1.0 + n.y)).abs() < 0.03,
                "level 0 at {n}: {}",
                sharpest[k]
            );
        }
    }

    #[test]
    fn sampling_follows_the_pdf_and_integrates_every_map() {
        let mut maps: Vec<Environment> = SHIPPED.iter().map(|name| shipped(name)).collect();
        maps[1].rotation = 40f32.to_radians();
        maps.push(Environment::uniform(Vec3::new(0.3, 0.6, 0.9)));
        let axis = Vec3::new(0.3, 0.8, -0.5).normalize();
        for env in &maps {
            let (w, h) = (env.width as usize, env.height as usize);
            // Brute force at the texel centres: luminance power, and the same in a cosine lobe about `axis`.
            let (mut exact, mut exact_lobe) = (0f64, 0f64);
            for (t, (l, centre)) in env.radiance.iter().zip(centres(w, h)).enumerate() {
                let d = env.world_direction(centre);
                let power =
                    f64::from(luminance(l.to_array()) * env.texel_solid_angle((t / w) as u32));
                exact += power;
                exact_lobe += power * f64::from(d.dot(axis).max(0.0));
            }
            assert!(close(
                luminance(env.integral().to_array()),
                exact as f32,
                1e-4
            ));
            let t = env.tables();
            let bright: HashSet<usize> = t.bright.iter().map(|&k| k as usize).collect();
            let mut rng = SplitMix64(7);
            let n = 200_000;
            let (mut mean, mut lobe, mut in_bright, mut mismatched) = (0f64, 0f64, 0, 0);
            for _ in 0..n {
                let (d, pdf) = env.sample(random3(&mut rng));
                assert!(pdf > 0.0 && (d.length() - 1.0).abs() < 1e-5, "{d} {pdf}");
                if !close(env.pdf(d), pdf, 1e-3) {
                    mismatched += 1;
                }
                let f = f64::from(luminance(env.radiance_toward(d).to_array()) / pdf);
                mean += f;
                lobe += f * f64::from(d.dot(axis).max(0.0));
                in_bright +=
                    usize::from(bright.contains(&env.texel_of_local(env.local_direction(d))));
            }
            let (mean, lobe) = (mean / n as f64, lobe / n as f64);
            let in_bright = in_bright as f32 / n as f32;
            println!(
                "{}: mean L/pdf {mean:.4} of {exact:.4}, lobe {lobe:.4} of {exact_lobe:.4}, \
                 in bright texels {in_bright:.4} (P_b {:.4}), pdf mismatches {mismatched}",
                env.source, t.p_bright
            );
            assert!(
                close(mean as f32, exact as f32, 0.02)
                    && close(lobe as f32, exact_lobe as f32, 0.02)
            );
            assert!((in_bright - t.p_bright).abs() < 0.01);
            // A direction within f32 rounding of a texel's border can look up its neighbour (~1 in 40 000).
            assert!(
                mismatched <= n / 10_000,
                "{mismatched} samples whose pdf(d) differs"
            );
        }
    }

    #[test]
    fn the_packed_buffer_samples_as_the_cpu_does() {
        let mut sky = shipped("sky.exr");
        sky.rotation = 1.0;
        let mut radiance = vec![Vec3::splat(0.1); 64 * 32];
        radiance[300] = Vec3::new(500.0, 20.0, 3.0);
        let hot = Environment::from_texels("hot".into(), 64, 32, radiance);
        for env in [sky, hot, Environment::uniform(Vec3::ONE)] {
            let data = env.gpu_data();
            let mut rng = SplitMix64(3);
            for _ in 0..20_000 {
                let u = random3(&mut rng);
                let ((d, pdf), (packed, packed_pdf)) = (env.sample(u), sample_packed(&data, u));
                assert!(
                    d.distance(packed) < 1e-6 && close(packed_pdf, pdf, 1e-6),
                    "{}: {u:?}",
                    env.source
                );
            }
        }
    }

    #[test]
    fn the_gpu_buffer_has_the_documented_layout_and_cdfs() {
        let mut env = shipped("studio.exr");
        env.rotation = 0.5;
        env.background = false;
        let data = env.gpu_data();
        let layout = Layout::of(&data);
        let t = env.tables();
        let (w, h, nb) = (512, 256, t.bright.len());
        assert_eq!(
            (
                layout.width,
                layout.height,
                layout.bright_count,
                layout.present
            ),
            (w, h, nb, 1)
        );
        assert!(close(data[1][0], 0.5f32.cos(), 1e-6) && close(data[1][1], 0.5f32.sin(), 1e-6));
        assert_eq!(data[1][2..], [t.p_bright, t.total]);
        assert_eq!(data[2][..3], [t.rest, t.bright_total, 0.0]);
        assert!(
            close(t.rest + t.bright_total, t.total, 1e-5)
                && close(t.bright_total / t.total, t.p_bright, 1e-5)
        );
        let n = w * h;
        let expected = [n, n + h, n + h + nb, n + h + nb + 2048].map(|o| o + HEADER_LEN);
        assert_eq!(layout.offsets, expected);
        // The irradiance map, four prefiltered levels and the bright texels' irradiance map.
        assert_eq!(data.len(), HEADER_LEN + n + h + nb + 6 * 2048);

        let ends_at_one =
            |cdf: &[f32]| cdf.windows(2).all(|p| p[0] <= p[1]) && cdf.last() == Some(&1.0);
        let texels = layout.texels(&data);
        assert!(texels.iter().zip(&env.radiance).all(|(t, l)| rgb(t) == *l));
        for row in texels.chunks_exact(w) {
            assert!(ends_at_one(&row.iter().map(|t| t[3]).collect::<Vec<_>>()));
        }
        let marginal = layout.marginal(&data);
        assert!(ends_at_one(
            &marginal.iter().map(|m| m[0]).collect::<Vec<_>>()
        ));
        let row_weights: f32 = marginal.iter().map(|m| m[1]).sum();
        assert!(close(row_weights, t.rest, 1e-4));
        let bright = layout.bright(&data);
        assert!(ends_at_one(
            &bright.iter().map(|b| b[1]).collect::<Vec<_>>()
        ));
        let mean = luminance(env.integral().to_array()) / (4.0 * PI);
        for b in bright {
            let k = b[0].to_bits() as usize;
            let below = if k.is_multiple_of(w) {
                0.0
            } else {
                texels[k - 1][3]
            };
            assert_eq!(texels[k][3], below, "bright texel {k} has rest weight");
            assert!(luminance(rgb(&texels[k]).to_array()) > BRIGHT_FACTOR * mean);
            assert!(close(
                b[2],
                luminance(rgb(&texels[k]).to_array()) * row_sin(k / w, h),
                1e-5
            ));
        }

        let absent = Environment::absent_gpu_data();
        assert_eq!(absent.len(), HEADER_LEN + 1);
        assert_eq!(Layout::of(&absent).present, 0);
    }

    #[test]
    fn a_black_map_has_no_density() {
        let env = Environment::uniform(Vec3::ZERO);
        assert_eq!(env.sample([0.3, 0.5, 0.7]), (Vec3::Y, 0.0));
        assert_eq!((env.pdf(Vec3::X), env.brightest_share(0.01)), (0.0, 0.0));
        let data = env.gpu_data();
        assert_eq!((data[1][2], data[1][3]), (0.0, 0.0));
        let marginal = Layout::of(&data).marginal(&data).to_vec();
        assert_eq!((marginal[0][0], marginal[31][0]), (1.0 / 32.0, 1.0));
    }

    #[test]
    fn the_shipped_maps_are_as_their_readme_says() {
        // tests/data/env/README.md: size, mean and max luminance over the texels of the files. Moving the
        // negative texels into their neighbours keeps the mean (sky.exr's sun loses some of its peak).
        let table = [
            ("studio.exr", 1.849, 3482.0),
            ("sky.exr", 0.674, 22499.0),
            ("apartment.exr", 0.646, 14.05),
            ("sunset.exr", 0.408, 244.7),
        ];
        for (name, mean, max) in table {
            let env = shipped(name);
            let path: PathBuf = [env!("CARGO_MANIFEST_DIR"), "tests/data/env", name]
                .iter()
                .collect();
            let (width, height, file) = decode_exr(std::fs::read(path).unwrap()).unwrap();
            assert_eq!((env.width, env.height, width, height), (512, 256, 512, 256));
            let luminances = |texels: &[Vec3]| -> Vec<f32> {
                texels.iter().map(|l| luminance(l.to_array())).collect()
            };
            let (file, lum) = (luminances(&file), luminances(&env.radiance));
            let file_max = file.iter().copied().fold(0.0, f32::max);
            for (texels, what) in [(&file, "file"), (&lum, "loaded")] {
                let texel_mean = texels.iter().sum::<f32>() / texels.len() as f32;
                assert!(
                    close(texel_mean, mean, 0.002),
                    "{name} ({what}): mean {texel_mean}"
                );
            }
            assert!(close(file_max, max, 0.002), "{name}: max {file_max}");
            let t = env.tables();
            let share = env.brightest_share(0.01);
            println!(
                "{name}: {} bright texels, P_b {:.4}, brightest 1% of texels hold {share:.4} of the power",
                t.bright.len(),
                t.p_bright
            );
            // Each has a light source above 10x its mean: softboxes, a sun, windows.
            assert!(!t.bright.is_empty() && t.bright.len() <= lum.len() / 100);
            if name == "sky.exr" {
                assert!(share > 0.5);
                // Row 0 is up: the sun is above the horizon.
                let brightest = (0..lum.len())
                    .max_by(|&a, &b| lum[a].total_cmp(&lum[b]))
                    .unwrap();
                assert!(
                    brightest / 512 < 128,
                    "the sun is in row {}",
                    brightest / 512
                );
            }
        }
    }

    #[test]
    fn load_errors_name_the_file_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let error = |name: &str, intensity: f32| {
            let e = Environment::load(&dir.path().join(name), intensity, 0.0).unwrap_err();
            let message = format!("{e:#}");
            assert!(message.contains(name), "{message}");
            message
        };
        assert!(error("missing.exr", 1.0).contains("not found"));
        std::fs::write(dir.path().join("map.png"), b"png").unwrap();
        assert!(error("map.png", 1.0).contains(".exr"));
        std::fs::write(dir.path().join("garbage.exr"), b"not an exr").unwrap();
        assert!(error("garbage.exr", 1.0).contains("OpenEXR"));
        let write = |name: &str, bad: f32| {
            let texel = |x, y| {
                if (x, y) == (1, 2) {
                    (bad, 0.0, 0.0)
                } else {
                    (1.0, 1.0, 1.0)
                }
            };
            exr::prelude::write_rgb_file(dir.path().join(name), 4, 3, texel).unwrap();
        };
        write("nan.exr", f32::NAN);
        write("infinite.exr", f32::INFINITY);
        write("good.exr", 1.0);
        write("bright.exr", 1e4);
        assert!(error("nan.exr", 1.0).contains("(1, 2)"));
        assert!(error("infinite.exr", 1.0).contains("(1, 2)"));
        assert!(error("good.exr", -1.0).contains("intensity"));
        assert!(error("good.exr", f32::INFINITY).contains("intensity"));
        assert!(error("bright.exr", 1e38).contains("overflows"));
        assert!(Environment::load(&dir.path().join("good.exr"), 2.0, 0.0).is_ok());
    }

    #[test]
    fn negative_texels_are_moved_into_their_neighbours() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ringing.exr");
        let texel = |x, y| match (x, y) {
            (3, 1) => (-1.0, 0.5, -4.0),
            (0, 0) => (-0.5, 1.0, 1.0),
            _ => (2.0, 2.0, 2.0),
        };
        exr::prelude::write_rgb_file(&path, 8, 4, texel).unwrap();
        let env = Environment::load(&path, 1.0, 0.0).unwrap();
        let mut expected = Vec3::ZERO;
        for t in 0..32 {
            expected += Vec3::from(texel(t % 8, t / 8)) * env.texel_solid_angle(t as u32 / 8);
        }
        assert!(env.radiance.iter().all(|l| l.min_element() >= 0.0));
        assert!(
            close3(env.integral(), expected, 1e-5),
            "{} != {expected}",
            env.integral()
        );
        assert!(
            env.warnings.len() == 1 && env.warnings[0].starts_with("2 texels"),
            "{:?}",
            env.warnings
        );
        assert!(shipped("apartment.exr").warnings[0].starts_with("11 texels"));
    }

    #[test]
    fn radiance_hdr_files_load() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("map.HDR");
        let texel = |x: u32, y: u32| Vec3::new(x as f32 + 0.5, 2.0 * y as f32, 0.25);
        image::Rgb32FImage::from_fn(8, 4, |x, y| image::Rgb(texel(x, y).to_array()))
            .save_with_format(&path, image::ImageFormat::Hdr)
            .unwrap();
        let env = Environment::load(&path, 2.0, 90.0).unwrap();
        assert_eq!((env.width, env.height, env.rotation), (8, 4, PI / 2.0));
        for (t, l) in env.radiance.iter().enumerate() {
            // RGBE keeps 8 bits of mantissa under the largest channel's exponent.
            let expected = 2.0 * texel(t as u32 % 8, t as u32 / 8);
            assert!(
                (*l - expected).abs().max_element() <= 0.01 * expected.max_element(),
                "{l} {expected}"
            );
        }
    }

    #[test]
    fn oversized_maps_are_halved_and_keep_their_integral() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("wide.exr");
        let (w, h) = (4101, 64);
        let texel = |x: usize, y: usize| {
            let l = 1.0 + 0.5 * (x as f32 / 37.0).sin() + y as f32 / 64.0;
            (l, 0.5 * l, 2.0 * l)
        };
        exr::prelude::write_rgb_file(&path, w, h, texel).unwrap();
        let env = Environment::load(&path, 1.0, 0.0).unwrap();
        assert_eq!((env.width, env.height), (1025, 16));
        let mut expected = Vec3::ZERO;
        for y in 0..h {
            let omega = TAU / w as f32 * PI / h as f32 * row_sin(y, h);
            for x in 0..w {
                expected += Vec3::from(texel(x, y)) * omega;
            }
        }
        assert!(
            close3(env.integral(), expected, 0.01),
            "{} != {expected}",
            env.integral()
        );
    }

    #[test]
    fn gpu_data_of_a_512x256_map_is_fast() {
        let env = shipped("studio.exr");
        let start = std::time::Instant::now();
        let data = env.gpu_data();
        let seconds = start.elapsed().as_secs_f64();
        println!(
            "gpu_data of a 512x256 map: {:.1} ms, {} vec4s",
            seconds * 1e3,
            data.len()
        );
        // Debug builds are slower; the bound is the release one.
        assert!(cfg!(debug_assertions) || seconds < 0.5, "{seconds} s");
    }
}
