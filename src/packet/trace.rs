//! TraceRay for 8 rays at once, and the packet backend's per-row entry point.
//!
//! The scalar TraceRay recurses once per bounce. Here the bounces are a loop: each level traces
//! the packet's still-bouncing lanes, keeps its local colour and reflectivity, and the levels
//! are combined back to front afterwards, `c = local (1 - r) + c r`, in exactly the order the
//! recursion returns, so every lane rounds as its scalar twin does.

use glam::Vec3;

use super::intersect::closest_intersection8;
use super::lanes::{count, first_lanes, F32x8, Mask8, Vec3x8, LANES};
use super::ray::Ray8;
use super::shade::{compute_lighting8, reflect_ray8};
use super::soa::{Spheres8, Surface8};
use crate::scalar::RayCounts;
use crate::scene::{Scene, Viewport};

/// What one bounce level left for the back-to-front combination.
#[derive(Debug, Clone, Copy)]
pub struct Level8 {
    /// The local colour (background where the ray escaped).
    pub color: Vec3x8,
    pub reflective: F32x8,
    /// The lanes that bounced on to the next level.
    pub bounced: Mask8,
}

/// What `trace_ray8` keeps from packet to packet, allocated once per row.
#[derive(Debug, Clone)]
pub struct Scratch8 {
    /// One level per bounce, and one for the primary hit.
    pub levels: Vec<Level8>,
    /// Per light, the sphere that last blocked one of its shadow rays (see `occluded8`).
    pub last_blocker: Vec<usize>,
}

impl Scratch8 {
    /// Scratch for reflection depths up to `depth`, in a scene with `lights` lights.
    pub fn new(depth: u32, lights: usize) -> Scratch8 {
        let empty = Level8 {
            color: Vec3x8::ZERO,
            reflective: F32x8::ZERO,
            bounced: F32x8::ZERO,
        };
        Scratch8 {
            levels: vec![empty; depth as usize + 1],
            last_blocker: vec![0; lights],
        }
    }
}

/// The colour seen along each active lane of `ray`, with up to `depth` reflection bounces.
/// `scratch` is a [`Scratch8`] for at least `depth` and the scene's lights.
pub fn trace_ray8(
    scene: &Scene,
    spheres: &Spheres8,
    ray: Ray8,
    depth: u32,
    scratch: &mut Scratch8,
    counts: &mut RayCounts,
) -> Vec3x8 {
    let Scratch8 {
        levels,
        last_blocker,
    } = scratch;
    let background = Vec3x8::splat(scene.render.background);
    let epsilon = F32x8::splat(scene.render.epsilon);
    let mut ray = ray;
    let mut used = 0;
    for level in &mut levels[..=depth as usize] {
        used += 1;
        let hit = closest_intersection8(&ray, spheres);
        let hit_mask = hit.mask() & ray.active;
        let mut bounced = F32x8::ZERO;
        let mut color = background;
        let mut reflective = F32x8::ZERO;
        if hit_mask.any() {
            let surface = Surface8::gather(&spheres.surface, &hit.sphere_indices());
            let point = ray.origin + ray.direction * hit.t;
            let normal = point - surface.center;
            let normal = normal * (F32x8::ONE / normal.length());
            let view = -ray.direction;
            let origin_sphere = if scene.render.epsilon > 0.0 {
                hit.sphere
            } else {
                F32x8::splat(-1.0)
            };
            let lighting = compute_lighting8(
                scene,
                spheres,
                point,
                normal,
                view,
                surface.specular,
                origin_sphere,
                hit_mask,
                last_blocker,
                &mut counts.shadow,
            );
            let local_color = surface.color * lighting;
            color = Vec3x8::select(hit_mask, local_color, background);

            reflective = surface.reflective;
            if used <= depth as usize {
                bounced = hit_mask & reflective.simd_gt(F32x8::ZERO);
            }
            if bounced.any() {
                counts.reflection += count(bounced);
                ray = Ray8 {
                    origin: point,
                    direction: reflect_ray8(view, normal),
                    t_min: epsilon,
                    t_max: F32x8::splat(f32::INFINITY),
                    origin_sphere,
                    active: bounced,
                    from_camera: false,
                };
            }
        }
        *level = Level8 {
            color,
            reflective,
            bounced,
        };
        if !bounced.any() {
            break;
        }
    }

    let levels = &levels[..used];
    let (last, rest) = levels.split_last().expect("at least one level is traced");
    rest.iter().rev().fold(last.color, |reflected, level| {
        let r = level.reflective;
        Vec3x8::select(
            level.bounced,
            level.color * (F32x8::ONE - r) + reflected * r,
            level.color,
        )
    })
}

/// The packet backend as the render driver sees it.
pub struct PacketBackend<'a> {
    scene: &'a Scene,
    spheres: Spheres8,
    viewport: Viewport,
}

impl<'a> PacketBackend<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        let viewport = Viewport::new(&scene.camera, scene.render.width, scene.render.height);
        PacketBackend {
            scene,
            spheres: Spheres8::new(scene),
            viewport,
        }
    }

    /// Traces row `row` (0 = top) into `out`, 8 pixels per packet; the last packet of a row
    /// whose width is not a multiple of 8 masks its missing lanes.
    pub fn trace_row(&self, row: u32, out: &mut [Vec3]) -> RayCounts {
        let mut counts = RayCounts::default();
        let depth = self.scene.render.recursion_depth;
        let mut scratch = Scratch8::new(depth, self.scene.lights.len());
        for (packet, pixels) in (0u32..).zip(out.chunks_mut(LANES)) {
            // Lanes past the right edge trace real (off-image) directions, masked out.
            let active = first_lanes(pixels.len());
            let primary = Ray8::primary(
                &self.scene.camera,
                &self.viewport,
                packet * LANES as u32,
                row,
                active,
            );
            counts.primary += count(active);
            let colors = trace_ray8(
                self.scene,
                &self.spheres,
                primary,
                depth,
                &mut scratch,
                &mut counts,
            );
            for (pixel, color) in pixels.iter_mut().zip(colors.to_array()) {
                *pixel = color;
            }
        }
        counts
    }
}
