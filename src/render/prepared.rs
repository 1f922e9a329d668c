//! What a batch keeps of a scene from frame to frame, so that a frame costs its tracing.
//!
//! A [`Prepared`] holds one animation's current frame: its plain [`Scene`], the tree over its
//! spheres and their packet layout. [`Prepared::update`] moves it to another frame doing only
//! what that frame changes:
//!
//! * spheres that no frame changes are the animation's own, read where they are (a copy of 10^7
//!   spheres took 0.2 s and 400 MB of fresh memory); only keyframes and per-frame sphere files
//!   give a batch a copy of its own;
//! * a camera that moves rewrites the primary rays' per-sphere offsets, nothing else: the tree
//!   is padded for rays from anywhere in the box of every camera position and sphere of the
//!   animation (see `accel`), so it serves every frame without a rebuild;
//! * keyframed spheres are rewritten in place, with their leaves' boxes and those above them;
//! * spheres from per-frame sphere files are read into the memory the last frame's used. The
//!   tree is refitted when their number is the same as the last frame's, rebuilt when it is not,
//!   or when refits have let its SAH cost grow past [`REFIT_COST_GROWTH`] times that of a build.
//!
//! Nothing is validated per frame: the loader has checked every keyframe, interpolation stays
//! between valid keys, and the PLY reader checks what it reads. The image never depends on the
//! tree (see `accel`), so a frame renders the same bytes however it was reached.

use std::time::{Duration, Instant};

use glam::Vec3;
use rayon::prelude::*;

use super::{trace_frame, Accel, AccelStats, Backend, Progress, RenderOptions, Rendered};
use crate::accel::{ray_origin_bounds, Aabb, Bvh, Placement};
use crate::error::SceneError;
use crate::packet::SpheresN;
use crate::scene::{Animation, RenderOverrides, RenderSettings, Scene, Sphere};

/// How far refits may let a tree's SAH cost grow, relative to its cost when built, before the
/// next frame rebuilds it instead (measured on per-frame sphere files of drifting spheres: see
/// docs/performance.md, "Frames at scale").
pub const REFIT_COST_GROWTH: f32 = 1.3;

/// One animation as a batch renders it, frame after frame.
pub struct Prepared<'a> {
    animation: &'a Animation,
    accel: Accel,
    backend: Backend,
    /// The frame the scene and spheres are at; `None` before the first, or after a frame that
    /// could not be read.
    frame: Option<u32>,
    /// The current frame's scene but for its spheres, which are `spheres` (its own are empty).
    scene: Scene,
    spheres: Spheres<'a>,
    /// How many of the scene's spheres are the same on every frame but for keyframes: those
    /// of the scene file and its static sphere files. Per-frame files' spheres follow them.
    fixed_spheres: usize,
    /// The box of every ray origin on every frame, but for per-frame files' spheres.
    keyed_origins: Aabb,
    tree: Option<Tree>,
    /// The spheres of the current frame that keyframes changed (scratch).
    moved: Vec<u32>,
    /// Memory for reading per-frame sphere files.
    spare: Vec<Sphere>,
}

/// The spheres of the current frame.
enum Spheres<'a> {
    /// The animation's own, which no frame changes.
    Shared(&'a [Sphere]),
    /// A copy that frames change: by keyframes, or read from per-frame sphere files.
    Own(Vec<Sphere>),
}

impl Spheres<'_> {
    fn get(&self) -> &[Sphere] {
        match self {
            Spheres::Shared(spheres) => spheres,
            Spheres::Own(spheres) => spheres,
        }
    }

    /// The copy frames change; only an animation whose frames change spheres has one.
    fn own(&mut self) -> &mut Vec<Sphere> {
        match self {
            Spheres::Own(spheres) => spheres,
            Spheres::Shared(_) => unreachable!("spheres no frame changes are never written"),
        }
    }
}

/// The tree over a frame's spheres, and what keeps it up to date.
struct Tree {
    bvh: Bvh,
    /// [`Accel::Bvh`] or [`Accel::None`].
    accel: Accel,
    /// The box of ray origins the boxes are padded for.
    origins: Aabb,
    /// The SAH cost as built.
    built_cost: f32,
    /// The SAH cost now.
    cost: f32,
    /// Where the keyframed spheres lie, for refits of their leaves.
    placement: Option<Placement>,
    /// The packet layout, when the packet backend traces.
    packet: Option<SpheresN>,
    /// Each keyframed sphere and its position in [`Bvh::order`], by ascending sphere.
    slots: Vec<(u32, u32)>,
}

