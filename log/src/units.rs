//! Units as written in log headers, mappings and preambles, and their conversion to SI.
//!
//! SI here means the core's units: Pa (gauge), rad, m³/s, K, Hz (rev/s for speeds), s. Raw
//! transducer units (V, mV, mA, counts) convert to V, A or counts and need a
//! [`LinearScale`](super::LinearScale) to become a physical quantity.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::f64::consts::PI;
use std::fmt;

/// What a unit measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Pa, gauge.
    Pressure,
    /// rad.
    Angle,
    /// m³/s.
    Flow,
    /// K.
    Temperature,
    /// Hz (rev/s).
    Speed,
    /// s.
    Time,
    /// An electrical or digital reading that needs a scaling.
    Raw,
}

impl Quantity {
    /// The units of this quantity, for messages ("one of Pa, kPa, …").
    pub fn units(self) -> &'static str {
        match self {
            Quantity::Pressure => "Pa, kPa, MPa, bar, psi, psia, bara",
            Quantity::Angle => "rad, deg (°)",
            Quantity::Flow => "m³/s, L/min (lpm), gpm (US), mL/min",
            Quantity::Temperature => "°C (degC, C), K, °F",
            Quantity::Speed => "rpm, Hz (rev/s), rad/s",
            Quantity::Time => "s, ms, µs (us)",
            Quantity::Raw => "V, mV, mA, counts",
        }
    }

    /// The name with its article, for messages: "a pressure", "an angle".
    pub fn with_article(self) -> &'static str {
        match self {
            Quantity::Pressure => "a pressure",
            Quantity::Angle => "an angle",
            Quantity::Flow => "a flow",
            Quantity::Temperature => "a temperature",
            Quantity::Speed => "a speed",
            Quantity::Time => "a time",
            Quantity::Raw => "a raw signal",
        }
    }

    /// A short name for messages.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Pressure => "pressure",
            Quantity::Angle => "angle",
            Quantity::Flow => "flow",
            Quantity::Temperature => "temperature",
            Quantity::Speed => "speed",
            Quantity::Time => "time",
            Quantity::Raw => "raw signal",
        }
    }
}

/// A unit as written in a header or mapping; converts to SI with [`Unit::to_si`].
///
/// Serialised as its [`symbol`](Unit::symbol); deserialised from anything [`Unit::parse`]
/// accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Unit {
    /// Pascal (gauge).
    Pa,
    /// Kilopascal.
    KPa,
    /// Megapascal.
    MPa,
    /// Bar (10⁵ Pa).
    Bar,
    /// Pound-force per square inch, 6894.757… Pa.
    Psi,
    /// Pound-force per square inch absolute: gauge = absolute − 101.325 kPa (standard atmosphere).
    PsiAbsolute,
    /// Bar absolute: gauge = absolute − 101.325 kPa (standard atmosphere).
    BarAbsolute,
    /// Radian.
    Rad,
    /// Degree (π/180 rad).
    Deg,
    /// Cubic metre per second.
    M3PerS,
    /// Litre per minute (1/60000 m³/s).
    LPerMin,
    /// US gallon per minute (3.785411784 L/min).
    GpmUs,
    /// Millilitre per minute.
    MlPerMin,
    /// Kelvin.
    Kelvin,
    /// Degree Celsius.
    Celsius,
    /// Degree Fahrenheit.
    Fahrenheit,
    /// Revolutions per minute.
    Rpm,
    /// Hertz: revolutions per second for a speed.
    Hz,
    /// Radian per second.
    RadPerS,
    /// Second.
    Seconds,
    /// Millisecond.
    Milliseconds,
    /// Microsecond.
    Microseconds,
    /// Volt (raw: needs a scaling).
    Volt,
    /// Millivolt (raw: needs a scaling).
    Millivolt,
    /// Milliampere, e.g. a 4–20 mA transducer (raw: needs a scaling).
    Milliampere,
    /// ADC counts (raw: needs a scaling).
    Counts,
}

/// One pound-force per square inch in pascal (0.45359237 kg · 9.80665 m/s² / 0.0254² m²).
pub const PSI_PA: f64 = 6894.757293168361;
/// The standard atmosphere, Pa: absolute pressures are read as gauge by subtracting it (the
/// model's pressures are gauge, tank at 0 Pa).
pub const STANDARD_ATMOSPHERE_PA: f64 = 101_325.0;
/// One US gallon in cubic metres.
pub const US_GALLON_M3: f64 = 3.785411784e-3;

