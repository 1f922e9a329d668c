//! The one pixel driver: both backends render through [`render`].
//!
//! Rows go to rayon's pool; each backend fills a row of the f32 framebuffer and counts its rays.
//! Every pixel depends only on the scene, so the image is the same whatever the thread count.

use std::time::{Duration, Instant};

use glam::Vec3;
use rayon::prelude::*;

use crate::film::Framebuffer;
use crate::packet::PacketBackend;
use crate::scalar::ScalarBackend;
use crate::scene::Scene;

pub use crate::scalar::RayCounts;

/// Which backend traces the rays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Backend {
    /// One ray at a time, the reference.
    Scalar,
    /// 8 rays at a time in SIMD lanes.
    Packet,
}

impl Backend {
    pub const ALL: [Backend; 2] = [Backend::Scalar, Backend::Packet];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Scalar => "scalar",
            Backend::Packet => "packet",
        }
    }
}

/// What one render did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderStats {
    pub rays: RayCounts,
    /// Wall-clock tracing time, from the first ray to the last.
    pub elapsed: Duration,
}

impl RenderStats {
    pub fn mrays_per_second(&self) -> f64 {
        self.rays.total() as f64 / self.elapsed.as_secs_f64().max(1e-9) / 1e6
    }
}

/// Renders `scene` with `backend` on the current rayon pool (see [`with_threads`]).
///
/// # Panics
///
/// If the scene breaks a rule of [`Scene::validate`] (the loader's scenes never do): tracing it
/// could overflow the stack or produce garbage.
pub fn render(scene: &Scene, backend: Backend) -> (Framebuffer, RenderStats) {
    if let Err(error) = scene.validate() {
        panic!("render: invalid scene: {error}");
    }
    match backend {
        Backend::Scalar => {
            let tracer = ScalarBackend::new(scene);
            drive(scene, |row, out| tracer.trace_row(row, out))
        }
        Backend::Packet => {
            let tracer = PacketBackend::new(scene);
            drive(scene, |row, out| tracer.trace_row(row, out))
        }
    }
}

fn drive(
    scene: &Scene,
    trace_row: impl Fn(u32, &mut [Vec3]) -> RayCounts + Sync,
) -> (Framebuffer, RenderStats) {
    let mut film = Framebuffer::new(scene.render.width, scene.render.height);
    let width = film.width() as usize;
    let start = Instant::now();
    let rays = film
        .pixels_mut()
        .par_chunks_mut(width)
        .enumerate()
        .map(|(row, out)| trace_row(row as u32, out))
        .reduce(RayCounts::default, |a, b| a + b);
    let elapsed = start.elapsed();
    (film, RenderStats { rays, elapsed })
}

/// The most worker threads a pool may have: far more than any machine's cores, and few enough
/// that asking for a silly number fails as a usage error rather than by exhausting the system.
pub const MAX_THREADS: usize = 1024;

/// Runs `work` on a rayon pool of `threads` threads (0 = one per core).
pub fn with_threads<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> crate::Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| crate::Error::Other(format!("cannot start {threads} threads: {e}")))?;
    Ok(pool.install(work))
}
