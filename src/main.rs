//! The `raypack` command line: parse, run, map the outcome to an exit code.

use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use raypack::batch::{self, FrameSpec, Input, Job, OutputPattern, Rendered, Shard, Stop};
use raypack::bench::{self, progress::Progress, sweep};
use raypack::film;
use raypack::render::{self, Backend, RenderStats};
use raypack::scene::{self, Animation, RenderOverrides, Scene};

const EXIT_CODES: &str = "Exit codes: 0 success, 1 failure (I/O, or `diff` over its limits), \
2 usage error, 3 invalid scene (nothing is traced or written; with --keep-going, the other \
scenes are), 130 / 143 stopped by SIGINT / SIGTERM (finished images are kept; rerun with \
--skip-existing; `bench` prints what finished).";

/// The name and `{scene}` of the scene rendered when none is given.
const BUILT_IN: (&str, &str) = ("<built-in raytracer-05>", "raytracer-05");

#[derive(Parser)]
#[command(
    name = "raypack",
    version = version(),
    about = "A throughput raytracer for Computer Graphics From Scratch: scalar reference and 8-wide SIMD packet backends",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render scenes or animations (the book's reflections demo when none is given) to PNG or PPM.
    #[command(after_help = EXIT_CODES)]
    Render(RenderArgs),
    /// Validate scene files without rendering them.
    #[command(after_help = EXIT_CODES)]
    Check {
        /// Scene files (TOML).
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
    },
    /// Compare two images pixel by pixel.
    #[command(after_help = EXIT_CODES)]
    Diff(DiffArgs),
    /// Time the packet backend against the scalar one: full frames, trace-only replays per ray
    /// kind, or sweeps over sphere count, image size or depth.
    #[command(after_help = EXIT_CODES)]
    Bench(BenchArgs),
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene files (TOML); default: the built-in copy of scenes/book/raytracer-05.toml.
    scenes: Vec<PathBuf>,
    /// Output image, or a pattern for many: {scene} is the scene file's stem, {frame} the frame
    /// index, {frame:04} the same zero-padded; the format comes from the extension (.png, .ppm).
    #[arg(short, long, default_value = "render.png", value_parser = OutputPattern::parse)]
    output: OutputPattern,
    /// Frames of animated scenes to render: 7, 0-99, 0-99:5, 1,3,7-20:2 (default: all).
    #[arg(long, value_name = "SPEC", value_parser = FrameSpec::parse)]
    frames: Option<FrameSpec>,
    /// Render only shard K of N (0-based): every N-th image of the batch, starting at the K-th.
    #[arg(long, value_name = "K/N", value_parser = str::parse::<Shard>)]
    shard: Option<Shard>,
    /// Skip images whose output file exists (a rerun of a stopped batch renders the rest).
    #[arg(long)]
    skip_existing: bool,
    /// Render the valid scenes when some are invalid, and go on after a failed write; the exit
    /// code still reports the failure.
    #[arg(long)]
    keep_going: bool,
    /// Image width in pixels, replacing the scene's.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SIDE)))]
    width: Option<u32>,
    /// Image height in pixels, replacing the scene's.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SIDE)))]
    height: Option<u32>,
    /// Reflection depth, replacing the scene's recursion_depth.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=i64::from(scene::MAX_RECURSION_DEPTH)))]
    depth: Option<u32>,
    /// Worker threads; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Tracing backend.
    #[arg(long, value_enum, default_value_t = BackendArg::Packet)]
    backend: BackendArg,
    /// Print the figures of each image on stdout in this format.
    #[arg(long, value_enum)]
    stats: Option<StatsFormat>,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Scene file (TOML); default: the built-in copy of scenes/book/raytracer-05.toml.
    scene: Option<PathBuf>,
    /// Image width in pixels, replacing the scene's.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SIDE)))]
    width: Option<u32>,
    /// Image height in pixels, replacing the scene's.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SIDE)))]
    height: Option<u32>,
    /// Reflection depth, replacing the scene's recursion_depth.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=i64::from(scene::MAX_RECURSION_DEPTH)))]
    depth: Option<u32>,
    /// Thread counts to measure, comma-separated (e.g. 1,2,4); default: 1 and one per core.
    #[arg(long, value_name = "LIST")]
    threads: Option<String>,
    /// Timed runs per backend and thread count.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    runs: u64,
    /// Untimed runs per backend and thread count before the timed ones.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(0..=1_000_000_000))]
    warmup: u64,
    /// Refuse to start when the benchmark is estimated to take longer than this.
    #[arg(long, default_value_t = 300.0, value_name = "SECONDS", value_parser = positive_seconds)]
    max_seconds: f64,
    /// Sweep a parameter instead of timing one scene: spheres=4,16,64 (seeded random scenes),
    /// size=640x360,1920x1080 (or bare widths, keeping the aspect), depth=0..5. Repeatable.
    #[arg(long, value_name = "SPEC")]
    sweep: Vec<String>,
    /// Seed of the random scenes of a sphere sweep.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Skip the trace-only replay (it keeps one frame's rays in memory).
    #[arg(long)]
    no_replay: bool,
    /// Write every figure as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write each sweep's plot as SVG to FILE (several sweeps: FILE-spheres.svg, ...).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(seconds) if seconds > 0.0 && seconds.is_finite() => Ok(seconds),
        _ => Err(format!("{text:?} is not a positive number of seconds")),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    /// The one-ray-at-a-time reference.
    Scalar,
    /// 8 rays per SIMD packet; the same image, byte for byte.
    Packet,
}