impl Unit {
    /// Every unit, for tables and tests.
    pub const ALL: [Unit; 26] = [
        Unit::Pa,
        Unit::KPa,
        Unit::MPa,
        Unit::Bar,
        Unit::Psi,
        Unit::PsiAbsolute,
        Unit::BarAbsolute,
        Unit::Rad,
        Unit::Deg,
        Unit::M3PerS,
        Unit::LPerMin,
        Unit::GpmUs,
        Unit::MlPerMin,
        Unit::Kelvin,
        Unit::Celsius,
        Unit::Fahrenheit,
        Unit::Rpm,
        Unit::Hz,
        Unit::RadPerS,
        Unit::Seconds,
        Unit::Milliseconds,
        Unit::Microseconds,
        Unit::Volt,
        Unit::Millivolt,
        Unit::Milliampere,
        Unit::Counts,
    ];

    /// Read a unit as DAQ software writes it: `psi`, `bar`, `MPa`, `°`, `deg`, `L/min`, `lpm`,
    /// `gpm`, `m3/s`, `°C`, `degC`, `C`, `K`, `°F`, `rpm`, `1/min`, `Hz`, `rad/s`, `s`, `ms`,
    /// `µs`, `us`, `V`, `mV`, `mA`, … Case, spaces and surrounding brackets do not matter.
    pub fn parse(text: &str) -> Option<Unit> {
        let t = text
            .trim()
            .trim_start_matches(['[', '(', '{'])
            .trim_end_matches([']', ')', '}'])
            .trim();
        if !may_be_unit(t) {
            return None;
        }
        Self::from_key(t)
    }

    /// [`Unit::parse`] of the trimmed text.
    fn from_key(t: &str) -> Option<Unit> {
        // `mV` and `MV`, `mA`: case matters only for the milli prefix against mega; nobody logs
        // megavolts, so lowercase throughout.
        let mut key = String::with_capacity(t.len());
        for c in t.chars() {
            match c {
                ' ' | '_' => {}
                'µ' | 'μ' => key.push('u'),
                '³' => key.push('3'),
                '℃' => key.push_str("°c"),
                '℉' => key.push_str("°f"),
                _ => key.extend(c.to_lowercase()),
            }
        }
        let key = key.replace('^', "");
        Some(match key.as_str() {
            "pa" | "pag" | "pascal" => Unit::Pa,
            "kpa" | "kpag" => Unit::KPa,
            "mpa" | "mpag" => Unit::MPa,
            "bar" | "barg" | "bar(g)" => Unit::Bar,
            "psi" | "psig" | "psi(g)" | "lbf/in2" => Unit::Psi,
            // `bar(a)` arrives as `bar(a`: the closing bracket went with the surrounding ones.
            "psia" | "psi(a" | "psi(a)" | "psiabs" => Unit::PsiAbsolute,
            "bara" | "bar(a" | "bar(a)" | "barabs" => Unit::BarAbsolute,
            "rad" | "rads" | "radian" | "radians" => Unit::Rad,
            "°" | "deg" | "degs" | "degree" | "degrees" => Unit::Deg,
            "m3/s" | "m3s-1" | "m3/sec" => Unit::M3PerS,
            "l/min" | "lpm" | "lmin" | "l/m" | "lmin-1" | "litre/min" | "liter/min"
            | "litres/min" | "liters/min" => Unit::LPerMin,
            "gpm" | "usgpm" | "gal/min" | "usgal/min" => Unit::GpmUs,
            "ml/min" | "mlpm" | "mlmin" | "mlmin-1" => Unit::MlPerMin,
            "k" | "kelvin" => Unit::Kelvin,
            "°c" | "degc" | "degreec" | "degreesc" | "c" | "celsius" | "deg.c" => Unit::Celsius,
            "°f" | "degf" | "degreef" | "degreesf" | "fahrenheit" | "deg.f" => Unit::Fahrenheit,
            "rpm" | "rev/min" | "1/min" | "min-1" | "u/min" | "r/min" => Unit::Rpm,
            "hz" | "rev/s" | "rps" | "1/s" | "s-1" => Unit::Hz,
            "rad/s" | "rad/sec" | "rads-1" => Unit::RadPerS,
            "s" | "sec" | "secs" | "second" | "seconds" => Unit::Seconds,
            "ms" | "msec" | "millisecond" | "milliseconds" => Unit::Milliseconds,
            "us" | "usec" | "microsecond" | "microseconds" => Unit::Microseconds,
            "v" | "volt" | "volts" | "vdc" => Unit::Volt,
            "mv" | "millivolt" | "millivolts" => Unit::Millivolt,
            "ma" | "milliamp" | "milliamps" | "milliampere" => Unit::Milliampere,
            "counts" | "count" | "cnt" | "cnts" | "digits" | "lsb" | "adc" => Unit::Counts,
            _ => return None,
        })
    }

