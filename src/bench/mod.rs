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
//! Before anything is timed, [`Plan::estimate`] renders small copies of every scene to predict
//! each series' frame ([`schedule`]): a series (a backend through an acceleration structure)
//! whose single-thread frame would take longer than the frame budget is left out from that
//! scene on, and a benchmark whose whole predicted time is over its budget is refused in a few
//! seconds instead of running for hours ([`Plan::check_budget`]).
//!
//! The figures are a [`Report`]: printed as Markdown tables by [`report`], and serialised as
//! JSON with the field names documented on each type.

pub mod plot;
pub mod progress;
pub mod replay;
pub mod report;
pub mod schedule;
pub mod sweep;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use crate::render::{self, Accel, Backend, RayCounts, RenderOptions, MAX_THREADS};
use crate::scene::Scene;
use progress::Progress;
use replay::Replay;
use schedule::{Lineup, Measure, Series, Skipped};
use sweep::{Layout, Point, Sweep};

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
    /// The acceleration structures to measure, each with both backends (`auto` resolves per
    /// scene; two that resolve alike are measured once).
    #[serde(serialize_with = "serialize_accels")]
    pub accels: Vec<Accel>,
    /// The layout of a sphere sweep's scenes: "random" or "field".
    #[serde(serialize_with = "serialize_layout")]
    pub layout: Layout,
    /// The frame budget: a series whose single-thread frame (build included) is predicted to
    /// take longer is left out from that scene on.
    pub max_frame_seconds: f64,
}

fn serialize_accels<S: serde::Serializer>(
    accels: &[Accel],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serializer.collect_seq(accels.iter().map(|accel| accel.name()))
}

fn serialize_layout<S: serde::Serializer>(
    layout: &Layout,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(layout.name())
}

/// Parses `--accel`: a comma-separated list of `auto`, `bvh` and `none`.
pub fn parse_accels(list: &str) -> Result<Vec<Accel>, String> {
    let accel = |item: &str| Accel::ALL.into_iter().find(|accel| accel.name() == item);
    parse_list(
        "--accel",
        list,
        accel,
        "an acceleration structure (auto, bvh or none)",
    )
}

/// Parses `--threads`: a comma-separated list of thread counts, each at least 1.
pub fn parse_threads(list: &str) -> Result<Vec<usize>, String> {
    let count = |item: &str| {
        let count = item.parse::<usize>().ok();
        count.filter(|n| (1..=MAX_THREADS).contains(n))
    };
    let allowed = format!("a thread count (a whole number from 1 to {MAX_THREADS})");
    parse_list("--threads", list, count, &allowed)
}

/// The values of `option`'s comma-separated `list`, each parsed by `item` and given once; an
/// item `item` refuses is named in the error, with what is `allowed`.
fn parse_list<T: PartialEq>(
    option: &str,
    list: &str,
    item: impl Fn(&str) -> Option<T>,
    allowed: &str,
) -> Result<Vec<T>, String> {
    let mut values = Vec::new();
    for text in list.split(',').map(str::trim) {
        let value =
            item(text).ok_or_else(|| format!("{option} {list:?}: {text:?} is not {allowed}"))?;
        if values.contains(&value) {
            return Err(format!("{option} {list:?}: {text} is given twice"));
        }
        values.push(value);
    }
    Ok(values)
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
    /// The SIMD instruction set the packet lanes (`F32xN`) compile to in this build.
    pub instruction_set: &'static str,
    /// Whether a packet's lanes are one native register (false: two SSE halves or emulated).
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

/// One backend through one structure at one thread count, over full frames.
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
    /// Scalar median time over this row's median time, through the same structure at the same
    /// thread count (1 for the scalar row); `null` when the scalar backend did not run (left out
    /// over the frame budget, or interrupted).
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
    /// The series left out of this point over the frame budget.
    pub skipped: Vec<Skipped>,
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
    /// The scene's series left out over the frame budget (empty when sweeping).
    pub skipped: Vec<Skipped>,
    /// Which series were left out over the frame budget, and from where, in words.
    pub notes: Vec<String>,
    /// Trace-only figures of the scene, on one thread, through the first structure whose two
    /// backends both run (`null` when sweeping or skipped).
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

/// What a benchmark will run, decided by [`Plan::estimate`] before anything is timed: the
/// lineup of every scene (the one scene, or every sweep's points in order) and the predicted
/// seconds of the whole.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    lineups: Vec<Lineup>,
    pub seconds: f64,
}