/// The spheres of one frame's per-frame sphere files, read (empty for an animation without).
pub struct FrameSpheres {
    frame: u32,
    spheres: Result<Vec<Sphere>, SceneError>,
    /// How long reading them took (or, read ahead, how long the frame waited for them).
    pub load: Duration,
}

impl FrameSpheres {
    /// Reads `frame`'s per-frame sphere files of `animation` into `memory` (cleared first).
    pub fn read(animation: &Animation, frame: u32, mut memory: Vec<Sphere>) -> FrameSpheres {
        let start = Instant::now();
        memory.clear();
        let spheres = animation.frame_spheres(frame, &mut memory).map(|()| memory);
        FrameSpheres {
            frame,
            spheres,
            load: start.elapsed(),
        }
    }
}

/// What a frame's update cost, by stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateTimes {
    /// Reading the frame's sphere files.
    pub load: Duration,
    /// Bringing the tree and the packet layout to the frame: building, refitting, rewriting.
    pub build: Duration,
}

impl<'a> Prepared<'a> {
    /// `animation` with the command line's `overrides`, to be traced through `accel` by
    /// `backend`. Nothing is read or built before [`Prepared::update`].
    pub fn new(
        animation: &'a Animation,
        overrides: RenderOverrides,
        accel: Accel,
        backend: Backend,
    ) -> Prepared<'a> {
        let source = animation.scene();
        let spheres = if animation.changes_spheres() {
            // Copied in parallel: copying 10^7 spheres (400 MB, every page faulted in) on one
            // thread took 0.35 s, on two 0.21 s.
            Spheres::Own(source.spheres.par_iter().copied().collect())
        } else {
            Spheres::Shared(&source.spheres)
        };
        let scene = Scene {
            render: source.render.clone(),
            camera: source.camera,
            spheres: Vec::new(),
            lights: source.lights.clone(),
        }
        .with_overrides(&overrides);
        let (low, high) = animation.keyed_bounds();
        let keyed_origins = ray_origin_bounds(spheres.get(), scene.camera.position).union(Aabb {
            min: low,
            max: high,
        });
        Prepared {
            animation,
            accel,
            backend,
            frame: None,
            fixed_spheres: spheres.get().len(),
            scene,
            spheres,
            keyed_origins,
            tree: None,
            moved: Vec::new(),
            spare: Vec::new(),
        }
    }

    /// The render settings of the animation, as the command line overrides them.
    pub fn render_settings(&self) -> &RenderSettings {
        &self.scene.render
    }

    /// Brings the scene, the tree and the layout to `frame`. On an error (a per-frame sphere
    /// file missing or bad) nothing of the frame can be traced; the next update starts afresh.
    pub fn update(&mut self, frame: u32) -> Result<UpdateTimes, SceneError> {
        let memory = std::mem::take(&mut self.spare);
        let (updated, memory) = self.update_from(FrameSpheres::read(self.animation, frame, memory));
        self.spare = memory;
        updated
    }

    /// [`Prepared::update`] to the frame whose sphere files `read` holds, read ahead (on
    /// another thread while the last frame traced). Gives back `read`'s memory for the next.
    pub fn update_from(
        &mut self,
        read: FrameSpheres,
    ) -> (Result<UpdateTimes, SceneError>, Vec<Sphere>) {
        let FrameSpheres {
            frame,
            spheres,
            load,
        } = read;
        match spheres {
            Ok(spheres) => {
                let updated = self.update_to(frame, &spheres, load);
                (Ok(updated), spheres)
            }
            Err(error) => {
                self.frame = None;
                (Err(error), Vec::new())
            }
        }
    }

    /// Brings everything to `frame`, whose per-frame files held `frame_spheres` (read in
    /// `load`).
    fn update_to(&mut self, frame: u32, frame_spheres: &[Sphere], load: Duration) -> UpdateTimes {
        let start = Instant::now();
        let first = self.frame.is_none();
        self.frame = None;
        let animation = self.animation;
        self.moved.clear();
        for index in animation.moving_spheres() {
            let sphere = animation.sphere_at(index, frame);
            let spheres = self.spheres.own();
            if first || sphere != spheres[index] {
                spheres[index] = sphere;
                self.moved.push(index as u32);
            }
        }
        let per_frame = !animation.frame_files().is_empty();
        if per_frame {
            let spheres = self.spheres.own();
            spheres.truncate(self.fixed_spheres);
            spheres.extend_from_slice(frame_spheres);
        }

        // Checked for every frame by the loader; a hand-built degenerate aim keeps the scene's.
        let camera = animation
            .camera_at(frame)
            .unwrap_or(animation.scene().camera);
        let camera_moved = camera.position != self.scene.camera.position;
        self.scene.camera = camera;
        let spheres = self.spheres.get();
        let origins = if per_frame {
            let frame_spheres = &spheres[self.fixed_spheres..];
            self.keyed_origins
                .union(ray_origin_bounds(frame_spheres, camera.position))
        } else {
            self.keyed_origins.union(Aabb::point(camera.position))
        };
        let accel = self.accel.resolve(spheres.len());
        let rebuild = match &self.tree {
            None => true,
            Some(tree) => tree.accel != accel || tree.bvh.order.len() != spheres.len(),
        };
        if rebuild {
            self.rebuild(accel, origins);
        } else if let Some(tree) = &mut self.tree {
            let refitted = tree.update(
                spheres,
                camera.position,
                &self.moved,
                per_frame,
                camera_moved,
                origins,
            );
            if refitted {
                tree.cost = tree.bvh.sah_cost();
            }
            if tree.cost > REFIT_COST_GROWTH * tree.built_cost {
                let origins = tree.origins;
                self.rebuild(accel, origins);
            }
        }
        self.frame = Some(frame);
        UpdateTimes {
            load,
            build: start.elapsed(),
        }
    }

    /// Replaces the tree with a new one (see [`Prepared::build`]). The old one goes first: the
    /// new one needs nothing of it, and both at once would double a big scene's peak memory
    /// (some 0.9 GB more at 10^7 spheres).
    fn rebuild(&mut self, accel: Accel, origins: Aabb) {
        self.tree = None;
        self.tree = Some(self.build(accel, origins));
    }

    /// A new tree over the current spheres, for rays from `origins`, with its layout.
    fn build(&self, accel: Accel, origins: Aabb) -> Tree {
        let spheres = self.spheres.get();
        let camera = self.scene.camera.position;
        let (bvh, packet) = super::build_tree(spheres, &origins, camera, accel, self.backend);
        let moving = self.animation.moving_spheres();
        let (placement, slots) = if accel == Accel::Bvh && moving.len() > 0 {
            let mut slot_of = vec![0u32; bvh.order.len()];
            for (slot, &id) in bvh.order.iter().enumerate() {
                slot_of[id as usize] = slot as u32;
            }
            let slots = moving.map(|index| (index as u32, slot_of[index])).collect();
            (Some(Placement::of(&bvh)), slots)
        } else {
            // The plain loop's order is the scene's.
            let slots = moving.map(|index| (index as u32, index as u32)).collect();
            (None, slots)
        };
        let cost = bvh.sah_cost();
        Tree {
            built_cost: cost,
            cost,
            packet,
            bvh,
            accel,
            origins,
            placement,
            slots,
        }
    }

    /// Traces the current frame (see [`Prepared::update`]) as `options` say (their backend and
    /// tree are this preparation's), counting into `progress`. `times` are the update's,
    /// reported as the tree's build.
    ///
    /// # Errors
    /// [`Error::Cancelled`](crate::Error::Cancelled) if `progress` was cancelled before the
    /// frame was traced whole.
    ///
    /// # Panics
    /// Before the first successful update.
    pub fn render(
        &self,
        times: &UpdateTimes,
        options: &RenderOptions,
        progress: &Progress,
    ) -> crate::Result<Rendered> {
        let tree = self
            .tree
            .as_ref()
            .filter(|_| self.frame.is_some())
            .expect("a frame was prepared");
        let accel = AccelStats {
            accel: tree.accel,
            build: times.build,
            nodes: tree.bvh.nodes.len(),
            bytes: tree.bvh.bytes(),
            sah_cost: tree.cost,
        };
        trace_frame(
            &self.scene,
            self.spheres.get(),
            &tree.bvh,
            tree.packet.as_ref(),
            accel,
            options,
            progress,
        )
    }
}

