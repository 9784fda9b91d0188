//! Numbers from the bytes of one field, without allocating: a fast path for plain decimals
//! (`-12.345`, `3,5`) that is exact (Clinger's fast path, which is also the first thing a
//! general parser tries), and the `fast-float2` crate (Eisel–Lemire, with a big-decimal
//! fallback: correctly rounded) for the rest: exponents, 16 or more significant digits, `NaN`.
//! [`fast_field`] reads a plain decimal straight from a line, ended by the delimiter, so the
//! reader's short way finds the field's end while it parses it.

/// The decimal mark of a file. `Unknown` until the first number with a fraction decides it
/// (only in `;` and tab files: with `,` as delimiter it is always a point).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DecimalMark {
    Point,
    Comma,
    Unknown,
}

/// Why a field is not a number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NumberError {
    /// Nothing but spaces.
    Empty,
    /// Anything else, including the other decimal mark than the file's.
    Invalid,
}

/// Powers of ten that are exact in f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `b` without leading and trailing ASCII whitespace.
pub(crate) fn trim(b: &[u8]) -> &[u8] {
    // Nearly every field has no spaces around it.
    match (b.first(), b.last()) {
        (Some(f), Some(l)) if !f.is_ascii_whitespace() && !l.is_ascii_whitespace() => return b,
        _ => {}
    }
    let start = b.iter().position(|c| !c.is_ascii_whitespace());
    match start {
        None => &[],
        Some(s) => {
            let end = b
                .iter()
                .rposition(|c| !c.is_ascii_whitespace())
                .map_or(s, |e| e + 1);
            b.get(s..end).unwrap_or(&[])
        }
    }
}

/// The number in `field` (spaces around it allowed). NaN and infinities come back as such: the
/// caller rejects them with their own message. `mark` is the file's decimal mark; an `Unknown`
/// mark is settled by the first number that has one.
pub(crate) fn parse_number(field: &[u8], mark: &mut DecimalMark) -> Result<f64, NumberError> {
    let f = trim(field);
    if f.is_empty() {
        return Err(NumberError::Empty);
    }
    match fast(f) {
        Some((v, seen)) => {
            if let Some(seen) = seen {
                accept_mark(seen, mark)?;
            }
            Ok(v)
        }
        None => slow(f, mark),
    }
}

pub(crate) fn accept_mark(seen: u8, mark: &mut DecimalMark) -> Result<(), NumberError> {
    match (*mark, seen) {
        (DecimalMark::Point, b'.') | (DecimalMark::Comma, b',') => Ok(()),
        (DecimalMark::Unknown, b'.') => {
            *mark = DecimalMark::Point;
            Ok(())
        }
        (DecimalMark::Unknown, b',') => {
            *mark = DecimalMark::Comma;
            Ok(())
        }
        _ => Err(NumberError::Invalid),
    }
}

/// `[+-]digits[mark digits]` with at most 15 significant digits and 22 decimals: exact as one
/// correctly rounded division. Returns the value and the mark it used, or `None` to fall back.
fn fast(f: &[u8]) -> Option<(f64, Option<u8>)> {
    /// 10^15: one more significant digit than this and the mantissa may not be exact.
    const MAX_MANTISSA: u64 = 1_000_000_000_000_000;
    let (neg, digits) = match f.first()? {
        b'-' => (true, f.get(1..)?),
        b'+' => (false, f.get(1..)?),
        _ => (false, f),
    };
    // The integer part, then at most one mark and the fraction: two tight loops. Leading zeros
    // leave the mantissa 0, so it reaches 10^15 exactly at the 16th significant digit.
    let mut m: u64 = 0;
    let mut rest = digits.iter();
    let mut seen: Option<u8> = None;
    let mut int_digits = 0usize;
    for &c in rest.by_ref() {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            if c != b'.' && c != b',' {
                return None;
            }
            seen = Some(c);
            break;
        }
        m = m * 10 + u64::from(d);
        if m >= MAX_MANTISSA {
            return None;
        }
        int_digits += 1;
    }
    let mut decimals = 0usize;
    for &c in rest {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        m = m * 10 + u64::from(d);
        if m >= MAX_MANTISSA {
            return None;
        }
        decimals += 1;
    }
    if int_digits + decimals == 0 {
        return None;
    }
    let scale = POW10.get(decimals)?;
    // m < 10^15 < 2^53: exact; the one division rounds correctly.
    let v = m as f64 / scale;
    Some((if neg { -v } else { v }, seen))
}