impl From<BackendArg> for Backend {
    fn from(arg: BackendArg) -> Backend {
        match arg {
            BackendArg::Scalar => Backend::Scalar,
            BackendArg::Packet => Backend::Packet,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum StatsFormat {
    /// One JSON object per image.
    Json,
}

#[derive(clap::Args)]
struct DiffArgs {
    a: PathBuf,
    b: PathBuf,
    /// Write an image of where they differ (black = equal, blue = 1 level, red to white = more).
    #[arg(long)]
    heatmap: Option<PathBuf>,
    /// Exit 1 if any channel differs by more than N levels.
    #[arg(long, value_name = "N")]
    max_diff: Option<u8>,
    /// Exit 1 if fewer than PCT percent of the pixels are identical.
    #[arg(long, value_name = "PCT")]
    min_identical: Option<f64>,
}

/// A failure and the exit code it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Failure {
        let code = match error.downcast_ref::<raypack::Error>() {
            Some(raypack::Error::Scene(_)) => 3,
            Some(raypack::Error::UnsupportedFormat { .. }) => 2,
            _ => 1,
        };
        Failure { code, error }
    }
}

impl From<raypack::Error> for Failure {
    fn from(error: raypack::Error) -> Failure {
        anyhow::Error::from(error).into()
    }
}

fn usage(message: String) -> Failure {
    Failure {
        code: 2,
        error: anyhow::anyhow!(message),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Render(args) => render_command(args),
        Command::Check { scenes } => check_command(&scenes),
        Command::Diff(args) => diff_command(args),
        Command::Bench(args) => bench_command(args),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("raypack: {:#}", failure.error);
            ExitCode::from(failure.code)
        }
    }
}

/// `--version`: the crate version and the SIMD instruction set the packet backend was built for.
fn version() -> &'static str {
    static VERSION: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
        format!(
            "{} (packet backend: {})",
            env!("CARGO_PKG_VERSION"),
            raypack::packet::instruction_set()
        )
    });
    VERSION.as_str()
}

/// The batch's scenes: the files given, or the built-in scene. Each invalid file is a message.
fn load_inputs(paths: &[PathBuf]) -> (Vec<Input>, Vec<raypack::Error>) {
    if paths.is_empty() {
        let (name, stem) = BUILT_IN;
        let animation = Animation::still(scene::book::reflections());
        let input = Input {
            name: name.to_owned(),
            stem: stem.to_owned(),
            animation,
        };
        return (vec![input], Vec::new());
    }
    let mut inputs = Vec::new();
    let mut invalid = Vec::new();
    for path in paths {
        match scene::load_animation(path) {
            Ok(animation) => inputs.push(Input {
                name: path.display().to_string(),
                stem: path
                    .file_stem()
                    .map_or_else(String::new, |stem| stem.to_string_lossy().into_owned()),
                animation,
            }),
            Err(error) => invalid.push(error),
        }
    }
    (inputs, invalid)
}

