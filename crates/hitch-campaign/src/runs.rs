//! Sets of run indices held as arithmetic progressions: what a campaign plans, flies and
//! misses, in memory that grows with the number of pieces, never with the number of runs.
//!
//! A whole campaign of 10¹² runs is one piece (`0, 1, …`); shard `i` of `n` is one piece
//! (`i, i + n, …`); a resumed campaign is the plan minus the runs that already have a row
//! (one piece per gap, so memory in the rows already on disk); an interrupted one misses a
//! few runs in flight and one tail. [`Runs::get`] finds the `k`-th run by binary search over
//! the pieces, so the runner hands out runs without ever listing them.
//!
//! ```
//! use hitch_campaign::runs::Runs;
//! let shard = Runs::progression(1, 3, 1_000_000_000_000); // shard 1 of 3 of 3·10¹² runs
//! assert_eq!(shard.len(), 1_000_000_000_000);
//! assert_eq!(shard.get(2), Some(7));
//! let todo = shard.without([1, 7]); // two runs already have rows
//! assert_eq!((todo.len(), todo.get(0), todo.get(1)), (999_999_999_998, Some(4), Some(10)));
//! assert_eq!(Runs::from_iter([1, 2, 3, 7, 9, 10]).to_string(), "1-3, 7, 9-10");
//! ```

use std::fmt;
use std::ops::Range;

/// `first, first + step, …` (`count` terms, `count >= 1`, `step >= 1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Piece {
    first: u64,
    step: u64,
    count: u64,
}

impl Piece {
    fn last(&self) -> u64 {
        self.first + (self.count - 1) * self.step
    }
    fn nth(&self, k: u64) -> u64 {
        self.first + k * self.step
    }
    /// The position of `r` in the piece, if it is a term.
    fn position(&self, r: u64) -> Option<u64> {
        (r >= self.first
            && (r - self.first).is_multiple_of(self.step)
            && (r - self.first) / self.step < self.count)
            .then(|| (r - self.first) / self.step)
    }
}

/// A sorted set of run indices (see the [module](self)).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Runs {
    pieces: Vec<Piece>,
    /// `ends[j]`: the runs in pieces `0..=j`.
    ends: Vec<u64>,
}

impl Runs {
    /// No runs.
    pub fn new() -> Self {
        Self::default()
    }

    /// The runs `range.start, …, range.end - 1`.
    pub fn range(range: Range<u64>) -> Self {
        Self::progression(range.start, 1, range.end.saturating_sub(range.start))
    }

    /// The runs `first, first + step, …` (`count` of them; `step` 0 is taken as 1).
    pub fn progression(first: u64, step: u64, count: u64) -> Self {
        let mut r = Self::new();
        r.push_progression(first, step, count);
        r
    }

    /// Add `first, first + step, …` (`count` runs) after the last run.
    ///
    /// # Panics
    /// If `first` is not after the last run (a bug in the caller: the set stays sorted).
    pub fn push_progression(&mut self, first: u64, step: u64, count: u64) {
        let step = step.max(1);
        match count {
            0 => {}
            1 => self.push(first),
            _ => {
                self.push(first);
                let last = self.pieces.last_mut().expect("just pushed");
                if last.count == 1 {
                    last.step = step;
                }
                if last.step == step {
                    last.count += count - 1;
                    *self.ends.last_mut().expect("one per piece") += count - 1;
                } else {
                    self.add(Piece { first: first + step, step, count: count - 1 });
                }
            }
        }
    }

    /// Add run `r` after the last run.
    ///
    /// # Panics
    /// If `r` is not after the last run.
    pub fn push(&mut self, r: u64) {
        let Some(last) = self.pieces.last_mut() else {
            return self.add(Piece { first: r, step: 1, count: 1 });
        };
        let end = last.last();
        assert!(r > end, "runs are added in increasing order ({r} after {end})");
        if last.count == 1 {
            last.step = r - end;
            last.count = 2;
        } else if r - end == last.step {
            last.count += 1;
        } else if last.count == 2 && r == end + 1 {
            // `a, b` then `b + 1`: keep `b, b + 1` together (reads as a range).
            last.count = 1;
            last.step = 1;
            *self.ends.last_mut().expect("one per piece") -= 1;
            return self.add(Piece { first: end, step: 1, count: 2 });
        } else {
            return self.add(Piece { first: r, step: 1, count: 1 });
        }
        *self.ends.last_mut().expect("one per piece") += 1;
    }

