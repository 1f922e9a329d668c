//! Frame selections in the syntax job schedulers use (Slurm's `--array`, `seq`-like ranges):
//! `7`, `0-99`, `0-99:5`, `1,3,7-20:2`.
//!
//! A selection is kept as its ranges and turned into a set of frames without expanding each
//! range: a list of a thousand `0-999999` items selects a million frames, not a billion.

/// The largest frame index a selection may name, the last frame of the longest animation. It
/// also bounds the memory of a selection: a set of at most a million frames, one bit each.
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

impl Range {
    /// The last frame the range actually selects (`0-9:4` ends at 8).
    fn end(&self) -> u32 {
        self.first + (self.last - self.first) / self.step * self.step
    }
}

impl FrameSpec {
    /// Parses `spec`; the error says which item is wrong (when there are several) and what is
    /// allowed.
    pub fn parse(spec: &str) -> Result<FrameSpec, String> {
        let several = spec.contains(',');
        let items = spec
            .split(',')
            .map(|item| parse_item(item, several))
            .collect::<Result<_, _>>()?;
        Ok(FrameSpec { items })
    }

    /// The largest selected frame.
    pub fn last(&self) -> u32 {
        self.items.iter().map(Range::end).max().unwrap_or(0)
    }

    /// The selected frames as a set.
    ///
    /// Ranges of the same step that select the same residue are merged first, so the work is
    /// bounded by the frames selected per step, whatever the number of items: a range of step
    /// `s` sets at most a million / `s` frames, and there are at most `s` such classes of it.
    pub fn frames(&self) -> Frames {
        let mut ranges: Vec<Range> = self
            .items
            .iter()
            .map(|range| Range {
                last: range.end(),
                ..*range
            })
            .collect();
        ranges.sort_unstable_by_key(|range| (range.step, range.first % range.step, range.first));
        let mut merged: Vec<Range> = Vec::new();
        for range in ranges {
            match merged.last_mut() {
                Some(previous)
                    if previous.step == range.step
                        && previous.first % previous.step == range.first % range.step
                        && range.first <= previous.last.saturating_add(range.step) =>
                {
                    previous.last = previous.last.max(range.last);
                }
                _ => merged.push(range),
            }
        }
        let mut frames = Frames::with_last(self.last());
        for range in merged {
            if range.step == 1 {
                frames.insert_run(range.first, range.last);
            } else {
                for frame in (range.first..=range.last).step_by(range.step as usize) {
                    frames.insert(frame);
                }
            }
        }
        frames
    }
}

/// A set of frames, one bit each up to the largest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frames {
    words: Vec<u64>,
}

impl Frames {
    fn with_last(last: u32) -> Frames {
        Frames {
            words: vec![0; last as usize / 64 + 1],
        }
    }

    fn insert(&mut self, frame: u32) {
        self.words[frame as usize / 64] |= 1 << (frame % 64);
    }

    /// Inserts `first..=last`, a word at a time.
    fn insert_run(&mut self, first: u32, last: u32) {
        let (first, last) = (first as usize, last as usize);
        let (first_word, last_word) = (first / 64, last / 64);
        let from = u64::MAX << (first % 64);
        let to = u64::MAX >> (63 - last % 64);
        if first_word == last_word {
            self.words[first_word] |= from & to;
            return;
        }
        self.words[first_word] |= from;
        self.words[first_word + 1..last_word].fill(u64::MAX);
        self.words[last_word] |= to;
    }

    /// How many frames are selected.
    pub fn len(&self) -> usize {
        self.words
            .iter()
            .map(|word| word.count_ones() as usize)
            .sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The frames, ascending.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        self.words.iter().enumerate().flat_map(|(index, &word)| {
            let base = index as u32 * 64;
            std::iter::successors((word != 0).then_some(word), |rest| {
                let rest = rest & (rest - 1);
                (rest != 0).then_some(rest)
            })
            .map(move |rest| base + rest.trailing_zeros())
        })
    }
}

const SYNTAX: &str = "use frames like 7, ranges like 0-99, steps like 0-99:5, joined by commas";

