//! The one pixel driver: both backends render through [`render`].
//!
//! The driver builds the frame's acceleration structure (or the plain loop's single leaf),
//! then hands rows to rayon's pool. For each pixel it makes the primary rays through its
//! samples (correlated multi-jittered), has the backend trace them, and averages their colours
//! into the f32 framebuffer; the backends only trace the rays they are given. Every pixel
//! depends only on the scene and the frame number, so the image is the same whatever the
//! thread count, the backend and the tree.

use std::time::{Duration, Instant};

use glam::Vec3;
use rayon::prelude::*;

use crate::accel::{ray_origin_bounds, Aabb, BuildOptions, Bvh};
use crate::film::Framebuffer;
use crate::packet::lanes::LANES;
use crate::packet::trace::ScratchN;
use crate::packet::{PacketBackend, SpheresN};
use crate::scalar::{Directions, ScalarBackend};
use crate::scene::{RenderSettings, Scene, Sphere};

pub mod aov;
pub mod prepared;
mod progress;
pub(crate) mod samples;

pub use aov::{Aov, AovPixel, AovSet, Aovs};
pub use prepared::{Prepared, UpdateTimes};
pub use progress::Progress;
pub(crate) use samples::PrimaryRays;

pub use crate::scalar::RayCounts;

/// Which backend traces the rays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Backend {
    /// One ray at a time, the reference.
    Scalar,
    /// Packets of rays in SIMD lanes: 16 to a packet in an AVX-512 build, 8 otherwise.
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

    /// The SIMD it traces with in this build, for reports: `1 lane`, `AVX2, 8 lanes`, ...
    pub fn simd(self) -> &'static str {
        match self {
            Backend::Scalar => "1 lane",
            Backend::Packet => crate::packet::instruction_set(),
        }
    }
}

/// What finds the spheres a ray may hit. Images are identical whichever is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Accel {
    /// The BVH from [`Accel::AUTO_MIN_SPHERES`] spheres up, the plain loop below.
    Auto,
    /// A bounding volume hierarchy: built once per render, or once per scene of a batch and
    /// refitted from frame to frame where spheres move.
    Bvh,
    /// Every ray tests every sphere, in scene order.
    None,
}

impl Accel {
    pub const ALL: [Accel; 3] = [Accel::Auto, Accel::Bvh, Accel::None];

    /// The sphere count from which `auto` builds a BVH: below it the plain loop is as fast
    /// (measured with `raypack bench --sweep spheres=... --accel bvh,none`; see
    /// docs/performance.md).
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
    /// The tree's SAH cost ([`Bvh::sah_cost`]): the expected node visits and sphere tests of a
    /// ray through it, which refits of moving spheres make grow.
    pub sah_cost: f32,
}

/// What one render did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderStats {
    /// Every ray traced: primary rays of every sample (and of the AOVs), shadow and reflection
    /// rays.
    pub rays: RayCounts,
    /// Samples per pixel.
    pub samples: u32,
    /// Wall-clock tracing time, from the first ray to the last (without the build).
    pub elapsed: Duration,
    pub accel: AccelStats,
}

impl RenderStats {
    pub fn mrays_per_second(&self) -> f64 {
        self.rays.total() as f64 / self.elapsed.as_secs_f64().max(1e-9) / 1e6
    }

    /// The figures of this render, with the settings `render`, by `backend` on `threads`
    /// threads, by the names that the records of `raypack render --stats json` give them:
    /// `width`, `height`, `recursion_depth`, `samples`, `backend`, `simd`, `threads`, `accel`,
    /// `build_seconds`, `bvh_nodes`, `bvh_bytes`, `bvh_sah_cost`, `seconds` (tracing),
    /// `rays_primary`, `rays_shadow`, `rays_reflection` and `mrays_per_s`.
    pub fn figures(
        &self,
        render: &RenderSettings,
        backend: Backend,
        threads: usize,
    ) -> serde_json::Map<String, serde_json::Value> {
        use serde_json::json;
        [
            ("width", json!(render.width)),
            ("height", json!(render.height)),
            ("recursion_depth", json!(render.recursion_depth)),
            ("samples", json!(self.samples)),
            ("backend", json!(backend.name())),
            ("simd", json!(backend.simd())),
            ("threads", json!(threads)),
            ("accel", json!(self.accel.accel.name())),
            ("build_seconds", json!(self.accel.build.as_secs_f64())),
            ("bvh_nodes", json!(self.accel.nodes)),
            ("bvh_bytes", json!(self.accel.bytes)),
            ("bvh_sah_cost", json!(self.accel.sah_cost)),
            ("seconds", json!(self.elapsed.as_secs_f64())),
            ("rays_primary", json!(self.rays.primary)),
            ("rays_shadow", json!(self.rays.shadow)),
            ("rays_reflection", json!(self.rays.reflection)),
            ("mrays_per_s", json!(self.mrays_per_second())),
        ]
        .into_iter()
        .map(|(key, value)| (key.to_owned(), value))
        .collect()
    }
}

