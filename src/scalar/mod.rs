//! The scalar reference backend: one ray at a time, in the book's words.
//!
//! `ray` (the ray and hit types, and the observer told of every ray), `intersect`
//! (IntersectRaySphere), `geometry` (ClosestIntersection and the shadow test, through the
//! tree), `shade` (ComputeLighting), `trace` (TraceRay with recursive reflections, and the
//! backend entry point the driver calls). The packet backend has the same files.

pub mod geometry;
pub mod intersect;
pub mod ray;
pub mod shade;
pub mod trace;

pub use geometry::Geometry;
pub use ray::{Directions, Hit, Observer, Ray, RayCounts, RayKind};
pub use trace::{trace_ray, Frame, ScalarBackend};
