//! `raypack render`: scenes and animations to images, one at a time or as a batch.

use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};

use raypack::batch::{
    self, Event, FrameSpec, Input, Job, OutputPattern, Rendered, Shard, ShardSpec, StageTimes,
};
use raypack::film;
use raypack::render::{self, Accel, Aov, Backend, PixelBounds, Progress, RenderStats};
use raypack::scene::RenderSettings;

use super::{
    built_in, count, exit_on_signals, load_file, positive_seconds, print, stop_on_signals,
    OverrideArgs,
};
use crate::{usage, Failure};

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene files (TOML); default: the built-in copy of scenes/book/raytracer-05.toml.
    scenes: Vec<PathBuf>,
    /// Output image, or a pattern for many: {scene} is the scene file's stem, {frame} the frame
    /// index, {frame:04}, #### or %04d the same zero-padded; the format comes from the extension
    /// (.png, .ppm, or .exr for linear float32 with the AOVs). Missing folders are created.
    /// Default: render.png for one image; {scene}_{frame:04}.png when a scene has several
    /// frames; {scene}.png for several scenes of one frame each.
    #[arg(short, long, value_parser = OutputPattern::parse)]
    output: Option<OutputPattern>,
    /// Frames of animated scenes to render: 7, 0-99, 0-99:5, 1,3,7-20:2 (default: all).
    #[arg(long, value_name = "SPEC", value_parser = FrameSpec::parse)]
    frames: Option<FrameSpec>,
    /// Render only shard K of N (0-based): every N-th image of the batch, starting at the K-th.
    /// `auto` takes K and N from a Slurm job array; `auto/N` takes K from a Kubernetes Indexed
    /// Job or an AWS Batch array job (or Slurm).
    #[arg(long, value_name = "K/N|auto|auto/N", value_parser = str::parse::<ShardSpec>)]
    shard: Option<ShardSpec>,
    /// Skip images whose output file exists (a rerun of a stopped batch renders the rest).
    #[arg(long)]
    skip_existing: bool,
    /// Render the valid scenes when some are invalid, and go on after a failed write; the exit
    /// code still reports the failure.
    #[arg(long)]
    keep_going: bool,
    #[command(flatten)]
    overrides: OverrideArgs,
    /// Render only the pixels [X0, X1) x [Y0, Y1) of each image (pbrt's pixel bounds; 0,0 is
    /// the top left): that region of the whole image, pixel for pixel, with every option, as
    /// a farm splits a frame into tiles.
    #[arg(long, value_name = "X0,X1,Y0,Y1", value_parser = crop_arg)]
    crop: Option<PixelBounds>,
    /// Worker threads; 0 = one per core.
    #[arg(long, default_value_t = 0, value_parser = thread_count_arg)]
    threads: usize,
    /// Tracing backend.
    #[arg(long, value_enum, default_value_t = BackendArg::Packet)]
    backend: BackendArg,
    /// Acceleration structure: a BVH (built once per scene, refitted where spheres move), the
    /// plain loop over every sphere, or auto (the BVH for scenes of 16 spheres or more). The
    /// image is the same, byte for byte.
    #[arg(long, value_enum, default_value_t = AccelArg::Auto)]
    accel: AccelArg,
    /// Output variables to add as EXR channels, from the ray through each pixel's point:
    /// depth (Z), normal (N.X, N.Y, N.Z), id (0 background, k+1 for sphere k), albedo
    /// (albedo.R, .G, .B). EXR output only.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = aov_arg)]
    aov: Vec<Aov>,
    /// Record each image's tracing time in its metadata (EXR renderTime, PNG "Render Time");
    /// without it a frame rendered twice is the same bytes.
    #[arg(long)]
    record_render_time: bool,
    /// Print one record per image on stdout in this format: rendered (with its figures),
    /// skipped or failed (with the error), then a summary record of the run.
    #[arg(long, value_enum)]
    stats: Option<StatsFormat>,
    /// Print errors only: no summary, progress, notes or warnings (--stats still prints).
    #[arg(short, long)]
    quiet: bool,
    /// When stderr is a log rather than a terminal: a line of the tracing's progress (share,
    /// ETA, rays per second) whenever nothing was written for this long.
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS", value_parser = positive_seconds)]
    progress_every: f64,
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    /// The one-ray-at-a-time reference.
    Scalar,
    /// 8 rays per SIMD packet (16 in an AVX-512 build); the same image, byte for byte.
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
pub enum AccelArg {
    /// The BVH from 16 spheres up, the plain loop below.
    Auto,
    /// A bounding volume hierarchy over the spheres.
    Bvh,
    /// Every ray tests every sphere.
    None,
}

