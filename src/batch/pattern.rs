//! Output names from a pattern: `out/{scene}_{frame:04}.png`.
//!
//! `{scene}` is the scene file's stem, `{frame}` the global frame index, `{frame:0N}` the same
//! zero-padded to N digits; `{{` and `}}` are literal braces. The image format comes from the
//! extension of the expanded name.

use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputPattern {
    /// The pattern as written, for messages.
    text: String,
    parts: Vec<Part>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Part {
    Text(String),
    Scene,
    /// The frame index, zero-padded to this many digits (0 = no padding).
    Frame(usize),
}

const PLACEHOLDERS: &str = "{scene}, {frame} or {frame:04} (any width 1-9)";

impl OutputPattern {
    pub fn parse(pattern: &str) -> Result<OutputPattern, String> {
        let refuse = |why: String| format!("output pattern {pattern:?}: {why}");
        let mut parts = Vec::new();
        let mut text = String::new();
        let mut rest = pattern;
        while let Some(brace) = rest.find(['{', '}']) {
            text.push_str(&rest[..brace]);
            let tail = &rest[brace..];
            if let Some(after) = tail.strip_prefix("{{").or_else(|| tail.strip_prefix("}}")) {
                text.push_str(&tail[..1]);
                rest = after;
                continue;
            }
            let close = match (tail.starts_with('{'), tail.find('}')) {
                (true, Some(close)) => close,
                _ => {
                    let why = format!("unmatched brace; use {PLACEHOLDERS}, or {{{{ and }}}}");
                    return Err(refuse(why));
                }
            };
            let part = match &tail[1..close] {
                "scene" => Part::Scene,
                "frame" => Part::Frame(0),
                name => match name.strip_prefix("frame:0").map(str::parse) {
                    Some(Ok(width @ 1..=9)) => Part::Frame(width),
                    _ => return Err(refuse(format!("unknown {{{name}}}; use {PLACEHOLDERS}"))),
                },
            };
            parts.push(Part::Text(std::mem::take(&mut text)));
            parts.push(part);
            rest = &tail[close + 1..];
        }
        text.push_str(rest);
        parts.push(Part::Text(text));
        parts.retain(|part| *part != Part::Text(String::new()));
        if parts.is_empty() {
            return Err(refuse("is empty".to_owned()));
        }
        Ok(OutputPattern {
            text: pattern.to_owned(),
            parts,
        })
    }

    /// The pattern as written (`out/{scene}_{frame:04}.png`).
    pub fn as_str(&self) -> &str {
        &self.text
    }

    pub fn has_scene(&self) -> bool {
        self.parts.contains(&Part::Scene)
    }

    pub fn has_frame(&self) -> bool {
        self.parts.iter().any(|part| matches!(part, Part::Frame(_)))
    }

    /// The output path of frame `frame` of the scene whose file stem is `scene`.
    pub fn path(&self, scene: &str, frame: u32) -> PathBuf {
        let name: String = self
            .parts
            .iter()
            .map(|part| match part {
                Part::Text(text) => text.clone(),
                Part::Scene => scene.to_owned(),
                Part::Frame(width) => format!("{frame:0width$}"),
            })
            .collect();
        PathBuf::from(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(pattern: &str) -> String {
        let pattern = OutputPattern::parse(pattern).unwrap();
        pattern.path("orbit", 7).display().to_string()
    }

    #[test]
    fn placeholders_expand() {
        assert_eq!(path("out/{scene}.png"), "out/orbit.png");
        assert_eq!(path("{scene}_{frame}.ppm"), "orbit_7.ppm");
        assert_eq!(path("{scene}/{frame:04}.png"), "orbit/0007.png");
        assert_eq!(path("f{frame:01}.png"), "f7.png");
        assert_eq!(path("{{x}}-{scene}.png"), "{x}-orbit.png");
        assert_eq!(path("render.png"), "render.png");
        let pattern = OutputPattern::parse("a/{scene}.png").unwrap();
        assert!(pattern.has_scene() && !pattern.has_frame());
    }

    #[test]
    fn bad_patterns_are_refused() {
        for (pattern, fragment) in [
            ("", "is empty"),
            ("{name}.png", "unknown {name}"),
            ("{frame:4}.png", "unknown {frame:4}"),
            ("{frame:010}.png", "unknown {frame:010}"),
            ("{frame:00}.png", "unknown {frame:00}"),
            ("{scene.png", "unmatched brace"),
            ("scene}.png", "unmatched brace"),
        ] {
            let error = OutputPattern::parse(pattern).expect_err(pattern);
            assert!(error.contains(fragment), "{pattern:?}: {error}");
        }
    }
}