/// The tree `accel` asks for over `scene`'s spheres, built on the current rayon pool, and what
/// it took. (For the benchmarks and tests: a render builds its own.)
#[doc(hidden)]
pub fn build(scene: &Scene, accel: Accel) -> (Bvh, AccelStats) {
    let (bvh, _, stats) = build_with_layout(scene, accel, Backend::Scalar);
    (bvh, stats)
}

/// [`build`], with the packet layout if `backend` is the packet backend ([`build_tree`]); its
/// time counts as the build's.
fn build_with_layout(
    scene: &Scene,
    accel: Accel,
    backend: Backend,
) -> (Bvh, Option<SpheresN>, AccelStats) {
    let start = Instant::now();
    let accel = accel.resolve(scene.spheres.len());
    let camera = scene.camera.position;
    let origins = ray_origin_bounds(&scene.spheres, camera);
    let (bvh, packet) = build_tree(&scene.spheres, &origins, camera, accel, backend);
    let stats = AccelStats {
        accel,
        build: start.elapsed(),
        nodes: bvh.nodes.len(),
        bytes: bvh.bytes(),
        sah_cost: bvh.sah_cost(),
    };
    (bvh, packet, stats)
}

/// The tree `accel` (resolved) asks for over `spheres`, for rays from `origins`, and for the
/// packet backend its layout for a camera at `camera`, whose constants the build makes
/// (`Bvh::build_with_records`).
pub(crate) fn build_tree(
    spheres: &[Sphere],
    origins: &Aabb,
    camera: Vec3,
    accel: Accel,
    backend: Backend,
) -> (Bvh, Option<SpheresN>) {
    let options = BuildOptions::default();
    match (accel, backend) {
        (Accel::Bvh, Backend::Packet) => {
            let (bvh, packet) = SpheresN::with_constants(spheres, || {
                let constants_of = SpheresN::constants_of(spheres, camera);
                Bvh::build_with_records(spheres, origins, &options, constants_of)
            });
            (bvh, Some(packet))
        }
        (Accel::Bvh, Backend::Scalar) => (Bvh::build_for(spheres, origins, &options), None),
        _ => {
            let bvh = Bvh::linear(spheres);
            let packet =
                (backend == Backend::Packet).then(|| SpheresN::new(spheres, camera, &bvh.order));
            (bvh, packet)
        }
    }
}

/// How to render a scene: everything that is not part of the scene itself. The samples per
/// pixel are the scene's (`scene.render.samples`, which `--spp` overrides).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RenderOptions {
    pub backend: Backend,
    pub accel: Accel,
    /// Worker threads: 0 renders on the current rayon pool (rayon's global pool, one thread
    /// per core, unless the caller installed another), `n` on a pool of its own of `n`.
    pub threads: usize,
    /// The frame number of an animation (0 for a still): it seeds the sample pattern, so that
    /// each frame is sampled afresh, and the same frame always alike.
    pub frame: u32,
    /// The output variables to trace besides the colour.
    pub aovs: AovSet,
    /// Trace only these pixels of the image (`None`: all of it). The result is that region of
    /// the whole image, pixel for pixel: each pixel's rays depend on its place, not on what
    /// else is traced.
    pub crop: Option<PixelBounds>,
}

/// A rectangle of pixels, `[x0, x1) x [y0, y1)` (pbrt's pixel bounds), to trace alone: the
/// tile of a frame that a farm splits, or a region to look at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PixelBounds {
    pub x0: u32,
    pub x1: u32,
    pub y0: u32,
    pub y1: u32,
}

impl PixelBounds {
    /// Every pixel of a `width` x `height` image.
    pub fn whole(width: u32, height: u32) -> PixelBounds {
        PixelBounds {
            x0: 0,
            x1: width,
            y0: 0,
            y1: height,
        }
    }

    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    pub fn pixel_count(&self) -> u64 {
        u64::from(self.width()) * u64::from(self.height())
    }

