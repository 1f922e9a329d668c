//! The one scene model, shared by both backends: plain data, already validated.
//!
//! A [`Scene`] is built by the TOML loader ([`mod@load`]), by the built-in book scene
//! ([`book::reflections`]) or by code (tests, benchmarks). The backends never see TOML,
//! and this module knows neither backend.

pub mod animation;
pub mod book;
mod camera;
pub mod columns;
pub mod load;
pub mod ply;
pub mod random;
mod validate;
pub mod write;

pub use animation::{Animation, FramePath, MAX_FRAMES};
pub use camera::{Camera, Viewport};
pub use load::{
    load, load_animation, load_scene, parse_animation, parse_scene, Loaded, SphereSource,
    MAX_SCENE_BYTES,
};

use glam::Vec3;

/// The largest `recursion_depth` a scene may ask for. The book's demos use 0 to 5; past a few
/// dozen bounces a mirror adds less than one 8-bit level, and the cap keeps the recursive
/// scalar reference far from the stack limit.
pub const MAX_RECURSION_DEPTH: u32 = 64;
/// The most spheres a scene may hold: 5 * 10^7, a bound set by memory. Sphere ids are `u32`
/// (`u32::MAX` meaning none), so the ids alone would allow 4e9; but a sphere costs 40 bytes in
/// the scene model, 40 more in the per-frame copy a render takes, 56 in the packet backend's
/// structure-of-arrays copy and about 40 in the bounding volume hierarchy. Measured, a render
/// of 10^7 spheres peaks at 1.64 GB without the hierarchy, 164 bytes a sphere, so about 204
/// with it: 10 GB at the cap, which leaves a 24 GB machine room for the largest framebuffer
/// (3 GiB) and a second scene of a batch being prepared. Scenes that large come from sphere
/// files (PLY); as TOML they would be 6 GB of text.
pub const MAX_SPHERES: usize = 50_000_000;
/// What a sphere costs in the scene model: the budget is 64 bytes.
const _: () = assert!(std::mem::size_of::<Sphere>() <= 40);

/// The most samples per pixel a scene may ask for (SCENES.md: 1..=4096).
pub const MAX_SAMPLES: u32 = 4096;

/// The largest width or height.
pub const MAX_SIDE: u32 = 32_768;
/// The largest pixel count: 2^28 pixels, a 3 GiB f32 framebuffer.
pub const MAX_PIXELS: u64 = 1 << 28;

#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub render: RenderSettings,
    pub camera: Camera,
    pub spheres: Vec<Sphere>,
    pub lights: Vec<Light>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// RGB 0..255, returned by rays that hit nothing.
    pub background: Vec3,
    /// Reflection bounces; 0 = no reflections.
    pub recursion_depth: u32,
    /// Trace shadow rays (false for the book's chapter-3 demos).
    pub shadows: bool,
    /// `t_min` of shadow and reflection rays.
    pub epsilon: f32,
    /// Samples per pixel, 1..=[`MAX_SAMPLES`]; 1 is the book's ray through the pixel's point.
    pub samples: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 600,
            height: 600,
            background: Vec3::ZERO,
            recursion_depth: 3,
            shadows: true,
            epsilon: 0.001,
            samples: 1,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    /// RGB 0..255.
    pub color: Vec3,
    /// Phong exponent; `None` is matte (the book's `-1`).
    pub specular: Option<f32>,
    /// 0 (none) ..= 1 (perfect mirror).
    pub reflective: f32,
}

impl Sphere {
    /// The Phong exponent of a matte sphere as the book, scene files, sphere files and arrays
    /// write it.
    pub const MATTE: f32 = -1.0;

    /// A written exponent as [`Sphere::specular`] keeps it: `None` for [`Sphere::MATTE`].
    pub fn specular_from_book(value: f32) -> Option<f32> {
        (value != Sphere::MATTE).then_some(value)
    }

    /// [`Sphere::specular`] as the book writes it: [`Sphere::MATTE`] for a matte sphere.
    pub fn book_specular(&self) -> f32 {
        self.specular.unwrap_or(Sphere::MATTE)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    Ambient {
        intensity: f32,
    },
    Point {
        intensity: f32,
        position: Vec3,
    },
    /// `direction` points *towards* the light and is not normalised.
    Directional {
        intensity: f32,
        direction: Vec3,
    },
}

impl Light {
    pub fn intensity(&self) -> f32 {
        match *self {
            Light::Ambient { intensity }
            | Light::Point { intensity, .. }
            | Light::Directional { intensity, .. } => intensity,
        }
    }
}

impl Scene {
    /// The scene with its image size and reflection depth replaced where `Some`
    /// (the command line's `--width`, `--height`, `--depth`, `--spp`). The values must already be
    /// within the scene limits; see [`RenderOverrides::validate`].
    pub fn with_overrides(mut self, overrides: &RenderOverrides) -> Scene {
        if let Some(width) = overrides.width {
            self.render.width = width;
        }
        if let Some(height) = overrides.height {
            self.render.height = height;
        }
        if let Some(depth) = overrides.recursion_depth {
            self.render.recursion_depth = depth;
        }
        if let Some(samples) = overrides.samples {
            self.render.samples = samples;
        }
        self
    }

    pub fn pixel_count(&self) -> u64 {
        u64::from(self.render.width) * u64::from(self.render.height)
    }
}

/// Command-line replacements for a scene's `[render]` settings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderOverrides {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub recursion_depth: Option<u32>,
    pub samples: Option<u32>,
}

impl RenderOverrides {
    /// Checks the overrides against the same limits a scene file obeys, with the final size
    /// (an override of one side combined with the scene's other side).
    pub fn validate(&self, scene: &Scene) -> Result<(), String> {
        let width = self.width.unwrap_or(scene.render.width);
        let height = self.height.unwrap_or(scene.render.height);
        check_size(width, height)?;
        if let Some(depth) = self.recursion_depth {
            check_depth(depth)?;
        }
        if let Some(samples) = self.samples {
            check_samples(samples)?;
        }
        Ok(())
    }
}

/// The image-size rule shared by scene files and command-line overrides.
pub fn check_size(width: u32, height: u32) -> Result<(), String> {
    for (name, side) in [("width", width), ("height", height)] {
        if side == 0 || side > MAX_SIDE {
            return Err(format!(
                "{name} must be an integer from 1 to {MAX_SIDE}, got {side}"
            ));
        }
    }
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_PIXELS {
        return Err(format!(
            "{width}x{height} is {pixels} pixels; the framebuffer holds at most {MAX_PIXELS} (2^28)"
        ));
    }
    Ok(())
}

/// The reflection-depth rule shared by scene files and command-line overrides.
pub fn check_depth(depth: u32) -> Result<(), String> {
    if depth > MAX_RECURSION_DEPTH {
        return Err(format!(
            "recursion_depth must be from 0 to {MAX_RECURSION_DEPTH}, got {depth}"
        ));
    }
    Ok(())
}

/// The samples-per-pixel rule shared by scene files and command-line overrides.
pub fn check_samples(samples: u32) -> Result<(), String> {
    if samples == 0 || samples > MAX_SAMPLES {
        return Err(format!(
            "samples must be from 1 to {MAX_SAMPLES}, got {samples}"
        ));
    }
    Ok(())
}
