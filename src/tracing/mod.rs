//! The photon tracers on the CPU side (docs/ARCHITECTURE.md "Tracers"): the fan's closed forms, tested against
//! brute force, the hit accuracy of a tracer against exact ray casting, and the figures `photongi photons` reports.

pub mod accuracy;
pub mod fan;
pub mod report;
