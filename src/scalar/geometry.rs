//! The spheres and the tree over them, one ray at a time: the book's ClosestIntersection and the
//! shadow test, through the bounding volume hierarchy of [`crate::accel`].
//!
//! Whatever the tree, the answers are the linear loop's, bit for bit:
//!
//! * the closest hit is the lexicographic minimum of `(t, sphere index)` over every root with
//!   `t_min < t < t_max`: exactly what the book's loop over the spheres in scene order returns
//!   (a strictly closer root replaces the best, so of equally close spheres the first listed
//!   wins), now in any visiting order;
//! * a box is skipped only when the ray cannot meet it before its current limit. The boxes hold
//!   every point where the f32 quadratic can report a hit (see `accel::sphere_bounds`), and
//!   the slab test rounds its exit distance outwards, so no sphere that could be the answer is
//!   ever left out.

use std::ops::{ControlFlow, Range};

use arrayvec::ArrayVec;
use glam::Vec3;

use super::intersect::{direction_scale, intersect_ray_sphere};
use super::ray::{Hit, Ray};
use crate::accel::{Bvh, Node, Tally, MAX_DEPTH};
use crate::scene::Sphere;

/// `1 + 2 gamma(3)` rounded up (Ize 2013; pbrt-v4's `Bounds3::IntersectP`): a slab exit distance
/// computed in f32 times this is at least the exact one.
pub const ROBUST_EXIT: f32 = 1.0 + 4.0 * f32::EPSILON;

/// The spheres of a scene and a tree over them.
#[derive(Debug, Clone, Copy)]
pub struct Geometry<'a> {
    spheres: &'a [Sphere],
    bvh: &'a Bvh,
}