impl Tree {
    /// Brings the tree and the layout to `spheres`, as many as the tree's, seen from a camera
    /// at `camera`: `moved` changed by keyframes, every one past the fixed ones if `per_frame`,
    /// and rays start anywhere in `origins`. Whether the tree was refitted.
    fn update(
        &mut self,
        spheres: &[Sphere],
        camera: Vec3,
        moved: &[u32],
        per_frame: bool,
        camera_moved: bool,
        origins: Aabb,
    ) -> bool {
        let grown = !self.origins.contains(&origins);
        if grown {
            self.origins = self.origins.union(origins);
        }
        let refit = self.accel == Accel::Bvh && (per_frame || grown || !moved.is_empty());
        if refit {
            match &self.placement {
                Some(placement) if !per_frame && !grown => {
                    self.bvh
                        .refit_spheres(placement, spheres, moved, &self.origins);
                }
                _ => self.bvh.refit_for(spheres, &self.origins),
            }
        }
        if let Some(packet) = &mut self.packet {
            if per_frame {
                packet.lay_out(spheres, camera, &self.bvh.order);
            } else {
                if camera_moved {
                    packet.move_camera(camera);
                }
                for &id in moved {
                    let at = self.slots.partition_point(|&(keyed, _)| keyed < id);
                    let slot = self.slots[at].1 as usize;
                    packet.set_sphere(slot, id, &spheres[id as usize], camera);
                }
            }
        }
        refit
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::accel::{origin_reach, sphere_bounds};
    use crate::scene::animation::{Aim, SphereTracks, Track};
    use crate::scene::random::field_scene;

    /// The whole scene `prepared` holds for its current frame.
    fn frame_scene(prepared: &Prepared) -> Scene {
        Scene {
            spheres: prepared.spheres.get().to_vec(),
            ..prepared.scene.clone()
        }
    }

    /// Every sphere's padded box, for the frame's true ray origins, lies in its leaf's box and
    /// so in every box above it, and the packet layout is the one a fresh layout of the tree's
    /// order gives: what the traversals rely on.
    #[track_caller]
    fn assert_consistent(prepared: &Prepared, frame: u32) {
        let scene = &frame_scene(prepared);
        let tree = prepared.tree.as_ref().unwrap();
        let origins = ray_origin_bounds(&scene.spheres, scene.camera.position);
        assert!(tree.origins.contains(&origins), "frame {frame}");
        let placement = Placement::of(&tree.bvh);
        if tree.accel == Accel::Bvh {
            for (id, sphere) in scene.spheres.iter().enumerate() {
                let padded = sphere_bounds(sphere, origin_reach(&origins, sphere.center));
                let mut node = placement.leaf(id as u32);
                loop {
                    let bounds = tree.bvh.nodes[node as usize].bounds();
                    assert!(bounds.contains(&padded), "frame {frame}, sphere {id}");
                    if node == 0 {
                        break;
                    }
                    node = placement.parent(node);
                }
            }
        }
        let fresh = SpheresN::new(&scene.spheres, scene.camera.position, &tree.bvh.order);
        let packet = tree.packet.as_ref().unwrap();
        let bits = |spheres: &SpheresN| -> Vec<[u32; 8]> {
            let constants = spheres.constants.iter().map(|c| {
                let [x, y, z] = c.center.to_array().map(f32::to_bits);
                let [r, r2, o] = [c.radius, c.radius_squared, c.camera_offset].map(f32::to_bits);
                [x, y, z, c.id, r, r2, o, 0]
            });
            let materials = spheres.materials.iter().map(|m| m.map(f32::to_bits));
            constants.chain(materials).collect()
        };
        assert!(
            bits(packet) == bits(&fresh),
            "frame {frame}: the layout went stale"
        );
    }

    /// Brings `prepared` to `frame` and checks it against `animation`'s plain scene of it.
    #[track_caller]
    fn update_and_check(prepared: &mut Prepared, animation: &Animation, frame: u32) {
        prepared.update(frame).unwrap();
        assert_eq!(
            frame_scene(prepared),
            animation.scene_at(frame),
            "frame {frame}"
        );
        assert_consistent(prepared, frame);
    }

    fn track<T: crate::scene::animation::Interpolate>(keys: &[(u32, T)]) -> Track<T> {
        Track::new(keys.to_vec())
    }

    /// Built directly and, from `BuildOptions::default().clusters_from` spheres up, over
    /// clusters, whose build makes the packet layout's constants.
    #[test]
    fn a_moving_camera_and_keyframed_spheres_keep_the_tree_and_refit_their_leaves() {
        let clustered = crate::accel::BuildOptions::default().clusters_from;
        for count in [2000, clustered + 7000] {
            keyframes_keep_the_tree(count);
        }
    }

    fn keyframes_keep_the_tree(count: usize) {
        let scene = field_scene(3, count, 32, 24, 2);
        let far = Vec3::new(500.0, 20.0, -300.0);
        let tracks = |to: Vec3| SphereTracks {
            center: track(&[(0, scene.spheres[1].center), (4, to)]),
            radius: track(&[(2, 3.0)]),
            ..SphereTracks::default()
        };
        let camera = track(&[
            (0, scene.camera.position),
            (4, Vec3::new(30.0, 60.0, -40.0)),
        ]);
        let animation = Animation::new(
            scene.clone(),
            5,
            camera,
            Aim::Fixed,
            vec![(1, tracks(far)), (700, tracks(Vec3::ZERO))],
        );
        let mut prepared = Prepared::new(
            &animation,
            RenderOverrides::default(),
            Accel::Bvh,
            Backend::Packet,
        );
        prepared.update(0).unwrap();
        let order = prepared.tree.as_ref().unwrap().bvh.order.clone();
        for frame in [1, 4, 2, 3, 0] {
            update_and_check(&mut prepared, &animation, frame);
            // One tree for every frame: refitted, never rebuilt (its order would change).
            assert!(
                prepared.tree.as_ref().unwrap().bvh.order == order,
                "frame {frame}"
            );
        }
    }

    #[test]
    fn spheres_no_frame_changes_are_the_animations_own_not_a_copy() {
        let scene = field_scene(4, 500, 32, 24, 2);
        let camera = track(&[
            (0, scene.camera.position),
            (3, Vec3::new(10.0, 40.0, -30.0)),
        ]);
        let animation = Animation::new(scene, 4, camera, Aim::Fixed, Vec::new());
        let mut prepared = Prepared::new(
            &animation,
            RenderOverrides::default(),
            Accel::Bvh,
            Backend::Packet,
        );
        for frame in [0, 3, 1] {
            update_and_check(&mut prepared, &animation, frame);
            assert!(
                std::ptr::eq(prepared.spheres.get(), animation.scene().spheres.as_slice()),
                "frame {frame}: the spheres were copied"
            );
        }
    }

    /// An animation of `frames` frames whose spheres come from per-frame files of
    /// `spheres(frame)`, written in `dir`.
    fn per_frame(dir: &std::path::Path, spheres: impl Fn(u32) -> Vec<Sphere>) -> Animation {
        let frames = 4;
        for frame in 0..frames {
            let scene = Scene {
                spheres: spheres(frame),
                ..crate::scene::book::reflections()
            };
            let mut file = std::fs::File::create(dir.join(format!("f{frame}.ply"))).unwrap();
            crate::scene::ply::write_spheres(&scene.spheres, &mut file).unwrap();
        }
        let pattern = format!("{}/f{{frame}}.ply", dir.display());
        let files = vec![
            crate::scene::FramePath::parse(std::path::Path::new(""), &pattern)
                .unwrap()
                .unwrap(),
        ];
        let mut scene = crate::scene::book::reflections();
        scene.spheres.truncate(1);
        let still = Animation::new(scene, frames, Track::default(), Aim::Fixed, Vec::new());
        still.with_frame_files(files)
    }

    #[test]
    fn per_frame_files_refit_while_the_count_and_the_cost_hold_and_rebuild_otherwise() {
        let dir = tempfile::tempdir().unwrap();
        let field = field_scene(5, 3000, 32, 24, 2).spheres;
        let animation = per_frame(dir.path(), |frame| {
            let mut spheres = field.clone();
            match frame {
                // Drifted a little: a refit holds.
                1 => spheres.iter_mut().for_each(|s| s.center.x += 0.05),
                // Shuffled across the field: a refit this poor is rebuilt.
                2 => spheres.reverse(),
                // Fewer: rebuilt.
                3 => spheres.truncate(2000),
                _ => {}
            }
            spheres
        });
        let mut prepared = Prepared::new(
            &animation,
            RenderOverrides::default(),
            Accel::Bvh,
            Backend::Packet,
        );
        let mut orders = Vec::new();
        for frame in 0..4 {
            prepared.update(frame).unwrap();
            assert_eq!(
                frame_scene(&prepared),
                animation.load_frame(frame).unwrap(),
                "frame {frame}"
            );
            assert_consistent(&prepared, frame);
            orders.push(prepared.tree.as_ref().unwrap().bvh.order.clone());
        }
        assert!(orders[1] == orders[0], "frame 1 refits");
        assert!(orders[2] != orders[1], "frame 2 rebuilds");
        assert_eq!(orders[3].len(), 2001, "frame 3 rebuilds for its count");
    }
}
