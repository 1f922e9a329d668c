//! The scalar reference backend: one ray at a time, in the book's words.
//!
//! `ray` (the ray and hit types), `intersect` (IntersectRaySphere, ClosestIntersection and the
//! shadow test), `shade` (ComputeLighting), `trace` (TraceRay with recursive reflections, and the
//! backend entry point the driver calls). The packet backend has the same files.

pub mod intersect;
pub mod ray;
pub mod shade;
pub mod trace;

pub use ray::{Hit, Ray, RayCounts};
pub use trace::{trace_ray, ScalarBackend};
