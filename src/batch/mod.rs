//! Batch rendering: many scenes and frames in one process, split across machines by shards,
//! safe to kill and rerun.
//!
//! A batch is planned ([`plan`]) as the list of every image, scene by scene and frame by frame
//! in ascending order. That list is the same on every machine, so a [`Shard`] can take its share
//! of it without a coordinator. [`run`] renders a list of jobs keeping every core busy: small
//! images side by side, one per worker, large ones one at a time across all workers. Every
//! image depends only on its scene and frame, so its bytes do not depend on the shard, the
//! thread count or the order in which images finish.

pub mod frames;
pub mod pattern;
pub mod shard;

pub use frames::FrameSpec;
pub use pattern::OutputPattern;
pub use shard::{Shard, ShardSpec};

pub use crate::stop::Stop;

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::error::Error;
use crate::film;
use crate::render::prepared::FrameSpheres;
use crate::render::{
    Accel, AovSet, Backend, PixelBounds, Prepared, Progress, RayCounts, RenderOptions, RenderStats,
};
use crate::scene::{Animation, RenderOverrides, RenderSettings, Scene, Sphere};

/// Images below this many pixels are rendered one per worker, side by side: splitting a small
/// image's rows over all cores costs more in synchronisation than it gains, and leaves cores
/// idle at the end of each image.
pub const SMALL_IMAGE_PIXELS: u64 = 256 * 1024;

/// A scene file of a batch.
pub struct Input {
    /// How messages name it: the path as given.
    pub name: String,
    /// What `{scene}` becomes in output names: the file stem.
    pub stem: String,
    pub animation: Animation,
    /// How long reading and checking the scene file took (counted in the first of its images
    /// that a run renders).
    pub load: Duration,
}

/// One image of a batch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// Index into the batch's inputs.
    pub input: usize,
    /// The global frame index.
    pub frame: u32,
    pub path: PathBuf,
}

/// The most images one batch may hold, all shards together: a million frames of each of four
/// scenes. Past this the list of images alone takes gigabytes; split the batch.
pub const MAX_BATCH_IMAGES: u64 = 4 * crate::scene::MAX_FRAMES as u64;

/// Every image of `inputs`: each scene's `frames` (all of its frames when `None`), named by
/// `pattern`. Refuses a selection past a scene's last frame, a batch of more than
/// [`MAX_BATCH_IMAGES`] (before listing it), and names that would collide.
pub fn plan(
    inputs: &[Input],
    frames: Option<&FrameSpec>,
    pattern: &OutputPattern,
) -> Result<Vec<Job>, String> {
    let selected = frames.map(|spec| (spec.last(), spec.frames()));
    if let Some((last, _)) = &selected {
        if let Some(input) = inputs
            .iter()
            .find(|input| *last >= input.animation.frames())
        {
            let count = input.animation.frames();
            return Err(format!(
                "{}: --frames selects frame {last}, but the scene has {}",
                input.name,
                match count {
                    1 => "only frame 0 (it has no [animation])".to_owned(),
                    _ => format!("frames 0 to {}", count - 1),
                }
            ));
        }
    }
    let images: u64 = inputs
        .iter()
        .map(|input| match &selected {
            Some((_, frames)) => frames.len() as u64,
            None => u64::from(input.animation.frames()),
        })
        .sum();
    if images > MAX_BATCH_IMAGES {
        return Err(format!(
            "the batch has {images} images, more than the {MAX_BATCH_IMAGES} one batch may hold; split it into several runs"
        ));
    }
    let mut jobs = Vec::with_capacity(images as usize);
    for (index, input) in inputs.iter().enumerate() {
        let job = |frame| Job {
            input: index,
            frame,
            path: pattern.path(&input.stem, frame),
        };
        match &selected {
            Some((_, frames)) => jobs.extend(frames.iter().map(job)),
            None => jobs.extend((0..input.animation.frames()).map(job)),
        }
    }
    if pattern.has_scene() {
        if let Some(input) = inputs.iter().find(|input| !usable_stem(&input.stem)) {
            return Err(format!(
                "{}: the file name makes {{scene}} {:?}, which would leave the output folder; rename the file",
                input.name, input.stem
            ));
        }
    }
    if inputs.len() > 1 && !pattern.has_scene() {
        return Err(format!(
            "{} scenes need an output pattern with {{scene}} (as in -o 'out/{{scene}}.png') so that their images do not overwrite each other",
            inputs.len()
        ));
    }
    let animated = jobs.windows(2).any(|pair| pair[0].input == pair[1].input);
    if animated && !pattern.has_frame() {
        return Err(
            "several frames of a scene need an output pattern with {frame} or {frame:04} (as in -o 'out/{scene}_{frame:04}.png')"
                .to_owned(),
        );
    }
    // Compared with `..` resolved: `{scene}/../out.png` names one file for every scene.
    let mut owners: HashMap<Cow<Path>, &Job> = HashMap::new();
    for job in &jobs {
        if let Some(first) = owners.insert(pattern::normalized(&job.path), job) {
            let both = format!(
                "{} frame {} and {} frame {} would both be written to",
                inputs[first.input].name, first.frame, inputs[job.input].name, job.frame,
            );
            return Err(if first.path == job.path {
                format!(
                    "{both} {}; {{scene}} is the file name without its folder, so scenes with the same file name need distinct names (or separate runs)",
                    job.path.display()
                )
            } else {
                format!(
                    "{both} {}: {} and {} are one file once `..` is resolved; name each image's folder without leaving it",
                    pattern::normalized(&job.path).display(),
                    first.path.display(),
                    job.path.display()
                )
            });
        }
    }
    Ok(jobs)
}

