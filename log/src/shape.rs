//! The shape of a plain row: which of its bytes are digits, the others as written, and where
//! the digits of each parsed field lie. Nearly every row of a DAQ export has the shape of the
//! row before it (the same widths, signs and marks), so the reader's short way takes the shape
//! of a row it read byte by byte and checks the next rows against it eight bytes at a time,
//! reading their numbers eight digits at a time (the multiply-and-shift steps of fast-float's
//! eight-digit parse) instead of one.
//!
//! A row that has the shape is split into the same fields as the row the shape came from, its
//! fields differing only in digits; each parsed field is `[sign] digits [mark digits]` with at
//! most 15 digits, so its value is the one [`super::number::fast_field`] gives (the same
//! integer of its digits, divided once by the same power of ten) and its mark one the file's
//! mark already took. The bytewise reading and the shape's are held to the same answers by the
//! tests below and by `read_log_csv_only`.

/// The most bytes a shape covers (eight words).
const MAX_LEN: usize = 64;
/// The bytes of a row's window: every word read for a row lies inside it (a field's digits
/// begin before byte 64 and are read from two words at most 9 bytes on).
const WINDOW: usize = 96;
/// The rows of a batch, and the most values a row of one holds.
pub(crate) const BATCH: usize = 64;
pub(crate) const BATCH_SLOTS: usize = 8;
/// `b'0'` in every byte.
const ZEROS: u64 = 0x3030_3030_3030_3030;
/// The high bit of every byte.
const HIGH: u64 = 0x8080_8080_8080_8080;
/// Powers of ten that are exact in f64, for at most 15 decimals.
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];
/// Integer powers of ten, for the digits after the first eight.
const POW10_U64: [u64; 8] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];

/// Where a parsed column's value goes: its slot in a batch row, and the gain and offset that
/// make it SI (`-0.0` for the time, which has none: `x + -0.0` is `x`, signed zeros too).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Target {
    pub slot: usize,
    pub gain: f64,
    pub offset: f64,
    /// The time column's: its digits are kept too ([`super::times::Times`]).
    pub time: bool,
}

/// Where a parsed field's digits lie, relative to where the row's reading began.
#[derive(Debug, Clone, Copy)]
struct Digits {
    /// Its target (`slot · BATCH`), with the field's sign in the gain (`(-v)·g` is `v·(-g)`
    /// exactly); whether its value may not be finite (a gain so large that the digits' number
    /// times it may overflow), which is then checked.
    slot: usize,
    gain: f64,
    offset: f64,
    may_overflow: bool,
    /// Its values increase with its digits (the gain is above 0 and of a normal size).
    increasing: bool,
    /// The time's field: its digits (with the sign) and decimals go to the batch too.
    time: bool,
    negative: bool,
    decimals: u8,
    /// The first digit (after any sign).
    at: usize,
    /// Bytes 0xFF for the digits before the mark in the first word of the field's digits
    /// (those after it are one byte on, taken from the word one byte later), and the same for
    /// the second word (digits 9 to 15), when there is one.
    before_mark: [u64; 2],
    /// The left shift that puts the last word's digits at its top (zeros before them).
    shift: u32,
    /// `10^(digits in the second word)`, 0 without a second word.
    second_scale: u64,
    /// `10^decimals`.
    divisor: f64,
}

/// A row's shape; [`RowShape::read_rows`] reads rows of this shape.
#[derive(Debug, Default)]
pub(crate) struct RowShape {
    /// Bytes from where the row's reading begins to after its line break; 0: no shape.
    len: usize,
    /// The line breaks of empty lines before the row.
    lead: usize,
    words: usize,
    /// Per word: 0xFF for each byte that is not a digit, and those bytes.
    fixed: [u64; 8],
    bytes: [u64; 8],
    /// Per word: the high bit of each digit of a column that is not parsed.
    skipped_digits: [u64; 8],
    check_skipped: bool,
    fields: Vec<Digits>,
    /// The time field's slot (`slot · BATCH`), if it has one.
    time_slot: usize,
    /// No field's value may overflow, and the time's (if any) increases with its digits: the
    /// values are then made once the rows are read, a batch at a time, and the times checked
    /// to increase by their digits.
    deferred: bool,
    /// Rows read with this shape.
    pub hits: usize,
}

