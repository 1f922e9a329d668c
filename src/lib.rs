//! raypack: the raytracer of Gambetta's *Computer Graphics From Scratch* (part I), built for
//! throughput.
//!
//! # The library
//!
//! Load a scene (or build one: it is plain data), render it to an in-memory framebuffer with
//! the options you choose, and read the figures:
//!
//! ```
//! use raypack::{render, Backend, RenderOptions, Scene};
//!
//! let mut scene: Scene = raypack::scene::parse_scene(
//!     r#"
//!     [render]
//!     width = 64
//!     height = 48
//!     samples = 4
//!
//!     [[spheres]]
//!     center = [0, 0, 4]
//!     radius = 1
//!     color = [255, 0, 0]
//!
//!     [[lights]]
//!     type = "ambient"
//!     intensity = 1
//!     "#,
//!     "inline.toml",
//! )?;
//! scene.render.recursion_depth = 0;
//! let options = RenderOptions {
//!     backend: Backend::Packet,
//!     threads: 1,
//!     ..RenderOptions::default()
//! };
//! let rendered = render(&scene, &options)?;
//! let image = rendered.framebuffer.to_rgb8();
//! // The sphere fills the middle of the image, in the colour it was given; the corners are
//! // the black background.
//! assert_eq!(image.get_pixel(32, 24).0, [255, 0, 0]);
//! assert_eq!(image.get_pixel(0, 0).0, [0, 0, 0]);
//! assert_eq!(rendered.stats.rays.primary, 64 * 48 * 4);
//! # Ok::<(), raypack::Error>(())
//! ```
//!
//! The documented API is [`scene`] (the scene model, the loader, [`Scene::validate`]),
//! [`render`](mod@render) (the driver: [`render()`], [`RenderOptions`], [`Rendered`],
//! [`RenderStats`], the AOVs), [`film`] (the framebuffer, PNG/PPM/EXR output, image
//! comparison) and [`Error`]. No SIMD type appears in it. `examples/render_to_memory.rs` is a
//! whole program. The modules not documented here are the binary's, the benchmarks' and the
//! tests' view of the internals (the backends, the tree, batches, benchmarking): public only so
//! that they can reach them, and not part of the API.
//!
//! # How it works
//!
//! One scene model ([`scene`]), two backends with the same shape, one driver:
//!
//! * `scalar` is the reference. It reads like the book: one ray at a time, `trace_ray`,
//!   `closest_intersection`, `compute_lighting`, recursive reflections.
//! * `packet` traces a packet of rays at once in SIMD lanes against structure-of-arrays
//!   spheres: 8 lanes (`wide::f32x8`), or 16 (`wide::f32x16`) in a build for AVX-512. Its
//!   files are the scalar ones and its types and functions take the suffix `N` for "N lanes"
//!   (`RayN`, `GeometryN`, `closest_hit_n`), so `diff src/scalar/trace.rs src/packet/trace.rs`
//!   reads as the story of the vectorisation.
//! * `accel` is the bounding volume hierarchy over the spheres (binned SAH, parallel and
//!   deterministic), with boxes padded so that culling never changes a pixel.
//! * [`render`](mod@render) is the one pixel driver: it makes each pixel's samples and their
//!   primary rays, hands them to either backend row by row through rayon, averages them and
//!   counts rays by kind.
//! * [`film`] turns the f32 framebuffer into 8-bit pixels (the browser canvas's clamp and
//!   round-half-to-even) and writes PNG, PPM or EXR atomically.
//! * `bench` measures the packet backend against the scalar one: full frames at several thread
//!   counts, trace-only replays per ray kind, sweeps with an SVG plot.
//!
//! Both backends compute in f32 with the same formulas in the same order, so the packet image is
//! identical to the scalar one, byte for byte. The book computes in f64; to match its renders in
//! f32 the sphere intersection is the numerically stable one.

// One thing is unsafe Rust: a system call, the `madvise` of `memory::map_spare_capacity`. It
// is allowed there alone (a test checks that no other code allows it).
#![deny(unsafe_code)]

pub mod error;
pub mod film;
pub mod render;
pub mod scene;

#[doc(hidden)]
pub mod accel;
#[doc(hidden)]
pub mod batch;
#[doc(hidden)]
pub mod bench;
#[doc(hidden)]
pub mod memory;
#[doc(hidden)]
pub mod packet;
#[doc(hidden)]
pub mod scalar;
#[doc(hidden)]
pub mod stop;

pub use error::{Error, Result, SceneError};
pub use film::Framebuffer;
pub use render::{
    render, render_with_progress, with_threads, Accel, Aov, AovSet, Aovs, Backend, PixelBounds,
    Progress, RayCounts, RenderOptions, RenderStats, Rendered,
};
pub use scene::{Camera, Light, RenderSettings, Scene, Sphere};
