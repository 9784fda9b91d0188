//! Column headers → what they hold and the unit they carry: `Ps [psi]`, `Pump pressure (bar)`,
//! `P_s_MPa`, `swash_deg`, `Case drain flow [L/min]`, `oil_temp_C`, `Time (ms)`, `n_rpm`, …
//!
//! A header is split into a name and a unit: a bracketed unit (`[…]`, `(…)`, `{…}`), a DIN-style
//! `name / unit`, `name in unit`, or a last name token that is a unit (`_MPa`). The name is then
//! matched, case- and separator-insensitively, against the spellings DAQ exports use.

use super::Channel;
use super::units::{Quantity, Unit};

/// What a header names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Guess {
    Time,
    Channel(Channel),
}

impl Guess {
    fn quantity(self) -> Quantity {
        match self {
            Guess::Time => Quantity::Time,
            Guess::Channel(c) => c.quantity(),
        }
    }
}

/// A header read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct HeaderInfo {
    pub guess: Option<Guess>,
    /// The unit text the header carries, if any (it may not parse).
    pub unit_text: Option<String>,
}

/// Read one header.
pub(crate) fn read_header(header: &str) -> HeaderInfo {
    let (name, bracket_unit) = split_unit(header.trim());
    let tokens = tokens(&name);
    // Names that are all filler words to the tokenizer: LabVIEW's `X_Value`.
    let whole: String = name
        .chars()
        .filter(|c| c.is_alphanumeric())
        .flat_map(char::to_lowercase)
        .collect();
    if whole == "xvalue" {
        return HeaderInfo {
            guess: Some(Guess::Time),
            unit_text: bracket_unit,
        };
    }
    if let Some(unit) = bracket_unit {
        return HeaderInfo {
            guess: tame(classify(&tokens), Unit::parse(&unit)),
            unit_text: Some(unit),
        };
    }
    let full = classify(&tokens);
    let suffix = match tokens.split_last() {
        Some((last, rest)) if !rest.is_empty() => Unit::parse(last).map(|u| (u, last, rest)),
        _ => None,
    };
    if let Some((unit, text, rest)) = suffix {
        let stripped = classify(rest);
        if let Some(g) = tame(stripped, Some(unit))
            && (full.is_none() || unit.is_raw() || g.quantity() == unit.quantity())
        {
            return HeaderInfo {
                guess: Some(g),
                unit_text: Some(text.clone()),
            };
        }
    }
    // A header that is only a unit of its own quantity: `rpm`.
    let whole_unit = match tokens.as_slice() {
        [only] => Unit::parse(only)
            .filter(|u| full.is_some_and(|g| g.quantity() == u.quantity()))
            .map(|_| only.clone()),
        _ => None,
    };
    HeaderInfo {
        guess: full,
        unit_text: whole_unit,
    }
}

/// `t` is time, but `T [°C]` is a temperature.
fn tame(guess: Option<Guess>, unit: Option<Unit>) -> Option<Guess> {
    match (guess, unit) {
        (Some(Guess::Time), Some(u)) if u.quantity() == Quantity::Temperature => {
            Some(Guess::Channel(Channel::Temperature))
        }
        _ => guess,
    }
}

