//! Where each pixel's samples lie, and the primary rays through them.
//!
//! The pattern is Kensler's correlated multi-jittered sampling ("Correlated Multi-Jittered
//! Sampling", Pixar Technical Memo 13-01, 2013): `n` points in an `m x k` grid of cells
//! (`m = floor(sqrt(n))`, `k = ceil(n / m)`), one point per cell, whose x and y are each also
//! stratified into `n` slices, so that an edge at any angle, horizontal and vertical ones
//! included, is met by evenly spread samples. Chosen over plain stratified jitter because it
//! works for every `n` from 1 to 4096, not only squares, and over a low-discrepancy sequence
//! because each pixel's pattern is its own permutation, drawn from a hash of the pixel and the
//! frame: no structure repeats from pixel to pixel to alias against regular scenes. Each sample
//! is a pure function of (pixel, frame, index), a counter-based hash with no random stream, so
//! every sample is the same whatever thread, shard or backend computes it.

use std::ops::Range;

use glam::Vec3;

use crate::scene::{Scene, Viewport};

/// The samples of every pixel of one frame.
#[derive(Debug, Clone, Copy)]
pub struct SamplePattern {
    samples: u32,
    /// Columns `m` and rows `k` of the grid of cells, `m * k >= samples`.
    columns: u32,
    rows: u32,
    frame: u32,
}

impl SamplePattern {
    /// `samples` points per pixel (at least 1) for frame `frame` of an animation (0 for a still).
    pub fn new(samples: u32, frame: u32) -> SamplePattern {
        let samples = samples.max(1);
        let columns = samples.isqrt();
        SamplePattern {
            samples,
            columns,
            rows: samples.div_ceil(columns),
            frame,
        }
    }

    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Sample `index` (below [`SamplePattern::samples`]) of pixel (`column`, `row`), as the
    /// offset from the pixel's point, each coordinate in `[-0.5, 0.5]` (a point may round onto
    /// the square's far edge).
    pub fn offset(&self, column: u32, row: u32, index: u32) -> (f32, f32) {
        let (n, m, k) = (self.samples, self.columns, self.rows);
        let pixel = hash(column ^ hash(row ^ hash(self.frame)));
        let s = permute(index, n, pixel.wrapping_mul(0x51633e2d));
        let cell_x = permute(s % m, m, pixel.wrapping_mul(0x68bc21eb));
        let cell_y = permute(s / m, k, pixel.wrapping_mul(0x02e5be93));
        let jitter_x = unit_float(s, pixel.wrapping_mul(0x967a889b));
        let jitter_y = unit_float(s, pixel.wrapping_mul(0x368cc8b7));
        let (m, k, n) = (m as f32, k as f32, n as f32);
        let x = (cell_x as f32 + (cell_y as f32 + jitter_x) / k) / m;
        let y = (s as f32 + jitter_y) / n;
        (x - 0.5, y - 0.5)
    }
}

/// A bijection of `0..length` chosen by `seed` (Kensler's `permute`: a hash restricted to the
/// next power of two, cycle-walked until it lands below `length`).
fn permute(index: u32, length: u32, seed: u32) -> u32 {
    if length <= 1 {
        return 0;
    }
    let mask = u32::MAX >> (length - 1).leading_zeros();
    let mut i = index;
    loop {
        i ^= seed;
        i = i.wrapping_mul(0xe170893d);
        i ^= seed >> 16;
        i ^= (i & mask) >> 4;
        i ^= seed >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= seed >> 23;
        i ^= (i & mask) >> 1;
        i = i.wrapping_mul(1 | seed >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & mask) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & mask) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & mask) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= mask;
        i ^= i >> 5;
        if i < length {
            return (i.wrapping_add(seed)) % length;
        }
    }
}

/// A float in `[0, 1)` hashed from `index` and `seed` (Kensler's `randfloat`).
fn unit_float(index: u32, seed: u32) -> f32 {
    let mut i = index ^ seed;
    i ^= i >> 17;
    i ^= i >> 10;
    i = i.wrapping_mul(0xb36534e5);
    i ^= i >> 12;
    i ^= i >> 21;
    i = i.wrapping_mul(0x93fc4795);
    i ^= 0xdf6e307f;
    i ^= i >> 17;
    i = i.wrapping_mul(1 | seed >> 18);
    // The largest u32 rounds to 2^32 as an f32, which this keeps below 1.
    i as f32 * (1.0 / 4_294_967_808.0)
}

/// A 32-bit integer hash with full avalanche (Wellons's `lowbias32`), to seed each pixel.
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846ca68b);
    x ^= x >> 16;
    x
}

/// The primary rays of a frame: from the camera through each sample of each pixel.
#[derive(Debug, Clone, Copy)]
pub struct PrimaryRays {
    viewport: Viewport,
    pattern: SamplePattern,
}

impl PrimaryRays {
    /// The primary rays of frame `frame` of `scene`, with the scene's samples per pixel.
    pub fn new(scene: &Scene, frame: u32) -> PrimaryRays {
        PrimaryRays {
            viewport: Viewport::new(&scene.camera, scene.render.width, scene.render.height),
            pattern: SamplePattern::new(scene.render.samples, frame),
        }
    }

    pub fn samples(&self) -> u32 {
        self.pattern.samples()
    }

    /// Appends to `out` the directions of the samples of pixels `columns` of row `row`, pixel
    /// by pixel, each pixel's in sample order. With one sample, the direction is the book's,
    /// through the pixel's point itself.
    pub fn directions(&self, row: u32, columns: Range<u32>, out: &mut Vec<Vec3>) {
        let viewport = &self.viewport;
        if self.samples() == 1 {
            out.extend(columns.map(|column| viewport.direction(column, row)));
            return;
        }
        for column in columns {
            let (x, y) = viewport.canvas_point(column, row);
            out.extend((0..self.samples()).map(|index| {
                let (dx, dy) = self.pattern.offset(column, row, index);
                viewport.direction_through(x + dx, y + dy)
            }));
        }
    }

