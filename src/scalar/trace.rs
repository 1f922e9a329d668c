//! TraceRay with recursive reflections, and the scalar backend's per-row entry point.

use glam::Vec3;

use super::intersect::closest_intersection;
use super::ray::Ray;
use super::ray::RayCounts;
use super::shade::{compute_lighting, reflect_ray};
use crate::scene::{Scene, Sphere, Viewport};

/// The colour seen along `ray`, with up to `depth` further reflection bounces.
pub fn trace_ray(scene: &Scene, ray: &Ray, depth: u32, counts: &mut RayCounts) -> Vec3 {
    let Some(hit) = closest_intersection(ray, &scene.spheres) else {
        return scene.render.background;
    };
    let sphere = &scene.spheres[hit.sphere as usize];

    let Surface {
        point,
        normal,
        view,
    } = Surface::of(ray, hit.t, sphere);
    let origin_sphere = secondary_origin(scene, hit.sphere);
    let lighting = compute_lighting(
        scene,
        point,
        normal,
        view,
        sphere.specular,
        origin_sphere,
        &mut counts.shadow,
    );
    let local_color = sphere.color * lighting;

    let reflective = sphere.reflective;
    if depth == 0 || reflective <= 0.0 {
        return local_color;
    }
    counts.reflection += 1;
    let reflected_ray = Ray {
        origin: point,
        direction: reflect_ray(view, normal),
        t_min: scene.render.epsilon,
        t_max: f32::INFINITY,
        origin_sphere,
    };
    let reflected_color = trace_ray(scene, &reflected_ray, depth - 1, counts);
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
pub fn secondary_origin(scene: &Scene, sphere: u32) -> Option<u32> {
    (scene.render.epsilon > 0.0).then_some(sphere)
}

/// The scalar backend as the render driver sees it.
pub struct ScalarBackend<'a> {
    scene: &'a Scene,
    viewport: Viewport,
}

impl<'a> ScalarBackend<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        let viewport = Viewport::new(&scene.camera, scene.render.width, scene.render.height);
        ScalarBackend { scene, viewport }
    }

    /// Traces row `row` (0 = top) into `out`, one pixel per element.
    pub fn trace_row(&self, row: u32, out: &mut [Vec3]) -> RayCounts {
        let mut counts = RayCounts::default();
        let camera = &self.scene.camera;
        for (column, pixel) in (0u32..).zip(out.iter_mut()) {
            let direction = self.viewport.direction(column, row);
            let ray = Ray::primary(camera.position, direction, camera.projection_plane);
            counts.primary += 1;
            *pixel = trace_ray(
                self.scene,
                &ray,
                self.scene.render.recursion_depth,
                &mut counts,
            );
        }
        counts
    }
}
