//! Which series a benchmark runs on each scene, decided once before anything is timed: the
//! estimate and the run read the same [`Lineup`]s.
//!
//! A series is a backend through an acceleration structure (`packet, bvh`, `scalar, none`). Its
//! single-thread frame is predicted on every scene, and a series whose prediction exceeds the
//! frame budget (`--max-frame-seconds`) is left out from that scene on: along a sphere sweep
//! the plain loop's cost grows linearly with the sphere count, and past some point one frame of
//! it takes hours.
//!
//! A prediction comes from probes: renders of the scene at a few pixels, then more, each run
//! only when the figures so far say it fits in the budget. The first figures are the series'
//! previous scene, grown by how much more work the new one is: the plain loop's
//! cost grows linearly with the sphere count, which bounds the BVH's (that barely grows, and is
//! then measured by the probe); only a series' first scene starts from a probe of
//! [`PROBE_RUNGS`]`[0]` pixels without any figure. So planning a sweep that reaches 10^6 spheres
//! with the plain loop costs seconds, not the hours its probes would take.

use serde::Serialize;

use crate::render::{self, Accel, Backend, RenderOptions};
use crate::scene::{RenderOverrides, Scene};

/// A backend through a resolved acceleration structure ([`Accel::Bvh`] or [`Accel::None`]): one
/// group of rows of a table, one line of a plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Series {
    pub backend: Backend,
    pub accel: Accel,
}

impl Series {
    /// The series of a scene of `spheres` spheres for the requested `accels`: each structure
    /// they resolve to, once, in the order asked, scalar then packet.
    pub fn of(spheres: usize, accels: &[Accel]) -> Vec<Series> {
        let mut series: Vec<Series> = Vec::new();
        for accel in accels.iter().map(|accel| accel.resolve(spheres)) {
            if series.iter().all(|s| s.accel != accel) {
                series.extend(Backend::ALL.map(|backend| Series { backend, accel }));
            }
        }
        series
    }

    /// `packet, bvh`.
    pub fn name(&self) -> String {
        format!("{}, {}", self.backend.name(), self.accel.name())
    }
}

/// A single-thread frame's seconds, as the probes measure them: tracing scales with the pixel
/// count, building the tree does not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub trace: f64,
    pub build: f64,
}

impl Frame {
    pub fn seconds(&self) -> f64 {
        self.trace + self.build
    }

    /// What `renders` renders of the frame's scene at `pixels` of its `full` pixels take.
    fn probe_cost(&self, pixels: u64, full: u64, renders: usize) -> f64 {
        renders as f64 * (self.trace * pixels as f64 / full as f64 + self.build)
    }
}

/// A series left out of a scene: its predicted frame was over the budget there or at an earlier
/// point of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// "scalar" or "packet".
    pub backend: &'static str,
    /// "bvh" or "none".
    pub accel: &'static str,
    /// The single-thread frame predicted (build included): from a probe, or, when no probe fit
    /// in the budget or the series was left out at an earlier point, scaled up from the series'
    /// previous point.
    pub predicted_seconds: f64,
}

/// The series of one scene: those that run, with their predicted frames, and those left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Lineup {
    pub runs: Vec<(Series, Frame)>,
    pub skipped: Vec<Skipped>,
}

/// The probes' pixel counts, each at most the scene's own (a probe keeps the scene's framing).
pub const PROBE_RUNGS: [u64; 4] = [16, 256, 4096, 128 * 128];

/// What a probe does: `renders` single-thread renders of the scene at about `pixels` pixels with
/// one series, and the full frame they predict.
pub type Measure<'a> = dyn FnMut(&Scene, Series, u64, usize) -> crate::Result<Frame> + 'a;

/// The lineup of every scene of `scenes`, in order (a sweep's points, or the one scene), for the
/// requested `accels` and a frame `budget` in seconds.
pub fn plan(
    scenes: &[&Scene],
    accels: &[Accel],
    budget: f64,
    measure: &mut Measure,
) -> crate::Result<Vec<Lineup>> {
    // Each series' last scene and what its frame was predicted at there; `dropped` once over.
    struct Track<'s> {
        series: Series,
        scene: &'s Scene,
        frame: Frame,
        dropped: bool,
    }
    let mut tracks: Vec<Track> = Vec::new();
    let mut lineups = Vec::with_capacity(scenes.len());
    for &scene in scenes {
        let mut lineup = Lineup {
            runs: Vec::new(),
            skipped: Vec::new(),
        };
        for series in Series::of(scene.spheres.len(), accels) {
            let track = tracks.iter_mut().find(|t| t.series == series);
            let bound = track.as_ref().map(|t| grown(t.frame, t.scene, scene));
            let dropped = track.as_ref().is_some_and(|t| t.dropped);
            let frame = match bound {
                Some(bound) if dropped => bound,
                _ => predict(scene, series, bound, budget, measure)?,
            };
            let over = frame.seconds() > budget;
            match track {
                Some(track) => {
                    (track.scene, track.frame, track.dropped) = (scene, frame, over);
                }
                None => tracks.push(Track {
                    series,
                    scene,
                    frame,
                    dropped: over,
                }),
            }
            if over {
                lineup.skipped.push(Skipped {
                    backend: series.backend.name(),
                    accel: series.accel.name(),
                    predicted_seconds: frame.seconds(),
                });
            } else {
                lineup.runs.push((series, frame));
            }
        }
        lineups.push(lineup);
    }
    Ok(lineups)
}