/// The eight bytes at `i` (at most 88) of a row's window.
#[inline(always)]
fn window_word(window: &[u8; WINDOW], i: usize) -> u64 {
    let i = i.min(WINDOW - 8);
    match window.get(i..i + 8) {
        Some(s) => u64::from_le_bytes(s.try_into().unwrap_or([0; 8])),
        None => 0,
    }
}

/// The high bit of each byte of `w` that is an ASCII digit (no carry between bytes: the high
/// bits of `ge` say `b & 0x7F >= b'0'`, of `gt` that `b & 0x7F > b'9'`).
#[inline(always)]
fn digit_bits(w: u64) -> u64 {
    let ge = (w | HIGH).wrapping_sub(ZEROS);
    let gt = (w & !HIGH).wrapping_add(0x4646_4646_4646_4646);
    ge & !gt & !w & HIGH
}

/// Eight digit values (0–9, the first in the lowest byte) as the number they write.
#[inline(always)]
fn eight_digits(v: u64) -> u64 {
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    let lo = (v & 0x0000_00FF_0000_00FF).wrapping_mul(100 + (1_000_000 << 32));
    let hi = ((v >> 16) & 0x0000_00FF_0000_00FF).wrapping_mul(1 + (10_000 << 32));
    // The sum's bits from 32 are the number (below 10^8 < 2^32); those past 64 wrapped away.
    lo.wrapping_add(hi) >> 32
}

/// The digit values of a word of digits with the mark removed: the bytes of `a` below the mark
/// and those of `b` (the word one byte on) from it, less `b'0'`; and, in the high bit of a
/// byte (the other bits are noise: mask with [`HIGH`]), whether it was not a digit. `shift`
/// drops what is past the digits.
#[inline(always)]
fn squeezed(a: u64, b: u64, before_mark: u64, shift: u32) -> (u64, u64) {
    // A borrow out of a byte that is not a digit reaches only higher bytes; that byte itself
    // shows as a value of 0xD0 or more, which the check catches (as it catches 10–0xCF).
    let d = (b ^ ((a ^ b) & before_mark)).wrapping_sub(ZEROS) << shift;
    (d, d.wrapping_add(0x7676_7676_7676_7676) | d)
}

/// The value of digits `m` of field `f`: exact (m < 10^15 < 2^53), then the one division that
/// rounds correctly, as fast_field's, then the gain (with the field's sign) and offset.
#[inline(always)]
fn value(m: u64, f: &Digits) -> f64 {
    (m as i64) as f64 / f.divisor * f.gain + f.offset
}

/// 2^52: `f64::from_bits(m | TWO52_BITS) - TWO52` is `m` for `m < 2^52`.
const TWO52: f64 = 4_503_599_627_370_496.0;
const TWO52_BITS: u64 = 0x4330_0000_0000_0000;

/// A low mask of `n` bytes (n ≤ 8).
fn low_bytes(n: usize) -> u64 {
    match n {
        0 => 0,
        8.. => !0,
        n => (1u64 << (8 * n)) - 1,
    }
}

impl RowShape {
    /// Whether there is a shape to read with.
    #[inline]
    pub fn is_set(&self) -> bool {
        self.len > 0
    }

