//! TOML scene loading and validation (the contract in SCENES.md).
//!
//! Loading has two steps. serde maps the TOML tables onto the `*Table` structs (`tables.rs`),
//! which refuse unknown keys but keep every value as written (a `Value` with its byte span,
//! `spanned.rs`). The `Checker` (`check.rs`) then applies the rules and defaults of SCENES.md,
//! so that each problem is reported at the line and column of the value concerned, under its
//! key path (`spheres[2].radius`), with the value as the file spells it. The fast pass
//! (`fast.rs`) reads the common shape of scene files without the toml crate's spanned document
//! and hands the same tables to the same checker. This file is the API.
//!
//! Two choices SCENES.md leaves open: a light without `intensity` shines at full strength, 1
//! (SCENES.md does not mark the key required; 1 is demo 01's only light), and a key that belongs
//! to another light type (`direction` on a point light) is refused like an unknown key, since it
//! would otherwise be ignored without a word.

use std::io::Read;
use std::path::Path;

use super::animation::Animation;
use super::Scene;
use crate::error::{Error, SceneError};

mod check;
mod fast;
mod spanned;
mod tables;

use check::Checker;
pub(super) use check::{sphere_number, Rule, CHANNEL, RADIUS, REFLECTIVE, SPECULAR};
use spanned::line_column;

/// A scene file as loaded: its animation (a still scene is one frame), and where its spheres
/// came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    pub animation: Animation,
    /// The scene file's own `[[spheres]]` first, then each of its `[[sphere_files]]`, in order.
    pub sources: Vec<SphereSource>,
}

/// How many of a scene's spheres one file holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SphereSource {
    /// The file as messages name it (a sphere file's path joined to the scene file's folder).
    pub file: String,
    pub spheres: usize,
}

/// Reads and validates a scene file; an animated one gives its frame 0 (with frame 0's sphere
/// files, for paths with `{frame}`). A file that cannot be read is an [`Error::Io`]; every
/// problem of what it holds becomes a [`SceneError`] naming the file (and line, column and key
/// where they apply).
pub fn load_scene(path: &Path) -> Result<Scene, Error> {
    let animation = load_animation(path)?;
    if animation.frame_files().is_empty() {
        return Ok(animation.into_scene_at(0));
    }
    Ok(animation.load_frame(0)?)
}

/// Reads and validates a scene file with its `[animation]`, if any (a still scene is an
/// animation of one frame).
pub fn load_animation(path: &Path) -> Result<Animation, Error> {
    load(path).map(|loaded| loaded.animation)
}

/// Reads and validates a scene file and the sphere files it names: [`Error::Io`] if the scene
/// file cannot be read, [`Error::Scene`] for what is wrong in it (sphere files it names that
/// cannot be read included).
pub fn load(path: &Path) -> Result<Loaded, Error> {
    let file = path.display().to_string();
    let refuse = |location, message| {
        Error::Scene(SceneError {
            file: file.clone(),
            location,
            key: None,
            message,
        })
    };
    let bytes = read_scene_file(path)?.ok_or_else(|| {
        let message = format!(
            "is larger than {} MiB, the most a scene file may be; many spheres belong in a sphere file ([[sphere_files]], PLY)",
            MAX_SCENE_BYTES >> 20
        );
        refuse(None, message)
    })?;
    let source = String::from_utf8(bytes).map_err(|error| {
        let offset = error.utf8_error().valid_up_to();
        refuse(
            Some(line_column(error.as_bytes(), offset)),
            format!("is not valid UTF-8 (byte {offset})"),
        )
    })?;
    Ok(parse(&source, &file)?)
}

/// The largest scene file read: twice the text of 10^6 spheres as `raypack generate` writes
/// them, a bound on the memory a file that never ends (`/dev/zero`, a FIFO) can take.
pub const MAX_SCENE_BYTES: u64 = 256 << 20;