/// Split `Ps [psi]`, `Pump pressure (bar)`, `p / bar`, `Druck in bar` into name and unit text.
/// Of several bracket groups the last that is a unit wins; failing that, the last group.
fn split_unit(header: &str) -> (String, Option<String>) {
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut open: Option<(usize, char)> = None;
    for (i, c) in header.char_indices() {
        match c {
            '[' | '(' | '{' => open = Some((i, c)),
            ']' | ')' | '}' => {
                if let Some((start, o)) = open
                    && matches!((o, c), ('[', ']') | ('(', ')') | ('{', '}'))
                {
                    groups.push((start, i));
                }
                open = None;
            }
            _ => {}
        }
    }
    let inner = |&(s, e): &(usize, usize)| header.get(s + 1..e).unwrap_or("").trim().to_owned();
    let chosen = groups
        .iter()
        .rev()
        .find(|g| Unit::parse(&inner(g)).is_some())
        .or_else(|| groups.last().filter(|g| g.1 + 1 >= header.trim_end().len()));
    if let Some(g) = chosen {
        let mut name = String::new();
        let mut from = 0;
        for &(s, e) in &groups {
            name.push_str(header.get(from..s).unwrap_or(""));
            name.push(' ');
            from = e + 1;
        }
        name.push_str(header.get(from..).unwrap_or(""));
        return (name.trim().to_owned(), Some(inner(g)));
    }
    if let Some((name, unit)) = header.rsplit_once(" / ")
        && Unit::parse(unit).is_some()
    {
        return (name.trim().to_owned(), Some(unit.trim().to_owned()));
    }
    if let Some((name, unit)) = header.rsplit_once(" in ")
        && Unit::parse(unit).is_some()
    {
        return (name.trim().to_owned(), Some(unit.trim().to_owned()));
    }
    (header.to_owned(), None)
}

/// Lowercase alphanumeric tokens, without filler words and channel numbers (`CH1`, `AI0`).
fn tokens(name: &str) -> Vec<String> {
    name.split(|c: char| !(c.is_alphanumeric() || c == '°' || c == '³'))
        .filter(|t| !t.is_empty())
        .map(str::to_lowercase)
        .filter(|t| !is_filler(t))
        .collect()
}

