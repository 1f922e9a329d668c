//! Animated scenes: keyframe tracks over a plain [`Scene`].
//!
//! An [`Animation`] is a scene, a frame count, and tracks that replace some of its values per
//! frame. Each animated property (the camera's position, a sphere's radius, ...) is its own
//! track, made of the keyframes that set it: linear between two keyframes, held before the first
//! and after the last, and exactly the keyframe's value on its frame. [`Animation::scene_at`]
//! yields a plain `Scene`, so the backends never know about animation, and a frame depends only
//! on its global index: any subset of frames renders exactly what a full run renders.
//!
//! Sphere files whose path holds `{frame}` ([`FramePath`]) give each frame spheres of its own;
//! [`Animation::frame_spheres`] reads them, so only that step of a frame does I/O.

use std::path::{Path, PathBuf};

use glam::{Mat3, Quat, Vec3};

use super::columns::SphereColumns;
use super::{ply, Camera, Scene, Sphere};
use crate::error::SceneError;

/// The most frames an animation may have. It bounds what a scene file can make the renderer
/// plan and check (every frame's camera is validated when the file is loaded).
pub const MAX_FRAMES: u32 = 1_000_000;

/// One animated property: `(frame, value)` keys in ascending frame order, frames distinct.
#[derive(Debug, Clone, PartialEq)]
pub struct Track<T> {
    keys: Vec<(u32, T)>,
}

/// How a value is blended between two keyframes.
pub trait Interpolate: Copy {
    /// The value a fraction `t` (strictly between 0 and 1) of the way from `self` to `to`.
    fn interpolate(self, to: Self, t: f32) -> Self;
}

impl Interpolate for f32 {
    fn interpolate(self, to: f32, t: f32) -> f32 {
        self + (to - self) * t
    }
}

impl Interpolate for Vec3 {
    fn interpolate(self, to: Vec3, t: f32) -> Vec3 {
        self.lerp(to, t)
    }
}

/// Rotations turn at a constant rate (spherical interpolation): blending the matrices entry by
/// entry would shrink and shear the view half way through a turn.
impl Interpolate for Quat {
    fn interpolate(self, to: Quat, t: f32) -> Quat {
        self.slerp(to, t)
    }
}

impl<T: Interpolate> Track<T> {
    /// A track from keys in any order, at distinct frames (the loader refuses a frame keyed
    /// twice; were it not, the later key in frame order would win).
    pub fn new(mut keys: Vec<(u32, T)>) -> Track<T> {
        keys.sort_by_key(|&(frame, _)| frame);
        Track { keys }
    }

    /// The value at `frame`, or `None` for a track without keys.
    pub fn at(&self, frame: u32) -> Option<T> {
        let after = self.keys.partition_point(|&(key, _)| key <= frame);
        match (
            after.checked_sub(1).map(|i| self.keys[i]),
            self.keys.get(after),
        ) {
            (Some((key, value)), _) if key == frame => Some(value),
            (Some((from_frame, from)), Some(&(to_frame, to))) => {
                let t = (frame - from_frame) as f32 / (to_frame - from_frame) as f32;
                Some(from.interpolate(to, t))
            }
            (Some((_, held)), None) | (None, Some(&(_, held))) => Some(held),
            (None, None) => None,
        }
    }
}

impl<T> Default for Track<T> {
    fn default() -> Self {
        Track { keys: Vec::new() }
    }
}

/// Where the camera looks, when it is animated.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Aim {
    /// The scene's `rotation`, unchanged.
    #[default]
    Fixed,
    /// Keyframed rotations, interpolated at a constant angular rate.
    Rotation(Track<Quat>),
    /// Towards a target point, with an up direction, each a track of at least one key.
    LookAt {
        target: Track<Vec3>,
        up: Track<Vec3>,
    },
}

/// The keyframed values of one sphere; an empty track keeps the scene's value.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SphereTracks {
    pub center: Track<Vec3>,
    pub radius: Track<f32>,
    pub color: Track<Vec3>,
    pub reflective: Track<f32>,
}