/// One item of a spec; `several` when the spec has other items, so that the message names this
/// one (a lone item is the value itself, which the command line quotes already).
fn parse_item(item: &str, several: bool) -> Result<Range, String> {
    if item.is_empty() {
        return Err(format!("an item is empty; {SYNTAX}"));
    }
    let refuse = |why: String| match several {
        true => format!("the item {item:?} {why}"),
        false => why,
    };
    let (range, step) = match item.split_once(':') {
        Some((range, step)) => {
            let step = number(step).map_err(refuse)?;
            if step == 0 {
                return Err(refuse("has step 0; a step must be at least 1".to_owned()));
            }
            (range, Some(step))
        }
        None => (item, None),
    };
    let (first, last) = match range.split_once('-') {
        Some((first, last)) => (
            number(first).map_err(refuse)?,
            number(last).map_err(refuse)?,
        ),
        None if step.is_some() => {
            return Err(refuse("has a step but no range; write 0-99:5".to_owned()))
        }
        None => {
            let frame = number(range).map_err(refuse)?;
            (frame, frame)
        }
    };
    if first > last {
        return Err(refuse(
            "runs backwards; write the smaller frame first".to_owned(),
        ));
    }
    Ok(Range {
        first,
        last,
        step: step.unwrap_or(1),
    })
}

/// A frame number or step: decimal digits only (no sign, no spaces), at most [`MAX_FRAME`].
fn number(text: &str) -> Result<u32, String> {
    if text.is_empty() || !text.bytes().all(|byte| byte.is_ascii_digit()) {
        return Err(format!("is not a frame selection; {SYNTAX}"));
    }
    match text.parse::<u32>() {
        Ok(value) if value <= MAX_FRAME => Ok(value),
        _ => Err(format!("names {text}, past the largest frame, {MAX_FRAME}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn frames(spec: &str) -> Vec<u32> {
        FrameSpec::parse(spec).unwrap().frames().iter().collect()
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
        assert_eq!(frames("60-70,62-130"), (60..=130).collect::<Vec<_>>());
        assert_eq!(FrameSpec::parse("0-9:4").unwrap().last(), 8);
    }

    #[test]
    fn a_long_list_of_whole_ranges_selects_each_frame_once_without_expanding() {
        // 18 KB of `0-999999` items: a billion frames if each were expanded.
        let spec = vec!["0-999999"; 2000].join(",");
        let selection = FrameSpec::parse(&spec).unwrap().frames();
        assert_eq!(selection.len(), 1_000_000);
        assert_eq!(selection.iter().last(), Some(MAX_FRAME));
        // And so do stepped ones of many classes.
        let stepped: Vec<String> = (0..2000)
            .map(|i| format!("{}-999999:{}", i % 7, 2 + i % 5))
            .collect();
        let selection = FrameSpec::parse(&stepped.join(",")).unwrap().frames();
        let classes: std::collections::BTreeSet<(u32, u32)> =
            (0..2000).map(|i| (i % 7, 2 + i % 5)).collect();
        let expected = (0..=MAX_FRAME)
            .filter(|&frame| {
                classes
                    .iter()
                    .any(|&(first, step)| frame >= first && (frame - first) % step == 0)
            })
            .count();
        assert_eq!(selection.len(), expected);
    }

    #[test]
    fn malformed_specs_are_refused_with_the_item_and_the_rule() {
        for (spec, fragment) in [
            ("", "an item is empty"),
            ("1,,2", "an item is empty"),
            ("1,", "an item is empty"),
            ("a", "is not a frame selection; use frames like 7"),
            ("1,a", "the item \"a\" is not a frame selection"),
            ("-3", "is not a frame selection"),
            ("1-", "is not a frame selection"),
            ("1-2-3", "is not a frame selection"),
            (" 1", "is not a frame selection"),
            ("+1", "is not a frame selection"),
            ("5-3", "runs backwards"),
            ("1,5-3", "the item \"5-3\" runs backwards"),
            ("0-9:0", "has step 0"),
            ("0-9:", "is not a frame selection"),
            ("7:2", "has a step but no range"),
            ("0-1000000", "names 1000000, past the largest frame"),
            ("99999999999999999999", "past the largest frame"),
        ] {
            let error = FrameSpec::parse(spec).expect_err(spec);
            assert!(error.contains(fragment), "{spec:?}: {error}");
        }
        // A lone item is not quoted again: the command line quotes the value.
        assert!(!FrameSpec::parse("5-3").unwrap_err().contains('"'));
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
                prop_assert!(parsed.frames().iter().all(|frame| frame <= MAX_FRAME));
            }
        }
    }
}
