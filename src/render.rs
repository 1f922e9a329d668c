//! The one pixel driver: both backends render through [`render`].
//!
//! The driver builds the frame's acceleration structure (or the plain loop's single leaf),
//! then hands rows to rayon's pool; each backend fills a row of the f32 framebuffer and counts
//! its rays. Every pixel depends only on the scene, so the image is the same whatever the
//! thread count, and whatever the tree.

use std::time::{Duration, Instant};

use glam::Vec3;
use rayon::prelude::*;

use crate::accel::{BuildOptions, Bvh};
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

/// What finds the spheres a ray may hit. Images are identical whichever is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Accel {
    /// The BVH from [`Accel::AUTO_MIN_SPHERES`] spheres up, the plain loop below.
    Auto,
    /// A bounding volume hierarchy, built once per frame.
    Bvh,
    /// Every ray tests every sphere, in scene order.
    None,
}

impl Accel {
    pub const ALL: [Accel; 3] = [Accel::Auto, Accel::Bvh, Accel::None];

    /// The sphere count from which `auto` builds a BVH: below it the plain loop is as fast
    /// (measured with `raypack bench --sweep spheres=... --accel bvh,none`; see the README).
    pub const AUTO_MIN_SPHERES: usize = 16;

    pub fn name(self) -> &'static str {
        match self {
            Accel::Auto => "auto",
            Accel::Bvh => "bvh",
            Accel::None => "none",
        }
    }

    /// `Bvh` or `None`: what this choice uses for a scene of `spheres` spheres.
    pub fn resolve(self, spheres: usize) -> Accel {
        match self {
            Accel::Auto if spheres >= Accel::AUTO_MIN_SPHERES => Accel::Bvh,
            Accel::Auto => Accel::None,
            chosen => chosen,
        }
    }
}

/// The acceleration structure a render used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelStats {
    /// [`Accel::Bvh`] or [`Accel::None`].
    pub accel: Accel,
    /// Building the tree (zero for the plain loop).
    pub build: Duration,
    pub nodes: usize,
    /// Bytes of nodes and sphere order.
    pub bytes: usize,
}

/// What one render did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderStats {
    pub rays: RayCounts,
    /// Wall-clock tracing time, from the first ray to the last (without the build).
    pub elapsed: Duration,
    pub accel: AccelStats,
}

impl RenderStats {
    pub fn mrays_per_second(&self) -> f64 {
        self.rays.total() as f64 / self.elapsed.as_secs_f64().max(1e-9) / 1e6
    }
}

/// The tree `accel` asks for over `scene`'s spheres, built on the current rayon pool, and what
/// it took.
pub fn build(scene: &Scene, accel: Accel) -> (Bvh, AccelStats) {
    let start = Instant::now();
    let accel = accel.resolve(scene.spheres.len());
    let bvh = match accel {
        Accel::Bvh => Bvh::build(
            &scene.spheres,
            scene.camera.position,
            &BuildOptions::default(),
        ),
        _ => Bvh::linear(&scene.spheres),
    };
    let stats = AccelStats {
        accel,
        build: start.elapsed(),
        nodes: bvh.nodes.len(),
        bytes: bvh.bytes(),
    };
    (bvh, stats)
}

/// Renders `scene` with `backend` through `accel` on the current rayon pool (see
/// [`with_threads`]).
///
/// # Panics
///
/// If the scene breaks a rule of [`Scene::validate`] (the loader's scenes never do): tracing it
/// could overflow the stack or produce garbage.
pub fn render(scene: &Scene, backend: Backend, accel: Accel) -> (Framebuffer, RenderStats) {
    if let Err(error) = scene.validate() {
        panic!("render: invalid scene: {error}");
    }
    let (bvh, accel) = build(scene, accel);
    let (film, rays, elapsed) = match backend {
        Backend::Scalar => {
            let tracer = ScalarBackend::new(scene, &bvh);
            drive(scene, |row, out, counts| tracer.trace_row(row, out, counts))
        }
        Backend::Packet => {
            let tracer = PacketBackend::new(scene, &bvh);
            drive(scene, |row, out, counts| tracer.trace_row(row, out, counts))
        }
    };
    let stats = RenderStats {
        rays,
        elapsed,
        accel,
    };
    (film, stats)
}

fn drive(
    scene: &Scene,
    trace_row: impl Fn(u32, &mut [Vec3], &mut RayCounts) + Sync,
) -> (Framebuffer, RayCounts, Duration) {
    let mut film = Framebuffer::new(scene.render.width, scene.render.height);
    let width = film.width() as usize;
    let start = Instant::now();
    let rays = film
        .pixels_mut()
        .par_chunks_mut(width)
        .enumerate()
        .map(|(row, out)| {
            let mut counts = RayCounts::default();
            trace_row(row as u32, out, &mut counts);
            counts
        })
        .reduce(RayCounts::default, |a, b| a + b);
    (film, rays, start.elapsed())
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