fn render_command(args: RenderArgs) -> Result<(), Failure> {
    // The format is checked before anything is loaded; `x` and 0 stand for any scene and frame.
    film::Format::from_path(&args.output.path("x", 0))?;
    let (inputs, invalid) = load_inputs(&args.scenes);
    let invalid_count = invalid.len();
    let mut invalid = invalid.into_iter();
    if !args.keep_going {
        if let Some(first) = invalid.next() {
            if invalid_count == 1 {
                return Err(first.into());
            }
            for error in std::iter::once(first).chain(invalid) {
                eprintln!("raypack: {error}");
            }
            return Err(Failure {
                code: 3,
                error: anyhow::anyhow!(
                    "{invalid_count} of {} scenes are invalid; nothing was rendered (--keep-going renders the others)",
                    args.scenes.len()
                ),
            });
        }
    }
    // With --keep-going, each invalid scene is reported now and listed again at the end.
    let invalid: Vec<String> = invalid.map(|error| error.to_string()).collect();
    for error in &invalid {
        eprintln!("raypack: {error}");
    }
    let overrides = RenderOverrides {
        width: args.width,
        height: args.height,
        recursion_depth: args.depth,
    };
    for input in &inputs {
        overrides.validate(input.animation.scene()).map_err(usage)?;
    }
    let planned = batch::plan(&inputs, args.frames.as_ref(), &args.output).map_err(usage)?;
    let single = args.scenes.len() <= 1 && planned.len() == 1;
    let planned_count = planned.len();
    let mut jobs = match args.shard {
        Some(shard) => shard.select(planned),
        None => planned,
    };
    let selected = jobs.len();
    if args.skip_existing {
        jobs.retain(|job| !job.path.exists());
    }
    let folders: BTreeSet<&Path> = jobs.iter().filter_map(|job| job.path.parent()).collect();
    for folder in folders {
        check_output_folder(folder)?;
    }
    let settings = batch::Settings {
        backend: Backend::from(args.backend),
        overrides,
        keep_going: args.keep_going,
    };
    // A single image keeps the default signal behaviour: it holds no temporary file while it
    // traces, and Ctrl-C should not wait for a large image to finish.
    let stop = if single {
        Stop::default()
    } else {
        Stop::on_signals().map_err(|e| anyhow::anyhow!("cannot handle signals: {e}"))?
    };
    let (summary, threads, failures) = render::with_threads(args.threads, || {
        let threads = rayon::current_num_threads();
        let reporter = Reporter::new(&inputs, &settings, threads, args.stats, single, jobs.len());
        let summary = batch::run(&inputs, &jobs, &settings, &stop, &|rendered| {
            reporter.report(rendered)
        });
        reporter.finish();
        let failures = reporter.failures.into_inner();
        (
            summary,
            threads,
            failures.unwrap_or_else(|poisoned| poisoned.into_inner()),
        )
    })?;
    if !single {
        let mut line = format!(
            "raypack: {} of {} images in {:.3} s ({:.1} images/s, {:.1} Mrays/s) on {threads} thread{}",
            summary.finished,
            jobs.len(),
            summary.elapsed.as_secs_f64(),
            summary.images_per_second(),
            summary.mrays_per_second(),
            if threads == 1 { "" } else { "s" },
        );
        if let Some(shard) = &args.shard {
            line.push_str(&format!(
                "; shard {shard} has {selected} of the batch's {planned_count}"
            ));
        }
        if args.skip_existing {
            line.push_str(&format!(
                "; {} skipped, already written",
                selected - jobs.len()
            ));
        }
        eprintln!("{line}");
    }
    if let Some(signal) = stop.requested() {
        let name = match signal {
            signal_hook::consts::SIGTERM => "SIGTERM",
            _ => "SIGINT",
        };
        return Err(Failure {
            code: u8::try_from(128 + signal).unwrap_or(1),
            error: anyhow::anyhow!(
                "stopped by {name}: {} of {} images finished; rerun with --skip-existing to render the other {}",
                summary.finished,
                jobs.len(),
                jobs.len() - summary.finished
            ),
        });
    }
    if !invalid.is_empty() {
        return Err(Failure {
            code: 3,
            error: anyhow::anyhow!(
                "{} of {} scenes are invalid and were not rendered:\n  {}",
                invalid.len(),
                args.scenes.len(),
                invalid.join("\n  ")
            ),
        });
    }
    match failures.len() {
        0 => Ok(()),
        1 if single => Err(anyhow::anyhow!("{}", failures[0]).into()),
        count => Err(anyhow::anyhow!(
            "{count} images could not be written:\n  {}",
            failures.join("\n  ")
        )
        .into()),
    }
}