/// Whether a scene's file stem can stand for `{scene}` in a path: one name, not `.` or `..`
/// (`...toml` has the stem `..`) and no separator.
fn usable_stem(stem: &str) -> bool {
    !matches!(stem, "" | "." | "..") && !stem.contains(['/', '\\'])
}

/// How to render every image of a batch.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub backend: Backend,
    pub accel: Accel,
    pub overrides: RenderOverrides,
    /// The output variables each image gets (EXR outputs only).
    pub aovs: AovSet,
    /// Go on after an image fails to be written (otherwise no new image is started).
    pub keep_going: bool,
    /// Trace and write only these pixels of each image.
    pub crop: Option<PixelBounds>,
    /// Record each image's tracing time in its metadata (which makes two renders of a frame
    /// differ in their bytes).
    pub record_render_time: bool,
}

impl Settings {
    /// The width, height and samples per pixel of `scene`'s images under the overrides (the
    /// whole image's, whatever the crop).
    pub fn image_of(&self, scene: &Scene) -> (u32, u32, u32) {
        let (overrides, render) = (&self.overrides, &scene.render);
        (
            overrides.width.unwrap_or(render.width),
            overrides.height.unwrap_or(render.height),
            overrides.samples.unwrap_or(render.samples),
        )
    }

    /// The width and height traced of each of `scene`'s images: the crop's, or the whole
    /// image's.
    pub fn traced_size(&self, scene: &Scene) -> (u32, u32) {
        let (width, height, _) = self.image_of(scene);
        self.crop
            .map_or((width, height), |crop| (crop.width(), crop.height()))
    }

    /// Whether `input`'s images are rendered side by side, one per worker.
    fn is_small(&self, input: &Input) -> bool {
        let (width, height, _) = self.image_of(input.animation.scene());
        u64::from(width) * u64::from(height) < SMALL_IMAGE_PIXELS
    }
}

/// What became of one image of a batch.
pub enum Event<'a> {
    /// Traced, and written or not.
    Rendered(Rendered<'a>),
    /// Its frame could not be read (a per-frame sphere file missing or bad) or traced as asked
    /// (a crop outside its image): nothing written.
    Invalid { job: &'a Job, error: Error },
}

/// One image, traced, and whether it was written.
pub struct Rendered<'a> {
    pub job: &'a Job,
    /// The scene's render settings, with the command line's overrides.
    pub render: &'a RenderSettings,
    pub stats: RenderStats,
    pub times: StageTimes,
    pub written: Result<(), Error>,
}

