//! Geometry of the photon tracers (DESIGN.md "Tracers"), on the CPU: the closed forms the GLSL tracers use,
//! tested here against brute force.

pub mod fan;