/// A plain decimal at the start of `b` (`[+-]digits[mark digits]`, as [`fast`] takes), ended
/// by `delim`, a line break or the end of `b`: the value, the mark it used and its length in
/// bytes. `None` for anything else (spaces, an exponent, too many digits, another byte after
/// it), which the caller then reads as a whole field with [`parse_number`]; where this gives a
/// value, [`parse_number`] on the same field gives the same one.
#[inline]
pub(crate) fn fast_field(b: &[u8], delim: u8) -> Option<(f64, Option<u8>, usize)> {
    /// 10^15, as in [`fast`].
    const MAX_MANTISSA: u64 = 1_000_000_000_000_000;
    let (neg, mut i) = match b.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    let mut m: u64 = 0;
    let mut digits = 0usize;
    while let Some(&c) = b.get(i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        m = m * 10 + u64::from(d);
        if m >= MAX_MANTISSA {
            return None;
        }
        digits += 1;
        i += 1;
    }
    let mut seen = None;
    let mut decimals = 0usize;
    if let Some(&c) = b.get(i)
        && (c == b'.' || c == b',')
        && c != delim
    {
        seen = Some(c);
        i += 1;
        while let Some(&c) = b.get(i) {
            let d = c.wrapping_sub(b'0');
            if d > 9 {
                break;
            }
            m = m * 10 + u64::from(d);
            if m >= MAX_MANTISSA {
                return None;
            }
            decimals += 1;
            i += 1;
        }
    }
    if digits + decimals == 0 {
        return None;
    }
    match b.get(i) {
        None => {}
        Some(&c) if c == delim || c == b'\n' || c == b'\r' => {}
        Some(_) => return None,
    }
    let scale = POW10.get(decimals)?;
    // m < 10^15 < 2^53: exact; the one division rounds correctly.
    let v = m as f64 / scale;
    Some((if neg { -v } else { v }, seen, i))
}

fn slow(f: &[u8], mark: &mut DecimalMark) -> Result<f64, NumberError> {
    let has_comma = f.contains(&b',');
    let has_point = f.contains(&b'.');
    let seen = match (has_point, has_comma) {
        (true, true) => return Err(NumberError::Invalid),
        (true, false) => Some(b'.'),
        (false, true) => Some(b','),
        (false, false) => None,
    };
    if let Some(seen) = seen {
        // Check without settling an unknown mark: junk must not decide the file's mark.
        let mut probe = *mark;
        accept_mark(seen, &mut probe)?;
    }
    let v = if has_comma {
        let mut buf = [0u8; 64];
        match buf.get_mut(..f.len()) {
            Some(dst) => {
                for (d, &s) in dst.iter_mut().zip(f) {
                    *d = if s == b',' { b'.' } else { s };
                }
                std_parse(dst)?
            }
            None => {
                let owned: Vec<u8> = f
                    .iter()
                    .map(|&s| if s == b',' { b'.' } else { s })
                    .collect();
                std_parse(&owned)?
            }
        }
    } else {
        std_parse(f)?
    };
    if let Some(seen) = seen {
        accept_mark(seen, mark)?;
    }
    Ok(v)
}

/// The whole of `b` as a number (what Rust's `str::parse::<f64>` accepts, without the UTF-8
/// check; the tests hold the two to the same answers).
fn std_parse(b: &[u8]) -> Result<f64, NumberError> {
    fast_float2::parse::<f64, _>(b).map_err(|_| NumberError::Invalid)
}