/// Where an image's time went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Reading the frame's sphere files, and for the first image of a scene in this run, the
    /// scene file.
    pub load: Duration,
    /// Bringing the tree and the packet layout to the frame.
    pub build: Duration,
    /// Tracing, from the first ray to the last.
    pub trace: Duration,
    /// Encoding and writing the image.
    pub write: Duration,
    /// All of the image's time: these and whatever lies between them.
    pub total: Duration,
}

impl StageTimes {
    fn add(self, other: StageTimes) -> StageTimes {
        StageTimes {
            load: self.load + other.load,
            build: self.build + other.build,
            trace: self.trace + other.trace,
            write: self.write + other.write,
            total: self.total + other.total,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default)]
pub struct Summary {
    /// Images traced and written.
    pub finished: usize,
    /// Images traced but not written.
    pub failed: usize,
    /// Images whose frame could not be read.
    pub invalid: usize,
    pub rays: RayCounts,
    /// The images' stage times, added up (over workers, for images rendered side by side).
    pub times: StageTimes,
    /// Wall-clock time of the whole run.
    pub elapsed: Duration,
}

impl Summary {
    fn add(mut self, other: Summary) -> Summary {
        self.finished += other.finished;
        self.failed += other.failed;
        self.invalid += other.invalid;
        self.rays = self.rays + other.rays;
        self.times = self.times.add(other.times);
        self
    }

