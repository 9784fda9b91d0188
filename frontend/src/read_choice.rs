//! The upload page's read options from what was picked: a column of the file by name (and a
//! unit) per channel, the time column, the rate, the date order, the block; and the words the
//! page offers a file's columns in. Plain Rust, tested natively.

use pumpwatch_core::log::{
    Channel, ColumnGuess, ColumnMapping, ColumnRef, DateOrder, FileColumn, ReadOptions, TimeColumn,
    Unit,
};

/// One channel's pick: the column's header (empty: as the reader guesses) and the unit (empty:
/// the file's).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Pick {
    pub column: String,
    pub unit: String,
}

/// Everything picked on the page.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadChoice {
    pub picks: Vec<(Channel, Pick)>,
    /// Empty: a column whose name says time; `ignore`: none; else a header.
    pub time_column: String,
    /// Hz, for a file without a time column (empty: the file's).
    pub rate_hz: String,
    /// Empty, `dmy` or `mdy`.
    pub date_order: String,
    pub block: Option<usize>,
}

/// The units offered for a channel, as the reader spells them.
pub fn units_for(channel: Channel) -> &'static [&'static str] {
    match channel {
        Channel::Ps | Channel::Pcp | Channel::LoadPressure => {
            &["bar", "psi", "MPa", "kPa", "Pa", "bara", "psia"]
        }
        Channel::Phi => &["deg", "rad"],
        Channel::CaseDrainFlow => &["L/min", "gpm", "mL/min", "m3/s"],
        Channel::Temperature => &["degC", "K", "degF"],
        Channel::Speed => &["rpm", "Hz", "rad/s"],
    }
}

/// A column as the page lists it: `Pressure CH=2 — bar` and what its name says
/// (`— time`, `— guessed: pump pressure Ps`).
pub fn column_label(c: &FileColumn) -> String {
    let mut out = c.header.clone();
    if let Some(u) = &c.unit {
        out += &format!(" — {u}");
    }
    match c.guess {
        Some(ColumnGuess::Time) => out += " — time",
        Some(ColumnGuess::Channel(ch)) => out += &format!(" — guessed: {}", ch.description()),
        None => {}
    }
    out
}

/// The column the reader guessed for `channel`, if one.
pub fn guessed_column(columns: &[FileColumn], channel: Channel) -> Option<&FileColumn> {
    columns
        .iter()
        .find(|c| c.guess == Some(ColumnGuess::Channel(channel)))
}

impl ReadChoice {
    /// The read options picked, checked (a unit or a rate the reader would refuse is said here,
    /// with the field's label).
    pub fn options(&self) -> Result<ReadOptions, String> {
        let mut mapping = Vec::new();
        for (channel, pick) in &self.picks {
            let column = pick.column.trim();
            if column.is_empty() {
                continue;
            }
            let unit = match pick.unit.trim() {
                "" => None,
                u => Some(Unit::parse(u).ok_or_else(|| {
                    format!(
                        "{}: “{u}” is not a unit the reader knows",
                        channel.description()
                    )
                })?),
            };
            mapping.push(ColumnMapping {
                column: ColumnRef::Name(column.to_owned()),
                channel: *channel,
                unit,
                scale: None,
            });
        }
        let time_column = match self.time_column.trim() {
            "" => TimeColumn::Auto,
            "ignore" => TimeColumn::Ignore,
            name => TimeColumn::Column {
                column: ColumnRef::Name(name.to_owned()),
                unit: None,
            },
        };
        let sample_rate_hz = match self.rate_hz.trim().replace(',', ".").as_str() {
            "" => None,
            r => Some(
                r.parse::<f64>()
                    .ok()
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .ok_or_else(|| format!("sample rate: “{r}” is not a positive number of Hz"))?,
            ),
        };
        let date_order = match self.date_order.as_str() {
            "dmy" => Some(DateOrder::Dmy),
            "mdy" => Some(DateOrder::Mdy),
            _ => None,
        };
        Ok(ReadOptions {
            mapping,
            time_column,
            sample_rate_hz,
            date_order,
            block: self.block,
            ..ReadOptions::default()
        })
    }

