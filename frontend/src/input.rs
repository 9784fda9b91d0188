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

/// Parse a whole number (`"500"`, `" 40 "`); its bounds are the request's to check
/// (`pumpwatch_wire::jobs`).
pub fn parse_whole(text: &str) -> Result<usize, String> {
    let text = text.trim();
    text.parse()
        .map_err(|_| format!("“{text}” is not a whole number"))
}

/// A request's refusal as a form states it: the field by the form's label for it (`labels`
/// maps a request field, `config.folds`, to its label, `folds`).
pub fn field_error(e: &pumpwatch_wire::jobs::FieldError, labels: &[(&str, &str)]) -> String {
    let label = labels
        .iter()
        .find(|(field, _)| *field == e.field)
        .map_or(e.field.as_str(), |(_, label)| label);
    format!("{label}: {}", e.message)
}

#[cfg(test)]
mod tests {
    use super::{field_error, parse_factor, parse_whole};
    use pumpwatch_wire::jobs::FieldError;

    #[test]
    fn counts_are_whole_numbers() {
        assert_eq!(parse_whole(" 40 "), Ok(40));
        assert!(parse_whole("4.5").unwrap_err().contains("whole number"));
        assert!(parse_whole("-1").unwrap_err().contains("whole number"));
        assert!(parse_whole("").is_err());
    }

    #[test]
    fn a_refused_field_is_named_by_its_label() {
        let e = FieldError::new("config.folds", "must be from 2 to 50, got 1");
        assert_eq!(
            field_error(&e, &[("config.folds", "folds")]),
            "folds: must be from 2 to 50, got 1"
        );
        assert_eq!(
            field_error(&e, &[]),
            "config.folds: must be from 2 to 50, got 1"
        );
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
