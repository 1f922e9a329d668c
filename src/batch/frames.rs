//! Frame selections in the syntax job schedulers use (Slurm's `--array`, `seq`-like ranges):
//! `7`, `0-99`, `0-99:5`, `1,3,7-20:2`.

/// The largest frame index a selection may name, the last frame of the longest animation. It
/// also bounds the memory an expanded selection takes (`0-99999999999` is refused, not allocated).
pub const MAX_FRAME: u32 = crate::scene::MAX_FRAMES - 1;

/// A parsed frame selection: comma-separated items, each a frame or an inclusive range with an
/// optional step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameSpec {
    items: Vec<Range>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Range {
    first: u32,
    last: u32,
    step: u32,
}

impl FrameSpec {
    /// Parses `spec`; the error says which item is wrong and what is allowed.
    pub fn parse(spec: &str) -> Result<FrameSpec, String> {
        let items = spec
            .split(',')
            .map(|item| parse_item(item).map_err(|why| format!("{spec:?}: {why}")))
            .collect::<Result<_, _>>()?;
        Ok(FrameSpec { items })
    }

    /// The selected frames, ascending and without repeats.
    pub fn expand(&self) -> Vec<u32> {
        let mut frames: Vec<u32> = self
            .items
            .iter()
            .flat_map(|range| (range.first..=range.last).step_by(range.step as usize))
            .collect();
        frames.sort_unstable();
        frames.dedup();
        frames
    }
}

const SYNTAX: &str = "use frames like 7, ranges like 0-99, steps like 0-99:5, joined by commas";

fn parse_item(item: &str) -> Result<Range, String> {
    if item.is_empty() {
        return Err(format!("empty item; {SYNTAX}"));
    }
    let (range, step) = match item.split_once(':') {
        Some((range, step)) => {
            let step = number(step, item)?;
            if step == 0 {
                return Err(format!("{item:?} has step 0; a step must be at least 1"));
            }
            (range, Some(step))
        }
        None => (item, None),
    };
    let (first, last) = match range.split_once('-') {
        Some((first, last)) => (number(first, item)?, number(last, item)?),
        None if step.is_some() => {
            return Err(format!("{item:?}: a step needs a range, as in 0-99:5"))
        }
        None => {
            let frame = number(range, item)?;
            (frame, frame)
        }
    };
    if first > last {
        return Err(format!(
            "{item:?} runs backwards; write the smaller frame first"
        ));
    }
    Ok(Range {
        first,
        last,
        step: step.unwrap_or(1),
    })
}

/// A frame number or step: decimal digits only (no sign, no spaces), at most [`MAX_FRAME`].
fn number(text: &str, item: &str) -> Result<u32, String> {
    if text.is_empty() || !text.bytes().all(|byte| byte.is_ascii_digit()) {
        return Err(format!("{item:?} is not valid; {SYNTAX}"));
    }
    match text.parse::<u32>() {
        Ok(value) if value <= MAX_FRAME => Ok(value),
        _ => Err(format!(
            "{item:?}: {text} is past the largest frame, {MAX_FRAME}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn frames(spec: &str) -> Vec<u32> {
        FrameSpec::parse(spec).unwrap().expand()
    }

    #[test]
    fn the_scheduler_forms_expand_as_slurm_does() {
        assert_eq!(frames("7"), [7]);
        assert_eq!(frames("0-4"), [0, 1, 2, 3, 4]);
        assert_eq!(frames("0-20:5"), [0, 5, 10, 15, 20]);
        assert_eq!(frames("0-9:4"), [0, 4, 8]);
        assert_eq!(frames("1,3,7-20:2"), [1, 3, 7, 9, 11, 13, 15, 17, 19]);
        assert_eq!(frames("5,0-5:5,3"), [0, 3, 5]);
        assert_eq!(frames("999999"), [MAX_FRAME]);
    }

    #[test]
    fn malformed_specs_are_refused_with_the_item_and_the_rule() {
        for (spec, fragment) in [
            ("", "empty item"),
            ("1,,2", "empty item"),
            ("1,", "empty item"),
            ("a", "\"a\" is not valid"),
            ("-3", "\"-3\" is not valid"),
            ("1-", "\"1-\" is not valid"),
            ("1-2-3", "\"1-2-3\" is not valid"),
            (" 1", "\" 1\" is not valid"),
            ("+1", "is not valid"),
            ("5-3", "runs backwards"),
            ("0-9:0", "step 0"),
            ("0-9:", "is not valid"),
            ("7:2", "a step needs a range"),
            ("0-1000000", "past the largest frame"),
            ("99999999999999999999", "past the largest frame"),
        ] {
            let error = FrameSpec::parse(spec).expect_err(spec);
            assert!(error.contains(fragment), "{spec:?}: {error}");
        }
    }

    fn range() -> impl Strategy<Value = (u32, u32, u32)> {
        (0..300u32, 0..300u32, 1..20u32).prop_map(|(a, b, step)| (a.min(b), a.max(b), step))
    }

    proptest! {
        #[test]
        fn expansion_is_sorted_unique_within_range_and_complete(
            ranges in proptest::collection::vec(range(), 1..6)
        ) {
            let spec = ranges
                .iter()
                .map(|(first, last, step)| format!("{first}-{last}:{step}"))
                .collect::<Vec<_>>()
                .join(",");
            let expanded = frames(&spec);
            prop_assert!(expanded.windows(2).all(|pair| pair[0] < pair[1]));
            for frame in 0..320 {
                let selected = ranges.iter().any(|&(first, last, step)| {
                    (first..=last).contains(&frame) && (frame - first) % step == 0
                });
                prop_assert_eq!(selected, expanded.binary_search(&frame).is_ok(), "{}", frame);
            }
        }

        #[test]
        fn arbitrary_text_never_panics(spec in "[0-9,:\\- a]{0,12}") {
            if let Ok(parsed) = FrameSpec::parse(&spec) {
                prop_assert!(parsed.expand().iter().all(|&frame| frame <= MAX_FRAME));
            }
        }
    }
}
