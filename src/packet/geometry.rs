//! The spheres and the tree over them, a packet of rays at a time: ClosestIntersection and the
//! shadow test of [`crate::scalar::geometry`] for packets, with the same answers lane by lane.
//!
//! A packet walks the tree together: it descends into a box when any of its searching lanes
//! enters it before that lane's own limit, nearer child first by a vote of its lanes, and tests
//! a leaf's spheres for the lanes that entered the leaf. A lane that did not enter a box cannot
//! find its answer there (culling is conservative, see the scalar twin), and a sphere tested
//! for more lanes than need it changes nothing, because the closest hit is the lexicographic
//! minimum of `(t, sphere index)` whatever the order and the number of tests.

use std::ops::{ControlFlow, Range};

use arrayvec::ArrayVec;

use super::intersect::{direction_scale_n, intersect_ray_sphere_n};
use super::lanes::{id_below, F32xN, MaskN, U32xN, Vec3xN};
use super::ray::{HitN, RayN, NO_SPHERE};
use super::soa::SpheresN;
use crate::accel::{Bvh, Node, Tally, MAX_DEPTH};
use crate::scalar::geometry::ROBUST_EXIT;

/// The spheres of a scene, in the packet layout, and a tree over them.
#[derive(Debug, Clone, Copy)]
pub struct GeometryN<'a> {
    pub spheres: &'a SpheresN,
    bvh: &'a Bvh,
}

