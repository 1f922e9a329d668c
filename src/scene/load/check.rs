//! The checker: the rules and defaults of SCENES.md applied to the tables as read, each problem
//! reported at the line and column of its value, under its key path, with the value as the
//! file spells it.

use std::collections::hash_map::{Entry, HashMap};
use std::hash::Hash;
use std::ops::Range;
use std::path::Path;

use glam::{Mat3, Quat, Vec3};
use serde_path_to_error::Segment;
use toml::Spanned;

use super::spanned::{line_column, Field, Table, Value};
use super::tables::{
    AnimationTable, CameraKeyTable, CameraTable, LightTable, RenderTable, SceneTable, Sections,
    SphereFileTable, SphereKeyTable, SphereTable,
};
use super::{io_reason, Loaded, SphereSource};
use crate::error::SceneError;
use crate::scene::animation::{
    look_at, Aim, Animation, FramePath, SphereTracks, Track, MAX_FRAMES,
};
use crate::scene::{
    check_depth, check_samples, check_size, ply, Camera, Light, RenderSettings, Scene, Sphere,
    MAX_RECURSION_DEPTH, MAX_SAMPLES, MAX_SIDE, MAX_SPHERES,
};

/// A light's intensity when the file gives none.
const DEFAULT_INTENSITY: f32 = 1.0;

/// What a `[[sphere_files]]` table names.
enum SphereFile {
    /// A file read once, its spheres part of every frame.
    Static(SphereSource),
    /// One file per frame, read as each frame is rendered.
    PerFrame(FramePath),
}

/// A key of the loader's hash maps (sphere names, keyframe slots). In unit tests it counts its
/// comparisons, which shows that a lookup stays cheap however many spheres and keyframes a
/// scene has (a linear search compares with every entry).
#[derive(Debug, Eq)]
struct Key<T>(T);

/// The hash of the value itself, consistent with the equality below.
impl<T: Hash> Hash for Key<T> {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.0.hash(state);
    }
}

#[cfg(test)]
thread_local! {
    /// Comparisons of [`Key`]s made on this thread.
    pub(super) static COMPARISONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

impl<T: PartialEq> PartialEq for Key<T> {
    fn eq(&self, other: &Key<T>) -> bool {
        #[cfg(test)]
        COMPARISONS.with(|count| count.set(count.get() + 1));
        self.0 == other.0
    }
}

/// The spheres of `[[spheres]]` that have a `name`, by name.
#[derive(Debug, Default)]
pub(super) struct Names {
    index: HashMap<Key<String>, usize>,
}

impl Names {
    /// Records that sphere `index` is called `name`, or gives the index of the sphere already
    /// called so.
    fn insert(&mut self, name: &str, index: usize) -> Result<(), usize> {
        match self.index.entry(Key(name.to_owned())) {
            Entry::Occupied(first) => Err(*first.get()),
            Entry::Vacant(slot) => {
                slot.insert(index);
                Ok(())
            }
        }
    }

    fn get(&self, name: &str) -> Option<usize> {
        self.index.get(&Key(name.to_owned())).copied()
    }

    fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// The names in sphere order, quoted, for a message; past a dozen, how many more there are.
    fn listed(&self) -> String {
        const SHOWN: usize = 12;
        let mut names: Vec<_> = self.index.iter().map(|(name, &i)| (i, &name.0)).collect();
        names.sort_unstable();
        let mut listed: Vec<_> = names
            .iter()
            .take(SHOWN)
            .map(|(_, n)| format!("{n:?}"))
            .collect();
        if names.len() > SHOWN {
            listed.push(format!("... ({} more)", names.len() - SHOWN));
        }
        listed.join(", ")
    }
}

/// The tracks of the camera, and the frame of each `[[animation.camera]]` table in file order.
struct CameraTracks {
    position: Track<Vec3>,
    aim: Aim,
    key_frames: Vec<u32>,
}

/// One sphere's keyframes as they are read, before they become tracks.
#[derive(Clone, Default)]
struct SphereKeys {
    center: Vec<(u32, Vec3)>,
    radius: Vec<(u32, f32)>,
    color: Vec<(u32, Vec3)>,
    reflective: Vec<(u32, f32)>,
}

impl SphereKeys {
    fn into_tracks(self) -> SphereTracks {
        SphereTracks {
            center: Track::new(self.center),
            radius: Track::new(self.radius),
            color: Track::new(self.color),
            reflective: Track::new(self.reflective),
        }
    }
}

/// How far from orthonormal a keyframe `rotation` may be: the book's own matrix writes
/// 1/sqrt(2) as 0.7071.
const ROTATION_TOLERANCE: f32 = 1e-3;

pub(in crate::scene) const FINITE: &str =
    "must be a finite number (at most 3.4e38 in magnitude, the f32 range)";
const POINT: &str = "must be an array of 3 numbers [x, y, z]";
const RGB: &str = "must be an array of 3 numbers [r, g, b]";

/// A rule on one number of a sphere, shared by `[[spheres]]` and sphere files.
pub(in crate::scene) struct Rule {
    pub(in crate::scene) allows: fn(f32) -> bool,
    /// What is allowed, as the message says it.
    pub(in crate::scene) text: &'static str,
}

pub(in crate::scene) const RADIUS: Rule = Rule {
    allows: |radius| radius > 0.0,
    text: "must be > 0",
};
pub(in crate::scene) const CHANNEL: Rule = Rule {
    allows: |channel| (0.0..=255.0).contains(&channel),
    text: "must be from 0 to 255",
};
pub(in crate::scene) const SPECULAR: Rule = Rule {
    allows: |specular| specular == Sphere::MATTE || specular >= 0.0,
    text: "must be -1 (matte) or a number >= 0",
};
pub(in crate::scene) const REFLECTIVE: Rule = Rule {
    allows: |reflective| (0.0..=1.0).contains(&reflective),
    text: "must be from 0 to 1",
};

/// `value` as the f32 a sphere keeps, or what it breaks: the f32 range ([`FINITE`]), then
/// `rule` where there is one. Sphere files and arrays of spheres check each number so.
pub(in crate::scene) fn sphere_number(
    value: f64,
    rule: Option<&Rule>,
) -> Result<f32, &'static str> {
    let number = value as f32;
    if !number.is_finite() {
        return Err(FINITE);
    }
    match rule {
        Some(rule) if !(rule.allows)(number) => Err(rule.text),
        _ => Ok(number),
    }
}

