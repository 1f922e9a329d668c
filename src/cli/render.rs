//! `raypack render`: scenes and animations to images, one at a time or as a batch.

use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};

use raypack::batch::{self, FrameSpec, Input, Job, OutputPattern, Rendered, Shard};
use raypack::film;
use raypack::render::{self, Backend, RenderStats};
use raypack::scene::Scene;

use super::{
    built_in, check_output_folder, count, exit_on_signals, load_file, print, stop_on_signals,
    OverrideArgs,
};
use crate::{usage, Failure};

#[derive(clap::Args)]
pub struct RenderArgs {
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
    #[command(flatten)]
    overrides: OverrideArgs,
    /// Worker threads; 0 = one per core.
    #[arg(long, default_value_t = 0, value_parser = thread_count_arg)]
    threads: usize,
    /// Tracing backend.
    #[arg(long, value_enum, default_value_t = BackendArg::Packet)]
    backend: BackendArg,
    /// Print the figures of each image on stdout in this format.
    #[arg(long, value_enum)]
    stats: Option<StatsFormat>,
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

/// The batch's scenes: the files given, or the built-in scene. Each invalid file is a message.
fn load_inputs(paths: &[PathBuf]) -> (Vec<Input>, Vec<raypack::Error>) {
    if paths.is_empty() {
        return (vec![built_in()], Vec::new());
    }
    let mut inputs = Vec::new();
    let mut invalid = Vec::new();
    for path in paths {
        match load_file(path) {
            Ok(input) => inputs.push(input),
            Err(error) => invalid.push(error),
        }
    }
    (inputs, invalid)
}

pub fn run(args: RenderArgs) -> Result<(), Failure> {
    // The format is checked before anything is loaded, on the pattern as written: its
    // placeholders come before the extension.
    film::Format::from_path(Path::new(args.output.as_str()))?;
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
    let overrides = args
        .overrides
        .validated(inputs.iter().map(|input| input.animation.scene()))?;
    for input in &inputs {
        let scene = input.animation.scene();
        let warnings = scene.warnings().into_iter();
        for warning in warnings.chain(overrides.stretch_warning(scene)) {
            eprintln!("raypack: warning: {}: {warning}", input.name);
        }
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
        let removed = film::partial::remove_dead(folder);
        if removed > 0 {
            eprintln!(
                "raypack: removed {} that dead runs left in {}",
                count(removed, "temporary file"),
                folder.display()
            );
        }
    }
    let settings = batch::Settings {
        backend: Backend::from(args.backend),
        overrides,
        keep_going: args.keep_going,
    };
    // Ctrl-C should not wait for a single large image to finish: it ends the process at once.
    let stop = if single {
        exit_on_signals()?
    } else {
        stop_on_signals()?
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
            "raypack: {} of {} images in {:.3} s ({:.1} images/s, {:.1} Mrays/s) on {}",
            summary.finished,
            jobs.len(),
            summary.elapsed.as_secs_f64(),
            summary.images_per_second(),
            summary.mrays_per_second(),
            count(threads, "thread"),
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
        return Err(Failure::stopped(
            signal,
            anyhow::anyhow!(
                "stopped by {name}: {} of {} images finished; rerun with --skip-existing to render the other {}",
                summary.finished,
                jobs.len(),
                jobs.len() - summary.finished
            ),
        ));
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
    rays: AtomicU64,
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
            rays: AtomicU64::new(0),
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
        let rays = self.rays.fetch_add(stats.rays.total(), Ordering::Relaxed) + stats.rays.total();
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
            let record = stats_json(name, job, scene, self.backend, self.threads, &stats);
            print(&format!("{record}\n"));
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
        "{}: {}x{} {} ({}) on {}: {} primary + {} shadow + {} reflection rays in {:.3} s, {:.1} Mrays/s",
        output.display(),
        scene.render.width,
        scene.render.height,
        backend.name(),
        simd_of(backend),
        count(threads, "thread"),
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

/// `--threads`: 0 (one per core) up to the driver's limit.
fn thread_count_arg(text: &str) -> Result<usize, String> {
    text.parse::<usize>()
        .ok()
        .filter(|&n| n <= render::MAX_THREADS)
        .ok_or_else(|| {
            format!(
                "{text:?} is not a thread count: a whole number from 0 (one per core) to {}",
                render::MAX_THREADS
            )
        })
}
