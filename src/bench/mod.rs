//! `raypack bench`: the scalar backend against the packet backend, measured so the figures can
//! be trusted, pasted and plotted.
//!
//! * Full frames ([`Plan::run`]): every thread count renders with each backend in turn
//!   (scalar, packet, scalar, ...), after warm-up runs, so a machine that slows down or speeds
//!   up mid-benchmark affects both alike. Min and median seconds and the spread are kept;
//!   Mrays/s and the speedup come from the medians.
//! * Trace only ([`replay`]): one frame's rays replayed through each backend's intersection
//!   kernels without shading, per ray kind, to show where the speedup comes from.
//! * Sweeps ([`sweep`]): the full-frame comparison over sphere counts, image sizes or depths,
//!   tabled and plotted ([`plot`]).
//!
//! Before anything is timed, [`Plan::estimate`] renders a small copy of every scene to predict
//! how long the whole benchmark will take, so a request that would run for hours is refused in
//! a second instead ([`Plan::check_budget`]).
//!
//! The figures are a [`Report`]: printed as Markdown tables by [`report`], and serialised as
//! JSON with the field names documented on each type.

pub mod plot;
pub mod progress;
pub mod replay;
pub mod report;
pub mod sweep;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use crate::render::{self, Accel, Backend, RayCounts, MAX_THREADS};
use crate::scene::{RenderOverrides, Scene};
use progress::Progress;
use replay::Replay;
use sweep::{Point, Sweep};

/// What a benchmark runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Config {
    /// Thread counts, each measured separately, in the order given.
    pub threads: Vec<usize>,
    /// Timed runs per backend and thread count.
    pub runs: usize,
    /// Untimed runs before them (caches, page faults, CPU clocks).
    pub warmup: usize,
    /// The longest the whole benchmark may be estimated to take.
    pub max_seconds: f64,
    /// Seed of the random scenes of a sphere sweep.
    pub seed: u64,
    /// Whether to measure the trace-only replay (single-scene benchmarks only).
    pub replay: bool,
    /// The acceleration structure every render uses (`auto` resolves per scene).
    #[serde(serialize_with = "serialize_accel")]
    pub accel: Accel,
}

fn serialize_accel<S: serde::Serializer>(accel: &Accel, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(accel.name())
}

/// Parses `--threads`: a comma-separated list of thread counts, each at least 1.
pub fn parse_threads(list: &str) -> Result<Vec<usize>, String> {
    let mut threads = Vec::new();
    for item in list.split(',').map(str::trim) {
        let count = item
            .parse::<usize>()
            .ok()
            .filter(|n| (1..=MAX_THREADS).contains(n))
            .ok_or_else(|| {
                format!(
                    "--threads {list:?}: {item:?} is not a thread count (a whole number from 1 to {MAX_THREADS})"
                )
            })?;
        if threads.contains(&count) {
            return Err(format!("--threads {list:?}: {count} is given twice"));
        }
        threads.push(count);
    }
    Ok(threads)
}

/// The default thread counts: one, and one per core when there are several.
pub fn default_threads(cores: usize) -> Vec<usize> {
    if cores > 1 {
        vec![1, cores]
    } else {
        vec![1]
    }
}

/// The machine the figures were measured on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    /// `model name` from /proc/cpuinfo, or "unknown CPU".
    pub cpu_model: String,
    /// Hardware threads available to this process.
    pub cores: usize,
    /// The SIMD instruction set `f32x8` compiles to in this build.
    pub instruction_set: &'static str,
    /// Whether `f32x8` is one native 8-wide register (false: two SSE halves or emulated).
    pub native_width: bool,
    /// "release" or "debug".
    pub profile: &'static str,
    /// The 1-minute load average when the benchmark started (Linux), a hint of other work.
    pub load_average: Option<f64>,
}

impl Machine {
    pub fn detect() -> Machine {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu_model = cpuinfo
            .lines()
            .find_map(|line| {
                let (key, value) = line.split_once(':')?;
                (key.trim() == "model name").then(|| value.trim().to_string())
            })
            .unwrap_or_else(|| "unknown CPU".into());
        let load_average = std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|text| text.split_whitespace().next()?.parse().ok());
        Machine {
            cpu_model,
            cores: std::thread::available_parallelism().map_or(1, usize::from),
            instruction_set: crate::packet::instruction_set(),
            native_width: crate::packet::native_width(),
            profile: if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            },
            load_average,
        }
    }
}

