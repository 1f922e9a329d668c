//! `--shard K/N`: one of N disjoint slices of a batch, chosen without a coordinator.
//!
//! Shard K takes items K, K+N, K+2N, ... of the expanded batch. Interleaving (rather than
//! contiguous blocks) spreads a sweep whose cost grows along it (more spheres, larger frames)
//! evenly over the shards, and needs nothing but the batch itself to compute.

use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    index: usize,
    count: usize,
}

impl Shard {
    /// Shard `index` (0-based) of `count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 {
            return Err("the shard count N of K/N must be at least 1".to_owned());
        }
        if index >= count {
            return Err(format!(
                "shard {index}/{count}: K is 0-based, so it must be less than N ({count})"
            ));
        }
        Ok(Shard { index, count })
    }

    /// The items of `batch` that belong to this shard, in batch order.
    pub fn select<T>(&self, batch: Vec<T>) -> Vec<T> {
        batch
            .into_iter()
            .skip(self.index)
            .step_by(self.count)
            .collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    /// `K/N`, as in `--shard $SLURM_ARRAY_TASK_ID/32`.
    fn from_str(text: &str) -> Result<Shard, String> {
        let parse = |part: &str| {
            part.parse::<usize>()
                .ok()
                .filter(|_| part.bytes().all(|byte| byte.is_ascii_digit()))
        };
        match text.split_once('/').map(|(k, n)| (parse(k), parse(n))) {
            Some((Some(index), Some(count))) => Shard::new(index, count),
            _ => Err(format!(
                "{text:?} is not a shard; use K/N with 0 <= K < N, as in 3/32"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_k_of_n_and_refuses_the_rest() {
        assert_eq!("3/32".parse(), Shard::new(3, 32));
        assert_eq!("0/1".parse(), Shard::new(0, 1));
        for (text, fragment) in [
            ("32/32", "0-based"),
            ("0/0", "at least 1"),
            ("3", "is not a shard"),
            ("-1/4", "is not a shard"),
            ("+1/4", "is not a shard"),
            ("1/4/5", "is not a shard"),
            ("a/b", "is not a shard"),
            ("", "is not a shard"),
        ] {
            let error = text.parse::<Shard>().expect_err(text);
            assert!(error.contains(fragment), "{text:?}: {error}");
        }
    }

    #[test]
    fn shards_interleave() {
        let shard = Shard::new(1, 3).unwrap();
        assert_eq!(shard.select((0..10).collect()), [1, 4, 7]);
    }

    proptest! {
        #[test]
        fn shards_are_disjoint_and_their_union_is_the_batch(len in 0..200usize, count in 1..40usize) {
            let mut seen = vec![0u32; len];
            for index in 0..count {
                let shard = Shard::new(index, count).unwrap();
                let items = shard.select((0..len).collect());
                prop_assert!(items.windows(2).all(|pair| pair[0] < pair[1]));
                for item in items {
                    seen[item] += 1;
                }
            }
            prop_assert!(seen.iter().all(|&times| times == 1));
        }
    }
}
