//! `--sweep` specs: which scene parameter to vary, and over which values.
//!
//! ```text
//! spheres=4,16,64,256     seeded random scenes with that many spheres (the floor included),
//!                         in the book's view or spread over a field (`Layout`)
//! size=640x360,1920x1080  image sizes; a bare width (size=640,1280) keeps the scene's aspect
//! depth=0..5              reflection depths; `a..b` is inclusive, lists work too
//! ```

pub use crate::scene::random::Layout;
use crate::scene::{self, RenderOverrides, Scene};

/// The most values one sweep may have: each is a full comparison of both backends.
pub const MAX_POINTS: usize = 64;
/// The most spheres a sweep scene may have: 10^7 take about 400 MB, and their BVH a few seconds
/// to build. (The plain loop is long over its frame budget well before: `--max-frame-seconds`.)
pub const MAX_SPHERES: usize = 10_000_000;

/// The scene parameter a sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    Spheres,
    Size,
    Depth,
}

impl Parameter {
    pub const ALL: [Parameter; 3] = [Parameter::Spheres, Parameter::Size, Parameter::Depth];

    pub fn name(self) -> &'static str {
        match self {
            Parameter::Spheres => "spheres",
            Parameter::Size => "size",
            Parameter::Depth => "depth",
        }
    }

    /// The axis title of a plot against this parameter.
    pub fn axis_title(self) -> &'static str {
        match self {
            Parameter::Spheres => "spheres in the scene",
            Parameter::Size => "image size (pixels)",
            Parameter::Depth => "reflection depth",
        }
    }

    /// Whether the values are best plotted on a log scale (they usually grow geometrically).
    pub fn log_scale(self) -> bool {
        matches!(self, Parameter::Spheres | Parameter::Size)
    }
}

/// One value of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Value {
    Spheres(usize),
    /// A height of `None` keeps the base scene's aspect ratio.
    Size {
        width: u32,
        height: Option<u32>,
    },
    Depth(u32),
}

impl Value {
    /// The scene this value stands for: a seeded scene of `layout` for a sphere count (at the
    /// base scene's size and depth), otherwise the base scene with one setting replaced.
    pub fn scene(&self, base: &Scene, seed: u64, layout: Layout) -> Scene {
        let render = &base.render;
        match *self {
            Value::Spheres(count) => layout.scene(
                seed,
                count,
                render.width,
                render.height,
                render.recursion_depth,
            ),
            Value::Size { width, height } => base.clone().with_overrides(&RenderOverrides {
                width: Some(width),
                height: Some(height.unwrap_or_else(|| keep_aspect(width, base))),
                ..RenderOverrides::default()
            }),
            Value::Depth(depth) => base.clone().with_overrides(&RenderOverrides {
                recursion_depth: Some(depth),
                ..RenderOverrides::default()
            }),
        }
    }

    /// The value as a spec writes it (`64`, `1920x1080`, a bare width `640`).
    pub fn written(&self) -> String {
        match *self {
            Value::Spheres(count) => count.to_string(),
            Value::Size { width, height } => match height {
                Some(height) => format!("{width}x{height}"),
                None => width.to_string(),
            },
            Value::Depth(depth) => depth.to_string(),
        }
    }
}

/// The height that keeps `base`'s aspect ratio at `width`, at least 1 pixel.
fn keep_aspect(width: u32, base: &Scene) -> u32 {
    let height = f64::from(width) * f64::from(base.render.height) / f64::from(base.render.width);
    (height.round() as u32).max(1)
}

/// A parsed `--sweep`: one parameter, its values in increasing order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sweep {
    pub parameter: Parameter,
    pub values: Vec<Value>,
}

/// One value of a sweep made concrete against a base scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// How tables and plots name it (`64`, `1920x1080`, `3`).
    pub label: String,
    /// Its position on a plot's x axis: the sphere count, the pixel count, the depth.
    pub x: f64,
    pub scene: Scene,
}

