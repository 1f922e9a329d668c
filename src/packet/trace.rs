//! TraceRay for 8 rays at once, and the packet backend's entry point.
//!
//! The scalar TraceRay recurses once per bounce. Here the bounces are a loop: each level traces
//! the packet's still-bouncing lanes, keeps its local colour and reflectivity, and the levels
//! are combined back to front afterwards, `c = local (1 - r) + c r`, in exactly the order the
//! recursion returns, so every lane rounds as its scalar twin does.

use glam::Vec3;

use super::geometry::Geometry8;
use super::lanes::{F32x8, Mask8, U32x8, Vec3x8, LANES};
use super::ray::{Observer8, Ray8, NO_SPHERE};
use super::shade::{compute_lighting8, reflect_ray8};
use super::soa::Material8;
use crate::accel::Bvh;
use crate::scalar::{Directions, RayKind};
use crate::scene::{Camera, Light, RenderSettings, Scene};

/// What tracing a frame needs: the geometry, the lights and the render settings.
#[derive(Debug, Clone)]
pub struct Frame8<'a> {
    pub geometry: Geometry8<'a>,
    pub lights: &'a [Light],
    pub settings: &'a RenderSettings,
}

impl<'a> Frame8<'a> {
    /// `scene` traced through `bvh`, a tree over its spheres.
    pub fn new(scene: &'a Scene, bvh: &'a Bvh) -> Frame8<'a> {
        Frame8 {
            geometry: Geometry8::new(scene, bvh),
            lights: &scene.lights,
            settings: &scene.render,
        }
    }
}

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
            bounced: Mask8::NONE,
        };
        Scratch8 {
            levels: vec![empty; depth as usize + 1],
            last_blocker: vec![0; lights],
        }
    }
}

/// The colour seen along each active lane of `ray`, with up to `depth` reflection bounces.
/// `scratch` is a [`Scratch8`] for at least `depth` and the frame's lights; `observer` is told
/// of every shadow and reflection packet this traces.
pub fn trace_ray8(
    frame: &Frame8,
    ray: Ray8,
    depth: u32,
    scratch: &mut Scratch8,
    observer: &mut impl Observer8,
) -> Vec3x8 {
    let Scratch8 {
        levels,
        last_blocker,
    } = scratch;
    let background = Vec3x8::splat(frame.settings.background);
    let mut ray = ray;
    let mut used = 0;
    for level in &mut levels[..=depth as usize] {
        used += 1;
        let hit = frame.geometry.closest_hit8(&ray);
        let hit_mask = hit.mask() & ray.active;
        let mut bounced = Mask8::NONE;
        let mut color = background;
        let mut reflective = F32x8::ZERO;
        if hit_mask.any() {
            let material =
                Material8::gather(&frame.geometry.spheres.materials, &hit.sphere_indices());
            let surface = Surface8::of(&ray, hit.t, &material);
            let origin_sphere = if frame.settings.epsilon > 0.0 {
                hit.sphere
            } else {
                U32x8::splat(NO_SPHERE)
            };
            let lighting = compute_lighting8(
                frame,
                &surface,
                material.specular,
                origin_sphere,
                hit_mask,
                last_blocker,
                observer,
            );
            let local_color = material.color * lighting;
            color = Vec3x8::select(hit_mask, local_color, background);

            reflective = material.reflective;
            if used <= depth as usize {
                bounced = hit_mask & reflective.simd_gt(F32x8::ZERO).into();
            }
            if bounced.any() {
                ray = reflected_ray8(frame.settings, &surface, origin_sphere, bounced);
                observer.traced8(RayKind::Reflection, &ray);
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
        Vec3x8::select(
            level.bounced,
            combine8(level.color, reflected, level.reflective),
            level.color,
        )
    })
}

/// The rays mirrored at `surface` about its normals, leaving the spheres `origin_sphere`, the
/// lanes `bounced` active (the scalar `reflected_ray`).
#[inline]
pub fn reflected_ray8(
    settings: &RenderSettings,
    surface: &Surface8,
    origin_sphere: U32x8,
    bounced: Mask8,
) -> Ray8 {
    Ray8 {
        origin: surface.point,
        direction: reflect_ray8(surface.view, surface.normal),
        t_min: F32x8::splat(settings.epsilon),
        t_max: F32x8::splat(f32::INFINITY),
        origin_sphere,
        active: bounced,
        from_camera: false,
    }
}

/// `local (1 - r) + reflected r`, lane by lane (the scalar `combine`).
#[inline]
pub fn combine8(local_color: Vec3x8, reflected_color: Vec3x8, reflective: F32x8) -> Vec3x8 {
    local_color * (F32x8::ONE - reflective) + reflected_color * reflective
}

/// Where each lane's ray meets its sphere (the scalar `Surface`, lane by lane).
#[derive(Debug, Clone, Copy)]
pub struct Surface8 {
    pub point: Vec3x8,
    /// The unit normal, as the book computes it (`N / |N|` as a multiplication by `1 / |N|`).
    pub normal: Vec3x8,
    /// `-D`: towards where the ray came from.
    pub view: Vec3x8,
}

impl Surface8 {
    /// The surface of each lane's sphere (`material.center`) at `t` along `ray`.
    #[inline]
    pub fn of(ray: &Ray8, t: F32x8, material: &Material8) -> Surface8 {
        let point = ray.origin + ray.direction * t;
        let normal = point - material.center;
        Surface8 {
            point,
            normal: normal * (F32x8::ONE / normal.length()),
            view: -ray.direction,
        }
    }
}

/// The packet backend as the render driver sees it: it traces the primary rays it is given,
/// 8 to a packet.
pub struct PacketBackend<'a> {
    frame: Frame8<'a>,
    camera: &'a Camera,
}