impl SphereTracks {
    /// Sets what these tracks key of `sphere` to its value at `frame`.
    fn apply(&self, sphere: &mut Sphere, frame: u32) {
        sphere.center = self.center.at(frame).unwrap_or(sphere.center);
        sphere.radius = self.radius.at(frame).unwrap_or(sphere.radius);
        sphere.color = self.color.at(frame).unwrap_or(sphere.color);
        sphere.reflective = self.reflective.at(frame).unwrap_or(sphere.reflective);
    }
}

/// A scene and how it changes from frame to frame. A still scene is an animation of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Animation {
    scene: Scene,
    frames: u32,
    camera_position: Track<Vec3>,
    aim: Aim,
    /// The tracks of the spheres that move, with their indices in `scene`, ascending. The
    /// others (most of a big scene, every sphere from a sphere file) cost nothing here.
    spheres: Vec<(usize, SphereTracks)>,
    /// The sphere files named per frame, in the order listed: frame `k`'s spheres follow the
    /// scene's own, file by file.
    frame_files: Vec<FramePath>,
}

/// The path of a sphere file that changes from frame to frame: `sim/step_{frame:04}.ply`.
///
/// `{frame}` is the frame number, `{frame:0N}` the same zero-padded to N digits (1 to 9), as in
/// output patterns; the rest of the path is literal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FramePath {
    /// The path as written, joined to the scene file's folder: how messages name the files.
    text: String,
    parts: Vec<FramePart>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum FramePart {
    Text(String),
    /// The frame number, zero-padded to this many digits (0 = no padding).
    Frame(usize),
}

impl FramePath {
    /// The per-frame path `path` in `folder` (which is taken as written), or `None` when `path`
    /// names no frame (one file for every frame). Refuses a `{frame...}` placeholder other than
    /// `{frame}` and `{frame:01}` to `{frame:09}`.
    pub fn parse(folder: &Path, path: &str) -> Result<Option<FramePath>, String> {
        let prefix = folder.join("").display().to_string();
        let mut parts = vec![FramePart::Text(prefix.clone())];
        let mut rest = path;
        while let Some(start) = rest.find("{frame") {
            let (text, tail) = rest.split_at(start);
            let end = tail.find('}').map_or(tail.len(), |end| end + 1);
            let placeholder = &tail[..end];
            let width = match placeholder
                .strip_prefix("{frame")
                .and_then(|p| p.strip_suffix('}'))
            {
                Some("") => 0,
                Some(spec) => match spec.as_bytes() {
                    [b':', b'0', digit @ b'1'..=b'9'] => usize::from(digit - b'0'),
                    _ => return Err(bad_placeholder(placeholder)),
                },
                None => return Err(bad_placeholder(placeholder)),
            };
            if !text.is_empty() {
                parts.push(FramePart::Text(text.to_owned()));
            }
            parts.push(FramePart::Frame(width));
            rest = &tail[end..];
        }
        if parts.len() == 1 {
            return Ok(None);
        }
        parts.push(FramePart::Text(rest.to_owned()));
        parts.retain(|part| *part != FramePart::Text(String::new()));
        Ok(Some(FramePath {
            text: prefix + path,
            parts,
        }))
    }

    /// The path as written, with its placeholder.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The file of `frame`.
    pub fn path(&self, frame: u32) -> PathBuf {
        let mut path = String::with_capacity(self.text.len() + 8);
        for part in &self.parts {
            match part {
                FramePart::Text(text) => path.push_str(text),
                FramePart::Frame(width) => path.push_str(&format!("{frame:0width$}")),
            }
        }
        PathBuf::from(path)
    }
}

fn bad_placeholder(placeholder: &str) -> String {
    format!(
        "{placeholder} is not a frame placeholder; use {{frame}} or {{frame:04}} (1 to 9 digits)"
    )
}

impl Animation {
    /// A scene that does not move: one frame.
    pub fn still(scene: Scene) -> Animation {
        Animation {
            scene,
            frames: 1,
            camera_position: Track::default(),
            aim: Aim::Fixed,
            spheres: Vec::new(),
            frame_files: Vec::new(),
        }
    }

