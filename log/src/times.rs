//! The time column of the block read, kept compact while the rows are read, and the counts of
//! its steps that give their median without the column.
//!
//! A row read by its shape gives its time as digits (an integer and its decimals); the next
//! row's digits are nearly always the same small step on (100 for `12.345600` to `12.345700`),
//! kept as runs of one step. The time is then what those digits make, as the shape made it
//! (`±m / 10^d · gain`, one division). Other times are kept as they are. So a 60 s log at
//! 10 kHz keeps a few runs rather than 4.8 MB of times, which a reader at memory speed notices
//! (every fresh page costs a fault).
//!
//! The median step (for the sample interval) is counted as the rows come: a sample of steps
//! taken from the file before the pass brackets the median between two values, and the pass
//! counts the steps below, at and above them and keeps the few between. When the bracket holds
//! the median, it is the one `select_nth_unstable_by` finds among all steps; when it does not
//! (or there was no bracket), the times are written out and the median selected among them.

use super::timing::Steps;

/// A row whose time is not a step of digits from the row before: the next of `exact`.
const EXACT: u16 = u16::MAX;
/// No digits for a row's time (it is kept exactly).
pub(crate) const NO_DIGITS: u8 = u8::MAX;
/// Powers of ten that are exact in f64, as the row shapes divide by.
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// The time of signed digits `m` with `decimals`, as a row shape computes it.
#[inline(always)]
fn value(m: i64, decimals: u8, gain: f64) -> f64 {
    let scale = POW10[usize::from(decimals) & 15];
    let gain = if m < 0 { -gain } else { gain };
    (m.unsigned_abs() as i64) as f64 / scale * gain + -0.0
}

/// Counts of steps against a bracket `[lo, hi]` (positive steps as their bits, which order as
/// they do), and the steps strictly between.
#[derive(Debug)]
struct Bracket {
    lo: u64,
    hi: u64,
    below: usize,
    at_lo: usize,
    above: usize,
    inside: Vec<u64>,
    /// At most this many steps inside; more and the counts are given up.
    cap: usize,
    given_up: bool,
}

/// The extremes of steps. The times are finite (each was checked as it was read), so no step
/// is NaN; when the shortest is above 0 all are, and they compare as their bits do (and as
/// `total_cmp` does).
struct Tally {
    min: f64,
    max: f64,
}

impl Tally {
    #[inline(always)]
    fn extremes(&mut self, steps: impl Iterator<Item = f64>) {
        let (mut min, mut max) = (self.min, self.max);
        for s in steps {
            min = if s < min { s } else { min };
            max = if s > max { s } else { max };
        }
        (self.min, self.max) = (min, max);
    }

    /// The extremes, and the steps counted against the bracket.
    #[inline(always)]
    fn bracketed(&mut self, b: &mut Bracket, steps: impl Iterator<Item = f64> + Clone) {
        let (lo, hi) = (f64::from_bits(b.lo), f64::from_bits(b.hi));
        let (mut min, mut max) = (self.min, self.max);
        let (mut n, mut below, mut at_lo) = (0usize, 0usize, 0usize);
        if b.lo == b.hi {
            // Nothing between the ends: the rest are above.
            for s in steps {
                min = if s < min { s } else { min };
                max = if s > max { s } else { max };
                n += 1;
                below += usize::from(s < lo);
                at_lo += usize::from(s == lo);
            }
            (self.min, self.max) = (min, max);
            b.below += below;
            b.at_lo += at_lo;
            b.above += n - below - at_lo;
            return;
        }
        let (mut above, mut inside) = (0usize, 0usize);
        for s in steps.clone() {
            min = if s < min { s } else { min };
            max = if s > max { s } else { max };
            below += usize::from(s < lo);
            at_lo += usize::from(s == lo);
            above += usize::from(s > hi);
            inside += usize::from(lo < s && s < hi);
        }
        (self.min, self.max) = (min, max);
        b.below += below;
        b.at_lo += at_lo;
        b.above += above;
        if inside > 0 {
            if b.inside.len() + inside > b.cap {
                b.given_up = true;
            } else {
                b.inside
                    .extend(steps.filter(|&s| lo < s && s < hi).map(f64::to_bits));
            }
        }
    }
}

/// A time column.
#[derive(Debug)]
pub(crate) struct Times {
    len: usize,
    first: f64,
    last: f64,
    gain: f64,
    /// The rows in runs of one step of digits each (1 to 0xFFFE; [`EXACT`]: a run of exact
    /// rows), with the run's length: a log sampled at a constant rate and printed with enough
    /// digits is one run.
    runs: Vec<(u16, u32)>,
    exact: Vec<f64>,
    /// Exact rows that later rows step from: the index into `exact`, their digits and decimals.
    anchors: Vec<(usize, i64, u8)>,
    /// The last row's digits and decimals (decimals [`NO_DIGITS`]: none).
    digits: i64,
    decimals: u8,
    /// The shortest and longest step.
    min: f64,
    max: f64,
    bracket: Option<Bracket>,
}

