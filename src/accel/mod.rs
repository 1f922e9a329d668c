//! The acceleration structure both backends share: a bounding volume hierarchy over the spheres.
//! It knows boxes and sphere indices, never shading.

use glam::Vec3;

use crate::scene::Sphere;

/// One node of the binary tree: 32 bytes, two per cache line.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct Node {
    pub min: Vec3,
    /// Interior (`count == 0`): the index of the first child; the second is `first + 1`.
    /// Leaf: the index into [`Bvh::order`] of its first sphere.
    pub first: u32,
    pub max: Vec3,
    /// Spheres in the leaf; 0 for an interior node.
    pub count: u32,
}

/// A tree over a scene's spheres.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// `nodes[0]` is the root; children come after their parent. Empty without spheres.
    pub nodes: Vec<Node>,
    /// Sphere indices in leaf order: leaf `n` holds `order[n.first .. n.first + n.count]`.
    pub order: Vec<u32>,
}

impl Bvh {
    /// The tree of the linear loop: one root leaf with every sphere in scene order.
    pub fn linear(spheres: &[Sphere]) -> Bvh {
        let count = u32::try_from(spheres.len()).expect("sphere count fits in u32");
        let nodes = if spheres.is_empty() {
            Vec::new()
        } else {
            vec![Node {
                min: Vec3::splat(f32::NEG_INFINITY),
                first: 0,
                max: Vec3::splat(f32::INFINITY),
                count,
            }]
        };
        Bvh {
            nodes,
            order: (0..count).collect(),
        }
    }
}

/// The deepest a tree may be (the root at depth 0): traversal stacks hold this many nodes.
pub const MAX_DEPTH: usize = 64;

/// How a tree is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuildOptions {
    pub max_leaf: u32,
    pub bins: u32,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            max_leaf: 4,
            bins: 16,
        }
    }
}

impl Bvh {
    /// TEMPORARY until the builder lands.
    pub fn build(spheres: &[Sphere], _camera: Vec3, _options: &BuildOptions) -> Bvh {
        Bvh::linear(spheres)
    }

    /// Bytes of nodes and order.
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.order.len() * 4
    }
}