    /// `scene` over `frames` frames. `spheres` holds the tracks of the spheres that move, each
    /// with its index in the scene (the rest stay still; indices past the scene's spheres are
    /// dropped). The loader has checked that the camera is well defined on every frame (see
    /// [`look_at`]).
    pub fn new(
        scene: Scene,
        frames: u32,
        camera_position: Track<Vec3>,
        aim: Aim,
        mut spheres: Vec<(usize, SphereTracks)>,
    ) -> Animation {
        spheres.retain(|&(index, _)| index < scene.spheres.len());
        spheres.sort_by_key(|&(index, _)| index);
        Animation {
            scene,
            frames,
            camera_position,
            aim,
            spheres,
            frame_files: Vec::new(),
        }
    }

    /// The animation with spheres read for each frame from `files` (see [`FramePath`]).
    pub fn with_frame_files(self, frame_files: Vec<FramePath>) -> Animation {
        Animation {
            frame_files,
            ..self
        }
    }

    /// Adds the spheres of `columns` after the scene's own (see
    /// [`SphereColumns::append_to`]): they stay still on every frame, and come before the
    /// spheres of per-frame files.
    pub fn add_spheres(&mut self, columns: &SphereColumns) -> Result<(), SceneError> {
        columns.append_to(&mut self.scene.spheres)
    }

    /// The sphere files named per frame.
    pub fn frame_files(&self) -> &[FramePath] {
        &self.frame_files
    }

    /// Whether some frame's spheres differ from the scene's: keyframes move or recolour some,
    /// or per-frame sphere files give them.
    pub fn changes_spheres(&self) -> bool {
        !self.spheres.is_empty() || !self.frame_files.is_empty()
    }

    /// The indices of the spheres that keyframes move (or recolour), ascending.
    pub fn moving_spheres(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.spheres.iter().map(|&(index, _)| index)
    }

    /// The corners of a box that holds the camera position and every keyframed sphere at every
    /// frame, up to the rounding of interpolation: linear tracks stay inside the hull of their
    /// keys (and the scene's values, which they hold before their first key).
    pub fn keyed_bounds(&self) -> (Vec3, Vec3) {
        let mut low = self.scene.camera.position;
        let mut high = low;
        let mut grow = |point: Vec3, reach: f32| {
            low = low.min(point - reach);
            high = high.max(point + reach);
        };
        for (_, position) in &self.camera_position.keys {
            grow(*position, 0.0);
        }
        for (index, tracks) in &self.spheres {
            let sphere = &self.scene.spheres[*index];
            let radius = tracks
                .radius
                .keys
                .iter()
                .fold(sphere.radius, |most, &(_, radius)| most.max(radius));
            grow(sphere.center, radius);
            for (_, center) in &tracks.center.keys {
                grow(*center, radius);
            }
        }
        (low, high)
    }

    /// Sphere `index` of the scene as it stands at `frame`.
    pub fn sphere_at(&self, index: usize, frame: u32) -> Sphere {
        let mut sphere = self.scene.spheres[index];
        if let Ok(at) = self.spheres.binary_search_by_key(&index, |&(i, _)| i) {
            self.spheres[at].1.apply(&mut sphere, frame);
        }
        sphere
    }

    /// Appends frame `frame`'s spheres from its sphere files to `spheres`, file by file. A file
    /// that is missing, not PLY, truncated or holds a bad value is refused, named.
    pub fn frame_spheres(&self, frame: u32, spheres: &mut Vec<Sphere>) -> Result<(), SceneError> {
        for file in &self.frame_files {
            let path = file.path(frame);
            ply::read_spheres(&path, &path.display().to_string(), spheres)?;
        }
        Ok(())
    }

    /// The whole scene of `frame`: [`Animation::scene_at`] with the frame's sphere files read.
    pub fn load_frame(&self, frame: u32) -> Result<Scene, SceneError> {
        let mut scene = self.scene_at(frame);
        self.frame_spheres(frame, &mut scene.spheres)?;
        Ok(scene)
    }