/// Whether `field` reads as a number under either mark the delimiter allows (used to tell
/// headers from data). NaN and infinities count as numbers here.
pub(crate) fn looks_numeric(field: &[u8], comma_allowed: bool) -> bool {
    let mut point = DecimalMark::Point;
    if parse_number(field, &mut point).is_ok() {
        return true;
    }
    let mut comma = DecimalMark::Comma;
    comma_allowed && parse_number(field, &mut comma).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str, mark: DecimalMark) -> Result<f64, NumberError> {
        let mut m = mark;
        parse_number(s.as_bytes(), &mut m)
    }

    #[test]
    fn fast_path_is_exact() {
        for s in [
            "0",
            "-0",
            "1",
            "12.5",
            "-3.25",
            "0.1",
            "1000.0001",
            "0.000123",
            "+7",
            "5.",
            ".5",
            "123456789012345",
            "0.30000000000000004",
        ] {
            let want: f64 = s.parse().unwrap();
            let got = p(s, DecimalMark::Point).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{s}");
        }
    }

    #[test]
    fn slow_path_and_specials() {
        assert_eq!(p("1e3", DecimalMark::Point), Ok(1000.0));
        assert_eq!(p("1,5e3", DecimalMark::Comma), Ok(1500.0));
        assert_eq!(p(" 2.5 ", DecimalMark::Point), Ok(2.5));
        assert!(p("NaN", DecimalMark::Point).unwrap().is_nan());
        assert!(p("1e999", DecimalMark::Point).unwrap().is_infinite());
        assert_eq!(p("", DecimalMark::Point), Err(NumberError::Empty));
        assert_eq!(p("  ", DecimalMark::Point), Err(NumberError::Empty));
        assert_eq!(p("abc", DecimalMark::Point), Err(NumberError::Invalid));
        assert_eq!(p("-", DecimalMark::Point), Err(NumberError::Invalid));
        assert_eq!(p(".", DecimalMark::Point), Err(NumberError::Invalid));
        assert_eq!(p("1.234,5", DecimalMark::Comma), Err(NumberError::Invalid));
        let long = format!("1{}", "0".repeat(300));
        assert_eq!(p(&long, DecimalMark::Point), Ok(1e300));
        let long_comma = format!("1,{}", "1".repeat(100));
        assert!((p(&long_comma, DecimalMark::Comma).unwrap() - 1.111).abs() < 1e-3);
    }

    #[test]
    fn marks() {
        assert_eq!(p("3,5", DecimalMark::Comma), Ok(3.5));
        assert_eq!(p("3,5", DecimalMark::Point), Err(NumberError::Invalid));
        assert_eq!(p("3.5", DecimalMark::Comma), Err(NumberError::Invalid));
        let mut m = DecimalMark::Unknown;
        assert_eq!(parse_number(b"12", &mut m), Ok(12.0));
        assert_eq!(m, DecimalMark::Unknown);
        assert_eq!(parse_number(b"x,y", &mut m), Err(NumberError::Invalid));
        assert_eq!(m, DecimalMark::Unknown);
        assert_eq!(parse_number(b"1,25", &mut m), Ok(1.25));
        assert_eq!(m, DecimalMark::Comma);
    }

    #[test]
    fn trims() {
        assert_eq!(trim(b"  a b \r"), b"a b");
        assert_eq!(trim(b"   "), b"");
        assert_eq!(trim(b""), b"");
    }

    #[test]
    fn the_slow_parser_answers_as_the_standard_library() {
        let cases = [
            "1e3",
            "1E3",
            "-1.5e-7",
            "+2.5E+10",
            "1e",
            "e5",
            "1e+",
            ".e1",
            "1.e2",
            ".5e1",
            "NaN",
            "nan",
            "-nan",
            "+NaN",
            "inf",
            "-inf",
            "+inf",
            "Infinity",
            "-infinity",
            "INF",
            "infin",
            "nana",
            "1e999",
            "-1e999",
            "1e-999",
            "0x10",
            "1_0",
            "12345678901234567890",
            "0.12345678901234567890123",
            "1.7976931348623157e308",
            "2.2250738585072014e-308",
            "4.9e-324",
            "",
            "+",
            "-",
            ".",
            "..",
            "1..2",
            "1.2.3",
            "--1",
            "+-1",
            " 1",
            "1 ",
            "١",
            "1\u{0}",
            "00000000000000000000000001.5",
            "9007199254740993",
        ];
        for s in cases {
            let want = s.parse::<f64>().ok();
            let got = std_parse(s.as_bytes()).ok();
            match (want, got) {
                (Some(w), Some(g)) => assert!(
                    w.to_bits() == g.to_bits() || (w.is_nan() && g.is_nan()),
                    "{s:?}: std {w}, fast-float2 {g}"
                ),
                (w, g) => assert_eq!(
                    w.is_some(),
                    g.is_some(),
                    "{s:?}: std {w:?}, fast-float2 {g:?}"
                ),
            }
        }
    }

    #[test]
    fn a_field_read_from_its_line_is_the_field_read_alone() {
        let fields = [
            "0",
            "-0",
            "12.5",
            "-3.25",
            "+7",
            "5.",
            ".5",
            "3,5",
            "-0,125",
            "123456789012345",
            "1234567890123456",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "1e3",
            " 1.5",
            "1.5 ",
            "NaN",
            "-",
            ".",
            "",
            "1.2.3",
            "1,2,3",
            "1x",
            "\"1\"",
            "+",
            ",5",
        ];
        for delim in [b',', b';', b'\t'] {
            for f in fields {
                for end in ["", "\n", "\r\n", "\r", &(delim as char).to_string(), "x"] {
                    let line = format!("{f}{end}");
                    let Some((v, seen, len)) = fast_field(line.as_bytes(), delim) else {
                        continue;
                    };
                    // The field as the csv crate splits it: up to the delimiter or line break.
                    let field = &line.as_bytes()[..len];
                    assert!(!field.contains(&delim), "{line:?}: {len}");
                    for start in [DecimalMark::Point, DecimalMark::Comma, DecimalMark::Unknown] {
                        let (mut a, mut b) = (start, start);
                        let want = parse_number(field, &mut a);
                        let got = match seen {
                            Some(s) => accept_mark(s, &mut b).map(|()| v),
                            None => Ok(v),
                        };
                        assert_eq!(
                            want.map(f64::to_bits),
                            got.map(f64::to_bits),
                            "{line:?} {start:?}"
                        );
                        assert_eq!(a, b, "{line:?} {start:?}");
                    }
                    assert!(
                        matches!(line.as_bytes().get(len), None | Some(b'\n' | b'\r'))
                            || line.as_bytes().get(len) == Some(&delim),
                        "{line:?} ends at {len}"
                    );
                }
            }
        }
    }
}
