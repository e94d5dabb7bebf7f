//! One file per GPU pass. Each pass owns its pipelines and the images it writes, records its commands inside
//! a timer scope, and leaves the barriers between passes to `frame.rs`, which states every hand-over.

pub mod composite;
pub mod direct;
pub mod gbuffer;
pub mod impostors;
pub mod lgv;
pub mod lgv_density;
pub mod pathtrace;
pub mod photons;
pub mod raycast;
pub mod specular;
pub mod splat;
pub mod sslgv;

use crate::vk::{Access, Buffer};

/// The sub-pixel sample a screen pass records: its index, the frame's sample count, and the pixels that take the
/// samples after the first (one u32 per pixel, written by the composite with the first sample).
#[derive(Clone, Copy)]
pub struct SubPixelSample<'a> {
    pub index: u32,
    pub count: u32,
    pub refined: &'a Buffer,
}

/// How a screen target that every sub-pixel sample rewrites was last used before `sample` writes it: nothing
/// before the first sample, the composite's compute reads after each.
pub fn previous_reader(sample: u32) -> Access {
    match sample {
        0 => Access::Undefined,
        _ => Access::ComputeRead,
    }
}
