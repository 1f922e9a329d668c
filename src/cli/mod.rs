//! The subcommands, each with its clap arguments, and what render and bench share: the scene
//! source, the size and depth overrides, output folder checks and signal handling.

pub mod bench;
pub mod check;
pub mod cpu;
pub mod diff;
pub mod generate;
pub mod render;

use std::path::Path;

use raypack::batch::{Input, Stop};
use raypack::scene::{self, Animation, RenderOverrides, Scene};

use crate::{usage, Failure};

/// The flags that replace a scene's render settings, for render and bench alike.
#[derive(clap::Args)]
pub struct OverrideArgs {
    /// Image width in pixels, replacing the scene's.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SIDE)))]
    width: Option<u32>,
    /// Image height in pixels, replacing the scene's.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SIDE)))]
    height: Option<u32>,
    /// Reflection depth, replacing the scene's recursion_depth.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=i64::from(scene::MAX_RECURSION_DEPTH)))]
    depth: Option<u32>,
    /// Samples per pixel (antialiasing), replacing the scene's samples; 1 is the book's image.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=i64::from(scene::MAX_SAMPLES)))]
    spp: Option<u32>,
}

impl OverrideArgs {
    /// The overrides, checked against each scene: clap bounds every flag alone, but the final
    /// size also takes the side that a scene keeps.
    pub fn validated<'a>(
        &self,
        scenes: impl IntoIterator<Item = &'a Scene>,
    ) -> Result<RenderOverrides, Failure> {
        let overrides = RenderOverrides {
            width: self.width,
            height: self.height,
            recursion_depth: self.depth,
            samples: self.spp,
        };
        for scene in scenes {
            overrides.validate(scene).map_err(usage)?;
        }
        Ok(overrides)
    }
}

impl OverrideArgs {
    /// The width, height and depth given, with `defaults` for those that are not, checked
    /// together (for a scene that is made rather than loaded).
    pub fn resolve(&self, defaults: (u32, u32, u32)) -> Result<(u32, u32, u32), Failure> {
        let width = self.width.unwrap_or(defaults.0);
        let height = self.height.unwrap_or(defaults.1);
        scene::check_size(width, height).map_err(usage)?;
        Ok((width, height, self.depth.unwrap_or(defaults.2)))
    }
}

/// The scene rendered when none is given: the built-in copy of scenes/book/raytracer-05.toml.
pub fn built_in() -> Input {
    Input {
        name: "<built-in raytracer-05>".to_owned(),
        stem: "raytracer-05".to_owned(),
        animation: Animation::still(scene::book::reflections()),
        load: std::time::Duration::ZERO,
    }
}

/// A scene file, named by its path; its stem is the `{scene}` of output patterns.
pub fn load_file(path: &Path) -> Result<Input, raypack::Error> {
    let start = std::time::Instant::now();
    let animation = scene::load_animation(path)?;
    Ok(Input {
        name: path.display().to_string(),
        stem: path
            .file_stem()
            .map_or_else(String::new, |stem| stem.to_string_lossy().into_owned()),
        animation,
        load: start.elapsed(),
    })
}

/// Refuses an output folder that does not exist before any time is spent tracing.
pub fn check_output_folder(folder: &Path) -> Result<(), Failure> {
    if folder.as_os_str().is_empty() || folder.is_dir() {
        Ok(())
    } else {
        Err(anyhow::anyhow!("the output folder {} does not exist", folder.display()).into())
    }
}

/// "1 sphere", "3 spheres": a count and its noun, for messages.
pub fn count(number: usize, noun: &str) -> String {
    format!("{number} {noun}{}", if number == 1 { "" } else { "s" })
}

/// Writes `text` to stdout. A closed stdout (`raypack diff a b | head -1`) is no failure of the
/// command: what it does and its exit code stay the same, and the output is dropped.
pub fn print(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    let _ = stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush());
}

/// A stop that SIGINT, SIGTERM, SIGHUP and SIGQUIT request, for work that keeps what finished.
pub fn stop_on_signals() -> Result<Stop, Failure> {
    signal_failure(Stop::on_signals())
}

/// SIGINT, SIGTERM, SIGHUP and SIGQUIT end the process at once (removing temporary files), for a
/// single image.
pub fn exit_on_signals() -> Result<Stop, Failure> {
    signal_failure(Stop::exit_on_signals())
}

fn signal_failure(stop: std::io::Result<Stop>) -> Result<Stop, Failure> {
    stop.map_err(|e| anyhow::anyhow!("cannot handle signals: {e}").into())
}

/// A command-line number of seconds: finite and above zero.
fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(seconds) if seconds > 0.0 && seconds.is_finite() => Ok(seconds),
        _ => Err(format!("{text:?} is not a positive number of seconds")),
    }
}