const LIGHT_TYPES: &str = r#""ambient", "point" or "directional""#;

/// Turns the parsed tables into a [`Scene`], reporting problems against the source text.
pub(super) struct Checker<'a> {
    pub(super) source: &'a str,
    pub(super) file: &'a str,
    /// The folder of the scene file, where sphere file paths start.
    pub(super) base: &'a Path,
}

impl Checker<'_> {
    /// The located pass over the whole text.
    pub(super) fn located(&self) -> Result<Loaded, SceneError> {
        let document =
            toml::Deserializer::parse(self.source).map_err(|error| self.syntax(&error))?;
        let scene: SceneTable =
            serde_path_to_error::deserialize(document).map_err(|error| self.structure(error))?;
        self.scene(scene)
    }

    fn error(
        &self,
        span: Option<Range<usize>>,
        key: Option<String>,
        message: String,
    ) -> SceneError {
        SceneError {
            file: self.file.to_owned(),
            location: span.map(|span| line_column(self.source.as_bytes(), span.start)),
            key,
            message,
        }
    }

    /// A TOML syntax error (including a key given twice), which has no key path.
    fn syntax(&self, error: &toml::de::Error) -> SceneError {
        let message = match (error.message(), error.span()) {
            ("duplicate key", Some(span)) => format!(
                "duplicate key `{}`: a key may be set only once in a table",
                self.text(span)
            ),
            (message, _) => format!("invalid TOML: {message}"),
        };
        self.error(error.span(), None, message)
    }

    /// An error from serde: an unknown key, or a table where a value is expected or vice versa.
    ///
    /// serde words these with its standard `unknown_field` and `invalid_type` messages; they are
    /// recast in the loader's "must be ..., got ..." form, and anything else is passed on.
    fn structure(&self, error: serde_path_to_error::Error<toml::de::Error>) -> SceneError {
        let key = key_path(error.path());
        let error = error.into_inner();
        let found = error.span().map(|span| self.text(span)).unwrap_or_default();
        let message = error.message();
        let message = if let Some((field, expected)) = message
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split_once("`, "))
        {
            // A date-time reaches a table as a map with one private key.
            if field.starts_with("$__") {
                format!("must be a table, got the date-time {found}")
            } else {
                format!("is not a known key; {expected}")
            }
        } else if let Some((_, expected)) = message
            .strip_prefix("invalid type: ")
            .and_then(|rest| rest.split_once(", expected "))
        {
            format!("must be {expected}, got {found}")
        } else {
            format!("is invalid ({message}), got {found}")
        };
        self.error(error.span(), key, message)
    }

    /// The source text of `span`, on one line and cut short, for quoting in a message.
    fn text(&self, span: Range<usize>) -> String {
        shorten(self.source.get(span).unwrap_or_default())
    }

    /// How a value was written, for the "got ..." part of a message.
    fn found(&self, value: &Spanned<Value>) -> String {
        let text = self.text(value.span());
        match value.get_ref() {
            Value::String(_) => format!("the string {text}"),
            Value::Datetime => format!("the date-time {text}"),
            Value::Table => "a table".to_owned(),
            Value::Integer(_) | Value::Float(_) | Value::Boolean(_) | Value::Array(_) => text,
        }
    }

    /// A problem with `value` that is not about how it is written (so no "got ...").
    fn at(&self, value: &Spanned<Value>, key: &str, message: &str) -> SceneError {
        self.error(Some(value.span()), Some(key.to_owned()), message.to_owned())
    }

    /// `key` (`rule`, e.g. "must be > 0") does not hold for `value`.
    fn invalid(&self, value: &Spanned<Value>, key: &str, rule: &str) -> SceneError {
        let message = format!("{rule}, got {}", self.found(value));
        self.error(Some(value.span()), Some(key.to_owned()), message)
    }

    /// The value of the required key `name` (`what` describes it) of the table `key` at `table`.
    fn required<'v>(
        &self,
        field: &'v Field,
        table: Range<usize>,
        key: &str,
        name: &str,
        what: &str,
    ) -> Result<&'v Spanned<Value>, SceneError> {
        field.as_ref().ok_or_else(|| {
            let message = format!("is missing the required key `{name}` ({what})");
            self.error(Some(table), Some(key.to_owned()), message)
        })
    }

    /// A rule shared with the command line, whose messages start with the key's last segment.
    fn shared_rule(
        &self,
        value: &Spanned<Value>,
        key: &str,
        rule: Result<(), String>,
    ) -> Result<(), SceneError> {
        rule.map_err(|message| {
            let name = key.rsplit('.').next().unwrap_or(key);
            let message = message
                .strip_prefix(name)
                .map_or(message.as_str(), str::trim_start)
                .to_owned();
            self.error(Some(value.span()), Some(key.to_owned()), message)
        })
    }

    /// A real number: a TOML integer or float, finite once converted to f32.
    fn number(&self, value: &Spanned<Value>, key: &str) -> Result<f32, SceneError> {
        let number = match *value.get_ref() {
            // Within ±1.7e38, so always finite in f32.
            Value::Integer(integer) => integer as f32,
            Value::Float(float) => float as f32,
            _ => return Err(self.invalid(value, key, "must be a number")),
        };
        if number.is_finite() {
            Ok(number)
        } else {
            Err(self.invalid(value, key, FINITE))
        }
    }

    /// A real number for which `allowed` holds (`rule` says what that is).
    fn number_where(
        &self,
        value: &Spanned<Value>,
        key: &str,
        allowed: impl Fn(f32) -> bool,
        rule: &str,
    ) -> Result<f32, SceneError> {
        let number = self.number(value, key)?;
        if allowed(number) {
            Ok(number)
        } else {
            Err(self.invalid(value, key, rule))
        }
    }

    /// A real number that obeys one of the sphere rules.
    fn rule(&self, value: &Spanned<Value>, key: &str, rule: &Rule) -> Result<f32, SceneError> {
        self.number_where(value, key, rule.allows, rule.text)
    }

    /// An integer in `u32`; `rule` states the range the caller allows.
    fn integer(&self, value: &Spanned<Value>, key: &str, rule: &str) -> Result<u32, SceneError> {
        match *value.get_ref() {
            Value::Integer(integer) => u32::try_from(integer).ok(),
            _ => None,
        }
        .ok_or_else(|| self.invalid(value, key, rule))
    }

    /// An array of exactly `N` items, each checked by `item` under the key `key[i]`.
    fn array<T: Copy + Default, const N: usize>(
        &self,
        value: &Spanned<Value>,
        key: &str,
        shape: &str,
        item: impl Fn(&Spanned<Value>, &str) -> Result<T, SceneError>,
    ) -> Result<[T; N], SceneError> {
        let items = match value.get_ref() {
            Value::Array(items) if items.len() == N => items,
            _ => return Err(self.invalid(value, key, shape)),
        };
        let mut checked = [T::default(); N];
        for (index, (slot, value)) in checked.iter_mut().zip(items).enumerate() {
            *slot = item(value, &format!("{key}[{index}]"))?;
        }
        Ok(checked)
    }

    fn point(&self, value: &Spanned<Value>, key: &str) -> Result<Vec3, SceneError> {
        self.array(value, key, POINT, |item, key| self.number(item, key))
            .map(Vec3::from_array)
    }

    fn color(&self, value: &Spanned<Value>, key: &str) -> Result<Vec3, SceneError> {
        let channel = |item: &Spanned<Value>, key: &str| self.rule(item, key, &CHANNEL);
        self.array(value, key, RGB, channel).map(Vec3::from_array)
    }

    /// The located pass: the document as serde read it.
    fn scene(&self, scene: SceneTable) -> Result<Loaded, SceneError> {
        let sections = Sections {
            render: scene.render.map(|table| table.0).unwrap_or_default(),
            camera: scene.camera.map(|table| table.0).unwrap_or_default(),
            sphere_files: scene.sphere_files.map_or_else(Vec::new, |array| array.0),
            lights: scene.lights.map_or_else(Vec::new, |array| array.0),
            animation: scene.animation,
        };
        let sphere_tables = scene.spheres.map_or_else(Vec::new, |array| array.0);
        self.assemble(sections, || {
            if let Some(table) = sphere_tables.get(MAX_SPHERES) {
                return Err(self.too_many(table.span()));
            }
            let names = self.sphere_names(&sphere_tables)?;
            let spheres = sphere_tables
                .iter()
                .enumerate()
                .map(|(index, table)| self.sphere(table, &format!("spheres[{index}]")))
                .collect::<Result<_, _>>()?;
            Ok((spheres, names))
        })
    }

    /// The error for `[[spheres]]` table number `MAX_SPHERES` (at `span`), one past the cap.
    pub(super) fn too_many(&self, span: Range<usize>) -> SceneError {
        self.error(
            Some(span),
            Some(format!("spheres[{MAX_SPHERES}]")),
            format!("is one sphere too many: a scene holds at most {MAX_SPHERES} spheres"),
        )
    }

    /// The scene from its sections, in the order the located pass has always checked them,
    /// with `[[spheres]]` (checked, with their names) from `spheres`, then the sphere files.
    pub(super) fn assemble(
        &self,
        sections: Sections,
        spheres: impl FnOnce() -> Result<(Vec<Sphere>, Names), SceneError>,
    ) -> Result<Loaded, SceneError> {
        let render = self.render(sections.render)?;
        let camera = self.camera(&sections.camera)?;
        let (mut spheres, names) = spheres()?;
        let lights = sections
            .lights
            .iter()
            .enumerate()
            .map(|(index, table)| self.light(table, &format!("lights[{index}]")))
            .collect::<Result<_, _>>()?;
        let mut sources = vec![SphereSource {
            file: self.file.to_owned(),
            spheres: spheres.len(),
        }];
        let mut frame_files = Vec::new();
        let animated = sections.animation.is_some();
        for (index, table) in sections.sphere_files.iter().enumerate() {
            match self.sphere_file(table, index, animated, &mut spheres)? {
                SphereFile::Static(source) => sources.push(source),
                SphereFile::PerFrame(path) => frame_files.push(path),
            }
        }
        let scene = Scene {
            render,
            camera,
            spheres,
            lights,
        };
        let animation = match &sections.animation {
            None => Animation::still(scene),
            Some(table) => self.animation(scene, &sections.camera, &names, table)?,
        };
        Ok(Loaded {
            animation: animation.with_frame_files(frame_files),
            sources,
        })
    }

    /// Appends the spheres of `[[sphere_files]]` table `index` to `spheres`, or, for a path
    /// with `{frame}` in an `animated` scene, gives the path for the frames to read.
    fn sphere_file(
        &self,
        table: &Spanned<Table<SphereFileTable>>,
        index: usize,
        animated: bool,
        spheres: &mut Vec<Sphere>,
    ) -> Result<SphereFile, SceneError> {
        let key = format!("sphere_files[{index}]");
        let what = "a PLY file, relative to this scene file";
        let value = self.required(&table.get_ref().0.path, table.span(), &key, "path", what)?;
        let key = format!("{key}.path");
        let relative = match value.get_ref() {
            Value::String(path) if !path.is_empty() => path,
            _ => return Err(self.invalid(value, &key, "must be a non-empty string (a file path)")),
        };
        match FramePath::parse(self.base, relative) {
            Err(message) => return Err(self.at(value, &key, &message)),
            Ok(Some(_)) if !animated => {
                let message = "names one file per frame ({frame}), which needs [animation] frames";
                return Err(self.at(value, &key, message));
            }
            Ok(Some(path)) => return Ok(SphereFile::PerFrame(path)),
            Ok(None) => {}
        }
        let path = self.base.join(relative);
        let file = path.display().to_string();
        // A file that is not there is this scene file's mistake: say where it is named.
        match std::fs::metadata(&path) {
            Ok(metadata) if metadata.is_dir() => {
                let message = format!("names {file}, which is a directory, not a PLY file");
                return Err(self.at(value, &key, &message));
            }
            Ok(_) => {}
            Err(error) => {
                let message = format!("names {file}, which cannot be read: {}", io_reason(&error));
                return Err(self.at(value, &key, &message));
            }
        }
        let count = ply::read_spheres(&path, &file, spheres)?;
        Ok(SphereFile::Static(SphereSource {
            file,
            spheres: count,
        }))
    }

    fn render(&self, table: RenderTable) -> Result<RenderSettings, SceneError> {
        let mut render = RenderSettings::default();
        let side_rule = format!("must be an integer from 1 to {MAX_SIDE}");
        if let Some(value) = &table.width {
            render.width = self.integer(value, "render.width", &side_rule)?;
            // Alone, so that the failing side is the one reported.
            self.shared_rule(value, "render.width", check_size(render.width, 1))?;
        }
        if let Some(value) = &table.height {
            render.height = self.integer(value, "render.height", &side_rule)?;
            self.shared_rule(value, "render.height", check_size(1, render.height))?;
        }
        check_size(render.width, render.height).map_err(|message| {
            // Both sides share the blame; it is reported at `height`, or `width` if only it is given.
            let span = table.height.as_ref().or(table.width.as_ref());
            self.error(span.map(Spanned::span), Some("render".to_owned()), message)
        })?;
        if let Some(value) = &table.background {
            render.background = self.color(value, "render.background")?;
        }
        if let Some(value) = &table.recursion_depth {
            let key = "render.recursion_depth";
            let rule = format!("must be an integer from 0 to {MAX_RECURSION_DEPTH}");
            render.recursion_depth = self.integer(value, key, &rule)?;
            self.shared_rule(value, key, check_depth(render.recursion_depth))?;
        }
        if let Some(value) = &table.samples {
            let key = "render.samples";
            let rule = format!("must be an integer from 1 to {MAX_SAMPLES}");
            render.samples = self.integer(value, key, &rule)?;
            self.shared_rule(value, key, check_samples(render.samples))?;
        }
        if let Some(value) = &table.shadows {
            render.shadows = match *value.get_ref() {
                Value::Boolean(shadows) => shadows,
                _ => return Err(self.invalid(value, "render.shadows", "must be true or false")),
            };
        }
        if let Some(value) = &table.epsilon {
            render.epsilon =
                self.number_where(value, "render.epsilon", |e| e >= 0.0, "must be >= 0")?;
        }
        Ok(render)
    }

    /// A 3x3 matrix written row-major.
    fn rotation(&self, value: &Spanned<Value>, key: &str) -> Result<Mat3, SceneError> {
        let row = |row: &Spanned<Value>, key: &str| {
            let shape = "must be a row of 3 numbers [a, b, c]";
            self.array(row, key, shape, |item, key| self.number(item, key))
        };
        let shape = "must be 3 rows of 3 numbers [[a, b, c], [d, e, f], [g, h, i]]";
        let rows: [[f32; 3]; 3] = self.array(value, key, shape, row)?;
        // The file is row-major; glam's arrays are columns.
        Ok(Mat3::from_cols_array_2d(&rows).transpose())
    }

    /// The camera's `up`, (0, 1, 0) unless given; only meaningful with `look_at`.
    fn up(&self, value: &Field, key: &str) -> Result<Vec3, SceneError> {
        value
            .as_ref()
            .map_or(Ok(Vec3::Y), |value| self.point(value, key))
    }

    fn camera(&self, table: &CameraTable) -> Result<Camera, SceneError> {
        let mut camera = Camera::default();
        if let Some(value) = &table.position {
            camera.position = self.point(value, "camera.position")?;
        }
        if let Some(value) = &table.rotation {
            camera.rotation = self.rotation(value, "camera.rotation")?;
        }
        match (&table.look_at, &table.rotation, &table.up) {
            (Some(value), Some(_), _) => {
                let rule = "cannot be combined with camera.rotation; give one or the other";
                return Err(self.at(value, "camera.look_at", rule));
            }
            (Some(value), None, _) => {
                let target = self.point(value, "camera.look_at")?;
                let up = self.up(&table.up, "camera.up")?;
                camera.rotation = look_at(camera.position, target, up)
                    .map_err(|rule| self.at(value, "camera.look_at", rule))?;
            }
            (None, _, Some(value)) => {
                return Err(self.at(value, "camera.up", "is only used with camera.look_at"));
            }
            (None, _, None) => {}
        }
        if let Some(value) = &table.viewport {
            let size = |item: &Spanned<Value>, key: &str| {
                self.number_where(item, key, |side| side > 0.0, "must be > 0")
            };
            let shape = "must be an array of 2 numbers [width, height]";
            let [width, height] = self.array(value, "camera.viewport", shape, size)?;
            camera.viewport = Some((width, height));
        }
        if let Some(value) = &table.projection_plane {
            let key = "camera.projection_plane";
            camera.projection_plane = self.number_where(value, key, |d| d > 0.0, "must be > 0")?;
        }
        Ok(camera)
    }

    pub(super) fn sphere(
        &self,
        table: &Spanned<Table<SphereTable>>,
        key: &str,
    ) -> Result<Sphere, SceneError> {
        let sphere = &table.get_ref().0;
        let span = table.span();
        let center = self.required(&sphere.center, span.clone(), key, "center", "[x, y, z]")?;
        let center = self.point(center, &format!("{key}.center"))?;
        let radius = self.required(&sphere.radius, span.clone(), key, "radius", "a number > 0")?;
        let radius = self.radius(radius, &format!("{key}.radius"))?;
        let what = "[r, g, b], each from 0 to 255";
        let color = self.required(&sphere.color, span, key, "color", what)?;
        let color = self.color(color, &format!("{key}.color"))?;
        let specular = match &sphere.specular {
            None => None,
            Some(value) => {
                let specular = self.rule(value, &format!("{key}.specular"), &SPECULAR)?;
                Sphere::specular_from_book(specular)
            }
        };
        let reflective = match &sphere.reflective {
            None => 0.0,
            Some(value) => self.reflective(value, &format!("{key}.reflective"))?,
        };
        Ok(Sphere {
            center,
            radius,
            color,
            specular,
            reflective,
        })
    }

    fn radius(&self, value: &Spanned<Value>, key: &str) -> Result<f32, SceneError> {
        self.rule(value, key, &RADIUS)
    }

    fn reflective(&self, value: &Spanned<Value>, key: &str) -> Result<f32, SceneError> {
        self.rule(value, key, &REFLECTIVE)
    }

    /// The optional sphere `name`s that keyframes refer to: distinct, non-empty strings.
    fn sphere_names(&self, spheres: &[Spanned<Table<SphereTable>>]) -> Result<Names, SceneError> {
        let mut names = Names::default();
        for (index, table) in spheres.iter().enumerate() {
            self.sphere_name(&table.get_ref().0.name, index, &mut names)?;
        }
        Ok(names)
    }

    /// Records the `name` of sphere `index`, if it has one.
    pub(super) fn sphere_name(
        &self,
        name: &Field,
        index: usize,
        names: &mut Names,
    ) -> Result<(), SceneError> {
        let Some(value) = name else {
            return Ok(());
        };
        let key = format!("spheres[{index}].name");
        let name = match value.get_ref() {
            Value::String(name) if !name.is_empty() => name,
            _ => return Err(self.invalid(value, &key, "must be a non-empty string")),
        };
        names.insert(name, index).map_err(|first| {
            let message =
                format!("{name:?} is already the name of spheres[{first}]; names must be unique");
            self.at(value, &key, &message)
        })
    }

    /// The `frame` of a keyframe table, required and within the animation's `frames`.
    fn key_frame<'v>(
        &self,
        field: &'v Field,
        table: Range<usize>,
        key: &str,
        frames: u32,
    ) -> Result<(u32, &'v Spanned<Value>), SceneError> {
        let what = "the frame this keyframe is at, from 0";
        let value = self.required(field, table, key, "frame", what)?;
        let last = frames - 1;
        let rule = format!("must be an integer from 0 to {last} (animation.frames is {frames})");
        let frame = self.integer(value, &format!("{key}.frame"), &rule)?;
        if frame > last {
            return Err(self.invalid(value, &format!("{key}.frame"), &rule));
        }
        Ok((frame, value))
    }

    /// `[animation]`: the frame count, the camera's and the named spheres' keyframes.
    fn animation(
        &self,
        scene: Scene,
        camera: &CameraTable,
        names: &Names,
        table: &Spanned<Table<AnimationTable>>,
    ) -> Result<Animation, SceneError> {
        let animation = &table.get_ref().0;
        let what = format!("the number of frames, from 1 to {MAX_FRAMES}");
        let value = self.required(
            &animation.frames,
            table.span(),
            "animation",
            "frames",
            &what,
        )?;
        let rule = format!("must be an integer from 1 to {MAX_FRAMES}");
        let frames = self.integer(value, "animation.frames", &rule)?;
        if !(1..=MAX_FRAMES).contains(&frames) {
            return Err(self.invalid(value, "animation.frames", &rule));
        }
        let camera_keys = animation
            .camera
            .as_ref()
            .map_or(&[][..], |keys| &keys.0[..]);
        let camera_tracks = self.camera_keys(camera, camera_keys, frames)?;
        let sphere_keys = animation
            .spheres
            .as_ref()
            .map_or(&[][..], |keys| &keys.0[..]);
        let spheres = self.sphere_keys(names, sphere_keys, frames)?;
        let looks_at = matches!(camera_tracks.aim, Aim::LookAt { .. });
        let animation = Animation::new(
            scene,
            frames,
            camera_tracks.position.clone(),
            camera_tracks.aim.clone(),
            spheres,
        );
        if looks_at {
            // Interpolation can bring the camera onto its target between two good keyframes.
            for frame in 0..frames {
                if let Err(problem) = animation.camera_at(frame) {
                    // Blame the keyframe that starts the interpolation, or the first one.
                    let index = camera_tracks
                        .key_frames
                        .iter()
                        .rposition(|&key| key <= frame)
                        .unwrap_or(0);
                    let (key, span) = match camera_keys.get(index) {
                        Some(table) => (format!("animation.camera[{index}]"), table.span()),
                        None => ("camera".to_owned(), table.span()),
                    };
                    let message =
                        format!("leaves the camera undefined at frame {frame}: {problem}");
                    return Err(self.error(Some(span), Some(key), message));
                }
            }
        }
        Ok(animation)
    }

    /// The camera's tracks from `[[animation.camera]]`, with `[camera]` for what they leave out.
    fn camera_keys(
        &self,
        camera: &CameraTable,
        keys: &[Spanned<Table<CameraKeyTable>>],
        frames: u32,
    ) -> Result<CameraTracks, SceneError> {
        let mut positions = Vec::new();
        let mut rotations = Vec::new();
        let mut targets = Vec::new();
        let mut ups = Vec::new();
        // Which of `rotation` and `look_at` orients the camera, and where it was first given.
        let mut orientation: Option<(&str, String)> = if camera.rotation.is_some() {
            Some(("rotation", "camera.rotation".to_owned()))
        } else {
            camera
                .look_at
                .as_ref()
                .map(|_| ("look_at", "camera.look_at".to_owned()))
        };
        let mut seen = HashMap::new();
        let mut first_up = None;
        let mut key_frames = Vec::new();
        for (index, table) in keys.iter().enumerate() {
            let key = format!("animation.camera[{index}]");
            let entry = &table.get_ref().0;
            let (frame, frame_value) = self.key_frame(&entry.frame, table.span(), &key, frames)?;
            self.once(&mut seen, frame, frame_value, &key, "the camera")?;
            key_frames.push(frame);
            let fields = [&entry.position, &entry.rotation, &entry.look_at, &entry.up];
            if fields.iter().all(|field| field.is_none()) {
                let message =
                    "sets nothing; a camera keyframe takes position, rotation, look_at or up";
                return Err(self.error(Some(table.span()), Some(key), message.to_owned()));
            }
            for (name, field) in [("rotation", &entry.rotation), ("look_at", &entry.look_at)] {
                let Some(value) = field else { continue };
                let this = format!("{key}.{name}");
                match &orientation {
                    Some((other, first)) if *other != name => {
                        let rule = format!(
                            "cannot be combined with {first}; orient the camera with rotation or look_at, not both"
                        );
                        return Err(self.at(value, &this, &rule));
                    }
                    Some(_) => {}
                    None => orientation = Some((name, this)),
                }
            }
            if let Some(value) = &entry.position {
                positions.push((frame, self.point(value, &format!("{key}.position"))?));
            }
            if let Some(value) = &entry.rotation {
                let key = format!("{key}.rotation");
                let matrix = self.rotation(value, &key)?;
                rotations.push((frame, self.proper_rotation(matrix, value, &key)?));
            }
            if let Some(value) = &entry.look_at {
                targets.push((frame, self.point(value, &format!("{key}.look_at"))?));
            }
            if let Some(value) = &entry.up {
                let key = format!("{key}.up");
                ups.push((frame, self.point(value, &key)?));
                first_up = first_up.or(Some((value, key)));
            }
        }
        let aim = match orientation {
            Some(("look_at", _)) => {
                let target = match &camera.look_at {
                    Some(value) if targets.is_empty() => {
                        vec![(0, self.point(value, "camera.look_at")?)]
                    }
                    _ => targets,
                };
                if ups.is_empty() {
                    ups.push((0, self.up(&camera.up, "camera.up")?));
                }
                Aim::LookAt {
                    target: Track::new(target),
                    up: Track::new(ups),
                }
            }
            _ => {
                if let Some((value, key)) = first_up {
                    return Err(self.at(value, &key, "is only used with look_at"));
                }
                if rotations.is_empty() {
                    Aim::Fixed
                } else {
                    Aim::Rotation(Track::new(rotations))
                }
            }
        };
        Ok(CameraTracks {
            position: Track::new(positions),
            aim,
            key_frames,
        })
    }

    /// A keyframe rotation as a quaternion; interpolating it needs a true rotation.
    fn proper_rotation(
        &self,
        matrix: Mat3,
        value: &Spanned<Value>,
        key: &str,
    ) -> Result<Quat, SceneError> {
        let orthonormal =
            (matrix.transpose() * matrix).abs_diff_eq(Mat3::IDENTITY, ROTATION_TOLERANCE);
        if orthonormal && matrix.determinant() > 0.0 {
            Ok(Quat::from_mat3(&matrix))
        } else {
            let rule = format!(
                "must be a rotation (orthonormal rows, determinant 1, within {ROTATION_TOLERANCE}) to be interpolated"
            );
            Err(self.invalid(value, key, &rule))
        }
    }

    /// The tracks of the spheres that `[[animation.spheres]]` keys, with their indices.
    fn sphere_keys(
        &self,
        names: &Names,
        keys: &[Spanned<Table<SphereKeyTable>>],
        frames: u32,
    ) -> Result<Vec<(usize, SphereTracks)>, SceneError> {
        let mut tracks: HashMap<usize, SphereKeys> = HashMap::new();
        let mut seen = HashMap::new();
        for (index, table) in keys.iter().enumerate() {
            let key = format!("animation.spheres[{index}]");
            let entry = &table.get_ref().0;
            let what = "the name of a sphere in [[spheres]]";
            let name_value = self.required(&entry.name, table.span(), &key, "name", what)?;
            let name_key = format!("{key}.name");
            let (name, sphere) = match name_value.get_ref() {
                Value::String(name) => (name, names.get(name)),
                _ => return Err(self.invalid(name_value, &name_key, "must be a string")),
            };
            let Some(sphere) = sphere else {
                let rule = if names.is_empty() {
                    "must name a sphere, but no sphere has a `name`; give one in [[spheres]]"
                        .to_owned()
                } else {
                    format!("must name a sphere: {}", names.listed())
                };
                return Err(self.invalid(name_value, &name_key, &rule));
            };
            let (frame, frame_value) = self.key_frame(&entry.frame, table.span(), &key, frames)?;
            let target = format!("sphere {name:?}");
            self.once(&mut seen, (sphere, frame), frame_value, &key, &target)?;
            let keys = tracks.entry(sphere).or_default();
            let fields = [
                &entry.center,
                &entry.radius,
                &entry.color,
                &entry.reflective,
            ];
            if fields.iter().all(|field| field.is_none()) {
                let message =
                    "sets nothing; a sphere keyframe takes center, radius, color or reflective";
                return Err(self.error(Some(table.span()), Some(key), message.to_owned()));
            }
            if let Some(value) = &entry.center {
                keys.center
                    .push((frame, self.point(value, &format!("{key}.center"))?));
            }
            if let Some(value) = &entry.radius {
                keys.radius
                    .push((frame, self.radius(value, &format!("{key}.radius"))?));
            }
            if let Some(value) = &entry.color {
                keys.color
                    .push((frame, self.color(value, &format!("{key}.color"))?));
            }
            if let Some(value) = &entry.reflective {
                keys.reflective
                    .push((frame, self.reflective(value, &format!("{key}.reflective"))?));
            }
        }
        let mut tracks: Vec<_> = tracks
            .into_iter()
            .map(|(sphere, keys)| (sphere, keys.into_tracks()))
            .collect();
        tracks.sort_unstable_by_key(|&(sphere, _)| sphere);
        Ok(tracks)
    }

    /// Refuses a second keyframe of the same camera or sphere at the same frame.
    fn once<T: Hash + Eq>(
        &self,
        seen: &mut HashMap<Key<T>, String>,
        slot: T,
        frame_value: &Spanned<Value>,
        key: &str,
        target: &str,
    ) -> Result<(), SceneError> {
        match seen.entry(Key(slot)) {
            Entry::Occupied(first) => {
                let first = first.get();
                let message =
                    format!("is already a keyframe of {target} ({first}); one keyframe per frame");
                Err(self.at(frame_value, &format!("{key}.frame"), &message))
            }
            Entry::Vacant(slot) => {
                slot.insert(key.to_owned());
                Ok(())
            }
        }
    }

    fn light(&self, table: &Spanned<Table<LightTable>>, key: &str) -> Result<Light, SceneError> {
        let light = &table.get_ref().0;
        let span = table.span();
        let kind = self.required(&light.kind, span.clone(), key, "type", LIGHT_TYPES)?;
        let kind = match kind.get_ref() {
            Value::String(name) if ["ambient", "point", "directional"].contains(&name.as_str()) => {
                name.as_str()
            }
            _ => {
                let rule = format!("must be {LIGHT_TYPES}");
                return Err(self.invalid(kind, &format!("{key}.type"), &rule));
            }
        };
        let intensity = match &light.intensity {
            None => DEFAULT_INTENSITY,
            Some(value) => {
                let key = format!("{key}.intensity");
                self.number_where(value, &key, |i| i >= 0.0, "must be >= 0")?
            }
        };
        // A key of another light type would be ignored without a word; refuse it instead.
        let keys = match kind {
            "ambient" => "`type` and `intensity`",
            "point" => "`type`, `intensity` and `position`",
            _ => "`type`, `intensity` and `direction`",
        };
        for (name, field, owner) in [
            ("position", &light.position, "point"),
            ("direction", &light.direction, "directional"),
        ] {
            if let (Some(value), true) = (field, kind != owner) {
                let message = format!("is only for {owner} lights; {kind} lights take {keys}");
                let key = Some(format!("{key}.{name}"));
                return Err(self.error(Some(value.span()), key, message));
            }
        }
        match kind {
            "ambient" => Ok(Light::Ambient { intensity }),
            "point" => {
                let what = "[x, y, z], for a point light";
                let position = self.required(&light.position, span, key, "position", what)?;
                let position = self.point(position, &format!("{key}.position"))?;
                Ok(Light::Point {
                    intensity,
                    position,
                })
            }
            _ => {
                let what = "[x, y, z] towards the light, for a directional light";
                let value = self.required(&light.direction, span, key, "direction", what)?;
                let key = format!("{key}.direction");
                let direction = self.point(value, &key)?;
                if direction == Vec3::ZERO {
                    return Err(self.invalid(value, &key, "must be non-zero"));
                }
                // The lighting divides by |direction|, computed in f32.
                let length_squared = direction.length_squared();
                if length_squared == 0.0 || !length_squared.is_finite() {
                    let rule = "must have a length whose square is a non-zero finite f32 \
                                (scale it; only its direction matters)";
                    return Err(self.invalid(value, &key, rule));
                }
                Ok(Light::Directional {
                    intensity,
                    direction,
                })
            }
        }
    }
}

