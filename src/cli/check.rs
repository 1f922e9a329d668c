//! `raypack check`: validate scene files without rendering them.

use std::path::PathBuf;

use raypack::scene;

use super::count;
use crate::Failure;

#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scene files (TOML).
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
}

pub fn run(args: &CheckArgs) -> Result<(), Failure> {
    let scenes = &args.scenes;
    let mut invalid = Vec::new();
    for path in scenes {
        match scene::load_scene(path) {
            Ok(scene) => eprintln!(
                "{}: ok ({}x{}, {}, {})",
                path.display(),
                scene.render.width,
                scene.render.height,
                count(scene.spheres.len(), "sphere"),
                count(scene.lights.len(), "light")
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