    /// Take the shape of the row read from `pos` of `data` to `next` (after its line break),
    /// whose fields are `need.len()` long and split at `delim`; `false` (no shape) when it is
    /// too long or a parsed field is not a plain decimal of at most 15 digits.
    pub fn take(
        &mut self,
        data: &[u8],
        pos: usize,
        next: usize,
        need: &[bool],
        targets: &[Option<Target>],
        delim: u8,
    ) -> bool {
        self.len = 0;
        self.hits = 0;
        let Some(row) = data.get(pos..next) else {
            return false;
        };
        // A row of this shape ends where this one does: at a line break.
        if row.len() > MAX_LEN || !matches!(row.last(), Some(b'\n' | b'\r')) {
            return false;
        }
        self.words = row.len().div_ceil(8);
        self.fixed = [0; 8];
        self.bytes = [0; 8];
        self.skipped_digits = [0; 8];
        self.fields.clear();
        let lead = row
            .iter()
            .position(|&b| b != b'\n' && b != b'\r')
            .unwrap_or(row.len());
        let mut start = lead;
        for (column, &parsed) in need.iter().enumerate() {
            let rest = row.get(start..).unwrap_or(&[]);
            let len = rest
                .iter()
                .position(|&b| b == delim || b == b'\n' || b == b'\r')
                .unwrap_or(rest.len());
            let field = rest.get(..len).unwrap_or(&[]);
            if parsed {
                let Some(Some(target)) = targets.get(column) else {
                    return false;
                };
                match Self::digits(field, start, target) {
                    Some(d) => self.fields.push(d),
                    None => return false,
                }
            } else {
                for (i, b) in field.iter().enumerate() {
                    if b.is_ascii_digit() {
                        let at = start + i;
                        self.skipped_digits[at / 8] |= 0x80 << (8 * (at % 8));
                    }
                }
            }
            start += len + 1;
        }
        if start != row.len() {
            return false;
        }
        for (at, &b) in row.iter().enumerate() {
            if !b.is_ascii_digit() {
                self.fixed[at / 8] |= 0xFF << (8 * (at % 8));
                self.bytes[at / 8] |= u64::from(b) << (8 * (at % 8));
            }
        }
        self.check_skipped = self.skipped_digits.iter().any(|&w| w != 0);
        self.time_slot = self.fields.iter().find(|f| f.time).map_or(0, |f| f.slot);
        // The time's value too, when its digits order the times (then checked as integers).
        self.deferred = self
            .fields
            .iter()
            .all(|f| !f.may_overflow && (!f.time || f.increasing));
        self.lead = lead;
        self.len = row.len();
        true
    }

    /// Where the digits of `field` (a plain decimal, at `start` of the row) lie.
    fn digits(field: &[u8], start: usize, target: &Target) -> Option<Digits> {
        let (sign, body, at) = match field.first() {
            Some(b'-') => (1u64 << 63, field.get(1..)?, start + 1),
            Some(b'+') => (0, field.get(1..)?, start + 1),
            _ => (0, field, start),
        };
        if at >= MAX_LEN || target.slot >= BATCH_SLOTS {
            return None;
        }
        let before = body.iter().take_while(|b| b.is_ascii_digit()).count();
        let decimals = match body.get(before) {
            None => 0,
            Some(b'.' | b',') => {
                let after = body.get(before + 1..)?;
                if !after.iter().all(u8::is_ascii_digit) {
                    return None;
                }
                after.len()
            }
            Some(_) => return None,
        };
        let n = before + decimals;
        if n == 0 || n > 15 {
            return None;
        }
        let last = if n > 8 { n - 8 } else { n };
        // |value| < 10^n·|gain|·(1 + ε) + |offset|·(1 + ε): finite when twice the bound is.
        let bound = POW10.get(n)? * target.gain.abs() * 2.0 + target.offset.abs() * 2.0;
        Some(Digits {
            may_overflow: !(bound < f64::MAX),
            increasing: target.gain > 1e-250,
            time: target.time,
            negative: sign != 0,
            decimals: u8::try_from(decimals).ok()?,
            slot: target.slot * BATCH,
            gain: f64::from_bits(target.gain.to_bits() ^ sign),
            offset: target.offset,
            at,
            before_mark: [low_bytes(before), low_bytes(before.saturating_sub(8))],
            shift: 64 - 8 * last as u32,
            second_scale: if n > 8 { *POW10_U64.get(n - 8)? } else { 0 },
            divisor: *POW10.get(decimals)?,
        })
    }

    /// The bytes from where a row's reading begins to where it begins (the empty lines).
    #[inline]
    pub fn lead(&self) -> usize {
        self.lead
    }

