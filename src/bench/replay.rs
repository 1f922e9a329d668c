//! Trace-only timings: the rays of one frame, recorded by kind, then replayed through each
//! backend's intersection kernels without shading.
//!
//! A full frame mixes intersection with shading, packet set-up and lanes left idle where a
//! packet's rays part ways. Replaying the recorded rays through `closest_intersection` /
//! `occluded` and their packet twins isolates the kernels, so the gap between these figures and
//! the full-frame ones shows how much of the speedup the rest of the pipeline keeps.
//!
//! Rays are recorded in the order the packet backend meets them: `LANES` neighbouring pixels of
//! a row, bounce level by bounce level, one light at a time. Replayed packets are full (the rays
//! that ended are left out), so they measure the kernels at full lane occupancy.

use std::hint::black_box;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::progress::Progress;
use super::{Config, Rays, Summary};
use crate::accel::{Bvh, Tally, Visits};
use crate::packet::lanes::{MaskN, LANES};
use crate::packet::{GeometryN, ObserverN, PacketBackend, RayN, SpheresN};
use crate::render::{Accel, PrimaryRays};
use crate::scalar::{Directions, Geometry, Ray, RayKind};
use crate::scene::Scene;

/// One frame's rays, by kind.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub primary: Vec<Ray>,
    pub shadow: Vec<Ray>,
    pub reflection: Vec<Ray>,
    /// The packets the packet backend traces for these rays, by kind (primary, shadow,
    /// reflection): one per group of 8 pixels and bounce level that has such a ray at all, a
    /// shadow packet per light. Rays over packets is the backend's lane occupancy.
    pub packet_counts: [u64; 3],
}

impl Recording {
    pub fn rays(&self, kind: RayKind) -> &[Ray] {
        match kind {
            RayKind::Primary => &self.primary,
            RayKind::Shadow => &self.shadow,
            RayKind::Reflection => &self.reflection,
        }
    }

    /// The average active lanes of the packet backend's packets of `kind`, out of 8.
    pub fn lanes_per_packet(&self, kind: RayKind) -> f64 {
        let packets = self.packet_counts[kind as usize];
        self.rays(kind).len() as f64 / packets.max(1) as f64
    }

    pub fn counts(&self) -> Rays {
        Rays::new(
            self.primary.len() as u64,
            self.shadow.len() as u64,
            self.reflection.len() as u64,
        )
    }
}

impl ObserverN for Recording {
    /// Keeps the active lanes of every packet the packet backend traces, so the recording is
    /// the renderer's own rays, bit for bit, in the order it meets them.
    fn traced_n(&mut self, kind: RayKind, ray: &RayN) {
        self.packet_counts[kind as usize] += 1;
        let rays = match kind {
            RayKind::Primary => &mut self.primary,
            RayKind::Shadow => &mut self.shadow,
            RayKind::Reflection => &mut self.reflection,
        };
        rays.extend(
            (0..LANES)
                .filter(|&lane| ray.active.lane(lane))
                .map(|lane| ray.lane(lane)),
        );
    }
}

/// Records every ray a packet render of `scene` traces, by watching it render the frame (on
/// the calling thread; the image is thrown away).
pub fn record(scene: &Scene, bvh: &Bvh) -> Recording {
    let spheres = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
    let backend = PacketBackend::new(scene, &spheres, bvh);
    let primary = PrimaryRays::new(scene, 0);
    let mut recording = Recording::default();
    let mut scratch = backend.scratch();
    let mut directions = Directions::default();
    let mut colors = Vec::new();
    for row in 0..scene.render.height {
        directions.clear();
        primary.directions(row, 0..scene.render.width, &mut directions);
        colors.resize(directions.len(), glam::Vec3::ZERO);
        backend.trace_primaries(&directions, &mut colors, &mut scratch, &mut recording);
    }
    recording
}

/// Consecutive rays in packets of 8, the last one masked to the rays it holds.
pub fn packets(kind: RayKind, rays: &[Ray]) -> Vec<RayN> {
    rays.chunks(LANES)
        .map(|chunk| {
            // Idle lanes repeat the first ray, so they compute harmless numbers.
            let mut lanes = [chunk[0]; LANES];
            lanes[..chunk.len()].copy_from_slice(chunk);
            RayN {
                active: MaskN::first_lanes(chunk.len()),
                // Primary rays share the camera's origin; the packet backend uses its per-frame
                // sphere offsets for them, and so must the replay.
                from_camera: kind == RayKind::Primary,
                ..RayN::from(lanes)
            }
        })
        .collect()
}

/// How many of `rays` hit a sphere (shadow rays: are blocked), through the scalar geometry.
pub fn scalar_hits(kind: RayKind, rays: &[Ray], geometry: &Geometry) -> u64 {
    scalar_hits_tallied(kind, rays, geometry, &mut ())
}

