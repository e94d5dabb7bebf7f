//! The photon tracers on the CPU side (DESIGN.md "Tracers"): the fan's closed forms, tested against brute force,
//! and the hit accuracy of a tracer against exact ray casting.

pub mod accuracy;
pub mod fan;