impl Times {
    /// An empty column of times read with `gain` (seconds per unit of the digits' numbers),
    /// with a bracket for the median step if the sample gave one, for about `rows` rows.
    pub fn new(gain: f64, bracket: Option<(u64, u64)>, rows: usize) -> Self {
        Times {
            len: 0,
            first: f64::NAN,
            last: f64::NAN,
            gain,
            runs: Vec::new(),
            exact: Vec::new(),
            anchors: Vec::new(),
            digits: 0,
            decimals: NO_DIGITS,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            bracket: bracket.map(|(lo, hi)| Bracket {
                lo,
                hi,
                below: 0,
                at_lo: 0,
                above: 0,
                inside: Vec::new(),
                cap: rows / 4 + 16,
                given_up: false,
            }),
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn first(&self) -> f64 {
        self.first
    }

    pub fn last(&self) -> f64 {
        self.last
    }

    /// A row's time, kept exactly.
    pub fn push(&mut self, t: f64) {
        if self.len == 0 {
            self.first = t;
        } else {
            self.count_steps(self.last, &[t]);
        }
        self.last = t;
        self.push_one(t, 0, NO_DIGITS);
    }

    /// Rows' times `ts`, with their digits and decimals where a shape read them (decimals
    /// [`NO_DIGITS`] where not); `ts[i]` is then `value(digits[i], decimals[i])`.
    pub fn extend(&mut self, ts: &[f64], digits: &[i64], decimals: &[u8]) {
        let (Some(&t0), Some(&t_last)) = (ts.first(), ts.last()) else {
            return;
        };
        if self.len == 0 {
            self.first = t0;
        } else {
            self.count_steps(self.last, ts.get(..1).unwrap_or(&[]));
        }
        self.count_steps(t0, ts.get(1..).unwrap_or(&[]));
        self.last = t_last;

        // The times, as steps of digits where they are: a chunk of rows at once when each is
        // the last run's step on from the row before.
        const CHUNK: usize = 64;
        let n = ts.len().min(digits.len()).min(decimals.len());
        let mut from = 0;
        while from < n {
            let to = (from + CHUNK).min(n);
            let run = match self.runs.last() {
                Some(&(step, len)) if step != EXACT && len < u32::MAX - CHUNK as u32 => {
                    i64::from(step)
                }
                _ => 0,
            };
            let (mut last_digits, mut last_decimals) = (self.digits, self.decimals);
            let mut all = run != 0;
            for (&m, &d) in digits
                .get(from..to)
                .unwrap_or(&[])
                .iter()
                .zip(decimals.get(from..to).unwrap_or(&[]))
            {
                all &= d == last_decimals && m.wrapping_sub(last_digits) == run;
                (last_digits, last_decimals) = (m, d);
            }
            if all && let Some(last) = self.runs.last_mut() {
                // The decimals are those of a run of steps: not NO_DIGITS.
                last.1 += (to - from) as u32;
                self.len += to - from;
                (self.digits, self.decimals) = (last_digits, last_decimals);
            } else {
                for i in from..to {
                    let (t, m, d) = (ts[i], digits[i], decimals[i]);
                    self.push_one(t, m, d);
                }
            }
            from = to;
        }
    }

    /// One row's time (see [`Times::extend`]).
    fn push_one(&mut self, t: f64, m: i64, d: u8) {
        let step = m.wrapping_sub(self.digits);
        let code = if d != NO_DIGITS && d == self.decimals && step > 0 && step < i64::from(EXACT) {
            step as u16
        } else {
            if d != NO_DIGITS {
                self.anchors.push((self.exact.len(), m, d));
            }
            self.exact.push(t);
            EXACT
        };
        match self.runs.last_mut() {
            Some((c, len)) if *c == code && *len < u32::MAX => *len += 1,
            _ => self.runs.push((code, 1)),
        }
        (self.digits, self.decimals) = (m, d);
        self.len += 1;
    }

    /// Count the steps from `prev` through `ts`: their extremes, whether all are above 0 (and
    /// no NaN), and the bracket's counts.
    fn count_steps(&mut self, prev: f64, ts: &[f64]) {
        let Some(&first) = ts.first() else {
            return;
        };
        let mut tally = Tally {
            min: self.min,
            max: self.max,
        };
        let bracket = self.bracket.as_mut().filter(|b| !b.given_up);
        match bracket {
            Some(b) => {
                tally.bracketed(b, std::iter::once(first - prev));
                tally.bracketed(b, ts.iter().zip(ts.iter().skip(1)).map(|(a, b)| b - a));
            }
            None => {
                tally.extremes(std::iter::once(first - prev));
                tally.extremes(ts.iter().zip(ts.iter().skip(1)).map(|(a, b)| b - a));
            }
        }
        (self.min, self.max) = (tally.min, tally.max);
    }

    /// The steps' median, shortest and longest when the counts give them: the bracket held the
    /// median and every step is above 0 (the times increase). `None`: [`Steps::of`] the
    /// [`Times::values`].
    pub fn steps(&self) -> Option<Steps> {
        let b = self.bracket.as_ref()?;
        let n = self.len.checked_sub(1)?;
        // Every step above 0 (the times increase), so that they order as their bits do.
        if b.given_up || !(self.min > 0.0) || n == 0 {
            return None;
        }
        let kept = b.inside.len();
        let at_hi = n.checked_sub(b.below + b.at_lo + kept + b.above)?;
        // The ends one value: all of them counted at `lo`.
        if b.lo == b.hi && at_hi != 0 {
            return None;
        }
        let mid = n / 2;
        let median = if mid < b.below {
            return None;
        } else if mid < b.below + b.at_lo {
            b.lo
        } else if mid < b.below + b.at_lo + kept {
            let mut inside = b.inside.clone();
            *inside.select_nth_unstable(mid - b.below - b.at_lo).1
        } else if mid < b.below + b.at_lo + kept + at_hi {
            b.hi
        } else {
            return None;
        };
        Some(Steps {
            median: f64::from_bits(median),
            min: self.min,
            max: self.max,
        })
    }

    /// Every time, in order.
    pub fn values(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len);
        let (mut exact, mut anchors) = (self.exact.iter(), self.anchors.iter().peekable());
        let (mut m, mut d) = (0i64, NO_DIGITS);
        for &(code, len) in &self.runs {
            for _ in 0..len {
                let t = if code == EXACT {
                    let at = self.exact.len() - exact.len();
                    match anchors.next_if(|a| a.0 == at) {
                        Some(&(_, digits, decimals)) => (m, d) = (digits, decimals),
                        None => d = NO_DIGITS,
                    }
                    exact.next().copied().unwrap_or(f64::NAN)
                } else {
                    m += i64::from(code);
                    debug_assert!(d != NO_DIGITS, "a step from no digits");
                    value(m, d, self.gain)
                };
                out.push(t);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_times_are_those_pushed() {
        let gain = 1e-3;
        let mut times = Times::new(gain, None, 100);
        let mut want = Vec::new();
        // Exact rows, then rows of digits (a step each, a jump, new decimals, a negative
        // zero), then exact again.
        for t in [-5.0, -4.5] {
            times.push(t);
            want.push(t);
        }
        let rows: [(i64, u8); 9] = [
            (-300, 2),
            (-200, 2),
            (-100, 2),
            (0, 2),
            (100, 2),
            (100_000, 2),
            (100_100, 2),
            (1_001_010, 3),
            (1_001_020, 3),
        ];
        let ts: Vec<f64> = rows.iter().map(|&(m, d)| value(m, d, gain)).collect();
        let (ms, ds): (Vec<i64>, Vec<u8>) = rows.iter().copied().unzip();
        times.extend(&ts[..4], &ms[..4], &ds[..4]);
        times.extend(&ts[4..], &ms[4..], &ds[4..]);
        want.extend(&ts);
        times.push(1e6);
        want.push(1e6);
        let got = times.values();
        assert_eq!(
            got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!((times.len(), times.first(), times.last()), (12, -5.0, 1e6));
        // Runs: two exact, (-300, 2) exact (no digits before it), three steps of 100, 0 to
        // 100 (one more), the jump exact, a step of 100, new decimals exact, a step of 10,
        // then the last exact.
        assert_eq!(
            times.runs,
            [
                (EXACT, 3),
                (100, 4),
                (EXACT, 1),
                (100, 1),
                (EXACT, 1),
                (10, 1),
                (EXACT, 1)
            ]
        );
        assert_eq!(times.exact.len(), 2 + 3 + 1);
    }

    #[test]
    fn the_counted_median_is_the_selected_one() {
        let n = 20_000;
        let mut t = 0.0_f64;
        let mut all: Vec<f64> = Vec::new();
        for i in 0..n {
            t += match i % 7 {
                0 => 0.8e-3,
                1 | 2 => 1e-3,
                3 => 1.05e-3,
                4 => 0.95e-3,
                _ => 1.2e-3,
            };
            all.push(t);
        }
        let mut sorted: Vec<u64> = all.windows(2).map(|w| (w[1] - w[0]).to_bits()).collect();
        sorted.sort_unstable();
        let mid = sorted.len() / 2;
        let want = Steps::of(&all);
        // Around the median, at it, and beside it.
        for (lo, hi, holds) in [
            (sorted[mid - n / 100], sorted[mid + n / 100], true),
            (sorted[mid], sorted[mid], true),
            (sorted[n - 10], sorted[n - 5], false),
        ] {
            // Batches of rows of both parities, and rows one by one.
            for size in [64, 7, 1] {
                let mut times = Times::new(1.0, Some((lo, hi)), n);
                for chunk in all.chunks(size) {
                    times.extend(chunk, &vec![0; chunk.len()], &vec![NO_DIGITS; chunk.len()]);
                }
                assert_eq!(times.steps(), holds.then_some(want), "batches of {size}");
                assert_eq!(times.values(), all);
            }
        }
    }
}