/// A scene's size, as reports show it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneInfo {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub recursion_depth: u32,
    pub shadows: bool,
    pub spheres: usize,
    pub lights: usize,
}

impl SceneInfo {
    pub fn new(name: &str, scene: &Scene) -> SceneInfo {
        SceneInfo {
            name: name.to_string(),
            width: scene.render.width,
            height: scene.render.height,
            recursion_depth: scene.render.recursion_depth,
            shadows: scene.render.shadows,
            spheres: scene.spheres.len(),
            lights: scene.lights.len(),
        }
    }
}

/// Rays by kind, with their total.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Rays {
    pub primary: u64,
    pub shadow: u64,
    pub reflection: u64,
    pub total: u64,
}

impl Rays {
    pub fn new(primary: u64, shadow: u64, reflection: u64) -> Rays {
        Rays {
            primary,
            shadow,
            reflection,
            total: primary + shadow + reflection,
        }
    }
}

impl From<RayCounts> for Rays {
    fn from(counts: RayCounts) -> Rays {
        Rays::new(counts.primary, counts.shadow, counts.reflection)
    }
}

/// The timed runs of one measurement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Timed runs that finished.
    pub runs: usize,
    pub min_seconds: f64,
    pub median_seconds: f64,
    pub max_seconds: f64,
    /// `(max - min) / min`, in percent: how noisy the runs were.
    pub spread_percent: f64,
    /// Rays over the median time, in millions per second.
    pub mrays_per_s: f64,
    /// Every timed run, in the order they ran.
    pub samples: Vec<f64>,
}

impl Summary {
    /// The summary of `samples` seconds of `rays` rays each; `None` without samples.
    pub fn of(samples: &[f64], rays: u64) -> Option<Summary> {
        let mut sorted = samples.to_vec();
        sorted.sort_by(f64::total_cmp);
        let (&min, &max) = (sorted.first()?, sorted.last()?);
        let middle = sorted.len() / 2;
        let median = if sorted.len().is_multiple_of(2) {
            (sorted[middle - 1] + sorted[middle]) / 2.0
        } else {
            sorted[middle]
        };
        Some(Summary {
            runs: samples.len(),
            min_seconds: min,
            median_seconds: median,
            max_seconds: max,
            spread_percent: (max - min) / min.max(1e-12) * 100.0,
            mrays_per_s: rays as f64 / median.max(1e-12) / 1e6,
            samples: samples.to_vec(),
        })
    }
}

/// One backend at one thread count, over full frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameRow {
    /// "scalar" or "packet".
    pub backend: &'static str,
    /// "bvh" or "none": the structure the renders used.
    pub accel: &'static str,
    /// Seconds to build it (median over the timed runs; not part of `seconds`).
    pub build_seconds: f64,
    pub threads: usize,
    /// Rays of one frame.
    pub rays: Rays,
    pub seconds: Summary,
    /// Scalar median time over this row's median time at the same thread count (1 for the
    /// scalar row); `null` when the other backend did not finish a run.
    pub speedup: Option<f64>,
}

/// One value of a sweep and its full-frame rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The value as tables and plots show it (`64`, `1920x1080`, `3`).
    pub label: String,
    /// The value on the plot's x axis (sphere count, pixel count, depth).
    pub x: f64,
    pub scene: SceneInfo,
    pub frames: Vec<FrameRow>,
}

/// A whole sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// "spheres", "size" or "depth".
    pub parameter: &'static str,
    pub points: Vec<SweepPoint>,
}