impl Plan {
    /// Makes the scenes of `sweeps` from `scene` (a sweep replaces the single-scene benchmark).
    pub fn new(name: &str, scene: Scene, config: Config, sweeps: &[Sweep]) -> Result<Plan, String> {
        let sweeps = sweeps
            .iter()
            .map(|sweep| {
                let points = sweep.points(&scene, config.seed, config.layout)?;
                Ok((sweep.parameter.name(), points))
            })
            .collect::<Result<_, String>>()?;
        Ok(Plan {
            machine: Machine::detect(),
            name: name.to_string(),
            scene,
            config,
            sweeps,
        })
    }

    /// The scenes, in the groups along which a series' figures carry over: each sweep's points,
    /// or the one scene.
    fn scene_groups(&self) -> Vec<Vec<&Scene>> {
        if self.sweeps.is_empty() {
            vec![vec![&self.scene]]
        } else {
            self.sweeps
                .iter()
                .map(|(_, points)| points.iter().map(|point| &point.scene).collect())
                .collect()
        }
    }

    /// Timed and untimed runs in all, for the progress bar.
    pub fn steps(&self, schedule: &Schedule) -> u64 {
        let rounds = (self.config.warmup + self.config.runs) as u64;
        let series: u64 = schedule.lineups.iter().map(|l| l.runs.len() as u64).sum();
        let frames = series * self.config.threads.len() as u64 * rounds;
        // Each ray kind through each backend: the rounds, then one pass counting tests.
        let replay = match self.replayed(schedule.lineups.first()) {
            Some(_) => 3 * (rounds + 1) * 2,
            None => 0,
        };
        frames + replay
    }

    /// The structure the trace-only replay goes through: the first of `lineup` (the single
    /// scene's) with both backends running; `None` when sweeping or without a replay.
    fn replayed(&self, lineup: Option<&Lineup>) -> Option<Accel> {
        let lineup = lineup.filter(|_| self.config.replay && self.sweeps.is_empty())?;
        let runs = |series: Series| lineup.runs.iter().any(|&(s, _)| s == series);
        lineup.runs.iter().map(|(s, _)| s.accel).find(|&accel| {
            Backend::ALL
                .into_iter()
                .all(|backend| runs(Series { backend, accel }))
        })
    }

    /// The schedule of the benchmark: every series' single-thread frame predicted on every
    /// scene by small renders ([`schedule::plan`]), those over `--max-frame-seconds` left out,
    /// and the whole benchmark's predicted seconds, the frames divided among the threads that
    /// have a core each. Rays per pixel barely depend on the resolution (a probe sees the same
    /// view, sampled more coarsely), so the scaling holds well for a guard rail.
    pub fn estimate(&self) -> crate::Result<Schedule> {
        self.schedule(&mut schedule::probe)
    }

