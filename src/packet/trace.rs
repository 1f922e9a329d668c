//! TraceRay for 8 rays at once, and the packet backend's per-row entry point.
//!
//! The scalar TraceRay recurses once per bounce. Here the bounces are a loop: each level traces
//! the packet's still-bouncing lanes, keeps its local colour and reflectivity, and the levels
//! are combined back to front afterwards, `c = local (1 - r) + c r`, in exactly the order the
//! recursion returns, so every lane rounds as its scalar twin does.

use glam::Vec3;

use super::intersect::closest_intersection8;
use super::lanes::{count, first_lanes, gather, F32x8, Mask8, Vec3x8, LANES};
use super::ray::Ray8;
use super::shade::{compute_lighting8, reflect_ray8};
use super::soa::Spheres8;
use crate::scalar::{Ray, RayCounts};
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

/// The colour seen along each active lane of `ray`, with up to `depth` reflection bounces.
/// `levels` is scratch space for at least `depth + 1` levels, reused from packet to packet.
pub fn trace_ray8(
    scene: &Scene,
    spheres: &Spheres8,
    ray: Ray8,
    depth: u32,
    levels: &mut [Level8],
    counts: &mut RayCounts,
) -> Vec3x8 {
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
            let indices = hit.sphere_indices();
            let center = Vec3x8::gather(&spheres.center, &indices);
            let point = ray.origin + ray.direction * hit.t;
            let normal = point - center;
            let normal = normal * (F32x8::ONE / normal.length());
            let view = -ray.direction;
            let surface = if scene.render.epsilon > 0.0 {
                hit.sphere
            } else {
                F32x8::splat(-1.0)
            };
            let specular = (
                gather(&spheres.specular, &indices),
                gather(&spheres.has_specular, &indices).simd_gt(F32x8::ZERO),
            );
            let lighting = compute_lighting8(
                scene,
                spheres,
                point,
                normal,
                view,
                specular,
                surface,
                hit_mask,
                &mut counts.shadow,
            );
            let local_color = Vec3x8::gather(&spheres.color, &indices) * lighting;
            color = Vec3x8::select(hit_mask, local_color, background);

            reflective = gather(&spheres.reflective, &indices);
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
                    origin_sphere: surface,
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
        let mut levels = vec![
            Level8 {
                color: Vec3x8::ZERO,
                reflective: F32x8::ZERO,
                bounced: F32x8::ZERO,
            };
            depth as usize + 1
        ];
        let camera = &self.scene.camera;
        for (packet, pixels) in (0u32..).zip(out.chunks_mut(LANES)) {
            let first_column = packet * LANES as u32;
            let last_column = first_column + pixels.len() as u32 - 1;
            let rays: [Ray; LANES] = std::array::from_fn(|lane| {
                // Missing lanes repeat the last pixel: valid numbers, masked out.
                let column = (first_column + lane as u32).min(last_column);
                Ray::primary(
                    camera.position,
                    self.viewport.direction(column, row),
                    camera.projection_plane,
                )
            });
            let active = first_lanes(pixels.len());
            let primary = Ray8 {
                active,
                from_camera: true,
                ..Ray8::from(rays)
            };
            counts.primary += count(active);
            let colors = trace_ray8(
                self.scene,
                &self.spheres,
                primary,
                depth,
                &mut levels,
                &mut counts,
            );
            for (pixel, color) in pixels.iter_mut().zip(colors.to_array()) {
                *pixel = color;
            }
        }
        counts
    }
}
