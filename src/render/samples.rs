//! Where each pixel's samples lie, and the primary rays through them.
//!
//! The pattern is Kensler's correlated multi-jittered sampling ("Correlated Multi-Jittered
//! Sampling", Pixar Technical Memo 13-01, 2013): `n` points in an `m x k` grid of cells
//! (`m = floor(sqrt(n))`, `k = ceil(n / m)`), at most one point per cell, whose y is also
//! stratified into `n` slices, and x too where the grid is full (`m k = n`), so that an edge at
//! any angle, horizontal and vertical ones included, is met by evenly spread samples. Chosen
//! over plain stratified jitter because it works for every `n` from 1 to 4096, not only
//! squares, and over a low-discrepancy sequence because each pixel's pattern is its own, drawn
//! from a hash of the pixel and the frame: no structure repeats from pixel to pixel to alias
//! against regular scenes. A pixel's samples are a pure function of the pixel and the frame, a
//! counter-based hash with no random stream, so they are the same whatever thread, shard or
//! backend computes them.

use std::ops::Range;

use glam::Vec3;

use crate::scalar::Directions;
use crate::scene::{Scene, Viewport};

/// How many samples the permutation tables of a frame hold: 256 pairs of permutations for
/// up to 256 samples, fewer for more, so that the tables stay within 512 KiB.
const TABLE_SAMPLES: u32 = 65_536;

/// The samples of every pixel of one frame.
#[derive(Debug, Clone)]
pub struct SamplePattern {
    samples: u32,
    /// The frame number, hashed.
    frame_seed: u32,
    /// `tables` permutations of the grid's columns and as many of its rows, each written out
    /// sample by sample (the permuted column, or row, of sample `s` at `t * samples + s`).
    cells_x: Vec<f32>,
    cells_y: Vec<f32>,
    tables: u32,
    /// `1 / k`, `1 / m` and `1 / n`.
    per_row: f32,
    per_column: f32,
    per_sample: f32,
}

