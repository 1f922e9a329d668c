//! TOML scene loading and validation (the contract in SCENES.md).

use std::path::Path;

use super::Scene;
use crate::error::{Error, SceneError};

/// Reads and validates a scene file. Every problem becomes a [`SceneError`] naming the file
/// (and line, column and key where they apply).
pub fn load_scene(path: &Path) -> Result<Scene, Error> {
    let _ = path;
    todo!()
}

/// Parses and validates scene text; `file` is the name used in error messages.
pub fn parse_scene(source: &str, file: &str) -> Result<Scene, SceneError> {
    let _ = (source, file);
    todo!()
}