/// [`scalar_hits`], counting the geometry's box and sphere tests into `tally`.
pub fn scalar_hits_tallied(
    kind: RayKind,
    rays: &[Ray],
    geometry: &Geometry,
    tally: &mut impl Tally,
) -> u64 {
    let hits = match kind {
        RayKind::Shadow => rays
            .iter()
            .filter(|ray| geometry.occluded_tallied(black_box(ray), tally))
            .count(),
        RayKind::Primary | RayKind::Reflection => rays
            .iter()
            .filter(|ray| {
                geometry
                    .closest_hit_tallied(black_box(ray), tally)
                    .is_some()
            })
            .count(),
    };
    black_box(hits as u64)
}

/// The same count through the packet geometry, over [`packets`] of the rays.
pub fn packet_hits(kind: RayKind, packets: &[RayN], geometry: &GeometryN) -> u64 {
    packet_hits_tallied(kind, packets, geometry, &mut ())
}

/// [`packet_hits`], counting the geometry's box and sphere tests into `tally` (each test of a
/// packet once).
pub fn packet_hits_tallied(
    kind: RayKind,
    packets: &[RayN],
    geometry: &GeometryN,
    tally: &mut impl Tally,
) -> u64 {
    // The recording interleaves the lights' shadow rays, so one blocker hint serves them all.
    let mut last_blocker = 0;
    let hits = match kind {
        RayKind::Shadow => packets
            .iter()
            .map(|ray| {
                let blocked = geometry.occluded_n_tallied(black_box(ray), &mut last_blocker, tally);
                (blocked & ray.active).count()
            })
            .sum(),
        RayKind::Primary | RayKind::Reflection => packets
            .iter()
            .map(|ray| {
                let hit = geometry.closest_hit_n_tallied(black_box(ray), tally);
                (hit.mask() & ray.active).count()
            })
            .sum(),
    };
    black_box(hits)
}

/// Tests per ray (scalar) or per packet (packet), from a count over `of` of them.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TestsPer {
    pub boxes: f64,
    pub spheres: f64,
}

impl TestsPer {
    fn of(visits: Visits, of: usize) -> TestsPer {
        let of = of.max(1) as f64;
        TestsPer {
            boxes: visits.boxes as f64 / of,
            spheres: visits.spheres as f64 / of,
        }
    }
}

/// `pass` timed: its seconds and its result.
fn time(pass: impl FnOnce() -> u64) -> (f64, u64) {
    let start = Instant::now();
    let hits = pass();
    (start.elapsed().as_secs_f64(), hits)
}

/// The replay figures of one ray kind.
#[derive(Debug, Clone, Serialize)]
pub struct KindTiming {
    pub kind: &'static str,
    pub rays: u64,
    /// Rays that hit a sphere (shadow rays: that are blocked), as the scalar backend found.
    pub hits: u64,
    /// Whether the packet backend found the same number; anything else is a bug.
    pub hits_agree: bool,
    /// The average active lanes, out of 8, of the packets a render traces for these rays.
    pub lanes_per_packet: f64,
    pub scalar: Summary,
    pub packet: Summary,
    /// Packet Mrays/s over scalar Mrays/s (median times).
    pub speedup: f64,
    /// The scalar geometry's box and sphere tests per ray.
    pub scalar_tests_per_ray: TestsPer,
    /// The packet geometry's box and sphere tests per packet (a test of 8 or 16 lanes is one).
    pub packet_tests_per_packet: TestsPer,
}

/// The trace-only figures of one frame, on one thread.
#[derive(Debug, Clone, Serialize)]
pub struct Replay {
    /// "bvh" or "none": the structure the rays were replayed through.
    pub accel: &'static str,
    pub rays: Rays,
    pub kinds: Vec<KindTiming>,
}

