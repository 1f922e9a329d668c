//! raypack: the raytracer of Gambetta's *Computer Graphics From Scratch* (part I), built for
//! throughput.
//!
//! One scene model ([`scene`]), two backends with the same shape, one driver:
//!
//! * [`scalar`] is the reference. It reads like the book: one ray at a time, `trace_ray`,
//!   `closest_intersection`, `compute_lighting`, recursive reflections.
//! * [`packet`] traces 8 rays at once (`wide::f32x8`) against structure-of-arrays spheres. Its
//!   files and functions are the scalar ones with the suffix `8`, so
//!   `diff src/scalar/trace.rs src/packet/trace.rs` reads as the story of the vectorisation.
//! * [`accel`] is the bounding volume hierarchy over the spheres (binned SAH, parallel and
//!   deterministic), with boxes padded so that culling never changes a pixel.
//! * [`render`] is the one pixel driver: it hands rows of pixels to either backend through rayon
//!   and counts rays by kind.
//! * [`film`] turns the f32 framebuffer into 8-bit pixels (the browser canvas's clamp and
//!   round-half-to-even) and writes PNG or PPM atomically.
//! * [`bench`](mod@bench) measures the packet backend against the scalar one: full frames at several
//!   thread counts, trace-only replays per ray kind, sweeps with an SVG plot.
//!
//! Both backends compute in f32 with the same formulas in the same order, so the packet image is
//! identical to the scalar one, byte for byte. The book computes in f64; to match its renders in
//! f32 the sphere intersection is the numerically stable one (see [`scalar::intersect`]).

#![forbid(unsafe_code)]

pub mod accel;
pub mod batch;
pub mod bench;
pub mod error;
pub mod film;
pub mod packet;
pub mod render;
pub mod scalar;
pub mod scene;
pub mod stop;

pub use error::{Error, Result, SceneError};