/// `frame`, measured on `from`, bounded on `to`: tracing grows with the rays (pixels times
/// bounces) times the spheres each ray tests, building with the spheres. That is the plain
/// loop's growth, and more than a BVH's, so a probe it says fits in the budget does.
fn grown(frame: Frame, from: &Scene, to: &Scene) -> Frame {
    let spheres = |scene: &Scene| scene.spheres.len().max(1) as f64;
    let work = |scene: &Scene| {
        scene.pixel_count() as f64 * f64::from(scene.render.recursion_depth + 1) * spheres(scene)
    };
    Frame {
        trace: frame.trace * work(to) / work(from),
        build: frame.build * spheres(to) / spheres(from),
    }
}

/// The predicted single-thread frame of `series` on `scene`: probes of [`PROBE_RUNGS`] pixels,
/// each the largest whose cost, by the figures so far (`known` to start with), fits in
/// `budget`; without figures, the smallest. Stops when no larger probe fits, or after the
/// largest, which renders twice and keeps the faster (the first pays for cold caches, which a
/// small render magnifies and the benchmark's warm-up runs do not see).
fn predict(
    scene: &Scene,
    series: Series,
    mut known: Option<Frame>,
    budget: f64,
    measure: &mut Measure,
) -> crate::Result<Frame> {
    let full = scene.pixel_count();
    let mut sizes: Vec<u64> = PROBE_RUNGS
        .iter()
        .map(|&p| probe_pixels(scene, p))
        .collect();
    sizes.dedup();
    let largest = sizes.last().copied().unwrap_or(full);
    let renders = |pixels: u64| if pixels == largest { 2 } else { 1 };
    let mut probed = 0;
    while probed < largest {
        let mut larger = sizes.iter().copied().filter(|&pixels| pixels > probed);
        let next = match known {
            None => larger.next(),
            Some(frame) => {
                larger.rfind(|&pixels| frame.probe_cost(pixels, full, renders(pixels)) <= budget)
            }
        };
        let Some(pixels) = next else { break };
        known = Some(measure(scene, series, pixels, renders(pixels))?);
        probed = pixels;
    }
    Ok(known.expect("a scene without figures is probed at least once"))
}

/// The size of a copy of `scene` with about `pixels` pixels (at most its own) and its framing.
fn probe_size(scene: &Scene, pixels: u64) -> (u32, u32) {
    let scale = (pixels as f64 / scene.pixel_count() as f64).sqrt().min(1.0);
    let side = |n: u32| ((f64::from(n) * scale).round() as u32).max(1);
    (side(scene.render.width), side(scene.render.height))
}

fn probe_pixels(scene: &Scene, pixels: u64) -> u64 {
    let (width, height) = probe_size(scene, pixels);
    u64::from(width) * u64::from(height)
}