/// Refuses an output folder that does not exist before any time is spent tracing.
fn check_output_folder(folder: &Path) -> Result<(), Failure> {
    if folder.as_os_str().is_empty() || folder.is_dir() {
        Ok(())
    } else {
        Err(anyhow::anyhow!("the output folder {} does not exist", folder.display()).into())
    }
}

/// Progress and figures of a run, from whichever worker finishes an image: the one-line
/// summary for a single image; a bar on a terminal, plain lines in a log otherwise; and JSON
/// lines on stdout with `--stats json`.
struct Reporter<'a> {
    inputs: &'a [Input],
    backend: Backend,
    threads: usize,
    stats: Option<StatsFormat>,
    single: bool,
    bar: Option<ProgressBar>,
    total: usize,
    done: AtomicUsize,
    rays: Mutex<u64>,
    start: Instant,
    failures: Mutex<Vec<String>>,
}

impl<'a> Reporter<'a> {
    fn new(
        inputs: &'a [Input],
        settings: &batch::Settings,
        threads: usize,
        stats: Option<StatsFormat>,
        single: bool,
        total: usize,
    ) -> Reporter<'a> {
        let bar = (!single && std::io::stderr().is_terminal()).then(|| {
            let style =
                ProgressStyle::with_template("{wide_bar} {pos}/{len} images, ETA {eta}, {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar());
            ProgressBar::new(total as u64).with_style(style)
        });
        Reporter {
            inputs,
            backend: settings.backend,
            threads,
            stats,
            single,
            bar,
            total,
            done: AtomicUsize::new(0),
            rays: Mutex::new(0),
            start: Instant::now(),
            failures: Mutex::new(Vec::new()),
        }
    }

    fn report(&self, rendered: Rendered<'_>) {
        let Rendered {
            job,
            scene,
            stats,
            written,
        } = rendered;
        if let Err(error) = written {
            let message = format!("{error}");
            // A single image's failure is the command's own error, printed once by main.
            if !self.single {
                self.println(&format!("raypack: {message}"));
            }
            self.failures
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .push(message);
            return;
        }
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let rays = {
            let mut rays = self
                .rays
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner());
            *rays += stats.rays.total();
            *rays
        };
        let elapsed = self.start.elapsed().as_secs_f64().max(1e-9);
        let summary = summary_line(&job.path, scene, self.backend, self.threads, &stats);
        if self.single {
            eprintln!("{summary}");
        } else if let Some(bar) = &self.bar {
            bar.set_message(format!("{:.1} Mrays/s", rays as f64 / elapsed / 1e6));
            bar.inc(1);
        } else {
            let eta = elapsed / done as f64 * (self.total - done) as f64;
            eprintln!("[{done}/{}] {summary}; ETA {eta:.0} s", self.total);
        }
        if let Some(StatsFormat::Json) = self.stats {
            let name = &self.inputs[job.input].name;
            println!(
                "{}",
                stats_json(name, job, scene, self.backend, self.threads, &stats)
            );
        }
    }

    fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

