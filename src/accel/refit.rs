//! Refitting a tree to moved spheres, and its SAH cost (which tells when to rebuild instead).

use rayon::prelude::*;

use super::{
    origin_reach, padded_boxes, sphere_bounds, Aabb, Bvh, INTERSECTION_COST, TRAVERSAL_COST,
};
use crate::scene::Sphere;

pub(super) fn refit(bvh: &mut Bvh, spheres: &[Sphere], origins: &Aabb) {
    assert_eq!(
        spheres.len(),
        bvh.order.len(),
        "a refit keeps the tree's spheres: it needs as many as the tree holds"
    );
    // The padded boxes first, in scene order: leaves gather spheres in random order, and a
    // gather that only loads a box keeps many cache misses in flight where one that also
    // computes the padding (f64, a square root) stalls on each (about 4x slower for 10^6
    // spheres here).
    let boxes: Vec<Aabb> = padded_boxes(spheres, None, origins);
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
        refit_interior(bvh, i);
    }
}

/// Node `i`'s box as the union of its children's, if it is an interior node.
fn refit_interior(bvh: &mut Bvh, i: usize) {
    let node = bvh.nodes[i];
    if !node.is_leaf() {
        let first = node.first as usize;
        let bounds = bvh.nodes[first]
            .bounds()
            .union(bvh.nodes[first + 1].bounds());
        bvh.nodes[i].set_bounds(bounds);
    }
}

/// Where each sphere lies in a tree: its leaf and every node above it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Placement {
    /// The parent of each node (the root's is itself).
    parents: Vec<u32>,
    /// The leaf of each sphere, by sphere index.
    leaves: Vec<u32>,
}

impl Placement {
    /// Where each sphere of `bvh` lies.
    pub fn of(bvh: &Bvh) -> Placement {
        let mut parents = vec![0; bvh.nodes.len()];
        let mut leaves = vec![0; bvh.order.len()];
        for (i, node) in bvh.nodes.iter().enumerate() {
            if node.is_leaf() {
                for &sphere in &bvh.order[node.spheres()] {
                    leaves[sphere as usize] = i as u32;
                }
            } else {
                let first = node.first as usize;
                parents[first] = i as u32;
                parents[first + 1] = i as u32;
            }
        }
        Placement { parents, leaves }
    }

    /// The leaf holding sphere `sphere`.
    pub fn leaf(&self, sphere: u32) -> u32 {
        self.leaves[sphere as usize]
    }

    /// The parent of node `node` (the root is its own).
    pub fn parent(&self, node: u32) -> u32 {
        self.parents[node as usize]
    }
}

pub(super) fn refit_spheres(
    bvh: &mut Bvh,
    placement: &Placement,
    spheres: &[Sphere],
    moved: &[u32],
    origins: &Aabb,
) {
    let mut stale: Vec<u32> = moved
        .iter()
        .map(|&sphere| placement.leaves[sphere as usize])
        .collect();
    stale.sort_unstable();
    stale.dedup();
    for &leaf in &stale {
        let leaf = &mut bvh.nodes[leaf as usize];
        let bounds = bvh.order[leaf.spheres()]
            .iter()
            .map(|&i| {
                let sphere = &spheres[i as usize];
                sphere_bounds(sphere, origin_reach(origins, sphere.center))
            })
            .fold(Aabb::EMPTY, Aabb::union);
        leaf.set_bounds(bounds);
    }
    // Every ancestor of a stale leaf, deepest first: a parent's index is below its children's,
    // so a max-heap of indices gives each node after all of its stale children.
    let mut ancestors: std::collections::BinaryHeap<u32> = stale
        .iter()
        .filter(|&&leaf| leaf != 0)
        .map(|&leaf| placement.parents[leaf as usize])
        .collect();
    let mut last = None;
    while let Some(node) = ancestors.pop() {
        if last == Some(node) {
            continue;
        }
        last = Some(node);
        refit_interior(bvh, node as usize);
        if node != 0 {
            ancestors.push(placement.parents[node as usize]);
        }
    }
}

/// Nodes summed at a time by [`sah_cost`].
const COST_CHUNK: usize = 1 << 16;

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
    // In parallel over fixed chunks, whose sums are added in order: the same value on any
    // number of threads (at 10^7 spheres the tree's 3.5 million nodes took 0.02 s on one).
    let chunk_sums: Vec<f64> = bvh
        .nodes
        .par_chunks(COST_CHUNK)
        .map(|nodes| {
            nodes
                .iter()
                .map(|node| f64::from(node.bounds().surface_area()) * node_cost(node.count))
                .sum()
        })
        .collect();
    let weighted: f64 = chunk_sums.iter().sum();
    (weighted / root_area) as f32
}
