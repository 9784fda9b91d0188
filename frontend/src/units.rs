//! Display units: the user's choice for pressure, flow and angle, applied to every number and
//! axis. Everything inside is SI (Pa, m³/s, rad, s); this module converts at the edge.

use pumpwatch_core::log::{PSI_PA, US_GALLON_M3};

/// Pascals per bar.
const BAR_PA: f64 = 1e5;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PressureUnit {
    #[default]
    MPa,
    Bar,
    Psi,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FlowUnit {
    /// Litres per minute.
    #[default]
    LitrePerMin,
    /// US gallons per minute.
    UsGpm,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AngleUnit {
    #[default]
    Degree,
    Radian,
}

impl PressureUnit {
    pub const ALL: [Self; 3] = [Self::MPa, Self::Bar, Self::Psi];

    pub fn symbol(self) -> &'static str {
        match self {
            Self::MPa => "MPa",
            Self::Bar => "bar",
            Self::Psi => "psi",
        }
    }

    pub fn from_pa(self, pa: f64) -> f64 {
        match self {
            Self::MPa => pa * 1e-6,
            Self::Bar => pa / BAR_PA,
            Self::Psi => pa / PSI_PA,
        }
    }

    /// Decimals that show a test pressure to about 0.1 % of its range.
    pub fn decimals(self) -> usize {
        match self {
            Self::MPa => 2,
            Self::Bar => 1,
            Self::Psi => 0,
        }
    }
}

impl FlowUnit {
    pub const ALL: [Self; 2] = [Self::LitrePerMin, Self::UsGpm];

    pub fn symbol(self) -> &'static str {
        match self {
            Self::LitrePerMin => "L/min",
            Self::UsGpm => "gpm",
        }
    }

    pub fn from_m3_s(self, m3_s: f64) -> f64 {
        match self {
            Self::LitrePerMin => m3_s * 60_000.0,
            Self::UsGpm => m3_s * 60.0 / US_GALLON_M3,
        }
    }
}

impl AngleUnit {
    pub const ALL: [Self; 2] = [Self::Degree, Self::Radian];

    pub fn symbol(self) -> &'static str {
        match self {
            Self::Degree => "°",
            Self::Radian => "rad",
        }
    }

    pub fn from_rad(self, rad: f64) -> f64 {
        match self {
            Self::Degree => rad.to_degrees(),
            Self::Radian => rad,
        }
    }

    pub fn decimals(self) -> usize {
        match self {
            Self::Degree => 2,
            Self::Radian => 4,
        }
    }
}

/// The user's display units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Units {
    pub pressure: PressureUnit,
    pub flow: FlowUnit,
    pub angle: AngleUnit,
}

impl Units {
    /// `"mpa,lpm,deg"`: how the choice is kept in the browser's storage.
    pub fn to_storage(self) -> String {
        let p = match self.pressure {
            PressureUnit::MPa => "mpa",
            PressureUnit::Bar => "bar",
            PressureUnit::Psi => "psi",
        };
        let f = match self.flow {
            FlowUnit::LitrePerMin => "lpm",
            FlowUnit::UsGpm => "gpm",
        };
        let a = match self.angle {
            AngleUnit::Degree => "deg",
            AngleUnit::Radian => "rad",
        };
        format!("{p},{f},{a}")
    }

    /// The choice read back; anything unknown falls back to the default.
    pub fn from_storage(text: &str) -> Self {
        let mut units = Self::default();
        for part in text.split(',') {
            match part.trim() {
                "mpa" => units.pressure = PressureUnit::MPa,
                "bar" => units.pressure = PressureUnit::Bar,
                "psi" => units.pressure = PressureUnit::Psi,
                "lpm" => units.flow = FlowUnit::LitrePerMin,
                "gpm" => units.flow = FlowUnit::UsGpm,
                "deg" => units.angle = AngleUnit::Degree,
                "rad" => units.angle = AngleUnit::Radian,
                _ => {}
            }
        }
        units
    }

    /// `"19.31 MPa"`.
    pub fn pressure(self, pa: f64) -> String {
        let u = self.pressure;
        format!("{:.*} {}", u.decimals(), u.from_pa(pa), u.symbol())
    }

    /// `"10.44 L/min"`.
    pub fn flow(self, m3_s: f64) -> String {
        let u = self.flow;
        format!("{:.2} {}", u.from_m3_s(m3_s), u.symbol())
    }

    /// `"17.10°"` or `"0.2985 rad"`.
    pub fn angle(self, rad: f64) -> String {
        let u = self.angle;
        let sep = if u == AngleUnit::Degree { "" } else { " " };
        format!("{:.*}{sep}{}", u.decimals(), u.from_rad(rad), u.symbol())
    }

    /// The rate of change of a case-drain flow: `"+0.12 L/min per month"` (a month of 30.44 d).
    pub fn flow_per_month(self, m3_s_per_s: f64) -> String {
        let per_month = self.flow.from_m3_s(m3_s_per_s) * MONTH_S;
        format!("{per_month:+.2} {} per month", self.flow.symbol())
    }
}

/// A mean month, s.
pub const MONTH_S: f64 = 30.44 * 86_400.0;

/// What a chart axis or a table column shows, converted with the user's units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Time, shown in milliseconds.
    TimeMs,
    /// Time, shown in seconds.
    TimeS,
    Pressure,
    Flow,
    Angle,
    Frequency,
    /// A dimensionless factor such as Y_rslope.
    Factor,
}