    /// Whether these bounds hold at least one pixel, all of them inside a `width` x `height`
    /// image; the message says what is wrong otherwise.
    pub fn check(&self, width: u32, height: u32) -> Result<(), String> {
        let PixelBounds { x0, x1, y0, y1 } = *self;
        if x0 >= x1 || y0 >= y1 {
            return Err(format!(
                "the crop {x0},{x1},{y0},{y1} holds no pixel: x0 < x1 and y0 < y1 are needed"
            ));
        }
        if x1 > width || y1 > height {
            return Err(format!(
                "the crop {x0},{x1},{y0},{y1} leaves the {width}x{height} image: x1 <= {width} \
                 and y1 <= {height} are needed"
            ));
        }
        Ok(())
    }

    /// The bounds `options` trace of `scene`'s image.
    fn of(scene: &Scene, options: &RenderOptions) -> PixelBounds {
        options
            .crop
            .unwrap_or_else(|| PixelBounds::whole(scene.render.width, scene.render.height))
    }
}

impl Default for RenderOptions {
    /// The packet backend, the tree where it pays, the current pool, frame 0, no AOVs.
    fn default() -> Self {
        RenderOptions {
            backend: Backend::Packet,
            accel: Accel::Auto,
            threads: 0,
            frame: 0,
            aovs: AovSet::NONE,
            crop: None,
        }
    }
}

impl RenderOptions {
    /// `backend` through `accel`, the other options their defaults.
    pub fn new(backend: Backend, accel: Accel) -> RenderOptions {
        RenderOptions {
            backend,
            accel,
            ..RenderOptions::default()
        }
    }
}

/// A rendered frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The unclamped colours; [`Framebuffer::to_rgb8`] gives the image.
    pub framebuffer: Framebuffer,
    /// The output variables asked for in [`RenderOptions::aovs`].
    pub aovs: Aovs,
    pub stats: RenderStats,
}

/// Renders `scene` as `options` say.
///
/// ```
/// use raypack::{render, scene::book, Backend, RenderOptions};
///
/// let mut scene = book::reflections();
/// (scene.render.width, scene.render.height) = (32, 24);
/// let packet = render(&scene, &RenderOptions::default())?;
/// let scalar = render(&scene, &RenderOptions::new(Backend::Scalar, raypack::Accel::None))?;
/// // The two backends agree bit for bit, and count the same rays.
/// assert_eq!(packet.framebuffer, scalar.framebuffer);
/// assert_eq!(packet.stats.rays, scalar.stats.rays);
///
/// scene.render.samples = 0;
/// let error = render(&scene, &RenderOptions::default()).unwrap_err();
/// assert!(error.to_string().contains("render.samples"));
/// # Ok::<(), raypack::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::Scene`](crate::Error::Scene) if the scene breaks a rule of [`Scene::validate`]
/// (the loader's scenes never do), before any ray is traced; [`Error::Other`](crate::Error)
/// if a pool of `options.threads` threads cannot start.
pub fn render(scene: &Scene, options: &RenderOptions) -> crate::Result<Rendered> {
    render_with_progress(scene, options, &Progress::new())
}

/// [`render()`], counting what is traced into `progress` as it goes, which another thread may
/// read, or cancel.
///
/// # Errors
///
/// Those of [`render()`], and [`Error::Cancelled`](crate::Error::Cancelled) if
/// `progress` was cancelled before the frame was traced whole.
pub fn render_with_progress(
    scene: &Scene,
    options: &RenderOptions,
    progress: &Progress,
) -> crate::Result<Rendered> {
    scene.validate()?;
    let render = || {
        let (bvh, packet, accel) = build_with_layout(scene, options.accel, options.backend);
        trace_frame(
            scene,
            &scene.spheres,
            &bvh,
            packet.as_ref(),
            accel,
            options,
            progress,
        )
    };
    if options.threads > 0 {
        return with_threads(options.threads, render)?;
    }
    render()
}

/// Traces `scene`, whose spheres are `spheres` (its own are not read), through `bvh` as
/// `options` say (the backend is the packet one when `packet`, `spheres` in `bvh`'s order, is
/// given), with `accel` for what building it took, counting into `progress`. A crop outside the
/// image is refused before any ray.
fn trace_frame(
    scene: &Scene,
    spheres: &[Sphere],
    bvh: &Bvh,
    packet: Option<&SpheresN>,
    accel: AccelStats,
    options: &RenderOptions,
    progress: &Progress,
) -> crate::Result<Rendered> {
    let bounds = PixelBounds::of(scene, options);
    bounds
        .check(scene.render.width, scene.render.height)
        .map_err(crate::Error::Other)?;
    let primary = PrimaryRays::new(scene, options.frame);
    let start = Instant::now();
    let (framebuffer, mut rays) = match packet {
        None => drive(
            &primary,
            bounds,
            &ScalarBackend::new(scene, spheres, bvh),
            progress,
        ),
        Some(packet) => drive(
            &primary,
            bounds,
            &PacketBackend::new(scene, packet, bvh),
            progress,
        ),
    };
    if progress.is_cancelled() {
        return Err(crate::Error::Cancelled);
    }
    let (aovs, aov_rays) = aov::trace(scene, spheres, bvh, &primary, bounds, options.aovs);
    rays = rays + aov_rays;
    let stats = RenderStats {
        rays,
        samples: primary.samples(),
        elapsed: start.elapsed(),
        accel,
    };
    Ok(Rendered {
        framebuffer,
        aovs,
        stats,
    })
}