/// The real probe: `renders` renders of a copy of `scene` at about `pixels` pixels on one
/// thread; the fastest tracing, scaled to the full pixel count, and the fastest build.
pub fn probe(scene: &Scene, series: Series, pixels: u64, renders: usize) -> crate::Result<Frame> {
    let (width, height) = probe_size(scene, pixels);
    let small = scene.clone().with_overrides(&RenderOverrides {
        width: Some(width),
        height: Some(height),
        ..RenderOverrides::default()
    });
    let fastest = render::with_threads(1, || {
        let options = RenderOptions::new(series.backend, series.accel);
        (0..renders)
            .map(|_| render::render(&small, &options).map(|rendered| rendered.stats))
            .try_fold(
                Frame {
                    trace: f64::INFINITY,
                    build: f64::INFINITY,
                },
                |best, stats| {
                    stats.map(|stats| Frame {
                        trace: best.trace.min(stats.elapsed.as_secs_f64()),
                        build: best.build.min(stats.accel.build.as_secs_f64()),
                    })
                },
            )
    })??;
    let scale = scene.pixel_count() as f64 / (u64::from(width) * u64::from(height)) as f64;
    Ok(Frame {
        trace: fastest.trace * scale,
        build: fastest.build,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::random::random_scene;

    /// A machine where a plain-loop pixel costs 1 ms per sphere and a BVH pixel 0.1 ms, packet
    /// 4x faster, and a BVH takes 1 us per sphere to build; every probe is logged.
    fn model(
        log: &mut Vec<(usize, Series, u64)>,
    ) -> impl FnMut(&Scene, Series, u64, usize) -> crate::Result<Frame> + '_ {
        |scene, series, pixels, _renders| {
            log.push((scene.spheres.len(), series, pixels));
            let per_pixel = match series.accel {
                Accel::None => 1e-3 * scene.spheres.len() as f64,
                _ => 1e-4,
            } / if series.backend == Backend::Packet {
                4.0
            } else {
                1.0
            };
            Ok(Frame {
                trace: per_pixel * scene.pixel_count() as f64,
                build: if series.accel == Accel::Bvh {
                    1e-6 * scene.spheres.len() as f64
                } else {
                    0.0
                },
            })
        }
    }

    fn names(skipped: &[Skipped]) -> Vec<String> {
        skipped
            .iter()
            .map(|s| format!("{}, {}", s.backend, s.accel))
            .collect()
    }

    #[test]
    fn series_follow_the_requested_order_once_per_structure() {
        let names = |spheres, accels: &[Accel]| -> Vec<String> {
            Series::of(spheres, accels)
                .iter()
                .map(Series::name)
                .collect()
        };
        assert_eq!(
            names(100, &[Accel::None, Accel::Bvh]),
            ["scalar, none", "packet, none", "scalar, bvh", "packet, bvh"]
        );
        assert_eq!(
            names(100, &[Accel::Auto, Accel::Bvh]),
            ["scalar, bvh", "packet, bvh"]
        );
        assert_eq!(names(2, &[Accel::Auto]), ["scalar, none", "packet, none"]);
    }

    #[test]
    fn the_plain_loop_is_left_out_once_over_the_budget_without_probing_it_there() {
        // 16x16 pixels: the plain loop's scalar frame is 0.256 s per sphere.
        let scenes: Vec<Scene> = [1, 3, 1000, 100_000]
            .map(|n| random_scene(1, n, 16, 16, 0))
            .into();
        let refs: Vec<&Scene> = scenes.iter().collect();
        let mut log = Vec::new();
        let accels = [Accel::Bvh, Accel::None];
        let lineups = plan(&refs, &accels, 1.0, &mut model(&mut log)).unwrap();
        let running: Vec<Vec<String>> = lineups
            .iter()
            .map(|l| l.runs.iter().map(|(s, _)| s.name()).collect())
            .collect();
        // 3 spheres: scalar 0.768 s, packet 0.192 s; 1000: both over 1 s.
        assert_eq!(running[0].len(), 4, "{running:?}");
        assert_eq!(running[1].len(), 4, "{running:?}");
        assert_eq!(running[2], ["scalar, bvh", "packet, bvh"]);
        assert_eq!(running[3], ["scalar, bvh", "packet, bvh"]);
        assert_eq!(names(&lineups[2].skipped), ["scalar, none", "packet, none"]);
        assert_eq!(names(&lineups[3].skipped), names(&lineups[2].skipped));
        assert!((lineups[2].skipped[0].predicted_seconds - 256.0).abs() < 1e-9);
        // Still reported at the next point, scaled, and never probed again.
        assert!((lineups[3].skipped[0].predicted_seconds - 25600.0).abs() < 1e-6);
        let probed_plain = |n| {
            log.iter()
                .any(|&(spheres, s, _)| spheres == n && s.accel == Accel::None)
        };
        assert!(probed_plain(3));
        // At 1000 spheres the packet loop's figure from 3 (0.192 s) scales to 64 s: even the
        // smallest probe (16 of 256 pixels) would take 4 s, over the budget.
        assert!(!probed_plain(1000) && !probed_plain(100_000), "{log:?}");
        // The BVH keeps going, probed at every point.
        let (series, frame) = lineups[3].runs[0];
        assert_eq!(series.name(), "scalar, bvh");
        assert!((frame.trace - 0.0256).abs() < 1e-12 && (frame.build - 0.1).abs() < 1e-12);
        assert!(log.iter().any(|&(n, s, _)| n == 100_000 && s == series));
    }

    #[test]
    fn probes_grow_only_as_far_as_the_budget_allows() {
        let scene = random_scene(1, 50, 256, 256, 0);
        let plain = Series {
            backend: Backend::Scalar,
            accel: Accel::None,
        };
        let mut log = Vec::new();
        // 50 ms a pixel: 16 pixels cost 0.8 s, 256 cost 12.8 s.
        let frame = predict(&scene, plain, None, 10.0, &mut model(&mut log)).unwrap();
        let sizes: Vec<u64> = log.iter().map(|&(_, _, pixels)| pixels).collect();
        assert_eq!(sizes, [16], "the next probe would take 12.8 s");
        assert!(frame.seconds() > 10.0);
        // With a generous budget, from the smallest straight to the largest that fits.
        log.clear();
        predict(&scene, plain, None, 2000.0, &mut model(&mut log)).unwrap();
        let sizes: Vec<u64> = log.iter().map(|&(_, _, pixels)| pixels).collect();
        assert_eq!(sizes, [16, 16384]);
    }
}