/// The bytes of the scene file at `path`, or `None` for a file larger than
/// [`MAX_SCENE_BYTES`]: refused unread where its size is known, after one byte too many where it
/// is not. A file that cannot be read is an I/O error, with the reason as the message says it.
fn read_scene_file(path: &Path) -> Result<Option<Vec<u8>>, Error> {
    let unreadable = |error: std::io::Error| {
        // Linux opens a directory and then fails the read; other systems refuse the open.
        let reason = if error.kind() == std::io::ErrorKind::IsADirectory || path.is_dir() {
            "is a directory, not a scene file".to_owned()
        } else {
            format!("cannot read: {}", io_reason(&error))
        };
        Error::io(path, std::io::Error::new(error.kind(), reason))
    };
    let file = std::fs::File::open(path).map_err(unreadable)?;
    let metadata = file.metadata().map_err(unreadable)?;
    let known = metadata.is_file().then_some(metadata.len());
    if known.is_some_and(|size| size > MAX_SCENE_BYTES) {
        return Ok(None);
    }
    let mut bytes = Vec::with_capacity(known.unwrap_or(0) as usize);
    file.take(MAX_SCENE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(unreadable)?;
    Ok((bytes.len() as u64 <= MAX_SCENE_BYTES).then_some(bytes))
}

/// Parses and validates scene text; `file` is the name used in error messages. An animated
/// scene gives its frame 0.
///
/// Defaults are those of SCENES.md; a light without `intensity` has intensity 1.
pub fn parse_scene(source: &str, file: &str) -> Result<Scene, SceneError> {
    let animation = parse_animation(source, file)?;
    if animation.frame_files().is_empty() {
        return Ok(animation.into_scene_at(0));
    }
    animation.load_frame(0)
}

/// Parses and validates scene text with its `[animation]`, if any.
pub fn parse_animation(source: &str, file: &str) -> Result<Animation, SceneError> {
    parse(source, file).map(|loaded| loaded.animation)
}

/// Parses and validates scene text; `file` names it in messages, and its folder is where the
/// paths of `[[sphere_files]]` start.
///
/// Two passes: the fast one reads the common shape of scene files with no span
/// kept, checking each sphere as soon as it is read; anything it does not know for sure is
/// handed to the located pass, serde over the toml crate's spanned document, which says where
/// each mistake is. Both apply the same checks, so a file means the same either way.
pub fn parse(source: &str, file: &str) -> Result<Loaded, SceneError> {
    let checker = Checker {
        source,
        file,
        base: Path::new(file).parent().unwrap_or(Path::new("")),
    };
    fast::parse(&checker).unwrap_or_else(|| checker.located())
}

/// The description of an I/O error without the OS error code, which means nothing to a user.
pub(super) fn io_reason(error: &std::io::Error) -> String {
    let reason = error.to_string();
    match reason.find(" (os error ") {
        Some(end) => reason[..end].to_owned(),
        None => reason,
    }
}

#[cfg(test)]
mod tests {
    use super::check::{Checker, COMPARISONS};
    use super::{fast, Path};

    fn checker<'a>(source: &'a str) -> Checker<'a> {
        Checker {
            source,
            file: "scene.toml",
            base: Path::new(""),
        }
    }

    /// Scene files of every shape the project ships.
    const CORPUS: [&str; 4] = [
        include_str!("../../../scenes/book/raytracer-05.toml"),
        include_str!("../../../scenes/book/raytracer-06.toml"),
        include_str!("../../../scenes/book/raytracer-01-noground.toml"),
        include_str!("../../../scenes/animation/orbit.toml"),
    ];

    #[test]
    fn the_fast_pass_reads_the_shipped_scenes() {
        for source in CORPUS {
            let fast = fast::parse(&checker(source)).expect("the fast pass reads it");
            assert_eq!(fast, checker(source).located());
        }
    }

    /// Wherever the fast pass gives an answer, scene or error, it is the located pass's: over
    /// every one-byte deletion and a few insertions at every position of the shipped scenes.
    #[test]
    fn the_fast_pass_agrees_with_the_located_pass_or_defers() {
        let inserts = [
            "x", "\n", "[", "]", "\"", "-", "1", ".", "#", " = ", ",", "'", "\r",
        ];
        let mut answered = 0;
        for source in CORPUS {
            for at in (0..source.len()).filter(|&at| source.is_char_boundary(at)) {
                let deleted = source[..at].to_owned() + source[at..].get(1..).unwrap_or("");
                let variants = inserts
                    .iter()
                    .map(|insert| format!("{}{insert}{}", &source[..at], &source[at..]))
                    .chain(std::iter::once(deleted));
                for text in variants.filter(|text| std::str::from_utf8(text.as_bytes()).is_ok()) {
                    if let Some(fast) = fast::parse(&checker(&text)) {
                        answered += 1;
                        assert_eq!(fast, checker(&text).located(), "{text}");
                    }
                }
            }
        }
        assert!(
            answered > 10_000,
            "the fast pass answered only {answered} times"
        );
    }

    /// 10^5 named spheres, each moved by a keyframe, and 10^5 camera keyframes: every name and
    /// keyframe is looked up a constant number of times (a linear search would compare each
    /// with all before it, 5e9 comparisons), in both passes.
    #[test]
    fn names_and_keyframes_load_in_linear_work() {
        // A quadratic lookup would make count^2 / 2 comparisons, 2500 times the bound below.
        let count = 20_000;
        let mut text = String::new();
        for i in 0..count {
            text += &format!(
                "[[spheres]]\nname = \"s{i}\"\ncenter = [0, 0, 5]\nradius = 1\ncolor = [1, 2, 3]\n"
            );
        }
        text += &format!("[animation]\nframes = {count}\n");
        for i in 0..count {
            text += &format!("[[animation.spheres]]\nname = \"s{i}\"\nframe = {i}\nradius = 2\n");
            text += &format!("[[animation.camera]]\nframe = {i}\nposition = [0, {i}, 0]\n");
        }
        let fast = || fast::parse(&checker(&text)).expect("the fast pass reads it");
        let located = || checker(&text).located();
        for pass in [&fast as &dyn Fn() -> _, &located] {
            COMPARISONS.with(|count| count.set(0));
            let animation = pass().unwrap().animation;
            assert_eq!(animation.scene_at(7).spheres[7].radius, 2.0);
            let comparisons = COMPARISONS.with(|count| count.get());
            assert!(
                comparisons <= 4 * count,
                "{comparisons} key comparisons for {count} spheres"
            );
            // And the comparisons are counted: every keyframe looks its sphere up.
            assert!(
                comparisons >= count,
                "{comparisons} key comparisons for {count} spheres"
            );
        }
    }
}