impl<'a> GeometryN<'a> {
    /// `bvh` must be a tree over the spheres ([`Bvh::linear`] for the plain loop), and
    /// `spheres` laid out in its order (`SpheresN::new(&scene.spheres, camera, &bvh.order)`).
    pub fn new(spheres: &'a SpheresN, bvh: &'a Bvh) -> GeometryN<'a> {
        GeometryN { spheres, bvh }
    }

    /// ClosestIntersection for each active lane: the nearest sphere within `(t_min, t_max)`,
    /// the lower index of equally near ones.
    #[inline(always)]
    pub fn closest_hit_n(&self, ray: &RayN) -> HitN {
        self.closest_hit_n_tallied(ray, &mut ())
    }

    /// [`GeometryN::closest_hit_n`], counting its tests into `tally`.
    #[inline(always)]
    pub fn closest_hit_n_tallied(&self, ray: &RayN, tally: &mut impl Tally) -> HitN {
        // A tree of one leaf holds its spheres in scene order (a build permutes them only to
        // split), and in index order a strictly closer root is the whole rule. The two cases
        // are separate loops, so the sphere loop does not ask which one it is in at every root.
        if self.bvh.nodes.len() == 1 {
            self.closest_hit_in_n::<true>(ray, tally)
        } else {
            self.closest_hit_in_n::<false>(ray, tally)
        }
    }

    /// [`GeometryN::closest_hit_n`] in a tree of one leaf (`ONE_LEAF`) or of several.
    #[inline(always)]
    fn closest_hit_in_n<const ONE_LEAF: bool>(&self, ray: &RayN, tally: &mut impl Tally) -> HitN {
        let scale = direction_scale_n(ray.direction);
        let mut closest_sphere = U32xN::splat(NO_SPHERE);
        let mut closest_t = ray.t_max;
        self.traverse_n(ray, ray.active, tally, |leaf, lanes, tally| {
            tally.spheres(leaf.len() as u64);
            for sphere in &self.spheres.constants[leaf] {
                let Some((hit, t1, t2)) = intersect_ray_sphere_n(ray, scale, sphere, lanes) else {
                    continue;
                };
                let id = U32xN::splat(sphere.id);
                for t in [t1, t2] {
                    // (t, id) < (closest_t, closest_sphere); nothing ties with "no hit yet" at
                    // t_max, since no id is below NO_SPHERE (see `id_below`).
                    let mut closer = MaskN::from(t.simd_lt(closest_t));
                    if !ONE_LEAF {
                        closer |= MaskN::from(t.simd_eq(closest_t)) & id_below(id, closest_sphere);
                    }
                    let closer = hit & MaskN::from(ray.t_min.simd_lt(t)) & closer;
                    closest_t = closer.select(t, closest_t);
                    closest_sphere = closer.select_u32(id, closest_sphere);
                }
            }
            ControlFlow::Continue((ray.active, closest_t))
        });
        HitN {
            sphere: closest_sphere,
            t: closest_t,
        }
    }

    /// The active lanes whose ray is blocked within `(t_min, t_max)`: the shadow test. Stops
    /// as soon as every active lane is blocked. The sphere at leaf position `*first` is tried
    /// first, and `*first` is left at the last sphere that blocked a lane: neighbouring packets
    /// tend to share their blocker, so trying it first lets a fully shadowed packet stop after
    /// one test.
    #[inline(always)]
    pub fn occluded_n(&self, ray: &RayN, first: &mut usize) -> MaskN {
        self.occluded_n_tallied(ray, first, &mut ())
    }

    /// [`GeometryN::occluded_n`], counting its tests into `tally`.
    #[inline(always)]
    pub fn occluded_n_tallied(
        &self,
        ray: &RayN,
        first: &mut usize,
        tally: &mut impl Tally,
    ) -> MaskN {
        let scale = direction_scale_n(ray.direction);
        let constants = &self.spheres.constants;
        let hint = *first;
        let mut blocked = MaskN::NONE;
        let mut test = |position: usize, lanes: MaskN, blocked: &mut MaskN| {
            let Some((hit, t1, t2)) =
                intersect_ray_sphere_n(ray, scale, &constants[position], lanes)
            else {
                return;
            };
            let mut blocks = MaskN::NONE;
            for t in [t1, t2] {
                blocks |= hit & MaskN::from(ray.t_min.simd_lt(t)) & t.simd_lt(ray.t_max).into();
            }
            if blocks.any() {
                *blocked |= blocks;
                *first = position;
            }
        };
        if hint < constants.len() {
            tally.spheres(1);
            test(hint, ray.active, &mut blocked);
        }
        let searching = ray.active & !blocked;
        if !searching.any() {
            return blocked;
        }
        self.traverse_n(ray, searching, tally, |leaf, lanes, tally| {
            for position in leaf {
                if position != hint {
                    tally.spheres(1);
                    test(position, lanes & !blocked, &mut blocked);
                }
            }
            let searching = ray.active & !blocked;
            if searching.any() {
                ControlFlow::Continue((searching, ray.t_max))
            } else {
                ControlFlow::Break(())
            }
        });
        blocked
    }

    /// Calls `leaf` with the positions (in leaf order) of the spheres of every leaf whose box a
    /// searching lane may pass through between its `t_min` and its limit, and the lanes that
    /// do; `leaf` returns the lanes still searching and their new limits, or `Break` to stop.
    /// The lanes `searching` search at first, up to `t_max`. A tree that is a single leaf is the
    /// plain loop: no box is tested. The closest-hit order rule needs ties compared only across
    /// leaves, so [`GeometryN::closest_hit_n`] skips that compare for a single leaf. Box tests
    /// are counted into `tally`; `leaf` is handed it to count its sphere tests.
    #[inline(always)]
    fn traverse_n<T: Tally>(
        &self,
        ray: &RayN,
        searching: MaskN,
        tally: &mut T,
        mut leaf: impl FnMut(Range<usize>, MaskN, &mut T) -> ControlFlow<(), (MaskN, F32xN)>,
    ) {
        let nodes = &self.bvh.nodes;
        let Some(mut node) = nodes.first() else {
            return;
        };
        // Made at the first box: the plain loop needs none of the reciprocals a box test does.
        let mut probe = None;
        let (mut searching, mut limit) = (searching, ray.t_max);
        let mut lanes = searching;
        // The farther children still to visit: node, lanes that entered it, their entry (an
        // ArrayVec: no allocation, and nothing to initialise up front).
        let mut pending = ArrayVec::<(u32, MaskN, F32xN), MAX_DEPTH>::new();
        loop {
            if node.is_leaf() {
                match leaf(node.spheres(), lanes, tally) {
                    ControlFlow::Break(()) => return,
                    ControlFlow::Continue(still) => (searching, limit) = still,
                }
            } else {
                let probe = probe.get_or_insert_with(|| BoxProbeN::new(ray));
                let left = node.first as usize;
                tally.boxes(2);
                let (left_lanes, left_entry) = probe.entry(&nodes[left], searching, limit);
                let (right_lanes, right_entry) = probe.entry(&nodes[left + 1], searching, limit);
                let next = match (left_lanes.any(), right_lanes.any()) {
                    (true, true) => {
                        let both = left_lanes & right_lanes;
                        let left_nearer = both & left_entry.simd_le(right_entry).into();
                        if 2 * left_nearer.count() >= both.count() {
                            pending.push((left as u32 + 1, right_lanes, right_entry));
                            Some((left, left_lanes))
                        } else {
                            pending.push((left as u32, left_lanes, left_entry));
                            Some((left + 1, right_lanes))
                        }
                    }
                    (true, false) => Some((left, left_lanes)),
                    (false, true) => Some((left + 1, right_lanes)),
                    (false, false) => None,
                };
                if let Some((child, child_lanes)) = next {
                    node = &nodes[child];
                    lanes = child_lanes;
                    continue;
                }
            }
            // Back to the nearest pending box that some lane still needs.
            loop {
                let Some((index, entered, entry)) = pending.pop() else {
                    return;
                };
                let live = entered & searching & entry.simd_le(limit).into();
                if live.any() {
                    node = &nodes[index as usize];
                    lanes = live;
                    break;
                }
            }
        }
    }
}