impl<'a> Geometry<'a> {
    /// `bvh` must be a tree over `spheres` ([`Bvh::linear`] for the plain loop).
    pub fn new(spheres: &'a [Sphere], bvh: &'a Bvh) -> Geometry<'a> {
        Geometry { spheres, bvh }
    }

    /// Sphere `index`, in scene order.
    #[inline]
    pub fn sphere(&self, index: u32) -> &'a Sphere {
        &self.spheres[index as usize]
    }

    /// ClosestIntersection: the nearest sphere the ray hits within `(t_min, t_max)`, the lower
    /// index of equally near ones.
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.closest_hit_tallied(ray, &mut ())
    }

    /// [`Geometry::closest_hit`], counting its tests into `tally`.
    #[inline]
    pub fn closest_hit_tallied(&self, ray: &Ray, tally: &mut impl Tally) -> Option<Hit> {
        let scale = direction_scale(ray.direction);
        let mut closest: Option<Hit> = None;
        self.traverse(ray, tally, |leaf, tally| {
            tally.spheres(leaf.len() as u64);
            for &index in &self.bvh.order[leaf] {
                let sphere = self.sphere(index);
                let Some((t1, t2)) = intersect_ray_sphere(ray, scale, sphere, index) else {
                    continue;
                };
                for t in [t1, t2] {
                    let closer = match closest {
                        None => t < ray.t_max,
                        Some(best) => (t, index) < (best.t, best.sphere),
                    };
                    if ray.t_min < t && closer {
                        closest = Some(Hit { sphere: index, t });
                    }
                }
            }
            ControlFlow::Continue(closest.map_or(ray.t_max, |hit| hit.t))
        });
        closest
    }

    /// Whether anything blocks the ray within `(t_min, t_max)`: the shadow test. The book asks
    /// ClosestIntersection; any hit gives the same answer, so this stops at the first.
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_tallied(ray, &mut ())
    }

    /// [`Geometry::occluded`], counting its tests into `tally`.
    #[inline]
    pub fn occluded_tallied(&self, ray: &Ray, tally: &mut impl Tally) -> bool {
        let scale = direction_scale(ray.direction);
        let blocks = |&index: &u32| {
            intersect_ray_sphere(ray, scale, self.sphere(index), index)
                .is_some_and(|(t1, t2)| [t1, t2].iter().any(|&t| ray.t_min < t && t < ray.t_max))
        };
        let mut blocked = false;
        self.traverse(ray, tally, |leaf, tally| {
            let order = &self.bvh.order[leaf];
            let tested = order.iter().position(blocks);
            tally.spheres(tested.map_or(order.len(), |at| at + 1) as u64);
            blocked = tested.is_some();
            if blocked {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(ray.t_max)
            }
        });
        blocked
    }

    /// Calls `leaf` with the positions (in leaf order, `Bvh::order`) of the spheres of every
    /// leaf whose box the ray may pass through between `t_min` and the current limit, nearer
    /// boxes first. `leaf` returns the new limit (the
    /// best `t` so far), or `Break` to stop. A tree that is a single leaf is the plain loop: no
    /// box is tested.
    /// Box tests are counted into `tally`; `leaf` is handed it to count its sphere tests.
    #[inline]
    fn traverse<T: Tally>(
        &self,
        ray: &Ray,
        tally: &mut T,
        mut leaf: impl FnMut(Range<usize>, &mut T) -> ControlFlow<(), f32>,
    ) {
        let nodes = &self.bvh.nodes;
        let Some(mut node) = nodes.first() else {
            return;
        };
        // Made at the first box: the plain loop needs none of the reciprocals a box test does.
        let mut probe = None;
        let mut limit = ray.t_max;
        // The farther children still to visit, with the distance at which the ray enters them
        // (an ArrayVec: no allocation, and nothing to initialise up front).
        let mut pending = ArrayVec::<(u32, f32), MAX_DEPTH>::new();
        loop {
            if node.is_leaf() {
                match leaf(node.spheres(), tally) {
                    ControlFlow::Break(()) => return,
                    ControlFlow::Continue(new_limit) => limit = new_limit,
                }
            } else {
                let probe = probe.get_or_insert_with(|| BoxProbe::new(ray));
                let left = node.first as usize;
                tally.boxes(2);
                let entries = (
                    probe.entry(&nodes[left], limit),
                    probe.entry(&nodes[left + 1], limit),
                );
                let next = match entries {
                    (Some(near), Some(far)) => {
                        let (near_child, far_child, far_entry) = if near <= far {
                            (left, left + 1, far)
                        } else {
                            (left + 1, left, near)
                        };
                        pending.push((far_child as u32, far_entry));
                        Some(near_child)
                    }
                    (Some(_), None) => Some(left),
                    (None, Some(_)) => Some(left + 1),
                    (None, None) => None,
                };
                if let Some(child) = next {
                    node = &nodes[child];
                    continue;
                }
            }
            // Back to the nearest pending box that the limit has not moved in front of.
            loop {
                let Some((index, entry)) = pending.pop() else {
                    return;
                };
                if entry <= limit {
                    node = &nodes[index as usize];
                    break;
                }
            }
        }
    }
}

/// What every box test of one ray shares.
#[derive(Debug, Clone, Copy)]
struct BoxProbe {
    origin: Vec3,
    /// `1 / D` per axis (infinite where `D` has a zero component).
    inverse_direction: Vec3,
    t_min: f32,
}

impl BoxProbe {
    fn new(ray: &Ray) -> BoxProbe {
        BoxProbe {
            origin: ray.origin,
            inverse_direction: Vec3::ONE / ray.direction,
            t_min: ray.t_min,
        }
    }

    /// The distance at which the ray enters `node`'s box, if it is inside the box anywhere
    /// between `t_min` and `limit` (both included).
    ///
    /// A slab whose distances are NaN (the ray parallel to it and exactly on its face) may or
    /// may not cull: either is right, because every point where a sphere can be hit lies inside
    /// its padded box with a margin, never on its faces.
    #[inline]
    fn entry(&self, node: &Node, limit: f32) -> Option<f32> {
        let to_min = (node.min - self.origin) * self.inverse_direction;
        let to_max = (node.max - self.origin) * self.inverse_direction;
        let near = to_min.min(to_max).max_element().max(self.t_min);
        let far = (to_min.max(to_max).min_element() * ROBUST_EXIT).min(limit);
        (near <= far).then_some(near)
    }
}
