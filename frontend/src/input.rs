//! Reading numbers typed into the page's form.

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

#[cfg(test)]
mod tests {
    use super::parse_factor;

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