/// Replays `recording` through both backends' geometry over `bvh`, built as `accel`, on the
/// calling thread: `config.warmup` untimed then `config.runs` timed passes per kind,
/// alternating scalar and packet. Kinds without rays are left out; returns what finished if
/// `stop` is raised.
pub fn replay(
    scene: &Scene,
    bvh: &Bvh,
    accel: Accel,
    recording: &Recording,
    config: &Config,
    stop: &AtomicBool,
    progress: &mut Progress,
) -> Replay {
    let (warmup, runs) = (config.warmup, config.runs);
    let geometry = Geometry::new(&scene.spheres, bvh);
    let spheres_n = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
    let geometry_n = GeometryN::new(&spheres_n, bvh);
    let mut kinds = Vec::new();
    'kinds: for kind in RayKind::ALL {
        let rays = recording.rays(kind);
        if rays.is_empty() {
            continue;
        }
        let packed = packets(kind, rays);
        let mut seconds = [Vec::new(), Vec::new()];
        let mut hits = [0, 0];
        for round in 0..warmup + runs {
            let timed = round >= warmup;
            for (side, (pass_seconds, pass_hits)) in seconds.iter_mut().zip(&mut hits).enumerate() {
                if stop.load(Ordering::Relaxed) {
                    break 'kinds;
                }
                let (elapsed, found) = if side == 0 {
                    time(|| scalar_hits(kind, rays, &geometry))
                } else {
                    time(|| packet_hits(kind, &packed, &geometry_n))
                };
                *pass_hits = found;
                let backend = ["scalar", "packet"][side];
                progress.step(
                    &format!("replay {} rays, {backend}", kind.name()),
                    elapsed,
                    timed,
                );
                if timed {
                    pass_seconds.push(elapsed);
                }
            }
        }
        let rays = rays.len() as u64;
        if let (Some(scalar), Some(packet)) = (
            Summary::of(&seconds[0], rays),
            Summary::of(&seconds[1], rays),
        ) {
            let mut count = |side: &str, pass: &dyn Fn() -> Visits| {
                let start = Instant::now();
                let visits = pass();
                let what = format!("count tests of {} rays, {side}", kind.name());
                progress.step(&what, start.elapsed().as_secs_f64(), true);
                visits
            };
            if stop.load(Ordering::Relaxed) {
                break 'kinds;
            }
            let scalar_tests = count("scalar", &|| {
                let mut visits = Visits::default();
                scalar_hits_tallied(kind, recording.rays(kind), &geometry, &mut visits);
                visits
            });
            if stop.load(Ordering::Relaxed) {
                break 'kinds;
            }
            let packet_tests = count("packet", &|| {
                let mut visits = Visits::default();
                packet_hits_tallied(kind, &packed, &geometry_n, &mut visits);
                visits
            });
            kinds.push(KindTiming {
                scalar_tests_per_ray: TestsPer::of(scalar_tests, rays as usize),
                packet_tests_per_packet: TestsPer::of(packet_tests, packed.len()),
                kind: kind.name(),
                rays,
                hits: hits[0],
                hits_agree: hits[0] == hits[1],
                lanes_per_packet: recording.lanes_per_packet(kind),
                speedup: scalar.median_seconds / packet.median_seconds.max(1e-12),
                scalar,
                packet,
            });
        }
    }
    Replay {
        accel: accel.name(),
        rays: recording.counts(),
        kinds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::BuildOptions;
    use crate::render::{self, Accel, Backend, RenderOptions};
    use crate::scene::{book, random::random_scene, RenderOverrides, Sphere};
    use glam::Vec3;

    #[test]
    fn the_recording_has_the_rays_the_renderer_counts() {
        let small = RenderOverrides {
            width: Some(37),
            height: Some(11),
            ..RenderOverrides::default()
        };
        for scene in [
            book::reflections().with_overrides(&small),
            random_scene(9, 40, 29, 13, 4),
        ] {
            for accel in [Accel::None, Accel::Bvh] {
                let options = RenderOptions::new(Backend::Scalar, accel);
                let stats = render::render(&scene, &options).unwrap().stats;
                let recorded = record(&scene, &render::build(&scene, accel).0).counts();
                assert_eq!(
                    (recorded.primary, recorded.shadow, recorded.reflection),
                    (stats.rays.primary, stats.rays.shadow, stats.rays.reflection)
                );
            }
        }
    }

    #[test]
    fn both_backends_find_the_same_hits() {
        let scene = random_scene(4, 30, 21, 9, 2);
        for accel in [Accel::None, Accel::Bvh] {
            let (bvh, _) = render::build(&scene, accel);
            let recording = record(&scene, &bvh);
            let spheres_n = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
            let (geometry, geometry_n) = (
                Geometry::new(&scene.spheres, &bvh),
                GeometryN::new(&spheres_n, &bvh),
            );
            for kind in RayKind::ALL {
                let rays = recording.rays(kind);
                assert!(!rays.is_empty(), "{kind:?}");
                let scalar = scalar_hits(kind, rays, &geometry);
                let packet = packet_hits(kind, &packets(kind, rays), &geometry_n);
                assert_eq!(scalar, packet, "{kind:?} {accel:?}");
            }
        }
    }

    #[test]
    fn lane_occupancy_counts_the_packets_a_render_traces() {
        // 37 pixels a row are 5 packets of 8 lanes (4 full, one of 5 lanes): 37 / 5 = 7.4 lanes
        // each; or 3 packets of 16 lanes (2 full, one of 5): 37 / 3 lanes each.
        let (packets_per_row, lanes_per_packet) = match LANES {
            8 => (5, 7.4),
            16 => (3, 37.0 / 3.0),
            _ => unreachable!("packets have 8 or 16 lanes"),
        };
        let scene = random_scene(2, 12, 37, 11, 3);
        let recording = record(&scene, &Bvh::linear(&scene.spheres));
        assert_eq!(
            recording.packet_counts[RayKind::Primary as usize],
            packets_per_row * 11
        );
        assert_eq!(
            recording.lanes_per_packet(RayKind::Primary),
            lanes_per_packet
        );
        for kind in [RayKind::Shadow, RayKind::Reflection] {
            let lanes = recording.lanes_per_packet(kind);
            assert!((1.0..=LANES as f64).contains(&lanes), "{kind:?}: {lanes}");
        }
        // A packet holds at most `LANES` rays of a kind, and a kind with rays has a packet.
        for kind in RayKind::ALL {
            let packets = recording.packet_counts[kind as usize] as usize;
            assert!(recording.rays(kind).len() <= LANES * packets, "{kind:?}");
            assert_eq!(recording.rays(kind).is_empty(), packets == 0, "{kind:?}");
        }
    }

    #[test]
    fn tests_are_counted_as_solved_by_hand() {
        // Two unit spheres 100 apart, and rays from the origin straight at the first, which
        // pass far from the second's box.
        let mut scene = book::reflections();
        scene.camera.position = Vec3::ZERO;
        let sphere = |x: f32| Sphere {
            center: Vec3::new(x, 0.0, 10.0),
            radius: 1.0,
            color: Vec3::ONE,
            specular: None,
            reflective: 0.0,
        };
        scene.spheres = vec![sphere(0.0), sphere(100.0)];
        let ray = Ray {
            origin: Vec3::ZERO,
            direction: Vec3::Z,
            t_min: 0.001,
            t_max: f32::INFINITY,
            origin_sphere: None,
        };
        let packet = RayN::from([ray; LANES]);
        let linear = Bvh::linear(&scene.spheres);
        let options = BuildOptions {
            max_leaf: 1,
            ..BuildOptions::default()
        };
        let split = Bvh::build(&scene.spheres, Vec3::ZERO, &options);
        assert_eq!(split.nodes.len(), 3, "a root and a leaf for each sphere");
        let visits = |boxes, spheres| Visits { boxes, spheres };
        // Closest hit: the plain loop tests both spheres and no box; the tree tests the root's
        // two children and only the first sphere, the one leaf entered. The shadow test, given
        // the second sphere's position as its first guess: that sphere, then the first (and on
        // the tree, the two boxes); the scalar test has no guess, and stops at the first.
        for (bvh, closest, shadow_scalar, shadow_packet) in [
            (&linear, visits(0, 2), visits(0, 1), visits(0, 2)),
            (&split, visits(2, 1), visits(2, 1), visits(2, 2)),
        ] {
            let geometry = Geometry::new(&scene.spheres, bvh);
            let spheres_n = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
            let geometry_n = GeometryN::new(&spheres_n, bvh);
            let mut counted = Visits::default();
            assert_eq!(
                geometry
                    .closest_hit_tallied(&ray, &mut counted)
                    .map(|hit| hit.sphere),
                Some(0)
            );
            assert_eq!(counted, closest, "scalar closest hit");
            let mut counted = Visits::default();
            let hit = geometry_n.closest_hit_n_tallied(&packet, &mut counted);
            assert_eq!(hit.mask().count(), LANES as u64);
            assert_eq!(counted, closest, "packet closest hit");
            let mut counted = Visits::default();
            assert!(geometry.occluded_tallied(&ray, &mut counted));
            assert_eq!(counted, shadow_scalar, "scalar shadow");
            let mut counted = Visits::default();
            let mut first = bvh.order.iter().position(|&s| s == 1).unwrap();
            let blocked = geometry_n.occluded_n_tallied(&packet, &mut first, &mut counted);
            assert_eq!(blocked.count(), LANES as u64);
            assert_eq!(counted, shadow_packet, "packet shadow");
        }
    }

    #[test]
    fn the_last_packet_is_masked_to_its_rays() {
        let scene = random_scene(1, 4, 11, 1, 0);
        let rays = record(&scene, &Bvh::linear(&scene.spheres)).primary;
        let packed = packets(RayKind::Primary, &rays);
        // 11 rays: 8 + 3 in packets of 8 lanes, one packet of 11 in packets of 16.
        let (count, last) = match LANES {
            8 => (2, 3),
            16 => (1, 11),
            _ => unreachable!("packets have 8 or 16 lanes"),
        };
        assert_eq!(packed.len(), count);
        assert_eq!(packed[count - 1].active.count(), last);
        assert_eq!(packed[count - 1].lane(2), rays[LANES * (count - 1) + 2]);
    }
}