impl Quantity {
    pub fn unit(self, units: Units) -> &'static str {
        match self {
            Self::TimeMs => "ms",
            Self::TimeS => "s",
            Self::Pressure => units.pressure.symbol(),
            Self::Flow => units.flow.symbol(),
            Self::Angle => units.angle.symbol(),
            Self::Frequency => "Hz",
            Self::Factor => "–",
        }
    }

    /// One SI value (s, Pa, m³/s, rad, Hz) in the display unit.
    pub fn display(self, units: Units, si: f64) -> f64 {
        match self {
            Self::TimeMs => si * 1e3,
            Self::TimeS | Self::Frequency | Self::Factor => si,
            Self::Pressure => units.pressure.from_pa(si),
            Self::Flow => units.flow.from_m3_s(si),
            Self::Angle => units.angle.from_rad(si),
        }
    }

    pub fn display_all(self, units: Units, si: &[f64]) -> Vec<f64> {
        si.iter().map(|&v| self.display(units, v)).collect()
    }

    pub fn decimals(self, units: Units) -> usize {
        match self {
            Self::TimeMs => 1,
            Self::TimeS => 3,
            Self::Pressure => units.pressure.decimals(),
            Self::Flow => 2,
            Self::Angle => units.angle.decimals(),
            Self::Frequency => 1,
            Self::Factor => 3,
        }
    }

    /// A display-unit value with its unit: `"12.34 MPa"`, `"17.10°"`.
    pub fn format(self, units: Units, display_value: f64) -> String {
        let unit = self.unit(units);
        match unit {
            "°" => format!("{display_value:.*}°", self.decimals(units)),
            "–" => format!("{display_value:.*}", self.decimals(units)),
            _ => format!("{display_value:.*} {unit}", self.decimals(units)),
        }
    }

    /// An SI value formatted in the display unit.
    pub fn format_si(self, units: Units, si: f64) -> String {
        self.format(units, self.display(units, si))
    }
}

/// `value` with `decimals` digits, or "–" when it is not a number (a missing RMSE).
pub fn fixed(value: f64, decimals: usize) -> String {
    if value.is_finite() {
        format!("{value:.decimals$}")
    } else {
        "–".to_owned()
    }
}

/// A level (0–1) as a percentage: "90 %", "97.5 %".
pub fn percent(level: f64) -> String {
    let p = level * 100.0;
    if (p - p.round()).abs() < 0.05 {
        format!("{p:.0} %")
    } else {
        format!("{p:.1} %")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_and_missing_numbers_read_as_written() {
        assert_eq!(percent(0.9), "90 %");
        assert_eq!(percent(0.975), "97.5 %");
        assert_eq!(fixed(0.12345, 3), "0.123");
        assert_eq!(fixed(f64::NAN, 3), "–");
    }

    #[test]
    fn pressures_convert_to_each_unit() {
        let pa = 2800.0 * PSI_PA;
        assert!((PressureUnit::Psi.from_pa(pa) - 2800.0).abs() < 1e-9);
        assert!((PressureUnit::MPa.from_pa(pa) - 19.305).abs() < 1e-3);
        assert!((PressureUnit::Bar.from_pa(pa) - 193.05).abs() < 1e-2);
        let u = Units {
            pressure: PressureUnit::Bar,
            ..Units::default()
        };
        assert_eq!(u.pressure(16e6), "160.0 bar");
    }

    #[test]
    fn flows_convert_to_litres_and_us_gallons_per_minute() {
        let m3_s = 10.44 / 60_000.0;
        assert_eq!(Units::default().flow(m3_s), "10.44 L/min");
        let gpm = Units {
            flow: FlowUnit::UsGpm,
            ..Units::default()
        };
        // 10.44 L/min = 2.758 US gpm.
        assert_eq!(gpm.flow(m3_s), "2.76 gpm");
        assert_eq!(
            Units::default().flow_per_month(0.1 / 60_000.0 / MONTH_S),
            "+0.10 L/min per month"
        );
    }

    #[test]
    fn angles_show_in_degrees_or_radians() {
        assert_eq!(Units::default().angle(17.1f64.to_radians()), "17.10°");
        let rad = Units {
            angle: AngleUnit::Radian,
            ..Units::default()
        };
        assert_eq!(rad.angle(0.29846), "0.2985 rad");
    }

    #[test]
    fn the_choice_survives_storage_and_unknown_text_falls_back() {
        for pressure in PressureUnit::ALL {
            for flow in FlowUnit::ALL {
                for angle in AngleUnit::ALL {
                    let u = Units {
                        pressure,
                        flow,
                        angle,
                    };
                    assert_eq!(Units::from_storage(&u.to_storage()), u);
                }
            }
        }
        assert_eq!(Units::from_storage("kpa,???"), Units::default());
    }

    #[test]
    fn quantities_format_with_their_unit() {
        let u = Units::default();
        assert_eq!(Quantity::TimeMs.format_si(u, 0.05), "50.0 ms");
        assert_eq!(Quantity::Pressure.format_si(u, 16e6), "16.00 MPa");
        assert_eq!(Quantity::Angle.format_si(u, 0.1), "5.73°");
        assert_eq!(Quantity::Factor.format_si(u, 1.2345), "1.234");
        assert_eq!(Quantity::Frequency.unit(u), "Hz");
    }
}