    fn add(&mut self, p: Piece) {
        self.ends.push(self.len() + p.count);
        self.pieces.push(p);
    }

    /// How many runs.
    pub fn len(&self) -> u64 {
        self.ends.last().copied().unwrap_or(0)
    }

    /// No runs at all.
    pub fn is_empty(&self) -> bool {
        self.pieces.is_empty()
    }

    /// The `k`-th run (from 0), by binary search over the pieces.
    pub fn get(&self, k: u64) -> Option<u64> {
        let j = self.ends.partition_point(|&e| e <= k);
        let p = self.pieces.get(j)?;
        let before = if j == 0 { 0 } else { self.ends[j - 1] };
        Some(p.nth(k - before))
    }

    /// The first run.
    pub fn first(&self) -> Option<u64> {
        self.pieces.first().map(|p| p.first)
    }

    /// Whether run `r` is in the set.
    pub fn contains(&self, r: u64) -> bool {
        let j = self.pieces.partition_point(|p| p.first <= r);
        j > 0 && self.pieces[j - 1].position(r).is_some()
    }

    /// The runs at positions `positions` (the `k`-th for every `k` in the range).
    pub fn slice(&self, positions: Range<u64>) -> Runs {
        let (a, b) = (positions.start, positions.end.min(self.len()));
        let mut out = Runs::new();
        if a >= b {
            return out;
        }
        let mut j = self.ends.partition_point(|&e| e <= a);
        let mut k = a;
        while k < b {
            let p = self.pieces[j];
            let before = if j == 0 { 0 } else { self.ends[j - 1] };
            let upto = self.ends[j].min(b);
            out.push_progression(p.nth(k - before), p.step, upto - k);
            k = upto;
            j += 1;
        }
        out
    }

    /// These runs but those in `sorted` (increasing; runs not in the set are ignored). Work in
    /// the pieces and `sorted`, memory in the pieces of the result, never in the runs.
    pub fn without(&self, sorted: impl IntoIterator<Item = u64>) -> Runs {
        let mut out = Runs::new();
        let mut skip = sorted.into_iter().peekable();
        for p in &self.pieces {
            let mut from = 0u64; // the next position of `p` still to copy
            while let Some(&r) = skip.peek() {
                if r > p.last() {
                    break;
                }
                skip.next();
                if let Some(k) = p.position(r)
                    && k >= from
                {
                    out.push_progression(p.nth(from), p.step, k - from);
                    from = k + 1;
                }
            }
            if from < p.count {
                out.push_progression(p.nth(from), p.step, p.count - from);
            }
        }
        out
    }

    /// Every run of `self` then every run of `later` (all after `self`'s last).
    ///
    /// # Panics
    /// If `later` does not start after `self`'s last run.
    pub fn then(mut self, later: &Runs) -> Runs {
        for p in &later.pieces {
            self.push_progression(p.first, p.step, p.count);
        }
        self
    }

    /// The runs in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = u64> + '_ {
        self.pieces.iter().flat_map(|p| (0..p.count).map(move |k| p.nth(k)))
    }
}

impl From<Range<u64>> for Runs {
    fn from(r: Range<u64>) -> Self {
        Runs::range(r)
    }
}

/// Any runs, in any order (sorted and deduplicated here: memory in the runs given).
impl FromIterator<u64> for Runs {
    fn from_iter<I: IntoIterator<Item = u64>>(it: I) -> Self {
        let mut v: Vec<u64> = it.into_iter().collect();
        v.sort_unstable();
        v.dedup();
        let mut out = Runs::new();
        v.into_iter().for_each(|r| out.push(r));
        out
    }
}