impl Sweep {
    /// The sweep's scenes, made from `base` (and `seed` and `layout` for sphere counts), in
    /// increasing order of the swept quantity. Fails when a bare width gives an invalid size at
    /// `base`'s aspect.
    pub fn points(&self, base: &Scene, seed: u64, layout: Layout) -> Result<Vec<Point>, String> {
        let mut points = Vec::with_capacity(self.values.len());
        for value in &self.values {
            let scene = value.scene(base, seed, layout);
            let (width, height) = (scene.render.width, scene.render.height);
            if let Value::Size { .. } = value {
                scene::check_size(width, height)
                    .map_err(|e| format!("--sweep size={}: {e}", value.written()))?;
            }
            let (label, x) = match *value {
                Value::Spheres(count) => (value.written(), count as f64),
                Value::Size { .. } => (format!("{width}x{height}"), scene.pixel_count() as f64),
                Value::Depth(depth) => (value.written(), f64::from(depth)),
            };
            points.push(Point { label, x, scene });
        }
        points.sort_by(|a, b| a.x.total_cmp(&b.x));
        if let Some(pair) = points
            .windows(2)
            .find(|pair| pair[0].label == pair[1].label)
        {
            return Err(format!(
                "--sweep {}: {} is given twice",
                self.parameter.name(),
                pair[0].label
            ));
        }
        Ok(points)
    }
}

const EXAMPLES: &str = "expected spheres=4,16,64, size=640x360,1920x1080 or depth=0..5";

/// Parses one `--sweep` spec; the error says what is wrong and what is expected.
pub fn parse(spec: &str) -> Result<Sweep, String> {
    let fail = |why: String| format!("--sweep {spec:?}: {why}");
    let Some((name, list)) = spec.split_once('=') else {
        return Err(fail(format!("no \"=\"; {EXAMPLES}")));
    };
    let name = name.trim();
    let parameter = Parameter::ALL
        .into_iter()
        .find(|p| p.name() == name)
        .ok_or_else(|| {
            fail(format!(
                "unknown parameter {name:?}; the parameters are spheres, size and depth"
            ))
        })?;
    if list.trim().is_empty() {
        return Err(fail(format!("no values after \"=\"; {EXAMPLES}")));
    }
    let mut values = Vec::new();
    for item in list.split(',').map(str::trim) {
        values.extend(parse_item(parameter, item).map_err(fail)?);
        if values.len() > MAX_POINTS {
            return Err(fail(format!("more than {MAX_POINTS} values")));
        }
    }
    let repeated = (0..values.len()).find(|&i| values[..i].contains(&values[i]));
    if let Some(value) = repeated.map(|i| values[i]) {
        return Err(fail(format!("{} is given twice", value.written())));
    }
    Ok(Sweep { parameter, values })
}

/// One comma-separated item: a number, an inclusive range `a..b` (counts and depths), or a size.
fn parse_item(parameter: Parameter, item: &str) -> Result<Vec<Value>, String> {
    if item.is_empty() {
        return Err("an empty value between commas".into());
    }
    match parameter {
        Parameter::Spheres => {
            integers(item, 1, MAX_SPHERES as u64, "a sphere count").map(|counts| {
                counts
                    .into_iter()
                    .map(|n| Value::Spheres(n as usize))
                    .collect()
            })
        }
        Parameter::Depth => integers(
            item,
            0,
            u64::from(scene::MAX_RECURSION_DEPTH),
            "a reflection depth",
        )
        .map(|depths| depths.into_iter().map(|d| Value::Depth(d as u32)).collect()),
        Parameter::Size => parse_size(item).map(|size| vec![size]),
    }
}

/// `n` or the inclusive range `a..b`, each within `min..=max`.
fn integers(item: &str, min: u64, max: u64, what: &str) -> Result<Vec<u64>, String> {
    let number = |text: &str| -> Result<u64, String> {
        let value: u64 = text
            .trim()
            .parse()
            .map_err(|_| format!("{text:?} is not {what} (a whole number)"))?;
        if (min..=max).contains(&value) {
            Ok(value)
        } else {
            Err(format!("{what} must be from {min} to {max}, got {value}"))
        }
    };
    match item.split_once("..") {
        Some((start, end)) => {
            let (start, end) = (number(start)?, number(end)?);
            if start > end {
                return Err(format!(
                    "the range {start}..{end} is empty; write it from low to high, as {end}..{start}"
                ));
            }
            if end - start >= MAX_POINTS as u64 {
                return Err(format!(
                    "the range {start}..{end} has more than {MAX_POINTS} values"
                ));
            }
            Ok((start..=end).collect())
        }
        None => Ok(vec![number(item)?]),
    }
}