    /// The symbol used in messages and in serialised data (what [`Unit::parse`] reads back).
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Pa => "Pa",
            Unit::KPa => "kPa",
            Unit::MPa => "MPa",
            Unit::Bar => "bar",
            Unit::Psi => "psi",
            Unit::PsiAbsolute => "psia",
            Unit::BarAbsolute => "bara",
            Unit::Rad => "rad",
            Unit::Deg => "deg",
            Unit::M3PerS => "m3/s",
            Unit::LPerMin => "L/min",
            Unit::GpmUs => "gpm",
            Unit::MlPerMin => "mL/min",
            Unit::Kelvin => "K",
            Unit::Celsius => "degC",
            Unit::Fahrenheit => "degF",
            Unit::Rpm => "rpm",
            Unit::Hz => "Hz",
            Unit::RadPerS => "rad/s",
            Unit::Seconds => "s",
            Unit::Milliseconds => "ms",
            Unit::Microseconds => "us",
            Unit::Volt => "V",
            Unit::Millivolt => "mV",
            Unit::Milliampere => "mA",
            Unit::Counts => "counts",
        }
    }

    /// What this unit measures.
    pub fn quantity(self) -> Quantity {
        match self {
            Unit::Pa
            | Unit::KPa
            | Unit::MPa
            | Unit::Bar
            | Unit::Psi
            | Unit::PsiAbsolute
            | Unit::BarAbsolute => Quantity::Pressure,
            Unit::Rad | Unit::Deg => Quantity::Angle,
            Unit::M3PerS | Unit::LPerMin | Unit::GpmUs | Unit::MlPerMin => Quantity::Flow,
            Unit::Kelvin | Unit::Celsius | Unit::Fahrenheit => Quantity::Temperature,
            Unit::Rpm | Unit::Hz | Unit::RadPerS => Quantity::Speed,
            Unit::Seconds | Unit::Milliseconds | Unit::Microseconds => Quantity::Time,
            Unit::Volt | Unit::Millivolt | Unit::Milliampere | Unit::Counts => Quantity::Raw,
        }
    }

    /// A reading that needs a [`LinearScale`](super::LinearScale) to mean anything.
    pub fn is_raw(self) -> bool {
        self.quantity() == Quantity::Raw
    }

    /// `v` in this unit as SI: Pa, rad, m³/s, K, Hz (rev/s), s; raw units as V, A or counts.
    pub fn to_si(self, v: f64) -> f64 {
        let (gain, offset) = self.affine();
        v * gain + offset
    }

    /// `si = v · gain + offset`.
    pub(crate) fn affine(self) -> (f64, f64) {
        match self {
            Unit::Pa | Unit::Rad | Unit::M3PerS | Unit::Kelvin | Unit::Hz | Unit::Seconds => {
                (1.0, 0.0)
            }
            Unit::KPa => (1e3, 0.0),
            Unit::MPa => (1e6, 0.0),
            Unit::Bar => (1e5, 0.0),
            Unit::Psi => (PSI_PA, 0.0),
            Unit::PsiAbsolute => (PSI_PA, -STANDARD_ATMOSPHERE_PA),
            Unit::BarAbsolute => (1e5, -STANDARD_ATMOSPHERE_PA),
            Unit::Deg => (PI / 180.0, 0.0),
            Unit::LPerMin => (1e-3 / 60.0, 0.0),
            Unit::GpmUs => (US_GALLON_M3 / 60.0, 0.0),
            Unit::MlPerMin => (1e-6 / 60.0, 0.0),
            Unit::Celsius => (1.0, 273.15),
            Unit::Fahrenheit => (5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0),
            Unit::Rpm => (1.0 / 60.0, 0.0),
            Unit::RadPerS => (1.0 / (2.0 * PI), 0.0),
            Unit::Milliseconds => (1e-3, 0.0),
            Unit::Microseconds => (1e-6, 0.0),
            Unit::Volt | Unit::Counts => (1.0, 0.0),
            Unit::Millivolt | Unit::Milliampere => (1e-3, 0.0),
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

impl Serialize for Unit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.symbol())
    }
}