    /// The bytes from where a row's reading begins to after its line break.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Rows of this shape from `*pos` on into a batch (`values[slot * BATCH + row]`, from row
    /// `*row`), each its parsed columns' values made SI by their targets, while they come, the
    /// batch is not full and fewer than `limit` are read. With a time slot, each row's time
    /// must be after the last (`*prev_t`, then `*before_t` the one before it). A row that is
    /// not of the shape, or has a value that is not finite or a time that is not after the
    /// last, ends the rows, left as it was. Returns the rows read, `*pos` and `*row` past them.
    #[allow(clippy::too_many_arguments)]
    pub fn read_rows(
        &self,
        data: &[u8],
        pos: &mut usize,
        values: &mut [f64; BATCH * BATCH_SLOTS],
        time_digits: &mut [i64; BATCH],
        time_decimals: &mut [u8; BATCH],
        row: &mut usize,
        time_slot: Option<usize>,
        prev_t: &mut f64,
        before_t: &mut f64,
        limit: usize,
    ) -> usize {
        let (mut p, mut r, mut prev, mut before) = (*pos, *row, *prev_t, *before_t);
        let first_row = r;
        let mut count = 0;
        let words = self.words.min(8);
        let deferred = self.deferred;
        // The last row's time digits, once a row of this shape was read here: a time of this
        // shape is after it when its digits are more (the same decimals and sign; a digit's
        // step, 10^-d of at most 10^15, moves the quotient and then the product with a gain
        // of a normal size by several ulps). The first row's time is compared as a number.
        let mut last_digits: Option<i64> = None;
        while r < BATCH && count < limit && self.len > 0 {
            let Some(window) = data.get(p..p.saturating_add(WINDOW)) else {
                break;
            };
            let Ok(window) = <&[u8; WINDOW]>::try_from(window) else {
                break;
            };
            let mut bad = 0u64;
            for k in 0..words {
                let w = window_word(window, 8 * k);
                bad |= (w & self.fixed[k]) ^ self.bytes[k];
                if self.check_skipped {
                    bad |= (digit_bits(w) & self.skipped_digits[k]) ^ self.skipped_digits[k];
                }
            }
            let mut not_digits = 0u64;
            let mut finite = true;
            let mut later = true;
            let mut row_digits = 0i64;
            for f in &self.fields {
                let at = f.at & (MAX_LEN - 1);
                let (d, b) = squeezed(
                    window_word(window, at),
                    window_word(window, at + 1),
                    f.before_mark[0],
                    if f.second_scale == 0 { f.shift } else { 0 },
                );
                not_digits |= b;
                let mut m = eight_digits(d);
                if f.second_scale != 0 {
                    let (d, b) = squeezed(
                        window_word(window, at + 8),
                        window_word(window, at + 9),
                        f.before_mark[1],
                        f.shift,
                    );
                    not_digits |= b;
                    m = m * f.second_scale + eight_digits(d);
                }
                let at = (f.slot + r) & (BATCH * BATCH_SLOTS - 1);
                if f.time {
                    // A negative zero is no signed integer: such a row is read byte by byte.
                    bad |= u64::from(f.negative && m == 0);
                    row_digits = if f.negative { -(m as i64) } else { m as i64 };
                    time_digits[r & (BATCH - 1)] = row_digits;
                    time_decimals[r & (BATCH - 1)] = f.decimals;
                }
                if deferred {
                    // m < 10^15 < 2^52: its value is made below.
                    values[at] = f64::from_bits(m | TWO52_BITS);
                    if f.time {
                        later = match last_digits {
                            Some(last) => row_digits > last,
                            None => value(m, f) > prev,
                        };
                    }
                    continue;
                }
                let v = value(m, f);
                if f.may_overflow {
                    finite &= v.is_finite();
                }
                values[at] = v;
                if f.time {
                    later = v > prev;
                }
            }
            if bad != 0 || not_digits & HIGH != 0 || !finite || !later {
                break;
            }
            if time_slot.is_some() {
                if deferred {
                    last_digits = Some(row_digits);
                } else {
                    let t = values[(self.time_slot + r) & (BATCH * BATCH_SLOTS - 1)];
                    (before, prev) = (prev, t);
                }
            }
            r += 1;
            count += 1;
            p += self.len;
        }
        if deferred {
            // The values of the rows read, as `value` makes them.
            for f in &self.fields {
                let from = (f.slot + first_row).min(BATCH * BATCH_SLOTS);
                let to = (f.slot + r).min(BATCH * BATCH_SLOTS);
                if let Some(column) = values.get_mut(from..to) {
                    let (divisor, gain, offset) = (f.divisor, f.gain, f.offset);
                    for v in column {
                        *v = (*v - TWO52) / divisor * gain + offset;
                    }
                }
            }
            if time_slot.is_some() && count > 0 {
                let at = |r: usize| values[(self.time_slot + r) & (BATCH * BATCH_SLOTS - 1)];
                before = if count > 1 { at(r - 2) } else { prev };
                prev = at(r - 1);
            }
        }
        (*pos, *row, *prev_t, *before_t) = (p, r, prev, before);
        count
    }
}

