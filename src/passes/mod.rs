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