    fn schedule(&self, measure: &mut Measure) -> crate::Result<Schedule> {
        let config = &self.config;
        let mut lineups = Vec::new();
        for scenes in self.scene_groups() {
            let budget = config.max_frame_seconds;
            lineups.extend(schedule::plan(&scenes, &config.accels, budget, measure)?);
        }
        let rounds = (config.warmup + config.runs) as f64;
        let parallel: f64 = config
            .threads
            .iter()
            .map(|&t| 1.0 / t.min(self.machine.cores).max(1) as f64)
            .sum();
        let mut seconds = 0.0;
        for lineup in &lineups {
            let frames = lineup.runs.iter().map(|(_, frame)| frame.seconds());
            seconds += rounds * parallel * frames.sum::<f64>();
        }
        if let Some(accel) = self.replayed(lineups.first()) {
            // Recording walks the frame once; replay traces it without shading, in the rounds
            // and once more counting tests.
            let through = lineups[0].runs.iter().filter(|(s, _)| s.accel == accel);
            seconds += (2.0 + rounds) * through.map(|(_, frame)| frame.seconds()).sum::<f64>();
        }
        Ok(Schedule { lineups, seconds })
    }

    /// Refuses a benchmark whose `schedule` is predicted to take longer than `max_seconds`.
    /// The error is the command-line usage kind: it names what to change.
    pub fn check_budget(&self, schedule: &Schedule) -> Result<(), String> {
        let config = &self.config;
        if schedule.seconds <= config.max_seconds {
            return Ok(());
        }
        let series: usize = schedule.lineups.iter().map(|l| l.runs.len()).sum();
        Err(format!(
            "{} timed run{} and {} warm-up{} of {} series (a backend through a structure, over \
             every scene) at {} thread count{} would take about {} (estimated from small renders \
             of each scene), more than --max-seconds {}; lower --runs, --warmup, the image size \
             or --max-frame-seconds, or raise --max-seconds",
            config.runs,
            plural(config.runs),
            config.warmup,
            plural(config.warmup),
            series,
            config.threads.len(),
            plural(config.threads.len()),
            duration(schedule.seconds),
            config.max_seconds,
        ))
    }