impl SamplePattern {
    /// `samples` points per pixel (1 to 4096) for frame `frame` of an animation (0 for a
    /// still).
    pub fn new(samples: u32, frame: u32) -> SamplePattern {
        let n = samples.clamp(1, crate::scene::MAX_SAMPLES);
        let (m, frame_seed) = (n.isqrt(), hash(frame));
        let k = n.div_ceil(m);
        // A power of two, rounded down, so that a pixel picks a table with a mask.
        let tables = 1 << (TABLE_SAMPLES / n).clamp(1, 256).ilog2();
        let table = |axis: u32, length: u32, cell: fn(u32, u32) -> u32| -> Vec<f32> {
            (0..tables)
                .flat_map(|t| {
                    let seed = hash(t ^ hash(frame_seed ^ axis));
                    (0..n).map(move |s| permute(cell(s, m), length, seed) as f32)
                })
                .collect()
        };
        SamplePattern {
            samples: n,
            frame_seed,
            cells_x: table(0x68bc21eb, m, |s, m| s % m),
            cells_y: table(0x02e5be93, k, |s, m| s / m),
            tables,
            per_row: 1.0 / k as f32,
            per_column: 1.0 / m as f32,
            per_sample: 1.0 / n as f32,
        }
    }

    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Appends to `out` the direction `direction(dx, dy)` of each sample of pixel (`column`,
    /// `row`), in a fixed order, `(dx, dy)` its offset from the pixel's point, each coordinate
    /// in `[-0.5, 0.5]` (a point may round onto the square's far edge).
    ///
    /// Sample `s` is Kensler's with three changes, none of which touches the stratification.
    /// The samples come in row-major order of the grid (his first permutation, of the order in
    /// which they are drawn, is left out: they are averaged, so their order is only that of
    /// the sum, which is fixed either way). Each pixel takes its permutation of the grid's
    /// columns and the one of its rows from the frame's tables, by a hash of the pixel, rather
    /// than permuting afresh: 256 x 256 pairs for up to 256 samples, and the jitters, hashed
    /// from the pixel and `s`, make every pixel's points its own. And the loop over the
    /// samples is plain arithmetic on consecutive table entries, which the compiler vectorises.
    #[inline]
    pub fn directions(
        &self,
        column: u32,
        row: u32,
        out: &mut Directions,
        direction: impl Fn(f32, f32) -> Vec3,
    ) {
        let n = self.samples as usize;
        let pixel = hash(column ^ hash(row ^ self.frame_seed));
        let pick = |bits: u32| (bits & (self.tables - 1)) as usize * n;
        let (table_x, table_y) = (pick(pixel), pick(pixel >> 16));
        let cells_x = &self.cells_x[table_x..table_x + n];
        let cells_y = &self.cells_y[table_y..table_y + n];
        let (seed_x, seed_y) = (
            pixel.wrapping_mul(0x967a889b),
            pixel.wrapping_mul(0x368cc8b7),
        );
        let (per_row, per_column, per_sample) = (self.per_row, self.per_column, self.per_sample);
        let cells = cells_x.iter().zip(cells_y);
        out.extend_from(cells.enumerate(), |(s, (&cell_x, &cell_y))| {
            let s = s as u32;
            let jitter_x = unit_float(s, seed_x);
            let jitter_y = unit_float(s, seed_y);
            let x = (cell_x + (cell_y + jitter_x) * per_row) * per_column;
            let y = (s as f32 + jitter_y) * per_sample;
            direction(x - 0.5, y - 0.5)
        });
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
#[derive(Debug, Clone)]
pub struct PrimaryRays {
    viewport: Viewport,
    pattern: SamplePattern,
    /// How a direction changes with one canvas unit along x and along y: a sample's
    /// direction is its pixel's plus its offsets times these.
    step_x: Vec3,
    step_y: Vec3,
}

impl PrimaryRays {
    /// The primary rays of frame `frame` of `scene`, with the scene's samples per pixel.
    pub fn new(scene: &Scene, frame: u32) -> PrimaryRays {
        let viewport = Viewport::new(&scene.camera, scene.render.width, scene.render.height);
        let rotation = viewport.rotation;
        PrimaryRays {
            viewport,
            pattern: SamplePattern::new(scene.render.samples, frame),
            step_x: rotation.x_axis * (viewport.viewport_width / viewport.width),
            step_y: rotation.y_axis * (viewport.viewport_height / viewport.height),
        }
    }

    pub fn samples(&self) -> u32 {
        self.pattern.samples()
    }

    /// Appends to `out` the directions of the samples of pixels `columns` of row `row`, pixel
    /// by pixel, each pixel's in sample order. With one sample, the direction is the book's,
    /// through the pixel's point itself.
    pub fn directions(&self, row: u32, columns: Range<u32>, out: &mut Directions) {
        let viewport = &self.viewport;
        if self.samples() == 1 {
            out.extend_from(columns, |column| viewport.direction(column, row));
            return;
        }
        for column in columns {
            let center = viewport.direction(column, row);
            self.pattern.directions(column, row, out, |dx, dy| {
                center + self.step_x * dx + self.step_y * dy
            });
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

    fn offsets(pattern: &SamplePattern, column: u32, row: u32) -> Vec<(f32, f32)> {
        let mut offsets = Directions::default();
        pattern.directions(column, row, &mut offsets, |dx, dy| Vec3::new(dx, dy, 0.0));
        (0..offsets.len())
            .map(|i| (offsets.x[i], offsets.y[i]))
            .collect()
    }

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
    /// each of the `n` slices of x and each cell of the grid: the stratification that makes the
    /// pattern correlated multi-jittered. A jitter within an ulp of 1 can round a point onto
    /// the next slice's boundary; such points count for the slice they belong to.
    #[test]
    fn samples_are_stratified_in_the_grid_and_in_both_axes() {
        /// Whether the `i`-th smallest of `values` lies in the `i`-th of `n` slices of [0, 1].
        fn one_per_slice(mut values: Vec<f32>, n: usize) -> bool {
            values.sort_by(f32::total_cmp);
            let slack = 1e-6 * n as f32;
            (values.iter().enumerate())
                .all(|(i, &v)| (v * n as f32 - (i as f32 + 0.5)).abs() <= 0.5 + slack)
        }
        for samples in [4, 9, 16, 7, 10, 12, 64, 100, 4095, 4096] {
            let pattern = SamplePattern::new(samples, 3);
            let m = (samples as usize).isqrt();
            let k = (samples as usize).div_ceil(m);
            for (column, row) in [(0, 0), (17, 5), (1919, 1079)] {
                let points: Vec<(f32, f32)> = offsets(&pattern, column, row)
                    .into_iter()
                    .map(|(x, y)| (x + 0.5, y + 0.5))
                    .collect();
                assert_eq!(points.len(), samples as usize);
                assert!(points
                    .iter()
                    .all(|&(x, y)| (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y)));
                let (xs, ys): (Vec<f32>, Vec<f32>) = points.iter().copied().unzip();
                assert!(one_per_slice(ys, samples as usize), "{samples}: y slices");
                if m * k == samples as usize {
                    assert!(one_per_slice(xs, samples as usize), "{samples}: x slices");
                    for cell_row in 0..k {
                        // The points of each row of cells: one in each of its columns.
                        let row_points: Vec<f32> = points
                            .iter()
                            .filter(|&&(_, y)| ((y * k as f32) as usize).min(k - 1) == cell_row)
                            .map(|&(x, _)| x)
                            .collect();
                        assert_eq!(row_points.len(), m, "{samples}: row {cell_row}");
                        assert!(
                            one_per_slice(row_points, m),
                            "{samples}: cells of row {cell_row}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn each_pixel_and_frame_has_its_own_pattern() {
        let a = SamplePattern::new(16, 0);
        let b = SamplePattern::new(16, 1);
        assert_ne!(
            offsets(&a, 0, 0),
            offsets(&a, 1, 0),
            "whole patterns differ"
        );
        let first = |p: &SamplePattern, column, row| offsets(p, column, row)[0];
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
            let mut directions = Directions::default();
            rays.directions(row, 2..9, &mut directions);
            assert_eq!(directions.len(), 7 * 7);
            let directions: Vec<Vec3> = (0..49).map(|i| directions.get(i)).collect();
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
        let (sum_x, sum_y) = offsets(&pattern, 7, 9)
            .into_iter()
            .fold((0.0f64, 0.0f64), |(sx, sy), (x, y)| {
                (sx + f64::from(x), sy + f64::from(y))
            });
        assert!((sum_x / 4096.0).abs() < 1e-3 && (sum_y / 4096.0).abs() < 1e-3);
    }
}