/// What every box test of one packet shares (the scalar `BoxProbe`, lane by lane).
#[derive(Debug, Clone, Copy)]
struct BoxProbeN {
    origin: Vec3xN,
    inverse_direction: Vec3xN,
    t_min: F32xN,
}

impl BoxProbeN {
    #[inline(always)]
    fn new(ray: &RayN) -> BoxProbeN {
        let one = F32xN::ONE;
        let d = ray.direction;
        BoxProbeN {
            origin: ray.origin,
            inverse_direction: Vec3xN {
                x: one / d.x,
                y: one / d.y,
                z: one / d.z,
            },
            t_min: ray.t_min,
        }
    }

    /// The lanes of `lanes` that are inside `node`'s box anywhere between their `t_min` and
    /// `limit` (both included), and the distance at which each enters it. Slabs whose
    /// distances are NaN may go either way, as in the scalar test. `fast_min`/`fast_max` are
    /// `minps`/`maxps` here; their NaN rule is one of those either ways.
    #[inline(always)]
    fn entry(&self, node: &Node, lanes: MaskN, limit: F32xN) -> (MaskN, F32xN) {
        let slab = |low: f32, high: f32, origin: F32xN, inverse: F32xN| {
            let to_low = (F32xN::splat(low) - origin) * inverse;
            let to_high = (F32xN::splat(high) - origin) * inverse;
            (to_low.fast_min(to_high), to_low.fast_max(to_high))
        };
        let (o, inv) = (self.origin, self.inverse_direction);
        let (near_x, far_x) = slab(node.min.x, node.max.x, o.x, inv.x);
        let (near_y, far_y) = slab(node.min.y, node.max.y, o.y, inv.y);
        let (near_z, far_z) = slab(node.min.z, node.max.z, o.z, inv.z);
        let near = near_x
            .fast_max(near_y)
            .fast_max(near_z.fast_max(self.t_min));
        let far = far_x.fast_min(far_y).fast_min(far_z) * F32xN::splat(ROBUST_EXIT);
        let far = far.fast_min(limit);
        (lanes & near.simd_le(far).into(), near)
    }
}