/// A backend as the driver sees it: colours for the primary rays it is given.
trait Tracer: Sync {
    /// What the backend keeps from call to call on one thread.
    type Scratch;
    fn scratch(&self) -> Self::Scratch;
    /// The colour along each primary ray from the camera in direction `directions[i]`.
    fn trace(
        &self,
        directions: &Directions,
        colors: &mut [Vec3],
        scratch: &mut Self::Scratch,
        counts: &mut RayCounts,
    );
}

impl Tracer for ScalarBackend<'_> {
    type Scratch = ();
    fn scratch(&self) {}
    fn trace(
        &self,
        directions: &Directions,
        colors: &mut [Vec3],
        _: &mut (),
        counts: &mut RayCounts,
    ) {
        self.trace_primaries(directions, colors, counts);
    }
}

impl Tracer for PacketBackend<'_> {
    type Scratch = ScratchN;
    fn scratch(&self) -> ScratchN {
        PacketBackend::scratch(self)
    }
    fn trace(
        &self,
        directions: &Directions,
        colors: &mut [Vec3],
        scratch: &mut ScratchN,
        counts: &mut RayCounts,
    ) {
        self.trace_primaries(directions, colors, scratch, counts);
    }
}

/// About how many primary rays the driver hands a backend at once: enough that a call's set-up
/// is nothing beside its tracing, few enough that the rays stay in the L1 cache.
const RAYS_PER_BATCH: u32 = 1024;

/// Renders the pixels `bounds` of the image with `tracer`, rows in parallel: each row in
/// batches of whole pixels, each pixel's samples made here, traced by the backend (`LANES` to
/// a packet), then averaged in sample order; with one sample, traced straight into the row.
/// Each row is counted into `progress`; once it is cancelled, the rows not yet begun are left
/// black.
fn drive(
    primary: &PrimaryRays,
    bounds: PixelBounds,
    tracer: &impl Tracer,
    progress: &Progress,
) -> (Framebuffer, RayCounts) {
    let mut film = Framebuffer::new(bounds.width(), bounds.height());
    let width = film.width() as usize;
    let samples = primary.samples();
    // A multiple of `LANES` pixels, so that a batch is whole packets but at the end of a row.
    let lanes = LANES as u32;
    let pixels_per_batch = lanes * (RAYS_PER_BATCH / lanes / samples).max(1);
    let rays = film
        .pixels_mut()
        .par_chunks_mut(width)
        .enumerate()
        // The scratch, directions and colours are kept from row to row of one split of the
        // work (rayon makes a few per thread) rather than allocated and grown for each row.
        .map_init(
            || (tracer.scratch(), Directions::default(), Vec::new()),
            |(scratch, directions, colors), (row, out)| {
                let mut counts = RayCounts::default();
                if progress.is_cancelled() {
                    return counts;
                }
                let row = bounds.y0 + row as u32;
                for (first, pixels) in (bounds.x0..)
                    .step_by(pixels_per_batch as usize)
                    .zip(out.chunks_mut(pixels_per_batch as usize))
                {
                    directions.clear();
                    let columns = first..first + pixels.len() as u32;
                    primary.directions(row, columns, directions);
                    if samples == 1 {
                        tracer.trace(directions, pixels, scratch, &mut counts);
                    } else {
                        colors.resize(directions.len(), Vec3::ZERO);
                        tracer.trace(directions, colors, scratch, &mut counts);
                        average_samples(colors, samples, pixels);
                    }
                }
                progress.add(out.len() as u64 * u64::from(samples), counts.total());
                counts
            },
        )
        .reduce(RayCounts::default, |a, b| a + b);
    (film, rays)
}

/// Each pixel of `pixels` as the mean of its `samples` consecutive colours, summed in sample
/// order (the box filter over the pixel's square).
fn average_samples(colors: &[Vec3], samples: u32, pixels: &mut [Vec3]) {
    let count = samples as f32;
    for (pixel, colors) in pixels.iter_mut().zip(colors.chunks_exact(samples as usize)) {
        *pixel = colors.iter().fold(Vec3::ZERO, |sum, &color| sum + color) / count;
    }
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
