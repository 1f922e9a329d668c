//! The `raypack` command line: parse, run, map the outcome to an exit code.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};

use raypack::bench::{self, progress::Progress, sweep};
use raypack::film;
use raypack::render::{self, Backend, RenderStats};
use raypack::scene::{self, RenderOverrides, Scene};

const EXIT_CODES: &str = "Exit codes: 0 success, 1 failure (I/O, or `diff` over its limits), \
2 usage error, 3 invalid scene (nothing is traced or written), 130 `bench` interrupted by Ctrl-C.";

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
    /// Render a scene (the book's reflections demo when none is given) to PNG or PPM.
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
    /// Scene file (TOML); default: the built-in copy of scenes/book/raytracer-05.toml.
    scene: Option<PathBuf>,
    /// Output image; the format comes from the extension (.png or .ppm).
    #[arg(short, long, default_value = "render.png")]
    output: PathBuf,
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

fn load(path: Option<&Path>) -> Result<(Scene, String), Failure> {
    match path {
        Some(path) => Ok((scene::load_scene(path)?, path.display().to_string())),
        None => Ok((scene::book::reflections(), "<built-in raytracer-05>".into())),
    }
}

fn render_command(args: RenderArgs) -> Result<(), Failure> {
    film::Format::from_path(&args.output)?;
    check_output_folder(&args.output)?;
    let (scene, name) = load(args.scene.as_deref())?;
    let overrides = RenderOverrides {
        width: args.width,
        height: args.height,
        recursion_depth: args.depth,
    };
    overrides.validate(&scene).map_err(usage)?;
    let scene = scene.with_overrides(&overrides);
    let backend = Backend::from(args.backend);

    let ((image, stats), threads) = render::with_threads(args.threads, || {
        (
            render::render(&scene, backend),
            rayon::current_num_threads(),
        )
    })?;
    film::write_image(&image.to_rgb8(), &args.output)?;

    eprintln!(
        "{}",
        summary_line(&args.output, &scene, backend, threads, &stats)
    );
    if let Some(StatsFormat::Json) = args.stats {
        println!(
            "{}",
            stats_json(&name, &args.output, &scene, backend, threads, &stats)
        );
    }
    Ok(())
}

/// Refuses an output whose folder does not exist before any time is spent tracing.
fn check_output_folder(output: &Path) -> Result<(), Failure> {
    let folder = match output.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => return Ok(()),
    };
    if folder.is_dir() {
        Ok(())
    } else {
        Err(anyhow::anyhow!(
            "{}: the output folder {} does not exist",
            output.display(),
            folder.display()
        )
        .into())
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
    output: &Path,
    scene: &Scene,
    backend: Backend,
    threads: usize,
    stats: &RenderStats,
) -> serde_json::Value {
    serde_json::json!({
        "scene": name,
        "path": output.display().to_string(),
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

/// Raised by Ctrl-C; the benchmark checks it between runs.
static STOP: AtomicBool = AtomicBool::new(false);

fn bench_command(args: BenchArgs) -> Result<(), Failure> {
    let (scene, name) = load(args.scene.as_deref())?;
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
        check_output_folder(path)?;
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

    ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::Relaxed) {
            // A second Ctrl-C: the user does not want to wait for the current run.
            std::process::exit(130);
        }
        eprintln!(
            "\nraypack bench: interrupted; finishing the current run (Ctrl-C again to quit now)"
        );
    })
    .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))?;
    eprintln!(
        "raypack bench: about {:.0} s estimated; Ctrl-C stops and prints what finished",
        estimate.ceil()
    );
    let mut progress = Progress::new(plan.steps(), std::io::stderr().is_terminal());
    let report = plan.run(estimate, &STOP, &mut progress)?;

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
    if report.interrupted {
        return Err(Failure {
            code: 130,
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
