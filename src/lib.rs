//! photongi: headless, Vulkan-native global illumination of glTF 2.0 scenes, written as linear HDR EXR.
//!
//! The architecture is in docs/ARCHITECTURE.md: `vk` is the thin ash layer, `scene` turns glTF into flat GPU-ready
//! data, `passes` holds one file per GPU pass, `frame` orders them, `tracing` holds the photon tracers' CPU side,
//! `output` writes EXR/PNG, `metrics` compares images, `bench` sweeps settings for speed against error.

pub mod bench;
pub mod brdf_albedo;
pub mod frame;
pub mod metrics;
pub mod output;
pub mod passes;
pub mod random;
pub mod scene;
pub mod sh;
pub mod stopwatch;
pub mod tracing;
pub mod vk;