/// Everything a benchmark measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub raypack_version: &'static str,
    pub machine: Machine,
    /// The scene benchmarked, or the base of the sweeps.
    pub scene: SceneInfo,
    pub config: Config,
    /// What makes these figures mean something other than they seem (no AVX, a debug build,
    /// more threads than cores, a busy machine, backends that disagree).
    pub warnings: Vec<String>,
    /// Whether Ctrl-C stopped the benchmark; the figures are those of the runs that finished.
    pub interrupted: bool,
    /// The estimate [`Plan::check_budget`] made, and the time the benchmark really took.
    pub estimated_seconds: f64,
    pub elapsed_seconds: f64,
    /// Full-frame rows of the scene (empty when sweeping).
    pub frames: Vec<FrameRow>,
    /// Trace-only figures of the scene, on one thread (`null` when sweeping or skipped).
    pub replay: Option<Replay>,
    pub sweeps: Vec<SweepReport>,
}

/// A benchmark ready to run: the scenes made, the requests checked.
pub struct Plan {
    machine: Machine,
    name: String,
    scene: Scene,
    config: Config,
    sweeps: Vec<(&'static str, Vec<Point>)>,
}

/// The number of pixels a probe renders at most, to estimate the time of a full frame.
const PROBE_PIXELS: u64 = 128 * 128;

impl Plan {
    /// Makes the scenes of `sweeps` from `scene` (a sweep replaces the single-scene benchmark).
    pub fn new(name: &str, scene: Scene, config: Config, sweeps: &[Sweep]) -> Result<Plan, String> {
        let sweeps = sweeps
            .iter()
            .map(|sweep| Ok((sweep.parameter.name(), sweep.points(&scene, config.seed)?)))
            .collect::<Result<_, String>>()?;
        Ok(Plan {
            machine: Machine::detect(),
            name: name.to_string(),
            scene,
            config,
            sweeps,
        })
    }

    fn scenes(&self) -> Vec<&Scene> {
        if self.sweeps.is_empty() {
            vec![&self.scene]
        } else {
            self.sweeps
                .iter()
                .flat_map(|(_, points)| points.iter().map(|point| &point.scene))
                .collect()
        }
    }

    /// Timed and untimed runs in all, for the progress bar.
    pub fn steps(&self) -> u64 {
        let rounds = (self.config.warmup + self.config.runs) as u64;
        let frames = self.scenes().len() as u64 * self.config.threads.len() as u64 * rounds * 2;
        let replay = if self.replays() { 3 * rounds * 2 } else { 0 };
        frames + replay
    }

    fn replays(&self) -> bool {
        self.config.replay && self.sweeps.is_empty()
    }

    /// The predicted seconds of the whole benchmark: a probe of every scene at no more than
    /// 128x128 pixels (`PROBE_PIXELS`) on one thread, scaled by pixel count, divided among the threads
    /// that have a core each. Rays per pixel barely depend on the resolution (the probe sees
    /// the same view, sampled more coarsely), so the scaling holds well for a guard rail.
    pub fn estimate(&self) -> crate::Result<f64> {
        let rounds = (self.config.warmup + self.config.runs) as f64;
        let mut total = 0.0;
        for scene in self.scenes() {
            let frame = probe(scene, self.config.accel)?;
            let parallel: f64 = self
                .config
                .threads
                .iter()
                .map(|&t| 1.0 / t.min(self.machine.cores).max(1) as f64)
                .sum();
            total += rounds * frame * parallel;
            if self.replays() {
                // Recording walks the frame once; replay traces it without shading.
                total += frame + rounds * frame;
            }
        }
        Ok(total)
    }

    /// Refuses a benchmark estimated to take longer than `max_seconds`; returns the estimate.
    /// The error is the command-line usage kind: it names what to change.
    pub fn check_budget(&self, estimate: f64) -> Result<(), String> {
        let config = &self.config;
        if estimate <= config.max_seconds {
            return Ok(());
        }
        Err(format!(
            "{} timed run{} and {} warm-up{} of both backends at {} thread count{} over {} scene{} \
             would take about {} (estimated from a small render of each scene), more than \
             --max-seconds {}; lower --runs, --warmup or the image size, or raise --max-seconds",
            config.runs,
            plural(config.runs),
            config.warmup,
            plural(config.warmup),
            config.threads.len(),
            plural(config.threads.len()),
            self.scenes().len(),
            plural(self.scenes().len()),
            duration(estimate),
            config.max_seconds,
        ))
    }