/// `text` on one line and cut short, for quoting a value or a key in a message.
fn shorten(text: &str) -> String {
    const LIMIT: usize = 60;
    let mut quoted = text.split_whitespace().collect::<Vec<_>>().join(" ");
    if let Some((cut, _)) = quoted.char_indices().nth(LIMIT) {
        quoted.truncate(cut);
        quoted.push_str(" ...");
    }
    quoted
}

/// serde's key path without the private field names of [`Spanned`] and toml's date-times,
/// with keys that are not bare TOML keys quoted as TOML would (`render."wi dth"`).
fn key_path(path: &serde_path_to_error::Path) -> Option<String> {
    let mut key = String::new();
    for segment in path.iter() {
        match segment {
            Segment::Seq { index } => key.push_str(&format!("[{index}]")),
            Segment::Map { key: name } | Segment::Enum { variant: name } => {
                if name.starts_with("$__") {
                    continue;
                }
                if !key.is_empty() {
                    key.push('.');
                }
                let bare = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
                if !name.is_empty() && name.chars().all(bare) {
                    key.push_str(&shorten(name));
                } else {
                    key.push_str(&format!("{:?}", shorten(name)));
                }
            }
            Segment::Unknown => {}
        }
    }
    (!key.is_empty()).then_some(key)
}
