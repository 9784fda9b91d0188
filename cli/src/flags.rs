//! Flag values checked at the command line's edge.
//!
//! Every physical quantity a flag takes is parsed by [`positive`] (clap's `value_parser`): a
//! finite number above zero, or clap's usual error naming the flag, the value and the unit —
//! `invalid value 'nan' for '--speed-rpm <RPM>': must be a positive finite number (rev/min)` —
//! before anything is computed. Limits that only the core knows (the step time, the rig's range
//! of sample rates, …) stay in the core; [`core_field`] words its rejection of a config field by
//! the flag the value came from. Values read from files keep the core's field names.

/// What a factor flag takes (`--r-slope-factor`, …), for [`positive`]'s error.
pub const FACTOR: &str = "a factor on the median, 1 = nominal";

/// A clap value parser for a finite quantity above zero, in `unit` (shown in the error).
pub fn positive(
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text| match text.parse::<f64>() {
        Ok(value) if value.is_finite() && value > 0.0 => Ok(value),
        _ => Err(format!("must be a positive finite number ({unit})")),
    }
}

/// The core's rejection of config `field` (with its `reason`, e.g. "must be 100 Hz to 100 kHz
/// (got 50 Hz)"), as an error about the flag that set it; `None` when no flag in `flags` (pairs
/// of field and flag) did.
pub fn core_field(flags: &[(&str, &str)], field: &str, reason: &str) -> Option<anyhow::Error> {
    flags
        .iter()
        .find(|(f, _)| *f == field)
        .map(|(_, flag)| anyhow::anyhow!("invalid value for '{flag}': {reason}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_finite_numbers_pass_unchanged() {
        let hz = positive("Hz");
        for (text, value) in [("1", 1.0), ("0.5", 0.5), ("1e-12", 1e-12), ("+3", 3.0)] {
            assert_eq!(hz(text), Ok(value), "{text}");
        }
    }

    #[test]
    fn zero_negative_non_finite_and_junk_are_refused_with_the_unit() {
        let rpm = positive("rev/min");
        for text in [
            "0", "-0", "-5", "nan", "NaN", "inf", "-inf", "1e400", "", "fast", "5 ",
        ] {
            assert_eq!(
                rpm(text),
                Err("must be a positive finite number (rev/min)".to_string()),
                "{text:?}"
            );
        }
    }

    #[test]
    fn a_core_field_error_names_its_flag_and_keeps_the_reason() {
        let flags = [("sample_rate_hz", "--rate"), ("duration_s", "--duration")];
        let err = core_field(
            &flags,
            "sample_rate_hz",
            "must be 100 Hz to 100 kHz (got 50 Hz)",
        )
        .expect("a flag's field");
        assert_eq!(
            err.to_string(),
            "invalid value for '--rate': must be 100 Hz to 100 kHz (got 50 Hz)"
        );
        assert!(core_field(&flags, "sensors.bits", "must be 1 to 24").is_none());
    }
}
