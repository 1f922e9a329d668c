//! Trace-only timings: the rays of one frame, recorded by kind, then replayed through each
//! backend's intersection kernels without shading.
//!
//! A full frame mixes intersection with shading, packet set-up and lanes left idle where a
//! packet's rays part ways. Replaying the recorded rays through `closest_intersection` /
//! `occluded` and their 8-wide twins isolates the kernels, so the gap between these figures and
//! the full-frame ones shows how much of the speedup the rest of the pipeline keeps.
//!
//! Rays are recorded in the order the packet backend meets them: 8 neighbouring pixels of a row,
//! bounce level by bounce level, one light at a time. Replayed packets are full (the rays that
//! ended are left out), so they measure the kernels at full lane occupancy.

use std::hint::black_box;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::progress::Progress;
use super::{Rays, Summary};
use crate::packet::intersect::{closest_intersection8, occluded8};
use crate::packet::lanes::{count, first_lanes, LANES};
use crate::packet::soa::Spheres8;
use crate::packet::Ray8;
use crate::scalar::intersect::{closest_intersection, occluded};
use crate::scalar::shade::{reflect_ray, shadow_ray};
use crate::scalar::trace::{secondary_origin, Surface};
use crate::scalar::Ray;
use crate::scene::{Scene, Sphere, Viewport};