impl<'de> Deserialize<'de> for Unit {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        Unit::parse(&text).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown unit {text:?}; expected e.g. Pa, bar, psi, deg, rad, L/min, gpm, degC, rpm, s, ms, V"
            ))
        })
    }
}

/// Whether the trimmed `t` may be a unit: no unit's key has a digit but 1, 2 or 3, nor more
/// than 12 characters (each character of the text but a space, `_` or `^` gives the key at
/// least one). Turns numbers and long fields away before a key is built (the sniffer asks of
/// every field of its lines).
fn may_be_unit(t: &str) -> bool {
    let mut chars = 0usize;
    for c in t.chars() {
        match c {
            ' ' | '_' | '^' => {}
            '0' | '4'..='9' => return false,
            _ => {
                chars += 1;
                if chars > 12 {
                    return false;
                }
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_may_not_be_a_unit_is_none() {
        let mut texts: Vec<String> = Vec::new();
        for u in Unit::ALL {
            let s = u.symbol();
            texts.push(s.to_owned());
            for d in ['0', '4', '9', '1', '3'] {
                texts.push(format!("{s}{d}"));
                texts.push(format!("{d}{s}"));
            }
            texts.push(format!("{s}{s}{s}{s}{s}"));
        }
        for t in [
            "milliseconds",
            "microseconds",
            "milli seconds",
            "millisecondss",
            "0.000100,470.61,286.58",
            "12.5",
            "liters/min",
            "litres / min",
            "m³s-1",
            "μs",
            "℃",
        ] {
            texts.push(t.to_owned());
        }
        for t in &texts {
            if !may_be_unit(t) {
                assert_eq!(Unit::from_key(t), None, "{t:?}");
            }
        }
        assert!(may_be_unit("milliseconds") && may_be_unit("m3/s") && may_be_unit("1/min"));
    }

    #[test]
    fn every_symbol_parses_back() {
        for u in Unit::ALL {
            assert_eq!(Unit::parse(u.symbol()), Some(u), "{u:?}");
        }
    }

    #[test]
    fn spellings() {
        for (text, unit) in [
            ("[psi]", Unit::Psi),
            ("(bar)", Unit::Bar),
            ("°", Unit::Deg),
            ("m³/s", Unit::M3PerS),
            ("m^3/s", Unit::M3PerS),
            ("l/min", Unit::LPerMin),
            ("LPM", Unit::LPerMin),
            ("°C", Unit::Celsius),
            ("℃", Unit::Celsius),
            ("deg C", Unit::Celsius),
            ("µs", Unit::Microseconds),
            ("μs", Unit::Microseconds),
            ("1/min", Unit::Rpm),
            ("mV", Unit::Millivolt),
        ] {
            assert_eq!(Unit::parse(text), Some(unit), "{text}");
        }
        assert_eq!(Unit::parse("psia"), Some(Unit::PsiAbsolute));
        assert_eq!(Unit::parse("atm"), None);
        assert_eq!(Unit::parse(""), None);
    }

    #[test]
    fn conversions() {
        assert_eq!(Unit::Psi.to_si(1.0), 6894.757293168361);
        // Absolute units read as gauge against the standard atmosphere.
        assert!((Unit::BarAbsolute.to_si(1.01325)).abs() < 1e-9);
        assert!((Unit::PsiAbsolute.to_si(14.695948775513449)).abs() < 1e-6);
        assert_eq!(Unit::parse("[psia]"), Some(Unit::PsiAbsolute));
        assert_eq!(Unit::parse("bar(a)"), Some(Unit::BarAbsolute));
        assert_eq!(Unit::Bar.to_si(2.0), 2e5);
        assert!((Unit::Fahrenheit.to_si(212.0) - 373.15).abs() < 1e-12);
        assert!((Unit::Fahrenheit.to_si(32.0) - 273.15).abs() < 1e-12);
        assert!((Unit::Rpm.to_si(1740.0) - 29.0).abs() < 1e-12);
        assert!((Unit::RadPerS.to_si(2.0 * PI) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn serde_uses_the_symbol() {
        let json = serde_json::to_string(&Unit::LPerMin).unwrap();
        assert_eq!(json, "\"L/min\"");
        let back: Unit = serde_json::from_str("\"lpm\"").unwrap();
        assert_eq!(back, Unit::LPerMin);
        assert!(serde_json::from_str::<Unit>("\"furlong\"").is_err());
    }
}