    /// Runs the benchmark `schedule` lays out. `stop` (Ctrl-C) is checked between runs: when it
    /// is raised the report holds the runs that finished and `interrupted` is set.
    pub fn run(
        &self,
        schedule: &Schedule,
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
            estimated_seconds: schedule.seconds,
            elapsed_seconds: 0.0,
            frames: Vec::new(),
            skipped: Vec::new(),
            notes: Vec::new(),
            replay: None,
            sweeps: Vec::new(),
        };
        for warning in &report.warnings {
            progress.note(&format!("warning: {warning}"));
        }
        report.notes = self.notes(schedule);
        for note in &report.notes {
            progress.note(&format!("note: {note}"));
        }
        let mut lineups = schedule.lineups.iter();
        if self.sweeps.is_empty() {
            let lineup = lineups.next().expect("a lineup per scene");
            report.skipped = lineup.skipped.clone();
            report.frames = compare(&self.scene, "", lineup, &self.config, stop, progress)?;
            if let Some(accel) = self.replayed(Some(lineup)) {
                if !stop.load(Ordering::Relaxed) {
                    progress.note("raypack bench: recording one frame's rays for the replay");
                    let (bvh, _) = render::build(&self.scene, accel);
                    let recording = replay::record(&self.scene, &bvh);
                    let config = &self.config;
                    let replayed = replay::replay(
                        &self.scene,
                        &bvh,
                        accel,
                        &recording,
                        config,
                        stop,
                        progress,
                    );
                    report.replay = Some(replayed);
                }
            }
        }
        for (parameter, points) in &self.sweeps {
            let mut sweep = SweepReport {
                parameter,
                points: Vec::new(),
            };
            for (point, lineup) in points.iter().zip(lineups.by_ref()) {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let what = format!("{parameter}={}, ", point.label);
                let frames = compare(&point.scene, &what, lineup, &self.config, stop, progress)?;
                let name = scene_name(parameter, point, &self.config, &self.name);
                sweep.points.push(SweepPoint {
                    label: point.label.clone(),
                    x: point.x,
                    scene: SceneInfo::new(&name, &point.scene),
                    frames,
                    skipped: lineup.skipped.clone(),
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

    /// A note for each series `schedule` leaves out over the frame budget, where it is first
    /// left out: the scene, or the point of a sweep from which it is.
    fn notes(&self, schedule: &Schedule) -> Vec<String> {
        let groups: Vec<Vec<String>> = if self.sweeps.is_empty() {
            vec![vec![String::new()]]
        } else {
            let labels = |(parameter, points): &(&str, Vec<Point>)| {
                let label = |point: &Point| format!("{parameter}={}", point.label);
                points.iter().map(label).collect()
            };
            self.sweeps.iter().map(labels).collect()
        };
        let mut lineups = schedule.lineups.iter();
        let mut notes = Vec::new();
        for labels in groups {
            let mut before: &[Skipped] = &[];
            for (label, lineup) in labels.iter().zip(lineups.by_ref()) {
                let new = lineup.skipped.iter().filter(|skipped| {
                    let same =
                        |s: &Skipped| (s.backend, s.accel) == (skipped.backend, skipped.accel);
                    !before.iter().any(same)
                });
                for skipped in new {
                    let (where_, from) = if label.is_empty() {
                        (String::new(), "")
                    } else {
                        (format!("{label}: "), " from here on")
                    };
                    notes.push(format!(
                        "{where_}{}, {} left out{from}: a single-thread frame is predicted to \
                         take {}, over --max-frame-seconds {}",
                        skipped.backend,
                        skipped.accel,
                        duration(skipped.predicted_seconds),
                        self.config.max_frame_seconds
                    ));
                }
                before = &lineup.skipped;
            }
        }
        let replay_asked = self.config.replay && self.sweeps.is_empty();
        if replay_asked && self.replayed(schedule.lineups.first()).is_none() {
            notes.push(
                "no trace-only replay: no structure has both backends within the frame budget"
                    .into(),
            );
        }
        notes
    }
}

fn scene_name(parameter: &str, point: &Point, config: &Config, base: &str) -> String {
    if parameter == "spheres" {
        format!("{} scene, {} spheres", config.layout.name(), point.label)
    } else {
        format!("{base}, {parameter} {}", point.label)
    }
}

/// The full-frame comparison of `scene` at every thread count, for the series of `lineup` that
/// run: warm-ups, then timed runs, alternating the series run by run.
fn compare(
    scene: &Scene,
    what: &str,
    lineup: &Lineup,
    config: &Config,
    stop: &AtomicBool,
    progress: &mut Progress,
) -> crate::Result<Vec<FrameRow>> {
    let series: Vec<Series> = lineup.runs.iter().map(|&(series, _)| series).collect();
    let mut rows = Vec::new();
    for &threads in &config.threads {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        // Per series: trace seconds and build seconds of the timed runs, and the rays.
        let measured = render::with_threads(threads, || {
            let mut samples = vec![(Vec::new(), Vec::new(), RayCounts::default()); series.len()];
            'rounds: for round in 0..config.warmup + config.runs {
                let timed = round >= config.warmup;
                for (series, (seconds, builds, rays)) in series.iter().zip(&mut samples) {
                    if stop.load(Ordering::Relaxed) {
                        break 'rounds;
                    }
                    let options = RenderOptions::new(series.backend, series.accel);
                    let stats = render::render(scene, &options)?.stats;
                    let elapsed = stats.elapsed.as_secs_f64();
                    let label = format!(
                        "{what}{}, {threads} thread{}",
                        series.name(),
                        plural(threads)
                    );
                    progress.step(&label, elapsed, timed);
                    if timed {
                        seconds.push(elapsed);
                        builds.push(stats.accel.build.as_secs_f64());
                        *rays = stats.rays;
                    }
                }
            }
            Ok::<_, crate::Error>(samples)
        })??;
        let mut group: Vec<FrameRow> = series
            .iter()
            .zip(measured)
            .filter_map(|(series, (seconds, builds, counts))| {
                Some(FrameRow {
                    backend: series.backend.name(),
                    accel: series.accel.name(),
                    build_seconds: Summary::of(&builds, 0)?.median_seconds,
                    threads,
                    rays: counts.into(),
                    seconds: Summary::of(&seconds, counts.total())?,
                    speedup: None,
                })
            })
            .collect();
        let medians: Vec<(&str, &str, f64)> = group
            .iter()
            .map(|row| (row.backend, row.accel, row.seconds.median_seconds))
            .collect();
        for row in &mut group {
            let scalar = medians
                .iter()
                .find(|&&(backend, accel, _)| backend == "scalar" && accel == row.accel);
            row.speedup =
                scalar.map(|&(_, _, median)| median / row.seconds.median_seconds.max(1e-12));
        }
        rows.extend(group);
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
    // Every series traces the same rays: the image does not depend on the backend, the
    // structure or the thread count.
    for rows in frames {
        let Some(first) = rows.first() else { continue };
        for row in rows.iter().filter(|row| row.rays != first.rays) {
            warnings.push(format!(
                "{}, {} at {} thread{} traced different rays from {}, {} at {} ({:?} against {:?})",
                row.backend,
                row.accel,
                row.threads,
                plural(row.threads),
                first.backend,
                first.accel,
                first.threads,
                row.rays,
                first.rays
            ));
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

/// `0.042 s`, `42 s`, `3.5 min`, `2.1 h`.
fn duration(seconds: f64) -> String {
    if seconds < 1.0 {
        format!("{seconds:.3} s")
    } else if seconds < 120.0 {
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
            accels: vec![Accel::Auto],
            layout: Layout::Random,
            max_frame_seconds: 10.0,
        }
    }

    #[test]
    fn accel_lists() {
        assert_eq!(parse_accels("bvh, none"), Ok(vec![Accel::Bvh, Accel::None]));
        assert_eq!(parse_accels("auto"), Ok(vec![Accel::Auto]));
        let error = parse_accels("bvh,fast").unwrap_err();
        assert_eq!(
            error,
            "--accel \"bvh,fast\": \"fast\" is not an acceleration structure (auto, bvh or none)"
        );
        assert!(parse_accels("bvh,").unwrap_err().contains("\"\" is not"));
        assert!(parse_accels("none,bvh,none")
            .unwrap_err()
            .contains("none is given twice"));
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
        let schedule = plan.estimate().unwrap();
        assert!(
            schedule.seconds > 0.0 && schedule.seconds < 1.0,
            "{schedule:?}"
        );
        let report = plan
            .run(&schedule, &AtomicBool::new(false), &mut Progress::quiet())
            .unwrap();
        assert_eq!(report.frames.len(), 2);
        assert!(report.skipped.is_empty() && report.notes.is_empty());
        assert_eq!(report.frames[0].rays, report.frames[1].rays);
        assert_eq!(report.frames[1].seconds.runs, 2);
        let replay = report.replay.unwrap();
        assert_eq!(replay.rays, report.frames[0].rays);
        assert_eq!(replay.accel, "none", "auto, 12 spheres");
        assert!(replay.kinds.iter().all(|kind| kind.hits_agree));
        assert!(!report.interrupted);
    }

    #[test]
    fn a_raised_stop_flag_leaves_an_empty_interrupted_report() {
        let plan = Plan::new("tiny", random_scene(2, 4, 8, 8, 1), config(), &[]).unwrap();
        let schedule = plan.estimate().unwrap();
        let report = plan
            .run(&schedule, &AtomicBool::new(true), &mut Progress::quiet())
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
        let schedule = plan.estimate().unwrap();
        let error = plan.check_budget(&schedule).unwrap_err();
        assert!(error.contains("more than --max-seconds 1"), "{error}");
        let shorter = Schedule {
            seconds: 0.5,
            ..schedule
        };
        assert!(plan.check_budget(&shorter).is_ok());
    }

    #[test]
    fn a_sweep_replaces_the_single_scene() {
        let sweeps = [sweep::parse("depth=0..1").unwrap()];
        let plan = Plan::new("tiny", random_scene(2, 6, 8, 4, 3), config(), &sweeps).unwrap();
        let schedule = plan.estimate().unwrap();
        let report = plan
            .run(&schedule, &AtomicBool::new(false), &mut Progress::quiet())
            .unwrap();
        assert!(report.frames.is_empty() && report.replay.is_none());
        let points = &report.sweeps[0].points;
        assert_eq!(points.len(), 2);
        assert_eq!(points[1].scene.recursion_depth, 1);
        assert_eq!(points[0].frames[0].rays.reflection, 0);
    }

    /// The run follows the schedule: what the predictions leave out is not rendered, and the
    /// report says so. (The predictions come from a model, not from the clock.)
    #[test]
    fn a_sweep_runs_what_its_schedule_keeps() {
        let config = Config {
            accels: vec![Accel::Bvh, Accel::None],
            layout: Layout::Field,
            max_frame_seconds: 1.0,
            ..config()
        };
        let sweeps = [sweep::parse("spheres=2,20,200").unwrap()];
        let plan = Plan::new("tiny", random_scene(0, 0, 8, 4, 1), config, &sweeps).unwrap();
        // The plain loop: 0.1 s per sphere, so over the budget from 20 spheres; the BVH: 0.1 s.
        let mut model = |scene: &Scene, series: Series, _pixels: u64, _renders: usize| {
            let spheres = scene.spheres.len() as f64;
            let trace = if series.accel == Accel::None {
                0.1 * spheres
            } else {
                0.1
            };
            Ok(schedule::Frame { trace, build: 0.0 })
        };
        let schedule = plan.schedule(&mut model).unwrap();
        // 3 points x (warm-up + 2 runs) x 1 thread: the BVH's two series at each point, the
        // plain loop's at the first.
        assert!(
            (schedule.seconds - 3.0 * (3.0 * 0.2) - 3.0 * 0.4).abs() < 1e-9,
            "{schedule:?}"
        );
        assert_eq!(plan.steps(&schedule), 3 * 3 * 2 + 3 * 2);
        let report = plan
            .run(&schedule, &AtomicBool::new(false), &mut Progress::quiet())
            .unwrap();
        let points = &report.sweeps[0].points;
        let series = |point: &SweepPoint| -> Vec<String> {
            point
                .frames
                .iter()
                .map(|r| format!("{}, {}", r.backend, r.accel))
                .collect()
        };
        assert_eq!(
            series(&points[0]),
            ["scalar, bvh", "packet, bvh", "scalar, none", "packet, none"]
        );
        assert_eq!(series(&points[1]), ["scalar, bvh", "packet, bvh"]);
        assert_eq!(series(&points[2]), series(&points[1]));
        let skipped: Vec<_> = points[2]
            .skipped
            .iter()
            .map(|s| (s.backend, s.accel))
            .collect();
        assert_eq!(skipped, [("scalar", "none"), ("packet", "none")]);
        assert_eq!(points[1].scene.name, "field scene, 20 spheres");
        assert_eq!(
            report.notes,
            [
                "spheres=20: scalar, none left out from here on: a single-thread frame is \
                 predicted to take 2 s, over --max-frame-seconds 1",
                "spheres=20: packet, none left out from here on: a single-thread frame is \
                 predicted to take 2 s, over --max-frame-seconds 1",
            ]
        );
        // The speedup compares packet with scalar through the same structure.
        for row in &points[0].frames {
            let scalar = points[0]
                .frames
                .iter()
                .find(|r| r.backend == "scalar" && r.accel == row.accel)
                .unwrap();
            let expected = scalar.seconds.median_seconds / row.seconds.median_seconds;
            assert_eq!(row.speedup, Some(expected));
        }
    }
}