impl<'a> PacketBackend<'a> {
    /// The backend for `scene`, tracing through `bvh`, a tree over its spheres.
    pub fn new(scene: &'a Scene, bvh: &'a Bvh) -> Self {
        PacketBackend {
            frame: Frame8::new(scene, bvh),
            camera: &scene.camera,
        }
    }

    /// Scratch for [`PacketBackend::trace_primaries`], to keep from call to call.
    pub fn scratch(&self) -> Scratch8 {
        Scratch8::new(self.frame.settings.recursion_depth, self.frame.lights.len())
    }

    /// The colour seen along each primary ray, from the camera in direction `directions[i]`,
    /// into `colors[i]`, 8 rays per packet, telling `observer` of every packet; a last packet
    /// of fewer than 8 rays masks its missing lanes.
    pub fn trace_primaries(
        &self,
        directions: &Directions,
        colors: &mut [Vec3],
        scratch: &mut Scratch8,
        observer: &mut impl Observer8,
    ) {
        let depth = self.frame.settings.recursion_depth;
        for (first, colors) in (0..).step_by(LANES).zip(colors.chunks_mut(LANES)) {
            let primary = self.primary(directions, first, colors.len());
            observer.traced8(RayKind::Primary, &primary);
            let traced = trace_ray8(&self.frame, primary, depth, scratch, observer);
            for (color, traced) in colors.iter_mut().zip(traced.to_array()) {
                *color = traced;
            }
        }
    }

    /// The packet of the `count` (1 to 8) primary rays of `directions` from `first` on.
    #[inline(always)]
    fn primary(&self, directions: &Directions, first: usize, count: usize) -> Ray8 {
        let lanes = |axis: &[f32]| match axis[first..].first_chunk::<LANES>() {
            Some(&lanes) if count == LANES => F32x8::new(lanes),
            // Idle lanes repeat the first ray, so they compute harmless numbers.
            _ => {
                let mut lanes = [axis[first]; LANES];
                lanes[..count].copy_from_slice(&axis[first..first + count]);
                F32x8::new(lanes)
            }
        };
        Ray8 {
            origin: Vec3x8::splat(self.camera.position),
            direction: Vec3x8 {
                x: lanes(&directions.x),
                y: lanes(&directions.y),
                z: lanes(&directions.z),
            },
            t_min: F32x8::splat(self.camera.projection_plane),
            t_max: F32x8::splat(f32::INFINITY),
            origin_sphere: U32x8::splat(NO_SPHERE),
            active: Mask8::first_lanes(count),
            from_camera: true,
        }
    }
}