/// The kinds of ray, each with its own kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Primary,
    Shadow,
    Reflection,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::Primary, Kind::Shadow, Kind::Reflection];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Primary => "primary",
            Kind::Shadow => "shadow",
            Kind::Reflection => "reflection",
        }
    }
}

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
    pub fn rays(&self, kind: Kind) -> &[Ray] {
        match kind {
            Kind::Primary => &self.primary,
            Kind::Shadow => &self.shadow,
            Kind::Reflection => &self.reflection,
        }
    }

    /// The average active lanes of the packet backend's packets of `kind`, out of 8.
    pub fn lanes_per_packet(&self, kind: Kind) -> f64 {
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

/// Where a ray hit, with what shading and bouncing need (`scalar::trace::Surface`, as the
/// renderer computes it, so the recorded rays are the ones it traces, bit for bit).
struct Hit {
    surface: Surface,
    sphere: u32,
}

fn surface(ray: &Ray, spheres: &[Sphere]) -> Option<Hit> {
    let hit = closest_intersection(ray, spheres)?;
    Some(Hit {
        surface: Surface::of(ray, hit.t, &spheres[hit.sphere as usize]),
        sphere: hit.sphere,
    })
}

/// Records every ray a render of `scene` traces (SCENES.md: one primary ray per pixel; per hit,
/// one shadow ray per point or directional light when shadows are on; one reflection ray per
/// bounce off a reflective sphere while depth remains).
pub fn record(scene: &Scene) -> Recording {
    let render = &scene.render;
    let camera = &scene.camera;
    let viewport = Viewport::new(camera, render.width, render.height);
    let mut recording = Recording::default();
    let mut rays = Vec::with_capacity(LANES);
    let mut hits = Vec::with_capacity(LANES);
    for row in 0..render.height {
        for first in (0..render.width).step_by(LANES) {
            rays.clear();
            rays.extend(
                (first..render.width.min(first + LANES as u32)).map(|column| {
                    Ray::primary(
                        camera.position,
                        viewport.direction(column, row),
                        camera.projection_plane,
                    )
                }),
            );
            recording.primary.extend_from_slice(&rays);
            recording.packet_counts[Kind::Primary as usize] += 1;
            for remaining in (0..=render.recursion_depth).rev() {
                hits.clear();
                hits.extend(rays.iter().filter_map(|ray| surface(ray, &scene.spheres)));
                if render.shadows {
                    for light in &scene.lights {
                        let before = recording.shadow.len();
                        recording.shadow.extend(hits.iter().filter_map(|hit| {
                            let origin_sphere = secondary_origin(scene, hit.sphere);
                            shadow_ray(scene, hit.surface.point, light, origin_sphere)
                        }));
                        if recording.shadow.len() > before {
                            recording.packet_counts[Kind::Shadow as usize] += 1;
                        }
                    }
                }
                rays.clear();
                if remaining > 0 {
                    rays.extend(
                        hits.iter()
                            .filter(|hit| scene.spheres[hit.sphere as usize].reflective > 0.0)
                            .map(|hit| Ray {
                                origin: hit.surface.point,
                                direction: reflect_ray(hit.surface.view, hit.surface.normal),
                                t_min: render.epsilon,
                                t_max: f32::INFINITY,
                                origin_sphere: secondary_origin(scene, hit.sphere),
                            }),
                    );
                }
                recording.reflection.extend_from_slice(&rays);
                if !rays.is_empty() {
                    recording.packet_counts[Kind::Reflection as usize] += 1;
                }
                if rays.is_empty() {
                    break;
                }
            }
        }
    }
    recording
}

/// Consecutive rays in packets of 8, the last one masked to the rays it holds.
pub fn packets(kind: Kind, rays: &[Ray]) -> Vec<Ray8> {
    rays.chunks(LANES)
        .map(|chunk| {
            // Idle lanes repeat the first ray, so they compute harmless numbers.
            let mut lanes = [chunk[0]; LANES];
            lanes[..chunk.len()].copy_from_slice(chunk);
            Ray8 {
                active: first_lanes(chunk.len()),
                // Primary rays share the camera's origin; the packet backend uses its per-frame
                // sphere offsets for them, and so must the replay.
                from_camera: kind == Kind::Primary,
                ..Ray8::from(lanes)
            }
        })
        .collect()
}

/// How many of `rays` hit a sphere (shadow rays: are blocked), through the scalar kernels.
pub fn scalar_hits(kind: Kind, rays: &[Ray], spheres: &[Sphere]) -> u64 {
    let hits = match kind {
        Kind::Shadow => rays
            .iter()
            .filter(|ray| occluded(black_box(ray), spheres))
            .count(),
        Kind::Primary | Kind::Reflection => rays
            .iter()
            .filter(|ray| closest_intersection(black_box(ray), spheres).is_some())
            .count(),
    };
    black_box(hits as u64)
}

/// The same count through the packet kernels, over [`packets`] of the rays.
pub fn packet_hits(kind: Kind, packets: &[Ray8], spheres: &Spheres8) -> u64 {
    // The recording interleaves the lights' shadow rays, so one blocker hint serves them all.
    let mut last_blocker = 0;
    let hits = match kind {
        Kind::Shadow => packets
            .iter()
            .map(|ray| count(occluded8(black_box(ray), spheres, &mut last_blocker) & ray.active))
            .sum(),
        Kind::Primary | Kind::Reflection => packets
            .iter()
            .map(|ray| count(closest_intersection8(black_box(ray), spheres).mask() & ray.active))
            .sum(),
    };
    black_box(hits)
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
}

/// The trace-only figures of one frame, on one thread.
#[derive(Debug, Clone, Serialize)]
pub struct Replay {
    pub rays: Rays,
    pub kinds: Vec<KindTiming>,
}

/// Replays `recording` through both backends on the calling thread: `warmup` untimed then
/// `runs` timed passes per kind, alternating scalar and packet. Kinds without rays are left out;
/// returns what finished if `stop` is raised.
pub fn replay(
    scene: &Scene,
    recording: &Recording,
    warmup: usize,
    runs: usize,
    stop: &AtomicBool,
    progress: &mut Progress,
) -> Replay {
    let spheres = Spheres8::new(scene);
    let mut kinds = Vec::new();
    'kinds: for kind in Kind::ALL {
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
                    time(|| scalar_hits(kind, rays, &scene.spheres))
                } else {
                    time(|| packet_hits(kind, &packed, &spheres))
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
            kinds.push(KindTiming {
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
        rays: recording.counts(),
        kinds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{self, Backend};
    use crate::scene::{book, random::random_scene, RenderOverrides};

    #[test]
    fn the_recording_has_the_rays_the_renderer_counts() {
        let small = RenderOverrides {
            width: Some(37),
            height: Some(11),
            recursion_depth: None,
        };
        for scene in [
            book::reflections().with_overrides(&small),
            random_scene(9, 40, 29, 13, 4),
        ] {
            let (_, stats) = render::render(&scene, Backend::Scalar);
            let recorded = record(&scene).counts();
            assert_eq!(
                (recorded.primary, recorded.shadow, recorded.reflection),
                (stats.rays.primary, stats.rays.shadow, stats.rays.reflection)
            );
        }
    }

    #[test]
    fn both_backends_find_the_same_hits() {
        let scene = random_scene(4, 30, 21, 9, 2);
        let recording = record(&scene);
        let spheres = Spheres8::new(&scene);
        for kind in Kind::ALL {
            let rays = recording.rays(kind);
            assert!(!rays.is_empty(), "{kind:?}");
            let scalar = scalar_hits(kind, rays, &scene.spheres);
            let packet = packet_hits(kind, &packets(kind, rays), &spheres);
            assert_eq!(scalar, packet, "{kind:?}");
        }
    }

    #[test]
    fn lane_occupancy_counts_the_packets_a_render_traces() {
        // 37 pixels a row are 5 packets (4 full, one of 5 lanes): 37 / 5 = 7.4 lanes each.
        let scene = random_scene(2, 12, 37, 11, 3);
        let recording = record(&scene);
        assert_eq!(recording.packet_counts[Kind::Primary as usize], 5 * 11);
        assert_eq!(recording.lanes_per_packet(Kind::Primary), 7.4);
        for kind in [Kind::Shadow, Kind::Reflection] {
            let lanes = recording.lanes_per_packet(kind);
            assert!((1.0..=8.0).contains(&lanes), "{kind:?}: {lanes}");
        }
        // A packet holds at most 8 rays of a kind, and a kind with rays has a packet.
        for kind in Kind::ALL {
            let packets = recording.packet_counts[kind as usize] as usize;
            assert!(recording.rays(kind).len() <= 8 * packets, "{kind:?}");
            assert_eq!(recording.rays(kind).is_empty(), packets == 0, "{kind:?}");
        }
    }

    #[test]
    fn the_last_packet_is_masked_to_its_rays() {
        let rays = record(&random_scene(1, 4, 11, 1, 0)).primary;
        let packed = packets(Kind::Primary, &rays);
        assert_eq!(packed.len(), 2);
        assert_eq!(count(packed[1].active), 3);
        assert_eq!(packed[1].lane(2), rays[10]);
    }
}
