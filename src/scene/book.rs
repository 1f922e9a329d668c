//! The built-in scene: the book's reflections demo (`scenes/book/raytracer-05.toml`).

use super::{parse_scene, Scene};

/// The source of the built-in scene, the same file that `scenes/book` ships.
pub const REFLECTIONS_TOML: &str = include_str!("../../scenes/book/raytracer-05.toml");

/// The book's demo 05: four spheres, three lights, reflections at depth 3. Rendered when no
/// scene file is given.
pub fn reflections() -> Scene {
    parse_scene(REFLECTIONS_TOML, "<built-in raytracer-05>")
        .expect("the built-in scene is a valid scene file")
}
