//! The packet backend: 8 rays at a time in SIMD lanes, bit-identical to the scalar reference.
//!
//! The same files and function names as [`crate::scalar`], with the suffix `8`: `ray` (`Ray8`,
//! `Hit8`, `Observer8`), `intersect`, `geometry` (`Geometry8`), `shade`, `trace` (`Frame8`);
//! plus `lanes` (the only file that imports `wide`) and `soa` (the spheres as
//! structure-of-arrays, with their per-frame constants).
//!
//! Every branch of the scalar code becomes a mask: a packet computes each step for all 8 lanes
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

pub use geometry::Geometry8;
pub use lanes::{instruction_set, native_width};
pub use ray::{Hit8, Observer8, Ray8, NO_SPHERE};
pub use trace::{trace_ray8, Frame8, PacketBackend};