#[cfg(test)]
mod tests {
    use super::super::number::{DecimalMark, accept_mark, fast_field};
    use super::*;

    /// The row read byte by byte: its fields' values (parsed columns) as fast_field reads them.
    fn bytewise(row: &[u8], need: &[bool], delim: u8) -> Option<Vec<f64>> {
        let mut p = row.iter().position(|&b| b != b'\n' && b != b'\r')?;
        let mut out = Vec::new();
        for (c, &parsed) in need.iter().enumerate() {
            let rest = row.get(p..)?;
            let len = rest
                .iter()
                .position(|&b| b == delim || b == b'\n' || b == b'\r' || b == b'"')?;
            if rest.get(len) == Some(&b'"') {
                return None;
            }
            if parsed {
                let (v, _, l) = fast_field(rest, delim)?;
                if l != len {
                    return None;
                }
                out.push(v);
            }
            p += len;
            let end = row.get(p)?;
            if c + 1 < need.len() {
                if *end != delim {
                    return None;
                }
            } else if *end != b'\n' && *end != b'\r' {
                return None;
            }
            p += 1;
        }
        (p == row.len()).then_some(out)
    }

    fn padded(row: &[u8]) -> Vec<u8> {
        let mut d = row.to_vec();
        d.extend_from_slice(&[b'7'; WINDOW]);
        d
    }

    /// Targets that keep the values as they are, a slot per parsed column in order.
    fn as_read(need: &[bool]) -> Vec<Option<Target>> {
        let mut slot = 0;
        need.iter()
            .map(|&n| {
                n.then(|| {
                    slot += 1;
                    Target {
                        slot: slot - 1,
                        gain: 1.0,
                        offset: -0.0,
                        time: false,
                    }
                })
            })
            .collect()
    }

    fn take(shape: &mut RowShape, data: &[u8], len: usize, need: &[bool], delim: u8) -> bool {
        shape.take(data, 0, len, need, &as_read(need), delim)
    }

    /// The parsed values of the row at the start of `data`, if it has the shape.
    fn read(shape: &RowShape, data: &[u8]) -> Option<Vec<f64>> {
        let mut values = [f64::NAN; BATCH * BATCH_SLOTS];
        let (mut pos, mut row) = (0, 0);
        let (mut prev, mut before) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let read = shape.read_rows(
            data,
            &mut pos,
            &mut values,
            &mut [0; BATCH],
            &mut [0; BATCH],
            &mut row,
            None,
            &mut prev,
            &mut before,
            1,
        );
        (read == 1).then(|| {
            assert_eq!((pos, row), (shape.len(), 1));
            (0..shape.fields.len())
                .map(|slot| values[slot * BATCH])
                .collect()
        })
    }

    #[test]
    fn a_row_of_the_shape_reads_as_byte_by_byte() {
        let need = [true, true, false, true];
        let shapes: &[&[u8]] = &[
            b"12.345600,470.61,x1,9.8547\n",
            b"\n0.5,-3,7,+2.25\r",
            b"123456789.123456,-0.000001,0,1.\n",
            b"1,2,3,.5\n",
        ];
        let mut shape = RowShape::default();
        for template in shapes {
            let data = padded(template);
            assert!(
                take(&mut shape, &data, template.len(), &need, b','),
                "{template:?}"
            );
            // Every row the same but for its digits: each digit replaced in turn by the others,
            // and each byte by a few bytes that are not digits.
            for at in 0..template.len() {
                for b in [
                    b'0', b'5', b'9', b'.', b',', b'-', b' ', b'e', b'\n', b'"', 0xC3,
                ] {
                    let mut row = template.to_vec();
                    row[at] = b;
                    let data = padded(&row);
                    let want = bytewise(&row, &need, b',');
                    if let Some(got) = read(&shape, &data) {
                        let want = want.unwrap_or_else(|| panic!("{row:?} read, not bytewise"));
                        assert_eq!(
                            got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                            "{:?}",
                            String::from_utf8_lossy(&row)
                        );
                    } else {
                        // Not of the shape: a byte that is not a digit moved, or one that was
                        // a digit is not.
                        let same = row
                            .iter()
                            .zip(template.iter())
                            .all(|(a, b)| a == b || (a.is_ascii_digit() && b.is_ascii_digit()));
                        assert!(!same, "{:?} not read", String::from_utf8_lossy(&row));
                    }
                }
            }
        }
    }

