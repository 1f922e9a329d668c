//! The camera and the book's CanvasToViewport.

use glam::{Mat3, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The origin of every primary ray.
    pub position: Vec3,
    /// A view direction `D` becomes `rotation * D` (the book's `MultiplyMV`).
    pub rotation: Mat3,
    /// Viewport width and height; `None` = height 1 and width = image width / height,
    /// resolved per image so a `--width`/`--height` override keeps square pixels.
    pub viewport: Option<(f32, f32)>,
    /// Distance `d` from the camera to the viewport, and `t_min` of primary rays.
    pub projection_plane: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            position: Vec3::ZERO,
            rotation: Mat3::IDENTITY,
            viewport: None,
            projection_plane: 1.0,
        }
    }
}

/// Maps canvas pixels to primary-ray directions for one image size.
///
/// The render driver makes every primary ray of both backends from it.
#[derive(Debug, Clone, Copy)]
pub struct Viewport {
    pub rotation: Mat3,
    pub viewport_width: f32,
    pub viewport_height: f32,
    /// Image width and height, as floats.
    pub width: f32,
    pub height: f32,
    /// The projection plane distance `d`.
    pub distance: f32,
}

impl Viewport {
    pub fn new(camera: &Camera, width: u32, height: u32) -> Viewport {
        let (width, height) = (width as f32, height as f32);
        let (viewport_width, viewport_height) = camera.viewport.unwrap_or((width / height, 1.0));
        Viewport {
            rotation: camera.rotation,
            viewport_width,
            viewport_height,
            width,
            height,
            distance: camera.projection_plane,
        }
    }

    /// The view direction through pixel (`column`, `row`), row 0 at the top: the direction
    /// through its canvas point, no half-pixel offset, exactly as the book's loop.
    #[inline]
    pub fn direction(&self, column: u32, row: u32) -> Vec3 {
        let (x, y) = self.canvas_point(column, row);
        self.direction_through(x, y)
    }

    /// The book's canvas point of pixel (`column`, `row`): `x = c - W/2`, `y = H/2 - 1 - r`
    /// (half-integers when a side is odd, as in the book).
    #[inline]
    pub fn canvas_point(&self, column: u32, row: u32) -> (f32, f32) {
        (
            column as f32 - self.width / 2.0,
            self.height / 2.0 - 1.0 - row as f32,
        )
    }

    /// The view direction through canvas point (`x`, `y`): `D = R * (x * Vw / W, y * Vh / H, d)`.
    #[inline]
    pub fn direction_through(&self, x: f32, y: f32) -> Vec3 {
        self.rotation
            * Vec3::new(
                x * self.viewport_width / self.width,
                y * self.viewport_height / self.height,
                self.distance,
            )
    }
}