    /// The direction of the ray through the point of pixel (`column`, `row`), whatever the
    /// samples: the ray the book traces, and the one the AOVs come from.
    pub fn center(&self, column: u32, row: u32) -> Vec3 {
        self.viewport.direction(column, row)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_bijection_for_every_length() {
        for length in [1, 2, 3, 5, 8, 13, 64, 100, 4096] {
            for seed in [0, 1, 0xdead_beef] {
                let mut seen = vec![false; length as usize];
                for index in 0..length {
                    let image = permute(index, length, seed) as usize;
                    assert!(!seen[image], "length {length}: {image} twice");
                    seen[image] = true;
                }
            }
        }
    }

    /// One point in each of the `n` slices of y and, where the grid is full (`m * k = n`), in
    /// each cell of the grid and each of the `n` slices of x: the stratification that makes the
    /// pattern correlated multi-jittered.
    #[test]
    fn samples_are_stratified_in_the_grid_and_in_both_axes() {
        for samples in [4, 9, 16, 7, 10, 12, 64, 100] {
            let pattern = SamplePattern::new(samples, 3);
            let (m, k) = (pattern.columns, pattern.rows);
            let slice = |v: f32, n: u32| ((v * n as f32) as u32).min(n - 1) as usize;
            for (column, row) in [(0, 0), (17, 5), (1919, 1079)] {
                let points: Vec<(f32, f32)> = (0..samples)
                    .map(|i| pattern.offset(column, row, i))
                    .map(|(x, y)| (x + 0.5, y + 0.5))
                    .collect();
                let mut slices_y = vec![0; samples as usize];
                let mut slices_x = vec![0; samples as usize];
                let mut cells = vec![0; (m * k) as usize];
                for &(x, y) in &points {
                    assert!((0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y));
                    slices_y[slice(y, samples)] += 1;
                    slices_x[slice(x, samples)] += 1;
                    cells[slice(y, k) * m as usize + slice(x, m)] += 1;
                }
                assert!(slices_y.iter().all(|&c| c == 1), "{samples}: y slices");
                if m * k == samples {
                    assert!(slices_x.iter().all(|&c| c == 1), "{samples}: x slices");
                    assert!(cells.iter().all(|&c| c == 1), "{samples}: cells");
                }
            }
        }
    }

    #[test]
    fn each_pixel_and_frame_has_its_own_pattern() {
        let a = SamplePattern::new(16, 0);
        let b = SamplePattern::new(16, 1);
        let first = |p: &SamplePattern, column, row| p.offset(column, row, 0);
        assert_ne!(first(&a, 0, 0), first(&a, 1, 0));
        assert_ne!(first(&a, 0, 0), first(&a, 0, 1));
        assert_ne!(first(&a, 5, 5), first(&b, 5, 5));
        assert_eq!(first(&a, 5, 5), first(&SamplePattern::new(16, 0), 5, 5));
    }

    /// Mapped back through the camera, every sample's direction lands in its pixel's square
    /// on the canvas, under a rotated camera and an odd image size (half-integer points).
    #[test]
    fn every_sample_direction_passes_through_its_pixels_square() {
        let mut scene = crate::scene::book::reflections();
        (
            scene.render.width,
            scene.render.height,
            scene.render.samples,
        ) = (9, 5, 7);
        scene.camera.rotation =
            glam::Mat3::from_rotation_y(0.3) * glam::Mat3::from_rotation_x(-0.2);
        let viewport = Viewport::new(&scene.camera, 9, 5);
        let rays = PrimaryRays::new(&scene, 2);
        let (mut offsets_x, mut offsets_y) = (Vec::new(), Vec::new());
        for row in 0..5 {
            let mut directions = Vec::new();
            rays.directions(row, 2..9, &mut directions);
            assert_eq!(directions.len(), 7 * 7);
            for (column, samples) in (2..9).zip(directions.chunks(7)) {
                let (x, y) = viewport.canvas_point(column, row);
                for &direction in samples {
                    let view = scene.camera.rotation.transpose() * direction;
                    let along = view * (viewport.distance / view.z);
                    let canvas_x = along.x * 9.0 / viewport.viewport_width;
                    let canvas_y = along.y * 5.0 / viewport.viewport_height;
                    offsets_x.push(canvas_x - x);
                    offsets_y.push(canvas_y - y);
                }
            }
        }
        for offset in offsets_x.iter().chain(&offsets_y) {
            assert!(offset.abs() <= 0.5 + 1e-4, "{offset} outside the pixel");
        }
        let spread = |offsets: &[f32]| offsets.iter().fold(0.0f32, |m, o| m.max(o.abs()));
        assert!(
            spread(&offsets_x) > 0.3 && spread(&offsets_y) > 0.3,
            "samples spread"
        );
    }

    /// The mean of many samples is the pixel's point: the pattern has no bias.
    #[test]
    fn the_samples_of_a_pixel_average_to_its_point() {
        let pattern = SamplePattern::new(4096, 0);
        let (sum_x, sum_y) = (0..4096)
            .map(|i| pattern.offset(7, 9, i))
            .fold((0.0f64, 0.0f64), |(sx, sy), (x, y)| {
                (sx + f64::from(x), sy + f64::from(y))
            });
        assert!((sum_x / 4096.0).abs() < 1e-3 && (sum_y / 4096.0).abs() < 1e-3);
    }
}
