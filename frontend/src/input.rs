//! Reading numbers typed into the pages' forms.

/// Parse a positive, finite factor such as `"1.25"` (surrounding spaces allowed; a decimal comma
/// is accepted for locales that type one).
pub fn parse_factor(text: &str) -> Result<f64, String> {
    let text = text.trim();
    if text.is_empty() {
        return Err("enter a number".into());
    }
    let value: f64 = text
        .replace(',', ".")
        .parse()
        .map_err(|_| format!("“{text}” is not a number"))?;
    if !value.is_finite() || value <= 0.0 {
        return Err(format!("must be above 0, got {value}"));
    }
    Ok(value)
}

/// Parse a whole number from `min` to `max` (`"500"`, `" 40 "`).
pub fn parse_count(text: &str, min: usize, max: usize) -> Result<usize, String> {
    let text = text.trim();
    let value: usize = text
        .parse()
        .map_err(|_| format!("“{text}” is not a whole number"))?;
    if !(min..=max).contains(&value) {
        return Err(format!("must be from {min} to {max}, got {value}"));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::{parse_count, parse_factor};

    #[test]
    fn counts_are_whole_numbers_in_their_range() {
        assert_eq!(parse_count(" 40 ", 2, 50), Ok(40));
        assert!(
            parse_count("1", 2, 50)
                .unwrap_err()
                .contains("from 2 to 50")
        );
        assert!(
            parse_count("4.5", 2, 50)
                .unwrap_err()
                .contains("whole number")
        );
        assert!(parse_count("", 2, 50).is_err());
    }

    #[test]
    fn accepts_positive_numbers() {
        assert_eq!(parse_factor("1"), Ok(1.0));
        assert_eq!(parse_factor(" 1.25 "), Ok(1.25));
        assert_eq!(parse_factor("0,8"), Ok(0.8));
        assert_eq!(parse_factor("2e0"), Ok(2.0));
    }

    #[test]
    fn rejects_blanks_words_and_non_positive_values() {
        assert!(parse_factor("").is_err());
        assert!(parse_factor("abc").unwrap_err().contains("abc"));
        assert!(parse_factor("0").is_err());
        assert!(parse_factor("-1").is_err());
        assert!(parse_factor("inf").is_err());
        assert!(parse_factor("NaN").is_err());
    }
}