fn summary_line(
    output: &Path,
    scene: &Scene,
    backend: Backend,
    threads: usize,
    stats: &RenderStats,
) -> String {
    let rays = stats.rays;
    format!(
        "{}: {}x{} {} ({}) on {} thread{}: {} primary + {} shadow + {} reflection rays in {:.3} s, {:.1} Mrays/s",
        output.display(),
        scene.render.width,
        scene.render.height,
        backend.name(),
        simd_of(backend),
        threads,
        if threads == 1 { "" } else { "s" },
        rays.primary,
        rays.shadow,
        rays.reflection,
        stats.elapsed.as_secs_f64(),
        stats.mrays_per_second(),
    )
}

/// The SIMD a backend traces with, for reports.
fn simd_of(backend: Backend) -> &'static str {
    match backend {
        Backend::Scalar => "1 lane",
        Backend::Packet => raypack::packet::instruction_set(),
    }
}

fn stats_json(
    name: &str,
    job: &Job,
    scene: &Scene,
    backend: Backend,
    threads: usize,
    stats: &RenderStats,
) -> serde_json::Value {
    serde_json::json!({
        "scene": name,
        "frame": job.frame,
        "path": job.path.display().to_string(),
        "width": scene.render.width,
        "height": scene.render.height,
        "recursion_depth": scene.render.recursion_depth,
        "backend": backend.name(),
        "simd": simd_of(backend),
        "threads": threads,
        "seconds": stats.elapsed.as_secs_f64(),
        "rays_primary": stats.rays.primary,
        "rays_shadow": stats.rays.shadow,
        "rays_reflection": stats.rays.reflection,
        "mrays_per_s": stats.mrays_per_second(),
    })
}

fn check_command(scenes: &[PathBuf]) -> Result<(), Failure> {
    let mut invalid = Vec::new();
    for path in scenes {
        match scene::load_scene(path) {
            Ok(scene) => eprintln!(
                "{}: ok ({}x{}, {} spheres, {} lights)",
                path.display(),
                scene.render.width,
                scene.render.height,
                scene.spheres.len(),
                scene.lights.len()
            ),
            Err(error) => {
                eprintln!("raypack: {error}");
                invalid.push(error);
            }
        }
    }
    let count = invalid.len();
    match invalid.into_iter().next() {
        // Each message is printed above; the exit code is the first failure's.
        Some(first) => Err(Failure {
            code: Failure::from(first).code,
            error: anyhow::anyhow!("{count} of {} scenes are invalid", scenes.len()),
        }),
        None => Ok(()),
    }
}

fn diff_command(args: DiffArgs) -> Result<(), Failure> {
    let a = film::read_image(&args.a)?;
    let b = film::read_image(&args.b)?;
    let mismatch = || raypack::Error::SizeMismatch {
        a: args.a.display().to_string(),
        a_size: a.dimensions(),
        b: args.b.display().to_string(),
        b_size: b.dimensions(),
    };
    let report = film::diff(&a, &b).ok_or_else(mismatch)?;
    println!(
        "pixels: {}\nidentical: {} ({:.4}%)\noff by more than 1: {}\nmax channel difference: {}",
        report.pixels,
        report.identical,
        report.identical_percent(),
        report.off_by_more_than_one,
        report.max_difference
    );
    println!("histogram (largest channel difference: pixels):");
    for (difference, count) in report.histogram.iter().enumerate().filter(|(_, &n)| n > 0) {
        println!("  {difference:>3}: {count}");
    }
    if let Some(path) = &args.heatmap {
        let map = film::heatmap(&a, &b).ok_or_else(mismatch)?;
        film::write_image(&map, path)?;
    }

    let mut exceeded = Vec::new();
    if let Some(limit) = args.max_diff {
        if report.max_difference > limit {
            exceeded.push(format!(
                "max channel difference {} > --max-diff {limit}",
                report.max_difference
            ));
        }
    }
    if let Some(limit) = args.min_identical {
        if report.identical_percent() < limit {
            exceeded.push(format!(
                "{:.4}% identical < --min-identical {limit}",
                report.identical_percent()
            ));
        }
    }
    if exceeded.is_empty() {
        Ok(())
    } else {
        Err(anyhow::anyhow!(exceeded.join("; "))
            .context("images differ")
            .into())
    }
}

