//! The packet backend: [`lanes::LANES`] rays at a time in SIMD lanes (16 in an AVX-512 build, 8
//! otherwise), bit-identical to the scalar reference.
//!
//! The same files and function names as [`crate::scalar`], with the suffix `N` for "N lanes"
//! (`_n` on functions): `ray` (`RayN`, `HitN`, `ObserverN`), `intersect`, `geometry`
//! (`GeometryN`), `shade`, `trace` (`FrameN`); plus `lanes` (the only file that imports `wide`,
//! and the one place that knows the width) and `soa` (the spheres as structure-of-arrays, with
//! their per-frame constants).
//!
//! Every branch of the scalar code becomes a mask: a packet computes each step for all its lanes
//! and keeps the result where the scalar code would have taken that branch. Whole steps are
//! skipped only when no lane needs them (no lane near a sphere, no lane lit, no lane bouncing),
//! which changes nothing but the time.

pub mod geometry;
pub mod intersect;
pub mod lanes;
pub mod ray;
pub mod shade;
pub mod soa;
pub mod trace;

pub use geometry::GeometryN;
pub use lanes::{instruction_set, native_width};
pub use ray::{HitN, ObserverN, RayN, NO_SPHERE};
pub use soa::SpheresN;
pub use trace::{trace_ray_n, FrameN, PacketBackend};
