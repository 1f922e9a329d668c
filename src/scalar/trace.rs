//! TraceRay with recursive reflections, and the scalar backend's entry point.

use glam::Vec3;

use super::geometry::Geometry;
use super::ray::{Directions, Observer, Ray, RayKind};
use super::shade::{compute_lighting, reflect_ray};
use crate::accel::Bvh;
use crate::scene::{Camera, Light, RenderSettings, Scene, Sphere};

/// What tracing a frame needs: the geometry, the lights and the render settings.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    pub geometry: Geometry<'a>,
    pub lights: &'a [Light],
    pub settings: &'a RenderSettings,
}

impl<'a> Frame<'a> {
    /// `scene`, whose spheres are `spheres`, traced through `bvh`, a tree over them.
    pub fn new(scene: &'a Scene, spheres: &'a [Sphere], bvh: &'a Bvh) -> Frame<'a> {
        Frame {
            geometry: Geometry::new(spheres, bvh),
            lights: &scene.lights,
            settings: &scene.render,
        }
    }
}

/// The colour seen along `ray`, with up to `depth` further reflection bounces. `observer` is
/// told of every shadow and reflection ray this traces.
pub fn trace_ray(frame: &Frame, ray: &Ray, depth: u32, observer: &mut impl Observer) -> Vec3 {
    let Some(hit) = frame.geometry.closest_hit(ray) else {
        return frame.settings.background;
    };
    let sphere = frame.geometry.sphere(hit.sphere);

    let surface = Surface::of(ray, hit.t, sphere);
    let origin_sphere = secondary_origin(frame.settings, hit.sphere);
    let lighting = compute_lighting(frame, &surface, sphere.specular, origin_sphere, observer);
    let local_color = sphere.color * lighting;

    let reflective = sphere.reflective;
    if depth == 0 || reflective <= 0.0 {
        return local_color;
    }
    let reflected_ray = reflected_ray(frame.settings, &surface, origin_sphere);
    observer.traced(RayKind::Reflection, &reflected_ray);
    let reflected_color = trace_ray(frame, &reflected_ray, depth - 1, observer);
    combine(local_color, reflected_color, reflective)
}

/// The ray mirrored at `surface` about its normal, leaving sphere `origin_sphere`.
#[inline]
pub fn reflected_ray(
    settings: &RenderSettings,
    surface: &Surface,
    origin_sphere: Option<u32>,
) -> Ray {
    Ray {
        origin: surface.point,
        direction: reflect_ray(surface.view, surface.normal),
        t_min: settings.epsilon,
        t_max: f32::INFINITY,
        origin_sphere,
    }
}

/// The book's mix of a surface's own colour with what it reflects: `local (1 - r) + reflected r`.
#[inline]
pub fn combine(local_color: Vec3, reflected_color: Vec3, reflective: f32) -> Vec3 {
    local_color * (1.0 - reflective) + reflected_color * reflective
}

/// Where a ray meets a sphere, and what shading and bouncing need there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub point: Vec3,
    /// The unit normal, as the book computes it (`N / |N|` as a multiplication by `1 / |N|`).
    pub normal: Vec3,
    /// `-D`: towards where the ray came from.
    pub view: Vec3,
}

impl Surface {
    /// The surface of `sphere` at `t` along `ray`.
    #[inline]
    pub fn of(ray: &Ray, t: f32, sphere: &Sphere) -> Surface {
        let point = ray.origin + ray.direction * t;
        let normal = point - sphere.center;
        Surface {
            point,
            normal: normal * (1.0 / normal.length()),
            view: -ray.direction,
        }
    }
}

/// The origin-sphere hint for rays leaving a surface of sphere `sphere`.
///
/// With `epsilon = 0` the scene asks for no self-intersection guard at all (the book's demo
/// 04-eps0, which shows the shadow acne the guard exists to prevent), so the hint, which is part
/// of that guard, is left out too and the rounding noise shows as it does in the book.
pub fn secondary_origin(settings: &RenderSettings, sphere: u32) -> Option<u32> {
    (settings.epsilon > 0.0).then_some(sphere)
}

/// The scalar backend as the render driver sees it: it traces the primary rays it is given.
pub struct ScalarBackend<'a> {
    frame: Frame<'a>,
    camera: &'a Camera,
}

impl<'a> ScalarBackend<'a> {
    /// The backend for `scene`, whose spheres are `spheres` (its own are not read), tracing
    /// through `bvh`, a tree over them.
    pub fn new(scene: &'a Scene, spheres: &'a [Sphere], bvh: &'a Bvh) -> Self {
        ScalarBackend {
            frame: Frame::new(scene, spheres, bvh),
            camera: &scene.camera,
        }
    }

    /// The colour seen along each primary ray, from the camera in direction `directions[i]`,
    /// into `colors[i]`, telling `observer` of every ray.
    pub fn trace_primaries(
        &self,
        directions: &Directions,
        colors: &mut [Vec3],
        observer: &mut impl Observer,
    ) {
        let camera = self.camera;
        let depth = self.frame.settings.recursion_depth;
        for (index, color) in colors.iter_mut().enumerate().take(directions.len()) {
            let direction = directions.get(index);
            let ray = Ray::primary(camera.position, direction, camera.projection_plane);
            observer.traced(RayKind::Primary, &ray);
            *color = trace_ray(&self.frame, &ray, depth, observer);
        }
    }
}