    /// Runs the benchmark. `stop` (Ctrl-C) is checked between runs: when it is raised the
    /// report holds the runs that finished and `interrupted` is set.
    pub fn run(
        &self,
        estimated_seconds: f64,
        stop: &AtomicBool,
        progress: &mut Progress,
    ) -> crate::Result<Report> {
        let start = Instant::now();
        let mut report = Report {
            raypack_version: env!("CARGO_PKG_VERSION"),
            machine: self.machine.clone(),
            scene: SceneInfo::new(&self.name, &self.scene),
            config: self.config.clone(),
            warnings: warnings(&self.machine, &self.config),
            interrupted: false,
            estimated_seconds,
            elapsed_seconds: 0.0,
            frames: Vec::new(),
            replay: None,
            sweeps: Vec::new(),
        };
        for warning in &report.warnings {
            progress.note(&format!("warning: {warning}"));
        }
        if self.sweeps.is_empty() {
            report.frames = compare(&self.scene, "", &self.config, stop, progress)?;
            if self.replays() && !stop.load(Ordering::Relaxed) {
                progress.note("raypack bench: recording one frame's rays for the replay");
                let (bvh, _) = render::build(&self.scene, self.config.accel);
                let recording = replay::record(&self.scene, &bvh);
                let replayed = replay::replay(
                    &self.scene,
                    &bvh,
                    &recording,
                    self.config.warmup,
                    self.config.runs,
                    stop,
                    progress,
                );
                report.replay = Some(replayed);
            }
        }
        for (parameter, points) in &self.sweeps {
            let mut sweep = SweepReport {
                parameter,
                points: Vec::new(),
            };
            for point in points {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let what = format!("{parameter}={}, ", point.label);
                let frames = compare(&point.scene, &what, &self.config, stop, progress)?;
                sweep.points.push(SweepPoint {
                    label: point.label.clone(),
                    x: point.x,
                    scene: SceneInfo::new(&scene_name(parameter, point, &self.name), &point.scene),
                    frames,
                });
            }
            report.sweeps.push(sweep);
        }
        report.warnings.extend(disagreements(&report));
        report.interrupted = stop.load(Ordering::Relaxed);
        report.elapsed_seconds = start.elapsed().as_secs_f64();
        progress.finish();
        Ok(report)
    }
}

fn scene_name(parameter: &str, point: &Point, base: &str) -> String {
    if parameter == "spheres" {
        format!("random scene, {} spheres", point.label)
    } else {
        format!("{base}, {parameter} {}", point.label)
    }
}

/// Seconds of one single-threaded frame of `scene` with each backend, summed, from a render of
/// at most [`PROBE_PIXELS`] pixels with the same framing.
fn probe(scene: &Scene, accel: Accel) -> crate::Result<f64> {
    let pixels = scene.pixel_count();
    let scale = (PROBE_PIXELS as f64 / pixels as f64).sqrt().min(1.0);
    let side = |n: u32| ((f64::from(n) * scale).round() as u32).max(1);
    let (width, height) = (side(scene.render.width), side(scene.render.height));
    let small = scene.clone().with_overrides(&RenderOverrides {
        width: Some(width),
        height: Some(height),
        recursion_depth: None,
    });
    // The faster of two renders: the first pays for cold caches and page faults, which a
    // small render magnifies, and the benchmark's own warm-up runs do not see.
    let seconds = render::with_threads(1, || {
        Backend::ALL
            .map(|backend| {
                (0..2)
                    .map(|_| {
                        let (_, stats) = render::render(&small, backend, accel);
                        (stats.elapsed + stats.accel.build).as_secs_f64()
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .iter()
            .sum::<f64>()
    })?;
    Ok(seconds * pixels as f64 / (u64::from(width) * u64::from(height)) as f64)
}

/// The full-frame comparison of `scene` at every thread count: warm-ups, then timed runs,
/// alternating the backends run by run.
fn compare(
    scene: &Scene,
    what: &str,
    config: &Config,
    stop: &AtomicBool,
    progress: &mut Progress,
) -> crate::Result<Vec<FrameRow>> {
    let mut rows = Vec::new();
    for &threads in &config.threads {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let measured = render::with_threads(threads, || {
            let mut seconds = Backend::ALL.map(|_| Vec::new());
            let mut builds = Backend::ALL.map(|_| Vec::new());
            let mut rays = Backend::ALL.map(|_| RayCounts::default());
            let mut accel = config.accel.resolve(scene.spheres.len());
            'rounds: for round in 0..config.warmup + config.runs {
                let timed = round >= config.warmup;
                for (backend, ((samples, counts), build)) in Backend::ALL
                    .into_iter()
                    .zip(seconds.iter_mut().zip(&mut rays).zip(&mut builds))
                {
                    if stop.load(Ordering::Relaxed) {
                        break 'rounds;
                    }
                    let (_, stats) = render::render(scene, backend, config.accel);
                    let elapsed = stats.elapsed.as_secs_f64();
                    accel = stats.accel.accel;
                    let label = format!(
                        "{what}{}, {threads} thread{}",
                        backend.name(),
                        plural(threads)
                    );
                    progress.step(&label, elapsed, timed);
                    if timed {
                        samples.push(elapsed);
                        build.push(stats.accel.build.as_secs_f64());
                        *counts = stats.rays;
                    }
                }
            }
            (seconds, builds, rays, accel)
        })?;
        let (seconds, builds, rays, accel) = measured;
        let mut pair: Vec<FrameRow> = Backend::ALL
            .into_iter()
            .zip(seconds.iter().zip(rays).zip(&builds))
            .filter_map(|(backend, ((samples, counts), build))| {
                Some(FrameRow {
                    backend: backend.name(),
                    accel: accel.name(),
                    build_seconds: Summary::of(build, 0)?.median_seconds,
                    threads,
                    rays: counts.into(),
                    seconds: Summary::of(samples, counts.total())?,
                    speedup: None,
                })
            })
            .collect();
        if let [scalar, packet] = pair.as_mut_slice() {
            scalar.speedup = Some(1.0);
            packet.speedup =
                Some(scalar.seconds.median_seconds / packet.seconds.median_seconds.max(1e-12));
        }
        rows.extend(pair);
    }
    Ok(rows)
}

/// Warnings known before anything runs.
fn warnings(machine: &Machine, config: &Config) -> Vec<String> {
    let mut warnings = Vec::new();
    if !machine.native_width {
        warnings.push(format!(
            "this build lacks AVX: f32x8 is {}, so the packet figures compare 2x4 lanes, \
             not 8, against scalar; build with RUSTFLAGS=\"-C target-cpu=native\" on an AVX \
             machine for the real comparison",
            machine.instruction_set
        ));
    }
    if machine.profile == "debug" {
        warnings.push(
            "a debug build: timings say little about release performance; use cargo run --release"
                .into(),
        );
    }
    if let Some(&most) = config.threads.iter().max() {
        if most > machine.cores {
            warnings.push(format!(
                "{most} threads on {} cores: threads share cores, so that row measures \
                 oversubscription",
                machine.cores
            ));
        }
    }
    if let Some(load) = machine.load_average.filter(|&load| load >= 0.5) {
        warnings.push(format!(
            "the machine was busy when the benchmark started (load average {load:.2} on {} \
             cores): expect noisy timings, and read the spread",
            machine.cores
        ));
    }
    warnings
}

/// Warnings about results that should be equal between backends and are not: a bug, not noise.
fn disagreements(report: &Report) -> Vec<String> {
    let frames = report
        .sweeps
        .iter()
        .flat_map(|sweep| sweep.points.iter().map(|point| point.frames.as_slice()))
        .chain([report.frames.as_slice()]);
    let mut warnings = Vec::new();
    for rows in frames {
        for pair in rows.chunks(2) {
            if let [scalar, packet] = pair {
                if scalar.rays != packet.rays {
                    warnings.push(format!(
                        "at {} thread{} the backends traced different rays ({:?} against {:?})",
                        scalar.threads,
                        plural(scalar.threads),
                        scalar.rays,
                        packet.rays
                    ));
                }
            }
        }
    }
    let replayed = report.replay.iter().flat_map(|replay| &replay.kinds);
    for kind in replayed.filter(|kind| !kind.hits_agree) {
        warnings.push(format!(
            "replay: the backends found different hits for {} rays",
            kind.kind
        ));
    }
    warnings
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

/// `42 s`, `3.5 min`, `2.1 h`.
fn duration(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.0} s")
    } else if seconds < 7200.0 {
        format!("{:.1} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::random::random_scene;

    fn config() -> Config {
        Config {
            threads: vec![1],
            runs: 2,
            warmup: 1,
            max_seconds: 60.0,
            seed: 1,
            replay: true,
            accel: Accel::Auto,
        }
    }

    #[test]
    fn threads_lists() {
        assert_eq!(parse_threads("1,2, 4"), Ok(vec![1, 2, 4]));
        assert!(parse_threads("0,x")
            .unwrap_err()
            .contains("\"0\" is not a thread count"));
        assert!(parse_threads("1,x")
            .unwrap_err()
            .contains("\"x\" is not a thread count"));
        assert!(parse_threads("").unwrap_err().contains("\"\" is not"));
        assert!(parse_threads("2,2")
            .unwrap_err()
            .contains("2 is given twice"));
        assert_eq!(default_threads(1), [1]);
        assert_eq!(default_threads(8), [1, 8]);
    }

    #[test]
    fn summaries() {
        let summary = Summary::of(&[3.0, 1.0, 2.0, 10.0], 4_000_000).unwrap();
        assert_eq!(
            (
                summary.min_seconds,
                summary.median_seconds,
                summary.max_seconds
            ),
            (1.0, 2.5, 10.0)
        );
        assert_eq!(summary.spread_percent, 900.0);
        assert_eq!(summary.mrays_per_s, 1.6);
        assert_eq!(
            summary.samples,
            [3.0, 1.0, 2.0, 10.0],
            "in the order they ran"
        );
        assert!(Summary::of(&[], 1).is_none());
    }

    #[test]
    fn a_tiny_benchmark_runs_both_backends_and_the_replay() {
        let plan = Plan::new("tiny", random_scene(2, 12, 16, 8, 2), config(), &[]).unwrap();
        let estimate = plan.estimate().unwrap();
        assert!(estimate > 0.0 && estimate < 1.0, "{estimate}");
        let report = plan
            .run(estimate, &AtomicBool::new(false), &mut Progress::quiet())
            .unwrap();
        assert_eq!(report.frames.len(), 2);
        assert_eq!(report.frames[0].rays, report.frames[1].rays);
        assert_eq!(report.frames[1].seconds.runs, 2);
        let replay = report.replay.unwrap();
        assert_eq!(replay.rays, report.frames[0].rays);
        assert!(replay.kinds.iter().all(|kind| kind.hits_agree));
        assert!(!report.interrupted);
    }

    #[test]
    fn a_raised_stop_flag_leaves_an_empty_interrupted_report() {
        let plan = Plan::new("tiny", random_scene(2, 4, 8, 8, 1), config(), &[]).unwrap();
        let report = plan
            .run(0.0, &AtomicBool::new(true), &mut Progress::quiet())
            .unwrap();
        assert!(report.interrupted && report.frames.is_empty() && report.replay.is_none());
    }

    #[test]
    fn the_budget_refuses_what_would_not_fit() {
        let config = Config {
            runs: 1_000_000,
            max_seconds: 1.0,
            ..config()
        };
        let plan = Plan::new("tiny", random_scene(2, 4, 64, 64, 1), config, &[]).unwrap();
        let estimate = plan.estimate().unwrap();
        let error = plan.check_budget(estimate).unwrap_err();
        assert!(error.contains("more than --max-seconds 1"), "{error}");
        assert!(plan.check_budget(0.5).is_ok());
    }

    #[test]
    fn a_sweep_replaces_the_single_scene() {
        let sweeps = [sweep::parse("depth=0..1").unwrap()];
        let plan = Plan::new("tiny", random_scene(2, 6, 8, 4, 3), config(), &sweeps).unwrap();
        let report = plan
            .run(0.0, &AtomicBool::new(false), &mut Progress::quiet())
            .unwrap();
        assert!(report.frames.is_empty() && report.replay.is_none());
        let points = &report.sweeps[0].points;
        assert_eq!(points.len(), 2);
        assert_eq!(points[1].scene.recursion_depth, 1);
        assert_eq!(points[0].frames[0].rays.reflection, 0);
    }
}