    /// The scene as the file states it, before any keyframe applies (image size, lights, ...).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The number of frames, at least 1; frames are numbered from 0.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// The camera of `frame`, or why it is undefined there (a target on the camera, an up
    /// direction along the view).
    pub fn camera_at(&self, frame: u32) -> Result<Camera, &'static str> {
        let mut camera = self.scene.camera;
        if let Some(position) = self.camera_position.at(frame) {
            camera.position = position;
        }
        match &self.aim {
            Aim::Fixed => {}
            Aim::Rotation(track) => {
                if let Some(rotation) = track.at(frame) {
                    camera.rotation = Mat3::from_quat(rotation);
                }
            }
            Aim::LookAt { target, up } => {
                let (Some(target), Some(up)) = (target.at(frame), up.at(frame)) else {
                    return Err("look_at and up need a keyframe each");
                };
                camera.rotation = look_at(camera.position, target, up)?;
            }
        }
        Ok(camera)
    }

    /// The plain scene of `frame` (frames past the last hold the last).
    pub fn scene_at(&self, frame: u32) -> Scene {
        self.moved(self.scene.clone(), frame)
    }

    /// The plain scene of `frame`, without a copy of the spheres (for a still scene, or the one
    /// frame a caller needs).
    pub fn into_scene_at(mut self, frame: u32) -> Scene {
        let spheres = std::mem::take(&mut self.scene.spheres);
        let scene = Scene {
            spheres,
            ..self.scene.clone()
        };
        self.moved(scene, frame)
    }

    /// `scene` (this animation's scene) as it stands at `frame`.
    fn moved(&self, mut scene: Scene, frame: u32) -> Scene {
        // Checked for every frame by the loader; a hand-built degenerate aim keeps the scene's.
        if let Ok(camera) = self.camera_at(frame) {
            scene.camera = camera;
        }
        for (index, tracks) in &self.spheres {
            tracks.apply(&mut scene.spheres[*index], frame);
        }
        scene
    }
}

/// The camera rotation that looks from `position` towards `target` with `up` pointing up in the
/// image: the columns are the image's right, up and forward axes, as the book's camera has them
/// (x right, y up, z forward, left-handed).
pub fn look_at(position: Vec3, target: Vec3, up: Vec3) -> Result<Mat3, &'static str> {
    // The difference of two far points can overflow f32 (from -3e38 to 3e38); the difference
    // of their halves cannot, and points the same way.
    let forward = direction(target - position)
        .or_else(|| direction(target * 0.5 - position * 0.5))
        .ok_or("look_at must differ from the camera position")?;
    let up = direction(up).ok_or("up must not be [0, 0, 0]")?;
    // Below this the roll of the view would be decided by rounding error.
    let right = up.cross(forward);
    if right.length() <= 1e-3 {
        return Err("up must not be parallel to the view direction (look_at - position)");
    }
    let right = right.normalize();
    Ok(Mat3::from_cols(right, forward.cross(right), forward))
}