/// `WxH`, or a bare width `W`.
fn parse_size(item: &str) -> Result<Value, String> {
    let side = |text: &str, name: &str| -> Result<u32, String> {
        text.trim()
            .parse::<u32>()
            .ok()
            .filter(|side| (1..=scene::MAX_SIDE).contains(side))
            .ok_or_else(|| {
                format!(
                    "{name} {text:?} is not a whole number from 1 to {}",
                    scene::MAX_SIDE
                )
            })
    };
    match item.split_once(['x', 'X']) {
        Some((width, height)) => {
            let (width, height) = (side(width, "width")?, side(height, "height")?);
            scene::check_size(width, height)?;
            Ok(Value::Size {
                width,
                height: Some(height),
            })
        }
        None => Ok(Value::Size {
            width: side(item, "width")?,
            height: None,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::random::{field_scene, random_scene};

    fn error(spec: &str) -> String {
        parse(spec).expect_err(spec)
    }

    #[test]
    fn lists_and_ranges() {
        let sweep = parse("spheres=4,16,64").unwrap();
        assert_eq!(sweep.parameter, Parameter::Spheres);
        assert_eq!(sweep.values, [4, 16, 64].map(Value::Spheres).to_vec());
        let depths = parse("depth=0..5").unwrap().values;
        assert_eq!(depths, (0..=5).map(Value::Depth).collect::<Vec<_>>());
        let base = random_scene(0, 0, 8, 8, 0);
        let points = parse("depth=4, 1..2")
            .unwrap()
            .points(&base, 0, Layout::Random)
            .unwrap();
        let labels: Vec<_> = points.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(labels, ["1", "2", "4"], "sorted, spaces allowed");
        assert_eq!(points[2].scene.render.recursion_depth, 4);
    }

    #[test]
    fn sizes_with_and_without_height() {
        let sweep = parse("size=1920x1080,640").unwrap();
        let base = random_scene(0, 0, 1920, 1080, 0);
        let points = sweep.points(&base, 0, Layout::Random).unwrap();
        assert_eq!(points[0].label, "640x360", "a bare width keeps the aspect");
        assert_eq!(points[0].scene.render.height, 360);
        assert_eq!(points[1].x, 1920.0 * 1080.0);
        let same = parse("size=640,640x360").unwrap();
        assert!(same
            .points(&base, 0, Layout::Random)
            .unwrap_err()
            .contains("640x360 is given twice"));
    }

    #[test]
    fn sphere_points_are_random_scenes_at_the_base_size() {
        let base = random_scene(0, 0, 32, 16, 2);
        let sweep = parse("spheres=1,8").unwrap();
        let points = sweep.points(&base, 5, Layout::Random).unwrap();
        assert_eq!(points[1].scene, random_scene(5, 8, 32, 16, 2));
        let fields = sweep.points(&base, 5, Layout::Field).unwrap();
        assert_eq!(fields[1].scene, field_scene(5, 8, 32, 16, 2));
        assert_ne!(fields[1].scene, points[1].scene);
    }

    #[test]
    fn malformed_specs_say_what_is_wrong() {
        assert!(error("spheres=").contains("no values"));
        assert!(error("spheres").contains("no \"=\""));
        assert!(error("bogus=1").contains("unknown parameter \"bogus\""));
        assert!(error("depth=5..2").contains("range 5..2 is empty"));
        assert!(error("depth=1,,2").contains("empty value"));
        assert!(error("spheres=4,x").contains("\"x\" is not a sphere count"));
        assert!(error("spheres=0").contains("from 1 to 10000000"));
        assert!(parse("spheres=10000000").is_ok());
        assert!(error("depth=65").contains("from 0 to 64"));
        assert!(error("spheres=1..100").contains("more than 64 values"));
        assert!(error("spheres=4,4").contains("4 is given twice"));
        assert!(error("size=0x10").contains("width \"0\""));
        assert!(error("size=640xabc").contains("height \"abc\""));
        assert!(error("size=32768x32768").contains("2^28"));
        // Every message names the spec it refuses.
        assert!(error("depth=5..2").starts_with("--sweep \"depth=5..2\": "));
    }

    #[test]
    fn bare_widths_are_checked_against_the_base_aspect() {
        let tall = random_scene(0, 0, 1, 32_768, 0);
        let sweep = parse("size=16").unwrap();
        assert!(sweep
            .points(&tall, 0, Layout::Random)
            .unwrap_err()
            .contains("height"));
        assert!(sweep
            .points(&random_scene(0, 0, 4, 3, 0), 0, Layout::Random)
            .is_ok());
    }
}