    /// The `read_options` form field: `None` when nothing was picked (the server's defaults),
    /// else the object of the options that were (only those).
    pub fn json(&self) -> Result<Option<String>, String> {
        let o = self.options()?;
        let mut object = serde_json::Map::new();
        if !o.mapping.is_empty() {
            object.insert("mapping".into(), to_json(&o.mapping));
        }
        if o.time_column != TimeColumn::Auto {
            object.insert("time_column".into(), to_json(&o.time_column));
        }
        if let Some(r) = o.sample_rate_hz {
            object.insert("sample_rate_hz".into(), r.into());
        }
        if let Some(d) = o.date_order {
            object.insert("date_order".into(), to_json(&d));
        }
        if let Some(b) = o.block {
            object.insert("block".into(), b.into());
        }
        Ok((!object.is_empty()).then(|| serde_json::Value::Object(object).to_string()))
    }
}

/// A value as JSON (these serialise infallibly: plain enums and lists of them).
fn to_json<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(header: &str, unit: Option<&str>, guess: Option<ColumnGuess>) -> FileColumn {
        FileColumn {
            index: 0,
            header: header.into(),
            unit: unit.map(Into::into),
            guess,
        }
    }

    #[test]
    fn nothing_picked_is_no_field() {
        assert_eq!(ReadChoice::default().json(), Ok(None));
    }

    #[test]
    fn a_column_by_name_and_the_read_options_picked() {
        let choice = ReadChoice {
            picks: vec![
                (
                    Channel::Ps,
                    Pick {
                        column: "Pressure CH=2".into(),
                        unit: String::new(),
                    },
                ),
                (Channel::Pcp, Pick::default()),
                (
                    Channel::Phi,
                    Pick {
                        column: "LVDT_ne CH=7".into(),
                        unit: "deg".into(),
                    },
                ),
            ],
            time_column: "ignore".into(),
            rate_hz: "2,5".into(),
            date_order: "dmy".into(),
            block: Some(2),
        };
        let json: serde_json::Value =
            serde_json::from_str(&choice.json().unwrap().unwrap()).unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "mapping": [
                    {"column": "Pressure CH=2", "channel": "ps", "unit": null, "scale": null},
                    {"column": "LVDT_ne CH=7", "channel": "phi", "unit": "deg", "scale": null}
                ],
                "time_column": "ignore",
                "sample_rate_hz": 2.5,
                "date_order": "dmy",
                "block": 2
            })
        );
        // The server reads it back as the same options.
        let back: ReadOptions = serde_json::from_value(json).unwrap();
        assert_eq!(back, choice.options().unwrap());
    }

    #[test]
    fn a_bad_unit_or_rate_is_said_with_its_field() {
        let mut choice = ReadChoice {
            picks: vec![(
                Channel::Ps,
                Pick {
                    column: "P".into(),
                    unit: "atm".into(),
                },
            )],
            ..ReadChoice::default()
        };
        assert_eq!(
            choice.json(),
            Err("pump pressure Ps: “atm” is not a unit the reader knows".into())
        );
        choice.picks.clear();
        choice.rate_hz = "fast".into();
        assert!(choice.json().unwrap_err().starts_with("sample rate"));
    }

    #[test]
    fn columns_are_listed_with_their_unit_and_guess() {
        let cols = [
            column(
                "Time  1 - default sample rate CH=1",
                Some("s"),
                Some(ColumnGuess::Time),
            ),
            column("Pressure CH=2", Some("bar"), None),
            column(
                "Ps [psi]",
                Some("psi"),
                Some(ColumnGuess::Channel(Channel::Ps)),
            ),
        ];
        assert_eq!(
            column_label(&cols[0]),
            "Time  1 - default sample rate CH=1 — s — time"
        );
        assert_eq!(column_label(&cols[1]), "Pressure CH=2 — bar");
        assert_eq!(
            column_label(&cols[2]),
            "Ps [psi] — psi — guessed: pump pressure Ps"
        );
        assert_eq!(
            guessed_column(&cols, Channel::Ps).map(|c| c.header.as_str()),
            Some("Ps [psi]")
        );
        for c in Channel::ALL {
            for u in units_for(c) {
                let unit = Unit::parse(u).unwrap_or_else(|| panic!("{u}"));
                assert_eq!(unit.quantity(), c.quantity(), "{u}");
            }
        }
    }
}