    #[test]
    fn no_shape_for_what_fast_field_does_not_read() {
        let mut shape = RowShape::default();
        for row in [
            &b"1e3,2\n"[..],
            b"1234567890123456,2\n",
            b" 1,2\n",
            b"1 ,2\n",
            b"-,2\n",
            b".,2\n",
            b"1.2.3,2\n",
            b"nan,2\n",
        ] {
            let data = padded(row);
            assert!(
                !take(&mut shape, &data, row.len(), &[true, true], b','),
                "{row:?}"
            );
        }
        // A column not parsed may hold anything but the delimiter.
        let row = b"1,a b.c,2\n";
        let data = padded(row);
        assert!(take(
            &mut shape,
            &data,
            row.len(),
            &[true, false, true],
            b','
        ));
        assert_eq!(read(&shape, &data), Some(vec![1.0, 2.0]));
    }

    #[test]
    fn rows_of_the_shape_are_read_while_their_times_increase() {
        // Time (ms, to seconds), then a channel with a gain and an offset.
        let need = [true, true];
        let targets = [
            Some(Target {
                slot: 1,
                gain: 1e-3,
                offset: -0.0,
                time: true,
            }),
            Some(Target {
                slot: 0,
                gain: 2.5,
                offset: 1.0,
                time: false,
            }),
        ];
        let rows = b"10.5,1.25\n11.5,2.50\n12.0,3.75\n12.0,4.00\n13.5,5.00\n";
        let data = padded(rows);
        let mut shape = RowShape::default();
        assert!(shape.take(&data, 0, 10, &need, &targets, b','));
        for prev in [f64::NEG_INFINITY, 0.0105, 0.0115] {
            let mut values = [f64::NAN; BATCH * BATCH_SLOTS];
            let (mut digits, mut decimals) = ([0; BATCH], [0; BATCH]);
            let (mut pos, mut row) = (0, 0);
            let (mut last, mut before) = (prev, prev);
            let read = shape.read_rows(
                &data,
                &mut pos,
                &mut values,
                &mut digits,
                &mut decimals,
                &mut row,
                Some(1),
                &mut last,
                &mut before,
                10,
            );
            // The repeated 12.0 ends the rows (and 10.5 is not after 11.5).
            let want = if prev < 0.0105 { 3 } else { 0 };
            assert_eq!(read, want, "after {prev}");
            if read == 3 {
                assert_eq!(pos, 30);
                assert_eq!(&values[BATCH..BATCH + 3], &[10.5e-3, 11.5e-3, 12.0e-3]);
                assert_eq!(
                    &values[..3],
                    &[1.25 * 2.5 + 1.0, 2.5 * 2.5 + 1.0, 3.75 * 2.5 + 1.0]
                );
                assert_eq!((last, before), (12.0e-3, 11.5e-3));
                assert_eq!(
                    (&digits[..3], &decimals[..3]),
                    (&[105, 115, 120][..], &[1, 1, 1][..])
                );
            }
        }
    }

    #[test]
    fn the_marks_of_a_shape_are_those_its_row_had() {
        // A `;` file with decimal commas: the shape keeps the commas as they were.
        let row = b"0,5;-12,25;3\n";
        let data = padded(row);
        let mut shape = RowShape::default();
        assert!(take(
            &mut shape,
            &data,
            row.len(),
            &[true, true, true],
            b';'
        ));
        let other = padded(b"0.5;-12,25;3\n");
        assert_eq!(read(&shape, &other), None);
        let next = padded(b"9,9;-99,99;9\n");
        assert_eq!(read(&shape, &next), Some(vec![9.9, -99.99, 9.0]));
        let mut mark = DecimalMark::Comma;
        assert!(accept_mark(b',', &mut mark).is_ok());
    }
}
