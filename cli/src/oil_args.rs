//! The oil flags of the commands that report leakage (`predict`, `leakage-fit`): which oil the
//! pump runs on and the temperature its leakage is normalised to. Laminar leakage scales with
//! 1/ν, so results taken at different oil temperatures compare only once normalised
//! (`core/src/oil.rs`, docs/assessment.md "Oil temperature").

use super::flags::positive;
use clap::Args;
use pumpwatch_core::assessment::OilReference;
use pumpwatch_core::oil::{CELSIUS_ZERO_K, IsoVg, Oil};

#[derive(Debug, Clone, Args)]
pub struct OilArgs {
    /// The pump's oil by its ISO VG grade (46, VG46 or "ISO VG 46"), to report leakage also
    /// normalised to --reference-temperature by the oil's viscosity (ASTM D341).
    #[arg(long, value_name = "GRADE", value_parser = parse_grade, conflicts_with = "oil_viscosities")]
    pub oil: Option<IsoVg>,
    /// The viscosity index of the --oil grade (ASTM D2270).
    #[arg(long, value_name = "VI", default_value_t = 100.0, requires = "oil", value_parser = positive("–"))]
    pub viscosity_index: f64,
    /// The pump's oil by its datasheet instead: kinematic viscosity at 40 °C and at 100 °C, in
    /// mm²/s, e.g. 46,6.8.
    #[arg(long, value_name = "NU40,NU100", value_parser = parse_viscosities)]
    pub oil_viscosities: Option<(f64, f64)>,
    /// The temperature leakage is normalised to, °C.
    #[arg(
        long,
        value_name = "CELSIUS",
        default_value_t = 50.0,
        allow_negative_numbers = true
    )]
    pub reference_temperature: f64,
}

impl OilArgs {
    /// The oil and reference temperature given, if an oil was.
    pub fn reference(&self) -> anyhow::Result<Option<OilReference>> {
        let oil = match (self.oil, self.oil_viscosities) {
            (Some(grade), _) => Oil::from_iso_vg(grade, self.viscosity_index).map_err(|e| {
                anyhow::anyhow!(
                    "invalid value for '--viscosity-index': ISO VG {} of VI {}: {e}",
                    grade.number(),
                    self.viscosity_index
                )
            })?,
            (None, Some((nu40, nu100))) => Oil::from_datasheet_mm2_s(nu40, nu100)
                .map_err(|e| anyhow::anyhow!("invalid value for '--oil-viscosities': {e}"))?,
            (None, None) => return Ok(None),
        };
        let t_c = self.reference_temperature;
        if !(t_c.is_finite() && (-50.0..=150.0).contains(&t_c)) {
            anyhow::bail!(
                "invalid value for '--reference-temperature': {t_c} °C is not an oil temperature (−50 to 150 °C)"
            );
        }
        Ok(Some(OilReference {
            oil,
            reference_temperature_k: t_c + CELSIUS_ZERO_K,
        }))
    }
}

fn parse_grade(text: &str) -> Result<IsoVg, String> {
    let digits = text
        .trim()
        .trim_start_matches(|c: char| c.is_ascii_alphabetic() || c.is_whitespace());
    let n: u32 = digits.parse().map_err(|_| {
        format!("'{text}' is not an ISO VG grade: give its number, e.g. 46 or VG46")
    })?;
    IsoVg::try_from(n)
}

fn parse_viscosities(text: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let number = |s: &str| {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| format!("'{s}' is not a positive viscosity in mm²/s"))
    };
    match parts.as_slice() {
        [nu40, nu100] => Ok((number(nu40)?, number(nu100)?)),
        _ => Err(format!(
            "'{text}': give two viscosities in mm²/s, at 40 °C and at 100 °C, e.g. 46,6.8"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grades_read_with_or_without_their_prefix() {
        for text in ["46", "VG46", "ISO VG 46", "vg 46"] {
            assert_eq!(parse_grade(text), Ok(IsoVg::Vg46), "{text}");
        }
        assert!(
            parse_grade("47")
                .unwrap_err()
                .contains("not an ISO 3448 grade")
        );
        assert!(
            parse_grade("thick")
                .unwrap_err()
                .contains("give its number")
        );
    }

    #[test]
    fn viscosities_are_two_positive_numbers() {
        assert_eq!(parse_viscosities("46, 6.8"), Ok((46.0, 6.8)));
        assert!(
            parse_viscosities("46")
                .unwrap_err()
                .contains("two viscosities")
        );
        assert!(parse_viscosities("46,-1").unwrap_err().contains("'-1'"));
    }
}
