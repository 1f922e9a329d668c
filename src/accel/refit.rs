//! Refitting a tree to moved spheres, and its SAH cost (which tells when to rebuild instead).

use glam::Vec3;
use rayon::prelude::*;

use super::{
    origin_reach, ray_origin_bounds, sphere_bounds, Aabb, Bvh, INTERSECTION_COST, TRAVERSAL_COST,
};
use crate::scene::Sphere;

pub(super) fn refit(bvh: &mut Bvh, spheres: &[Sphere], camera: Vec3) {
    assert_eq!(
        spheres.len(),
        bvh.order.len(),
        "a refit keeps the tree's spheres: it needs as many as the tree holds"
    );
    let origins = ray_origin_bounds(spheres, camera);
    // The padded boxes first, in scene order: leaves gather spheres in random order, and a
    // gather that only loads a box keeps many cache misses in flight where one that also
    // computes the padding (f64, a square root) stalls on each (about 4x slower for 10^6
    // spheres here).
    let boxes: Vec<Aabb> = spheres
        .par_iter()
        .map(|sphere| sphere_bounds(sphere, origin_reach(&origins, sphere.center)))
        .collect();
    let order = &bvh.order;
    // Leaves next, in parallel: each is the union of its spheres' boxes.
    bvh.nodes
        .par_iter_mut()
        .filter(|node| node.is_leaf())
        .for_each(|leaf| {
            let bounds = order[leaf.spheres()]
                .iter()
                .map(|&i| boxes[i as usize])
                .fold(Aabb::EMPTY, Aabb::union);
            leaf.set_bounds(bounds);
        });
    // Then interior nodes bottom-up: children come after their parent, so a reverse walk sees
    // both children of a node before the node.
    for i in (0..bvh.nodes.len()).rev() {
        let node = bvh.nodes[i];
        if !node.is_leaf() {
            let first = node.first as usize;
            let bounds = bvh.nodes[first]
                .bounds()
                .union(bvh.nodes[first + 1].bounds());
            bvh.nodes[i].set_bounds(bounds);
        }
    }
}

pub(super) fn sah_cost(bvh: &Bvh) -> f32 {
    let Some(root) = bvh.nodes.first() else {
        return 0.0;
    };
    let node_cost = |count: u32| {
        f64::from(if count > 0 {
            INTERSECTION_COST * count as f32
        } else {
            TRAVERSAL_COST
        })
    };
    // A root leaf is tested whatever its box (which may be unbounded): its cost is its spheres.
    if root.is_leaf() {
        return node_cost(root.count) as f32;
    }
    let root_area = f64::from(root.bounds().surface_area());
    let weighted: f64 = bvh
        .nodes
        .iter()
        .map(|node| f64::from(node.bounds().surface_area()) * node_cost(node.count))
        .sum();
    (weighted / root_area) as f32
}