fn bench_command(args: BenchArgs) -> Result<(), Failure> {
    let (scene, name) = match args.scene.as_deref() {
        Some(path) => (scene::load_scene(path)?, path.display().to_string()),
        None => (scene::book::reflections(), BUILT_IN.0.to_owned()),
    };
    let overrides = RenderOverrides {
        width: args.width,
        height: args.height,
        recursion_depth: args.depth,
    };
    overrides.validate(&scene).map_err(usage)?;
    let scene = scene.with_overrides(&overrides);
    let threads = match &args.threads {
        Some(list) => bench::parse_threads(list).map_err(usage)?,
        None => bench::default_threads(bench::Machine::detect().cores),
    };
    let sweeps = args
        .sweep
        .iter()
        .map(|spec| sweep::parse(spec))
        .collect::<Result<Vec<_>, _>>()
        .map_err(usage)?;
    let plots = plot_paths(args.plot.as_deref(), &sweeps)?;
    for path in args.json.iter().chain(&plots) {
        check_output_folder(path.parent().unwrap_or(Path::new("")))?;
    }
    let config = bench::Config {
        threads,
        runs: usize::try_from(args.runs).map_err(|e| usage(format!("--runs: {e}")))?,
        warmup: usize::try_from(args.warmup).map_err(|e| usage(format!("--warmup: {e}")))?,
        max_seconds: args.max_seconds,
        seed: args.seed,
        replay: !args.no_replay,
    };
    let plan = bench::Plan::new(&name, scene, config, &sweeps).map_err(usage)?;
    let estimate = plan.estimate()?;
    plan.check_budget(estimate).map_err(usage)?;

    let stop = Stop::on_signals().map_err(|e| anyhow::anyhow!("cannot handle signals: {e}"))?;
    eprintln!(
        "raypack bench: about {:.0} s estimated; Ctrl-C finishes the current run and prints what finished",
        estimate.ceil()
    );
    let mut progress = Progress::new(plan.steps(), std::io::stderr().is_terminal());
    let report = plan.run(estimate, stop.flag(), &mut progress)?;

    print!("{}", bench::report::render(&report));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| anyhow::anyhow!("cannot encode the report: {e}"))?;
        std::fs::write(path, text + "\n").map_err(|e| raypack::Error::io(path, e))?;
        eprintln!("raypack bench: wrote {}", path.display());
    }
    for (sweep, path) in report.sweeps.iter().zip(&plots) {
        let svg = bench::plot::sweep_svg(&report, sweep);
        std::fs::write(path, svg).map_err(|e| raypack::Error::io(path, e))?;
        eprintln!("raypack bench: wrote {}", path.display());
    }
    if let Some(signal) = stop.requested() {
        return Err(Failure {
            code: u8::try_from(128 + signal).unwrap_or(1),
            error: anyhow::anyhow!(
                "interrupted; the figures above are those of the runs that finished"
            ),
        });
    }
    Ok(())
}

/// Where each sweep's plot goes: FILE itself for one sweep, FILE-<parameter>.svg for several.
fn plot_paths(plot: Option<&Path>, sweeps: &[sweep::Sweep]) -> Result<Vec<PathBuf>, Failure> {
    let Some(plot) = plot else {
        return Ok(Vec::new());
    };
    if sweeps.is_empty() {
        return Err(usage(
            "--plot draws a sweep; add --sweep (e.g. --sweep spheres=4,16,64)".into(),
        ));
    }
    if plot.extension().and_then(|e| e.to_str()) != Some("svg") {
        return Err(usage(format!(
            "--plot {}: plots are written as SVG; name the file *.svg",
            plot.display()
        )));
    }
    if let [_] = sweeps {
        return Ok(vec![plot.to_path_buf()]);
    }
    let stem = plot.with_extension("");
    Ok(sweeps
        .iter()
        .map(|sweep| {
            let mut name = stem.clone().into_os_string();
            name.push(format!("-{}.svg", sweep.parameter.name()));
            PathBuf::from(name)
        })
        .collect())
}