/// `3, 5-9, 12`, with `first-last every step` for a progression of step > 1 and over two runs
/// (as long as the pieces, not the runs).
impl fmt::Display for Runs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (j, p) in self.pieces.iter().enumerate() {
            if j > 0 {
                f.write_str(", ")?;
            }
            match (p.count, p.step) {
                (1, _) => write!(f, "{}", p.first)?,
                (2, s) if s > 1 => write!(f, "{}, {}", p.first, p.last())?,
                (_, 1) => write!(f, "{}-{}", p.first, p.last())?,
                (_, s) => write!(f, "{}-{} every {s}", p.first, p.last())?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small pseudo-random sorted set (xorshift, seeded).
    fn scattered(seed: u64, n: usize, span: u64) -> Vec<u64> {
        let mut x = seed | 1;
        let mut v: Vec<u64> = (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x % span
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    #[test]
    fn the_pieces_hold_the_same_runs_as_the_list() {
        // Against the list itself: len, get, contains, iter, slice, without, over sets built
        // run by run and by progressions.
        for seed in 1..40u64 {
            let list = scattered(seed, 60, 200);
            let runs: Runs = list.iter().copied().collect();
            assert_eq!(runs.iter().collect::<Vec<_>>(), list);
            assert_eq!(runs.len(), list.len() as u64);
            for (k, &r) in list.iter().enumerate() {
                assert_eq!(runs.get(k as u64), Some(r));
            }
            assert_eq!(runs.get(list.len() as u64), None);
            for r in 0..210 {
                assert_eq!(runs.contains(r), list.contains(&r), "{r} in {runs}");
            }
            let skip = scattered(seed + 100, 30, 220);
            let want: Vec<u64> = list.iter().copied().filter(|r| !skip.contains(r)).collect();
            assert_eq!(runs.without(skip.iter().copied()).iter().collect::<Vec<_>>(), want);
            for (a, b) in [(0, 5), (3, 17), (10, 1000), (7, 7), (50, 40)] {
                let got: Vec<u64> = runs.slice(a..b).iter().collect();
                let want: Vec<u64> =
                    list.iter().copied().skip(a as usize).take(b.saturating_sub(a) as usize).collect();
                assert_eq!(got, want, "slice {a}..{b} of {runs}");
            }
        }
    }

    #[test]
    fn a_huge_progression_stays_one_piece() {
        let all = Runs::range(0..1 << 40);
        assert_eq!((all.len(), all.pieces.len()), (1 << 40, 1));
        assert_eq!(all.get((1 << 40) - 1), Some((1 << 40) - 1));
        let shard = Runs::progression(2, 5, 1 << 38);
        let tail = shard.slice(10..1 << 38);
        assert_eq!((tail.first(), tail.len(), tail.pieces.len()), (Some(52), (1 << 38) - 10, 1));
        // The plan minus a thousand kept rows: one piece per gap, not per run.
        let kept: Vec<u64> = (0..1000).map(|k| 2 + 5 * (3 * k)).collect();
        let todo = shard.without(kept);
        assert_eq!(todo.len(), (1 << 38) - 1000);
        assert!(todo.pieces.len() <= 1001, "{}", todo.pieces.len());
        assert!(!todo.contains(2) && todo.contains(7) && !todo.contains(3));
    }

    #[test]
    fn then_joins_and_display_is_compact() {
        let a = Runs::from_iter([1, 2, 3]);
        let b = Runs::range(4..9);
        let ab = a.then(&b);
        assert_eq!((ab.to_string(), ab.pieces.len()), ("1-8".to_string(), 1));
        assert_eq!(Runs::progression(1, 3, 4).to_string(), "1-10 every 3");
        assert_eq!(Runs::new().to_string(), "");
        assert_eq!(Runs::from_iter([4, 9]).to_string(), "4, 9");
    }

    #[test]
    #[should_panic(expected = "increasing order")]
    fn runs_out_of_order_are_a_bug() {
        let mut r = Runs::range(0..10);
        r.push(5);
    }
}