fn is_filler(t: &str) -> bool {
    const FILLER: [&str; 12] = [
        "gauge", "measured", "meas", "actual", "act", "value", "signal", "sensor", "avg", "mean",
        "channel", "of",
    ];
    if FILLER.contains(&t) {
        return true;
    }
    ["ch", "ai", "ain", "chan"].iter().any(|p| {
        t.strip_prefix(p)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// The channel a name's tokens spell, if any.
fn classify(tokens: &[String]) -> Option<Guess> {
    use Channel::*;
    if tokens.is_empty() {
        return None;
    }
    let compact: String = tokens.concat();
    let exact: &[(&[&str], Guess)] = &[
        (
            &[
                "t",
                "time",
                "times",
                "timestamp",
                "timestamps",
                "zeit",
                "elapsed",
                "elapsedtime",
                "reltime",
                "relativetime",
                "sampletime",
                "tsec",
                "datetime",
                "zeitstempel",
                "uhrzeit",
                "datumuhrzeit",
                "datumzeit",
            ],
            Guess::Time,
        ),
        (
            &[
                "ps",
                "psupply",
                "pp",
                "ppump",
                "pout",
                "poutlet",
                "pd",
                "pdischarge",
                "pumppressure",
                "supplypressure",
                "outletpressure",
                "pumpoutletpressure",
                "dischargepressure",
                "pumpdischargepressure",
                "systempressure",
                "pressurepump",
                "pumpp",
                "pumpout",
            ],
            Guess::Channel(Ps),
        ),
        (
            &[
                "pcp",
                "pc",
                "pcontrol",
                "controlpressure",
                "controlpistonpressure",
                "pcontrolpiston",
                "cppressure",
                "pressurecp",
                "pistonpressure",
                "controlp",
            ],
            Guess::Channel(Pcp),
        ),
        (
            &[
                "phi",
                "φ",
                "ϕ",
                "swash",
                "swashangle",
                "swashplate",
                "swashplateangle",
                "swashplateposition",
                "swashposition",
                "angle",
                "yokeangle",
                "yoke",
            ],
            Guess::Channel(Phi),
        ),
        (
            &[
                "pl",
                "pload",
                "pls",
                "loadpressure",
                "lspressure",
                "loadsensepressure",
                "loadsensingpressure",
                "pressureload",
                "loadp",
            ],
            Guess::Channel(LoadPressure),
        ),
        (
            &[
                "qcd",
                "qcase",
                "qdrain",
                "qleak",
                "qleakage",
                "qc",
                "casedrain",
                "casedrainflow",
                "drainflow",
                "caseflow",
                "leakage",
                "leakageflow",
                "leakflow",
                "casedrainleakage",
                "qcasedrain",
                "cdflow",
            ],
            Guess::Channel(CaseDrainFlow),
        ),
        (
            &[
                "temp",
                "temperature",
                "toil",
                "oiltemp",
                "oiltemperature",
                "tcd",
                "tfluid",
                "fluidtemp",
                "fluidtemperature",
                "casedraintemp",
                "casedraintemperature",
                "tcase",
                "tempoil",
                "oilt",
            ],
            Guess::Channel(Temperature),
        ),
        (
            &[
                "n",
                "speed",
                "shaftspeed",
                "pumpspeed",
                "motorspeed",
                "omega",
                "ω",
                "rotationalspeed",
                "nshaft",
                "npump",
                "shaftrpm",
                "rpm",
            ],
            Guess::Channel(Speed),
        ),
    ];
    for (names, guess) in exact {
        if names.contains(&compact.as_str()) {
            return Some(*guess);
        }
    }
    let has = |w: &str| tokens.iter().any(|t| t == w);
    let starts = |w: &str| tokens.iter().any(|t| t.starts_with(w));
    let pressure = has("pressure") || has("press") || has("druck") || has("p");
    let temperature = starts("temp");
    if starts("swash") {
        return Some(Guess::Channel(Phi));
    }
    if temperature {
        return Some(Guess::Channel(Temperature));
    }
    if has("speed") {
        return Some(Guess::Channel(Speed));
    }
    if pressure {
        if has("case") || has("drain") || has("inlet") || has("suction") || has("tank") {
            return None;
        }
        if has("control") || has("cp") {
            return Some(Guess::Channel(Pcp));
        }
        if has("load") || has("ls") {
            return Some(Guess::Channel(LoadPressure));
        }
        if has("pump") || has("supply") || has("outlet") || has("discharge") || has("system") {
            return Some(Guess::Channel(Ps));
        }
        return None;
    }
    if (has("case") && has("drain")) || starts("leak") || (has("drain") && has("flow")) {
        return Some(Guess::Channel(CaseDrainFlow));
    }
    // catman's `Time  1 - default sample rate`, `Zeit  1 - Standardmessrate`.
    if has("time") || has("timestamp") || has("zeit") {
        return Some(Guess::Time);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(h: &str) -> (Option<Guess>, Option<String>) {
        let info = read_header(h);
        (info.guess, info.unit_text)
    }

    #[test]
    fn splits_units() {
        assert_eq!(split_unit("Ps [psi]"), ("Ps".into(), Some("psi".into())));
        assert_eq!(
            split_unit("Ps (gauge) [psi]").1,
            Some("psi".into()),
            "the group that is a unit"
        );
        assert_eq!(split_unit("p / bar").1, Some("bar".into()));
        assert_eq!(split_unit("Druck in bar").1, Some("bar".into()));
        assert_eq!(split_unit("Temperature (oil)").1, Some("oil".into()));
        assert_eq!(split_unit("Ps").1, None);
    }

    #[test]
    fn suffix_units_only_when_the_rest_is_a_name() {
        use Channel::*;
        assert_eq!(g("P_s"), (Some(Guess::Channel(Ps)), None));
        assert_eq!(g("p_c"), (Some(Guess::Channel(Pcp)), None));
        assert_eq!(g("t_s"), (Some(Guess::Time), Some("s".into())));
        assert_eq!(g("P_s_MPa"), (Some(Guess::Channel(Ps)), Some("mpa".into())));
        assert_eq!(
            g("T [°C]"),
            (Some(Guess::Channel(Temperature)), Some("°C".into()))
        );
        assert_eq!(g("Case drain pressure [bar]").0, None);
        assert_eq!(g("CH3 Ps [bar]").0, Some(Guess::Channel(Ps)));
        assert_eq!(g("sample").0, None);
        for stamp in [
            "Timestamp",
            "Date/Time",
            "DateTime",
            "Date Time (UTC)",
            "Zeitstempel",
        ] {
            assert_eq!(g(stamp).0, Some(Guess::Time), "{stamp}");
        }
        assert_eq!(g("Date").0, None, "a date alone is not the time");
    }
}