impl From<AccelArg> for Accel {
    fn from(arg: AccelArg) -> Accel {
        match arg {
            AccelArg::Auto => Accel::Auto,
            AccelArg::Bvh => Accel::Bvh,
            AccelArg::None => Accel::None,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum StatsFormat {
    /// JSON lines: one object per image, as its status is known.
    Json,
}

/// The image `render` writes without `-o`.
const DEFAULT_OUTPUT: &str = "render.png";

/// The output pattern without `-o`: one name per image in the current folder, as Blender
/// names its frames. One image is `render.png`; a scene of several frames (all of it, or
/// those `frames` selects) numbers them, `{scene}_{frame:04}.png`; several scenes of one
/// frame each are `{scene}.png`.
fn default_output(inputs: &[Input], frames: Option<&FrameSpec>) -> OutputPattern {
    let frames_of = |input: &Input| match frames {
        Some(spec) => spec.frames().len() as u64,
        None => u64::from(input.animation.frames()),
    };
    let pattern = if inputs.iter().any(|input| frames_of(input) > 1) {
        "{scene}_{frame:04}.png"
    } else if inputs.len() > 1 {
        "{scene}.png"
    } else {
        DEFAULT_OUTPUT
    };
    OutputPattern::parse(pattern).expect("the default patterns parse")
}

/// Creates `folder` and its parents where missing, and proves that images can be written
/// there, before any time is spent tracing.
fn prepare_output_folder(folder: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(folder).map_err(|e| {
        anyhow::anyhow!("cannot create the output folder {}: {e}", folder.display())
    })?;
    film::partial::check_writable(folder).map_err(|e| {
        anyhow::anyhow!(
            "cannot write to the output folder {}: {e}",
            folder.display()
        )
        .into()
    })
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

/// `--crop X0,X1,Y0,Y1`: four whole numbers; whether they fit an image is checked per scene.
fn crop_arg(text: &str) -> Result<PixelBounds, String> {
    let numbers: Vec<u32> = text
        .split(',')
        .map(|part| part.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{text:?} is not a crop: four whole numbers X0,X1,Y0,Y1"))?;
    let [x0, x1, y0, y1] = numbers[..] else {
        return Err(format!(
            "{text:?} is not a crop: four numbers X0,X1,Y0,Y1 are needed, not {}",
            numbers.len()
        ));
    };
    Ok(PixelBounds { x0, x1, y0, y1 })
}

/// `--aov`: one of the names of [`Aov`].
fn aov_arg(name: &str) -> Result<Aov, String> {
    Aov::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Aov::ALL.iter().map(|aov| aov.name()).collect();
        format!("{name:?} is not an AOV; expected {}", names.join(", "))
    })
}

pub fn run(args: RenderArgs) -> Result<(), Failure> {
    // The format is checked before anything is loaded, on the pattern as written: its
    // placeholders come before the extension.
    let written = args
        .output
        .as_ref()
        .map_or(DEFAULT_OUTPUT, OutputPattern::as_str);
    let format = film::Format::from_path(Path::new(written))?;
    if !args.aov.is_empty() && format != film::Format::Exr {
        return Err(usage(format!(
            "--aov needs an EXR output (-o NAME.exr); {written} is not one"
        )));
    }
    let shard = args
        .shard
        .map(|spec| spec.resolve(|name| std::env::var_os(name)))
        .transpose()
        .map_err(usage)?;
    let note = |line: &str| {
        if !args.quiet {
            stderr_line!("{line}");
        }
    };
    let (inputs, invalid) = load_inputs(&args.scenes);
    let invalid_count = invalid.len();
    let mut invalid = invalid.into_iter();
    if !args.keep_going {
        if let Some(first) = invalid.next() {
            if invalid_count == 1 {
                return Err(first.into());
            }
            for error in std::iter::once(first).chain(invalid) {
                stderr_line!("raypack: {error}");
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
        stderr_line!("raypack: {error}");
    }
    let overrides = args
        .overrides
        .validated(inputs.iter().map(|input| input.animation.scene()))?;
    let settings = batch::Settings {
        backend: Backend::from(args.backend),
        accel: Accel::from(args.accel),
        overrides,
        aovs: args.aov.iter().copied().collect(),
        keep_going: args.keep_going,
        crop: args.crop,
        record_render_time: args.record_render_time,
    };
    if let Some(crop) = args.crop {
        for input in &inputs {
            let (width, height, _) = settings.image_of(input.animation.scene());
            crop.check(width, height)
                .map_err(|e| usage(format!("{}: --crop: {e}", input.name)))?;
        }
    }
    for input in &inputs {
        let scene = input.animation.scene();
        let warnings = scene.warnings().into_iter();
        for warning in warnings.chain(overrides.stretch_warning(scene)) {
            note(&format!("raypack: warning: {}: {warning}", input.name));
        }
    }
    let output = match &args.output {
        Some(pattern) => pattern.clone(),
        None => default_output(&inputs, args.frames.as_ref()),
    };
    let planned = batch::plan(&inputs, args.frames.as_ref(), &output).map_err(usage)?;
    let single = args.scenes.len() <= 1 && planned.len() == 1;
    let planned_count = planned.len();
    let jobs = match shard {
        Some(shard) => shard.select(planned),
        None => planned,
    };
    let selected = jobs.len();
    let (skipped, jobs): (Vec<Job>, Vec<Job>) = jobs
        .into_iter()
        .partition(|job| args.skip_existing && job.path.is_file());
    // Ctrl-C should not wait for a single large image to finish: it ends the process at once.
    // The signals are taken before the first temporary file (the folders' check below) is
    // made, so that none is left behind by a signal's default action.
    let stop = if single {
        exit_on_signals()?
    } else {
        stop_on_signals()?
    };
    let folders: BTreeSet<&Path> = jobs
        .iter()
        .map(|job| film::partial::folder_of(&job.path))
        .collect();
    for folder in folders {
        prepare_output_folder(folder)?;
        let removed = film::partial::remove_dead(folder);
        if removed > 0 {
            note(&format!(
                "raypack: removed {} that dead runs left in {}",
                count(removed, "temporary file"),
                folder.display()
            ));
        }
    }
    let events = args.stats.map(|StatsFormat::Json| Events {
        inputs: &inputs,
        shard,
    });
    if let Some(events) = &events {
        for job in &skipped {
            events.print(job, "skipped", serde_json::Map::new());
        }
    }
    let progress = Progress::new();
    let work = batch::work(&inputs, &jobs, &settings);
    let (summary, threads, failures) = render::with_threads(args.threads, || {
        let threads = rayon::current_num_threads();
        check_memory(&inputs, &jobs, &settings, threads)?;
        let reporter = Reporter::new(
            &settings,
            threads,
            events.as_ref(),
            single,
            &args,
            jobs.len(),
            work,
        );
        let summary = std::thread::scope(|scope| {
            let watching = scope.spawn(|| reporter.watch(&progress));
            let summary = batch::run(&inputs, &jobs, &settings, &stop, &progress, &|rendered| {
                reporter.report(rendered)
            });
            reporter.finish();
            // The watcher only shows progress: its end, however it came, changes no result.
            let _ = watching.join();
            summary
        });
        let failures = reporter.failures.into_inner();
        Ok::<_, Failure>((
            summary,
            threads,
            failures.unwrap_or_else(|poisoned| poisoned.into_inner()),
        ))
    })??;
    if let Some(events) = &events {
        events.print_summary(&summary, skipped.len(), invalid.len(), threads);
    }
    // A frame that could not be read is a bad scene (exit 3); a failed write is I/O (exit 1).
    let (code, what) = match summary.invalid {
        0 => (1, "could not be written"),
        _ => (3, "could not be rendered or written"),
    };
    if !single {
        let mut line = format!(
            "raypack: {} of {} images in {:.3} s ({:.1} images/s, {}) on {}",
            summary.finished,
            jobs.len(),
            summary.elapsed.as_secs_f64(),
            summary.images_per_second(),
            ray_rate(summary.mrays_per_second() * 1e6),
            count(threads, "thread"),
        );
        if let Some(shard) = &shard {
            line.push_str(&format!(
                "; shard {shard} has {selected} of the batch's {planned_count}"
            ));
        }
        if args.skip_existing {
            line.push_str(&format!("; {} skipped, already written", skipped.len()));
        }
        if summary.finished + summary.failed > 0 {
            line.push_str(&format!("; time: {}", stage_shares(&summary.times)));
        }
        note(&line);
    }
    if let Some(signal) = stop.requested() {
        return Err(Failure::stopped(
            signal,
            anyhow::anyhow!(
                "stopped by {}: {} of {} images finished; rerun with --skip-existing to render the other {}",
                raypack::stop::signal_name(signal),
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
    let error = match failures.len() {
        0 => return Ok(()),
        1 if single => anyhow::anyhow!("{}", failures[0]),
        failed => anyhow::anyhow!(
            "{} {what}:\n  {}",
            count(failed, "image"),
            failures.join("\n  ")
        ),
    };
    Err(Failure { code, error })
}

/// Refuses, before anything is traced, a batch whose images need more memory than the process
/// may still take: an allocation that fails aborts the process, and one the kernel grants but
/// cannot back wakes the OOM killer, either after all the tracing.
fn check_memory(
    inputs: &[Input],
    jobs: &[Job],
    settings: &batch::Settings,
    threads: usize,
) -> Result<(), Failure> {
    let (Some(need), Some(available)) = (
        batch::memory_needed(inputs, jobs, settings, threads),
        raypack::memory::available(),
    ) else {
        return Ok(());
    };
    if need.bytes <= available.bytes {
        return Ok(());
    }
    let at_once = match need.at_once {
        1 => String::new(),
        n => format!(", {n} images side by side"),
    };
    // A scene of millions of spheres needs its memory for them more than for its pixels.
    let spheres = match need.spheres {
        0 => String::new(),
        n => format!(
            ", and {} bytes a sphere for {}",
            need.bytes_per_sphere,
            count(n as usize, "sphere")
        ),
    };
    Err(anyhow::anyhow!(
        "{}: a {}x{} image needs about {} of memory ({} bytes a pixel for the framebuffer{}{spheres}{at_once}), \
         but only {} is available: {}; render it smaller (--width, --height){} or where there is more memory",
        inputs[need.input].name,
        need.size.0,
        need.size.1,
        raypack::memory::bytes(need.bytes),
        need.bytes_per_pixel,
        if settings.aovs.is_empty() { "" } else { " and the AOVs" },
        raypack::memory::bytes(available.bytes),
        available.limit,
        if settings.aovs.is_empty() { "" } else { " or with fewer --aov" },
    )
    .into())
}

/// How often the bar on a terminal is redrawn from the tracing's progress.
const BAR_INTERVAL: Duration = Duration::from_millis(100);

/// Progress and figures of a run, from whichever worker finishes an image: the one-line
/// summary for a single image; a bar on a terminal, plain lines in a log otherwise (none of
/// them with `--quiet`); and the event records of `--stats json`. While images trace,
/// [`Reporter::watch`] shows how far the tracing has got.
struct Reporter<'a> {
    backend: Backend,
    threads: usize,
    events: Option<&'a Events<'a>>,
    single: bool,
    quiet: bool,
    /// On a terminal: the pixel samples traced of `work`, with the images done and the rate.
    bar: Option<ProgressBar>,
    total: usize,
    /// The pixel samples of every image to trace.
    work: u64,
    /// How long a log may go without a line while images trace.
    log_interval: Duration,
    done: AtomicUsize,
    /// When the last line went to the log, in milliseconds from `start`.
    last_line: AtomicU64,
    finished: AtomicBool,
    start: Instant,
    failures: Mutex<Vec<String>>,
}

impl<'a> Reporter<'a> {
    fn new(
        settings: &batch::Settings,
        threads: usize,
        events: Option<&'a Events<'a>>,
        single: bool,
        args: &RenderArgs,
        total: usize,
        work: u64,
    ) -> Reporter<'a> {
        let quiet = args.quiet;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let style = ProgressStyle::with_template(
                "{wide_bar} {percent:>3}% {elapsed_precise}, ETA {eta}, {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            ProgressBar::new(work).with_style(style)
        });
        Reporter {
            backend: settings.backend,
            threads,
            events,
            single,
            quiet,
            bar,
            total,
            work,
            log_interval: Duration::from_secs_f64(args.progress_every),
            done: AtomicUsize::new(0),
            last_line: AtomicU64::new(0),
            finished: AtomicBool::new(false),
            start: Instant::now(),
            failures: Mutex::new(Vec::new()),
        }
    }

    /// Until [`Reporter::finish`]: redraws the bar from `progress`, or in a log, writes a line
    /// of it whenever nothing was written for the log interval.
    fn watch(&self, progress: &Progress) {
        if self.quiet {
            return;
        }
        let tick = if self.bar.is_some() {
            BAR_INTERVAL
        } else {
            // Short enough that the run's end is not kept waiting for the watcher.
            self.log_interval.min(Duration::from_millis(200))
        };
        // Rates and estimates count from the first traced sample, not from the loading and
        // building before it.
        let mut tracing_since = None;
        while !self.finished.load(Ordering::Relaxed) {
            std::thread::sleep(tick);
            let samples = progress.samples();
            if samples > 0 && tracing_since.is_none() {
                tracing_since = Some(Instant::now() - tick);
            }
            let tracing = tracing_since.map_or(Duration::ZERO, |since| since.elapsed());
            let rate = match tracing_since {
                None => "preparing".to_owned(),
                Some(_) => ray_rate(progress.rays() as f64 / tracing.as_secs_f64()),
            };
            let done = self.done.load(Ordering::Relaxed);
            if let Some(bar) = &self.bar {
                bar.set_position(samples);
                bar.set_message(match self.single {
                    true => rate,
                    false => format!("{done}/{} images, {rate}", self.total),
                });
                continue;
            }
            let elapsed = self.start.elapsed();
            let silent =
                (elapsed.as_millis() as u64).saturating_sub(self.last_line.load(Ordering::Relaxed));
            if silent < self.log_interval.as_millis() as u64 {
                continue;
            }
            if tracing_since.is_none() {
                self.println(&format!(
                    "raypack: loading and preparing the scenes, {:.0} s so far",
                    elapsed.as_secs_f64()
                ));
                continue;
            }
            let share = samples as f64 / self.work.max(1) as f64;
            let eta = match share {
                0.0 => String::new(),
                share => format!(", ETA {:.0} s", tracing.as_secs_f64() * (1.0 / share - 1.0)),
            };
            let images = match self.single {
                true => String::new(),
                false => format!(", {done} of {} images written", self.total),
            };
            self.println(&format!(
                "raypack: {:.0}% traced in {:.0} s{eta}, {rate}{images}",
                100.0 * share,
                elapsed.as_secs_f64()
            ));
        }
    }

    fn report(&self, event: Event<'_>) {
        let rendered = match event {
            Event::Rendered(rendered) => rendered,
            Event::Invalid { job, error } => {
                return self.fail(job, &error);
            }
        };
        let Rendered {
            job,
            render,
            stats,
            times,
            written,
        } = rendered;
        if let Err(error) = written {
            return self.fail(job, &error);
        }
        if let Some(events) = self.events {
            let mut figures = stats.figures(render, self.backend, self.threads);
            figures.extend(times_json(&times));
            events.print(job, "rendered", figures);
        }
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if self.quiet {
            return;
        }
        let summary = summary_line(&job.path, render, self.backend, self.threads, &stats);
        if self.single {
            self.println(&summary);
        } else if self.bar.is_none() {
            let elapsed = self.start.elapsed().as_secs_f64();
            let eta = elapsed / done as f64 * (self.total - done) as f64;
            self.println(&format!(
                "[{done}/{}] {summary}; ETA {eta:.0} s",
                self.total
            ));
        }
    }

    /// An image that was not written: its record, its message, and the run's failure.
    fn fail(&self, job: &Job, error: &raypack::Error) {
        let message = format!("{error}");
        if let Some(events) = self.events {
            let mut fields = serde_json::Map::new();
            fields.insert("error".to_owned(), message.clone().into());
            events.print(job, "failed", fields);
        }
        // A single image's failure is the command's own error, printed once by main.
        if !self.single {
            self.println(&format!("raypack: {message}"));
        }
        self.failures
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .push(message);
    }

    fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => {
                let since_start = self.start.elapsed().as_millis() as u64;
                self.last_line.store(since_start, Ordering::Relaxed);
                stderr_line!("{line}");
            }
        }
    }

    /// Clears the bar and ends [`Reporter::watch`].
    fn finish(&self) {
        self.finished.store(true, Ordering::Relaxed);
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// `--stats json`: one JSON line per image on stdout, as each is rendered, skipped or failed.
struct Events<'a> {
    inputs: &'a [Input],
    shard: Option<Shard>,
}

impl Events<'_> {
    /// The record of `job` with `status` and the `fields` that status has.
    fn print(
        &self,
        job: &Job,
        status: &str,
        mut fields: serde_json::Map<String, serde_json::Value>,
    ) {
        fields.insert(
            "scene".to_owned(),
            self.inputs[job.input].name.clone().into(),
        );
        fields.insert("frame".to_owned(), job.frame.into());
        fields.insert("path".to_owned(), job.path.display().to_string().into());
        self.print_record(status, fields);
    }

    /// The last record: what became of the shard's images, the stage times added up over them
    /// (as the summary line adds them), and `wall_seconds`, the run's own time.
    fn print_summary(
        &self,
        summary: &batch::Summary,
        skipped: usize,
        invalid_scenes: usize,
        threads: usize,
    ) {
        use serde_json::json;
        let times = &summary.times;
        let fields = [
            ("rendered", json!(summary.finished)),
            ("skipped", json!(skipped)),
            ("failed", json!(summary.failed)),
            ("invalid", json!(summary.invalid)),
            ("invalid_scenes", json!(invalid_scenes)),
            ("threads", json!(threads)),
            ("wall_seconds", json!(summary.elapsed.as_secs_f64())),
            ("rays_primary", json!(summary.rays.primary)),
            ("rays_shadow", json!(summary.rays.shadow)),
            ("rays_reflection", json!(summary.rays.reflection)),
            ("images_per_s", json!(summary.images_per_second())),
            ("mrays_per_s", json!(summary.mrays_per_second())),
            ("build_seconds", json!(times.build.as_secs_f64())),
            ("seconds", json!(times.trace.as_secs_f64())),
        ];
        let mut fields: serde_json::Map<String, serde_json::Value> = fields
            .into_iter()
            .map(|(key, value)| (key.to_owned(), value))
            .collect();
        fields.extend(times_json(times));
        self.print_record("summary", fields);
    }

    /// Prints a record of `status` and `fields`, with the `shard` and `timestamp` every record
    /// has, as one line.
    fn print_record(&self, status: &str, fields: serde_json::Map<String, serde_json::Value>) {
        let mut record = serde_json::json!({
            "status": status,
            "shard": self.shard.map(|shard| shard.to_string()),
            "timestamp": rfc3339_utc(std::time::SystemTime::now()),
        });
        if let Some(record) = record.as_object_mut() {
            record.extend(fields);
        }
        print(&format!("{record}\n"));
    }
}

fn summary_line(
    output: &Path,
    render: &RenderSettings,
    backend: Backend,
    threads: usize,
    stats: &RenderStats,
) -> String {
    let rays = stats.rays;
    let accel = &stats.accel;
    let accel = match accel.accel {
        Accel::Bvh => format!(
            "BVH of {} nodes built in {:.3} s, ",
            accel.nodes,
            accel.build.as_secs_f64()
        ),
        _ => String::new(),
    };
    let samples = match stats.samples {
        1 => String::new(),
        samples => format!(" at {samples} samples per pixel"),
    };
    format!(
        "{}: {}x{}{samples} {} ({}) on {}: {accel}{} primary + {} shadow + {} reflection rays in {:.3} s, {}",
        output.display(),
        render.width,
        render.height,
        backend.name(),
        backend.simd(),
        count(threads, "thread"),
        rays.primary,
        rays.shadow,
        rays.reflection,
        stats.elapsed.as_secs_f64(),
        ray_rate(stats.mrays_per_second() * 1e6),
    )
}

/// A rate of rays for people, to three significant digits in a unit that keeps a slow render
/// from reading `0.0 Mrays/s`.
fn ray_rate(rays_per_second: f64) -> String {
    let (value, unit) = match rays_per_second {
        r if r >= 1e6 => (r / 1e6, "Mrays/s"),
        r if r >= 1e3 => (r / 1e3, "krays/s"),
        r => (r, "rays/s"),
    };
    let decimals = match value {
        v if v >= 100.0 => 0,
        v if v >= 10.0 => 1,
        _ => 2,
    };
    format!("{value:.decimals$} {unit}")
}

/// The stage times of an image, for its event record (`build_seconds` and `seconds` are among
/// its figures).
fn times_json(times: &StageTimes) -> serde_json::Map<String, serde_json::Value> {
    [
        ("load_seconds", times.load),
        ("write_seconds", times.write),
        ("total_seconds", times.total),
    ]
    .into_iter()
    .map(|(key, time)| (key.to_owned(), serde_json::json!(time.as_secs_f64())))
    .collect()
}

/// Where a batch's time went: `load 2% (0.10 s), build 1%, trace 90%, write 5%, other 2%`.
fn stage_shares(times: &StageTimes) -> String {
    let total = times.total.as_secs_f64().max(1e-9);
    let stages = [
        ("load", times.load),
        ("build", times.build),
        ("trace", times.trace),
        ("write", times.write),
    ];
    let other = times
        .total
        .saturating_sub(stages.iter().map(|(_, time)| *time).sum());
    let shares: Vec<String> = stages
        .into_iter()
        .chain([("other", other)])
        .map(|(name, time)| {
            let seconds = time.as_secs_f64();
            format!("{name} {:.0}% ({seconds:.3} s)", 100.0 * seconds / total)
        })
        .collect();
    shares.join(", ")
}

/// `time` as RFC 3339 in UTC with milliseconds, `2026-12-16T04:10:00.123Z`.
fn rfc3339_utc(time: std::time::SystemTime) -> String {
    let since_epoch = time
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let seconds = since_epoch.as_secs();
    let (days, of_day) = (seconds / 86_400, seconds % 86_400);
    // Days to a civil date (Howard Hinnant's days_from_civil, inverted), in the proleptic
    // Gregorian calendar; eras of 400 years are 146097 days.
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_index = (5 * day_of_year + 2) / 153;
    let day = day_of_year - (153 * month_index + 2) / 5 + 1;
    let month = if month_index < 10 {
        month_index + 3
    } else {
        month_index - 9
    };
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        of_day / 3600,
        of_day / 60 % 60,
        of_day % 60,
        since_epoch.subsec_millis()
    )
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

#[cfg(test)]
mod tests {
    use super::{ray_rate, rfc3339_utc};
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn ray_rates_keep_three_digits_in_a_unit_that_fits() {
        assert_eq!(ray_rate(123_456_789.0), "123 Mrays/s");
        assert_eq!(ray_rate(2_500_000.0), "2.50 Mrays/s");
        assert_eq!(ray_rate(45_600.0), "45.6 krays/s");
        assert_eq!(ray_rate(12.0), "12.0 rays/s");
        assert_eq!(ray_rate(0.5), "0.50 rays/s");
    }

    #[test]
    fn timestamps_are_rfc3339_in_utc() {
        let at = |seconds: u64, millis: u64| {
            rfc3339_utc(UNIX_EPOCH + Duration::from_secs(seconds) + Duration::from_millis(millis))
        };
        assert_eq!(at(0, 0), "1970-01-01T00:00:00.000Z");
        // `date -u -d @951782400`: the leap day of 2000, a year divisible by 400.
        assert_eq!(at(951_782_400, 5), "2000-02-29T00:00:00.005Z");
        assert_eq!(at(1_700_000_000, 999), "2023-11-14T22:13:20.999Z");
        assert_eq!(at(4_102_444_799, 0), "2099-12-31T23:59:59.000Z");
    }
}