/// `vector` scaled to length 1, `None` for a zero or non-finite vector. A vector whose length
/// overflows or underflows f32 (a component past 1.8e19, or all below 1e-19) is first scaled
/// by its largest component; any other is normalised as glam does, to the same bits.
fn direction(vector: Vec3) -> Option<Vec3> {
    vector.try_normalize().or_else(|| {
        let largest = vector.abs().max_element();
        (largest.is_finite() && largest > 0.0).then(|| (vector / largest).normalize())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track<T: Interpolate>(keys: &[(u32, T)]) -> Track<T> {
        Track::new(keys.to_vec())
    }

    #[test]
    fn tracks_interpolate_linearly_and_hold_outside_their_keys() {
        let radius = track(&[(10, 1.0), (20, 3.0), (30, 2.0)]);
        let expected = [
            (0, 1.0),
            (10, 1.0),
            (15, 2.0),
            (18, 2.6),
            (20, 3.0),
            (25, 2.5),
            (30, 2.0),
            (99, 2.0),
        ];
        for (frame, value) in expected {
            let at = radius.at(frame).unwrap();
            assert!((at - value).abs() < 1e-6, "frame {frame}: {at} != {value}");
        }
        assert_eq!(Track::<f32>::default().at(3), None);
        assert_eq!(track(&[(4, 7.0)]).at(0), Some(7.0));
    }

    #[test]
    fn keys_may_come_in_any_order() {
        let center = track(&[(8, Vec3::splat(8.0)), (0, Vec3::ZERO)]);
        assert_eq!(center.at(2), Some(Vec3::splat(2.0)));
    }

    #[test]
    fn rotations_turn_at_a_constant_rate() {
        let quarter = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let turn = track(&[(0, Quat::IDENTITY), (10, quarter)]);
        let half = Mat3::from_quat(turn.at(5).unwrap());
        let eighth = Mat3::from_rotation_y(std::f32::consts::FRAC_PI_4);
        assert!(half.abs_diff_eq(eighth, 1e-6), "{half} != {eighth}");
    }

    #[test]
    fn look_at_matches_the_books_rotated_camera() {
        // The book's demo 06 turns the camera 45 degrees: its rotation matrix, row-major.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let book = Mat3::from_cols_array_2d(&[[s, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, s]]);
        let rotation = look_at(Vec3::new(3.0, 0.0, 1.0), Vec3::new(2.0, 0.0, 2.0), Vec3::Y);
        assert!(rotation.unwrap().abs_diff_eq(book.transpose(), 1e-6));
        assert_eq!(
            look_at(Vec3::ZERO, Vec3::Z, Vec3::Y).unwrap(),
            Mat3::IDENTITY
        );
        assert!(look_at(Vec3::ONE, Vec3::ONE, Vec3::Y).is_err());
        assert!(look_at(Vec3::ZERO, Vec3::Y * 5.0, Vec3::Y).is_err());
    }

    #[test]
    fn look_at_judges_far_points_and_long_or_short_up_vectors_by_their_direction() {
        // The difference overflows f32, the lengths overflow or underflow its square.
        let far = Vec3::new(3e38, 0.0, 0.0);
        let facing_x = Mat3::from_cols(Vec3::NEG_Z, Vec3::Y, Vec3::X);
        assert_eq!(look_at(-far, far, Vec3::Y), Ok(facing_x));
        assert_eq!(look_at(Vec3::ZERO, far, Vec3::Y), Ok(facing_x));
        assert_eq!(look_at(Vec3::ZERO, Vec3::X * 1e-40, Vec3::Y), Ok(facing_x));
        assert_eq!(look_at(Vec3::ZERO, Vec3::X, Vec3::Y * 3e38), Ok(facing_x));
        assert_eq!(look_at(Vec3::ZERO, Vec3::X, Vec3::Y * 1e-30), Ok(facing_x));
        let up = Vec3::new(3e38, 3e38, 0.0);
        let rotation = look_at(Vec3::ZERO, Vec3::Z, up).unwrap();
        let tilted = look_at(Vec3::ZERO, Vec3::Z, Vec3::new(1.0, 1.0, 0.0)).unwrap();
        assert!(rotation.abs_diff_eq(tilted, 1e-6), "{rotation} != {tilted}");
        // What is wrong is still said.
        assert_eq!(
            look_at(far, far, Vec3::Y),
            Err("look_at must differ from the camera position")
        );
        assert_eq!(
            look_at(Vec3::ZERO, Vec3::Y, Vec3::Y * 3e38),
            Err("up must not be parallel to the view direction (look_at - position)")
        );
        assert_eq!(
            look_at(Vec3::ZERO, Vec3::Z, Vec3::ZERO),
            Err("up must not be [0, 0, 0]")
        );
    }

    #[test]
    fn scene_at_moves_named_spheres_and_the_camera() {
        let mut scene = crate::scene::book::reflections();
        scene.spheres.truncate(2);
        let red = SphereTracks {
            center: track(&[(0, Vec3::ZERO), (4, Vec3::new(4.0, 0.0, 8.0))]),
            color: track(&[(2, Vec3::new(0.0, 0.0, 255.0))]),
            ..SphereTracks::default()
        };
        let position = track(&[(0, Vec3::ZERO), (4, Vec3::new(0.0, 4.0, 0.0))]);
        let animation = Animation::new(scene.clone(), 5, position, Aim::Fixed, vec![(0, red)]);
        let frame = animation.scene_at(1);
        assert_eq!(frame.spheres[0].center, Vec3::new(1.0, 0.0, 2.0));
        assert_eq!(frame.spheres[0].color, Vec3::new(0.0, 0.0, 255.0));
        assert_eq!(frame.spheres[0].radius, scene.spheres[0].radius);
        assert_eq!(frame.spheres[1], scene.spheres[1]);
        assert_eq!(frame.camera.position, Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(frame.lights, scene.lights);
        assert_eq!(Animation::still(scene.clone()).scene_at(0), scene);
    }
}