    pub fn images_per_second(&self) -> f64 {
        self.finished as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    pub fn mrays_per_second(&self) -> f64 {
        self.rays.total() as f64 / self.elapsed.as_secs_f64().max(1e-9) / 1e6
    }
}

/// Renders and writes `jobs` on the current rayon pool, calling `report` once per image as it
/// is written or refused (from any worker), until done or `stop` is requested. Every image's
/// tracing counts into `progress` (see [`work`] for its whole).
///
/// Each scene is prepared once ([`Prepared`]) and brought from frame to frame, so that an image
/// costs its tracing; images of one scene are in ascending frame order.
pub fn run<'a>(
    inputs: &'a [Input],
    jobs: &[Job],
    settings: &Settings,
    stop: &Stop,
    progress: &Progress,
    report: &(dyn Fn(Event<'_>) + Sync),
) -> Summary {
    let start = Instant::now();
    let failed = AtomicBool::new(false);
    let load_reported: Vec<AtomicBool> = inputs.iter().map(|_| AtomicBool::new(false)).collect();
    // `prepared` is the scene last prepared on this worker, if any, and which input it is;
    // `ahead`, the job's per-frame sphere files if they were read ahead.
    let render_one = |prepared: &mut Option<(usize, Prepared<'a>)>,
                      job: &Job,
                      ahead: Option<FrameSpheres>|
     -> (Summary, Vec<Sphere>) {
        if stop.requested().is_some() || failed.load(Ordering::Relaxed) {
            return (Summary::default(), Vec::new());
        }
        let started = Instant::now();
        let input = &inputs[job.input];
        let prepared = match prepared {
            Some((index, prepared)) if *index == job.input => prepared,
            _ => {
                let fresh = Prepared::new(
                    &input.animation,
                    settings.overrides,
                    settings.accel,
                    settings.backend,
                );
                &mut prepared.insert((job.input, fresh)).1
            }
        };
        // The wait for files read ahead is this image's time; their reading, in the shadow of
        // the last image, is not.
        let mut waited = Duration::ZERO;
        let (updated, memory) = match ahead {
            Some(read) => {
                waited = read.load;
                prepared.update_from(read)
            }
            None => (prepared.update(job.frame), Vec::new()),
        };
        // A frame refused before anything is written: its files could not be read, or it
        // cannot be traced as asked (a crop outside its image).
        let refuse = |error: Error| {
            if !settings.keep_going {
                failed.store(true, Ordering::Relaxed);
            }
            report(Event::Invalid { job, error });
            Summary {
                invalid: 1,
                ..Summary::default()
            }
        };
        let updated = match updated {
            Ok(updated) => updated,
            Err(error) => return (refuse(error.into()), memory),
        };
        let options = RenderOptions {
            frame: job.frame,
            aovs: settings.aovs,
            crop: settings.crop,
            ..RenderOptions::new(settings.backend, settings.accel)
        };
        let rendered = match prepared.render(&updated, &options, progress) {
            Ok(rendered) => rendered,
            Err(error) => return (refuse(error), memory),
        };
        let stats = rendered.stats;
        let writing = Instant::now();
        let metadata = film::Metadata {
            scene: input.name.clone(),
            frame: job.frame,
            samples: stats.samples,
            render_time: settings.record_render_time.then_some(stats.elapsed),
        };
        // Written to a temporary file renamed into place: no partial image under its name.
        let written = film::write(&rendered.framebuffer, &rendered.aovs, &job.path, &metadata);
        let write = writing.elapsed();
        let first_of_scene = !load_reported[job.input].swap(true, Ordering::Relaxed);
        let scene_load = if first_of_scene {
            input.load
        } else {
            Duration::ZERO
        };
        let times = StageTimes {
            load: scene_load + updated.load,
            build: updated.build,
            trace: stats.elapsed,
            write,
            total: scene_load + waited + started.elapsed(),
        };
        let ok = written.is_ok();
        if !ok && !settings.keep_going {
            failed.store(true, Ordering::Relaxed);
        }
        report(Event::Rendered(Rendered {
            job,
            render: prepared.render_settings(),
            stats,
            times,
            written,
        }));
        let summary = Summary {
            finished: usize::from(ok),
            failed: usize::from(!ok),
            rays: stats.rays,
            times,
            ..Summary::default()
        };
        (summary, memory)
    };
    let small: Vec<bool> = inputs
        .iter()
        .map(|input| settings.is_small(input))
        .collect();
    let (small_jobs, large_jobs): (Vec<&Job>, Vec<&Job>) =
        jobs.iter().partition(|job| small[job.input]);
    // Small images side by side, each worker keeping the scene it last prepared for the next
    // image of its share (consecutive images, so mostly of one scene); the driver's own row
    // loop nested inside is cheap, since rayon runs it on the worker that started it unless
    // another one is idle.
    let side_by_side = small_jobs
        .par_iter()
        .map_init(|| None, |prepared, job| render_one(prepared, job, None).0)
        .reduce(Summary::default, Summary::add);
    // Large images one after another, each over all workers, through one preparation a scene.
    // The next image's per-frame sphere files are read on a thread of their own while this
    // one renders: the reading is one core's work, which would leave the others idle.
    let one_by_one = std::thread::scope(|scope| {
        let mut prepared = None;
        let mut ahead: Option<std::thread::ScopedJoinHandle<FrameSpheres>> = None;
        let mut memory = Vec::new();
        let mut summary = Summary::default();
        for (index, job) in large_jobs.iter().enumerate() {
            if stop.requested().is_some() || failed.load(Ordering::Relaxed) {
                break;
            }
            let waiting = Instant::now();
            let read = ahead.take().and_then(|reading| reading.join().ok());
            let read = read.map(|mut read| {
                read.load = waiting.elapsed();
                read
            });
            if let Some(next) = large_jobs.get(index + 1) {
                let animation = &inputs[next.input].animation;
                if next.input == job.input && !animation.frame_files().is_empty() {
                    let (frame, memory) = (next.frame, std::mem::take(&mut memory));
                    ahead = Some(scope.spawn(move || FrameSpheres::read(animation, frame, memory)));
                }
            }
            let (rendered, spare) = render_one(&mut prepared, job, read);
            summary = summary.add(rendered);
            memory = spare;
        }
        summary
    });
    Summary {
        elapsed: start.elapsed(),
        ..side_by_side.add(one_by_one)
    }
}

/// The pixel samples that tracing `jobs` takes: the whole of the [`Progress`] that [`run`]
/// counts.
pub fn work(inputs: &[Input], jobs: &[Job], settings: &Settings) -> u64 {
    jobs.iter()
        .map(|job| {
            let scene = inputs[job.input].animation.scene();
            let (width, height) = settings.traced_size(scene);
            let (_, _, samples) = settings.image_of(scene);
            u64::from(width) * u64::from(height) * u64::from(samples)
        })
        .sum()
}

/// What a worker takes for each sphere of the scene it prepares: up to two tree nodes (a tree
/// of one sphere a leaf) and the sphere's place in the tree's order, and the packet layout's
/// constants and shading record; and [`COPIED_BYTES_PER_SPHERE`] more where frames change the
/// spheres.
pub const PREPARED_BYTES_PER_SPHERE: u64 = (2 * std::mem::size_of::<crate::accel::Node>()
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<crate::packet::soa::SphereConstants>()
    + std::mem::size_of::<[f32; 8]>()) as u64;

/// A worker's copy of a sphere, which it keeps only where frames change the spheres
/// ([`Animation::changes_spheres`]); others it reads where the scene holds them.
pub const COPIED_BYTES_PER_SPHERE: u64 = std::mem::size_of::<Sphere>() as u64;

/// The memory a batch takes at most beyond what the process holds when it starts: the images
/// of one scene, which need the most.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MemoryNeed {
    pub bytes: u64,
    /// The input whose images need it, and the width and height traced of each.
    pub input: usize,
    pub size: (u32, u32),
    /// How many of its images are rendered at once (small ones side by side, one per worker).
    pub at_once: u64,
    /// What one of them takes for each pixel: the framebuffer and the AOV planes.
    pub bytes_per_pixel: u64,
    /// The spheres counted, and what one of them takes for each (see
    /// [`PREPARED_BYTES_PER_SPHERE`]).
    pub spheres: u64,
    pub bytes_per_sphere: u64,
}

/// What rendering `jobs` of `inputs` on `threads` workers takes at most: for each image, its
/// framebuffer and AOV planes (the encoders read them a row at a time and keep no copy) and
/// the worker's tree and layout over the scene's spheres (and its copy of them, where frames
/// change them), times the images held at once. The spheres of per-frame sphere files are not
/// known before they are read, and not counted.
/// `None` when there is no job.
pub fn memory_needed(
    inputs: &[Input],
    jobs: &[Job],
    settings: &Settings,
    threads: usize,
) -> Option<MemoryNeed> {
    let bytes_per_pixel = std::mem::size_of::<glam::Vec3>() as u64
        + crate::render::Aovs::bytes_per_pixel(settings.aovs);
    let small_jobs = jobs
        .iter()
        .filter(|job| settings.is_small(&inputs[job.input]))
        .count() as u64;
    let side_by_side = small_jobs.min(threads.max(1) as u64);
    jobs.iter()
        .map(|job| {
            let input = &inputs[job.input];
            let scene = input.animation.scene();
            let (width, height) = settings.traced_size(scene);
            let pixels = u64::from(width) * u64::from(height);
            let spheres = scene.spheres.len() as u64;
            let per_sphere = if input.animation.changes_spheres() {
                PREPARED_BYTES_PER_SPHERE + COPIED_BYTES_PER_SPHERE
            } else {
                PREPARED_BYTES_PER_SPHERE
            };
            let image = pixels * bytes_per_pixel + spheres * per_sphere;
            let at_once = if settings.is_small(input) {
                side_by_side
            } else {
                1
            };
            MemoryNeed {
                bytes: image * at_once,
                input: job.input,
                size: (width, height),
                at_once,
                bytes_per_pixel,
                spheres,
                bytes_per_sphere: per_sphere,
            }
        })
        .max_by_key(|need| need.bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_animation;

    fn input(name: &str, frames: u32) -> Input {
        let source = format!("[render]\nwidth = 8\nheight = 6\n[animation]\nframes = {frames}\n");
        Input {
            name: format!("{name}.toml"),
            stem: name.to_owned(),
            animation: parse_animation(&source, name).unwrap(),
            load: Duration::ZERO,
        }
    }

    fn paths(jobs: &[Job]) -> Vec<String> {
        jobs.iter()
            .map(|job| job.path.display().to_string())
            .collect()
    }

    #[test]
    fn a_batch_is_scene_by_scene_then_frame_by_frame() {
        let pattern = OutputPattern::parse("{scene}-{frame}.png").unwrap();
        let jobs = plan(&[input("a", 3), input("b", 2)], None, &pattern).unwrap();
        assert_eq!(
            paths(&jobs),
            ["a-0.png", "a-1.png", "a-2.png", "b-0.png", "b-1.png"]
        );
        let spec = FrameSpec::parse("1").unwrap();
        let jobs = plan(&[input("a", 3), input("b", 2)], Some(&spec), &pattern).unwrap();
        assert_eq!(paths(&jobs), ["a-1.png", "b-1.png"]);
    }

    /// A frame that cannot be traced as asked is reported refused, and nothing is written.
    #[test]
    fn a_crop_outside_the_images_refuses_each_frame() {
        let dir = tempfile::tempdir().unwrap();
        let inputs = [input("a", 2)];
        let pattern = format!("{}/{{frame}}.png", dir.path().display());
        let jobs = plan(&inputs, None, &OutputPattern::parse(&pattern).unwrap()).unwrap();
        let settings = Settings {
            backend: Backend::Packet,
            accel: Accel::Auto,
            overrides: RenderOverrides::default(),
            aovs: AovSet::NONE,
            keep_going: true,
            // The images are 8x6.
            crop: Some(PixelBounds {
                x0: 0,
                x1: 9,
                y0: 0,
                y1: 6,
            }),
            record_render_time: false,
        };
        let refused = std::sync::Mutex::new(Vec::new());
        let summary = run(
            &inputs,
            &jobs,
            &settings,
            &Stop::default(),
            &Progress::new(),
            &|event| {
                if let Event::Invalid { job, error } = event {
                    refused.lock().unwrap().push((job.frame, error.to_string()));
                }
            },
        );
        assert_eq!((summary.invalid, summary.finished), (2, 0));
        let refused = refused.into_inner().unwrap();
        assert_eq!(refused.len(), 2);
        assert!(refused[0].1.contains("leaves the 8x6 image"), "{refused:?}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn colliding_or_out_of_range_batches_are_refused() {
        let refused = |inputs: &[Input], frames: Option<&str>, pattern: &str| {
            let spec = frames.map(|spec| FrameSpec::parse(spec).unwrap());
            let pattern = OutputPattern::parse(pattern).unwrap();
            plan(inputs, spec.as_ref(), &pattern).unwrap_err()
        };
        let two = [input("a", 1), input("b", 1)];
        assert!(refused(&two, None, "x.png").contains("{scene}"));
        assert!(refused(&[input("a", 2)], None, "{scene}.png").contains("{frame}"));
        assert!(refused(&[input("a", 2)], Some("2"), "{frame}.png").contains("frames 0 to 1"));
        assert!(refused(&[input("a", 1)], Some("1"), "x.png").contains("only frame 0"));
        let twins = [input("a", 1), input("a", 1)];
        assert!(refused(&twins, None, "{scene}.png").contains("both be written to a.png"));
        // The same file under two names.
        let two = [input("a", 1), input("b", 1)];
        assert!(refused(&two, None, "{scene}/../out.png").contains(
            "a.toml frame 0 and b.toml frame 0 would both be written to out.png: a/../out.png and b/../out.png are one file"
        ));
        let frames = [input("a", 4)];
        assert!(refused(&frames, Some("0-3"), "f{frame}/../x.png")
            .contains("a.toml frame 0 and a.toml frame 1 would both be written to x.png"));
        assert!(plan(
            &frames,
            None,
            &OutputPattern::parse("f{frame}/../{frame}.png").unwrap()
        )
        .is_ok());
        let dots = Input {
            stem: "..".to_owned(),
            ..input("...", 1)
        };
        assert!(refused(&[dots], None, "out/{scene}.png").contains("would leave the output folder"));
        let long: Vec<Input> = (0..5).map(|_| input("a", 1_000_000)).collect();
        assert!(refused(&long, None, "{scene}{frame}.png").contains("more than the 4000000"));
    }

    /// The settings of a batch of images of `width` x `height` with the planes `aovs`.
    fn settings(aovs: AovSet, width: u32, height: u32) -> Settings {
        Settings {
            backend: Backend::Packet,
            accel: Accel::Auto,
            overrides: RenderOverrides {
                width: Some(width),
                height: Some(height),
                ..RenderOverrides::default()
            },
            aovs,
            keep_going: false,
            crop: None,
            record_render_time: false,
        }
    }

    #[test]
    fn the_memory_a_batch_needs_counts_the_planes_asked_for_and_the_images_at_once() {
        let inputs = [input("a", 4)];
        let pattern = OutputPattern::parse("{frame}.exr").unwrap();
        let jobs = plan(&inputs, None, &pattern).unwrap();
        let large = settings(AovSet::NONE, 32_768, 8_192);
        let need = memory_needed(&inputs, &jobs, &large, 2).unwrap();
        assert_eq!((need.bytes_per_pixel, need.at_once), (12, 1));
        assert_eq!(
            need.bytes,
            12 << 28,
            "a framebuffer of 2^28 pixels, one at a time"
        );
        let every = crate::render::Aov::ALL.into_iter().collect();
        let need = memory_needed(&inputs, &jobs, &settings(every, 32_768, 8_192), 2).unwrap();
        assert_eq!(need.bytes_per_pixel, 12 + 4 + 12 + 4 + 12);
        // Small images: one per worker, at most as many as there are images.
        let small = settings(AovSet::NONE, 100, 100);
        let need = memory_needed(&inputs, &jobs, &small, 8).unwrap();
        assert_eq!((need.at_once, need.bytes), (4, 4 * 12 * 100 * 100));
        assert_eq!(
            memory_needed(&inputs, &jobs[..1], &small, 8)
                .unwrap()
                .at_once,
            1
        );
        assert_eq!(memory_needed(&inputs, &[], &small, 8), None);
        // A crop traces, and holds, only its pixels.
        let cropped = Settings {
            crop: Some(PixelBounds {
                x0: 0,
                x1: 1024,
                y0: 4096,
                y1: 4608,
            }),
            ..large
        };
        let need = memory_needed(&inputs, &jobs, &cropped, 2).unwrap();
        assert_eq!((need.size, need.bytes), ((1024, 512), 12 * 1024 * 512));
        let pattern = OutputPattern::parse("x.png").unwrap();
        assert!(plan(
            &[input("a", 2)],
            Some(&FrameSpec::parse("1").unwrap()),
            &pattern
        )
        .is_ok());
    }

    #[test]
    fn a_worker_copies_the_spheres_only_where_frames_change_them() {
        let scene = |keyframe: &str| {
            let spheres = (0..10)
                .map(|i| {
                    format!("[[spheres]]\nname = \"s{i}\"\ncenter = [{i}, 0, 3]\nradius = 1\ncolor = [9, 9, 9]\n")
                })
                .collect::<String>();
            let source = format!(
                "[render]\nwidth = 8\nheight = 6\n{spheres}[animation]\nframes = 2\n{keyframe}"
            );
            Input {
                name: "s.toml".to_owned(),
                stem: "s".to_owned(),
                animation: parse_animation(&source, "s").unwrap(),
                load: Duration::ZERO,
            }
        };
        let still = scene("");
        let moving = scene("[[animation.spheres]]\nname = \"s3\"\nframe = 1\ncenter = [3, 1, 3]\n");
        let pattern = OutputPattern::parse("{frame}.png").unwrap();
        let need = |input: Input| {
            let inputs = [input];
            let jobs = plan(&inputs, None, &pattern).unwrap();
            memory_needed(&inputs, &jobs, &settings(AovSet::NONE, 8, 6), 1)
                .unwrap()
                .bytes
        };
        let pixels = 12 * 8 * 6;
        // 10 spheres: two nodes, an order entry, the packet constants and shading record each,
        // and a sphere copied where a keyframe moves one.
        assert_eq!(need(still), pixels + 10 * (64 + 4 + 32 + 32));
        assert_eq!(need(moving), pixels + 10 * (64 + 4 + 32 + 32 + 40));
    }
}
