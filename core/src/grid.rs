//! The estimator's signals and sampling grid (`MODEL.md`: 300 uniform points over the [0, 0.4] s
//! window, the first dropped, signals concatenated Ps, Pcp, φ).

use serde::{Deserialize, Serialize};

/// A measured or simulated signal the estimator can read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    /// Pump outlet pressure P_s, Pa.
    Ps,
    /// Control-piston pressure P_cp, Pa.
    Pcp,
    /// Swash angle φ, rad.
    Phi,
}

impl Signal {
    /// All signals in concatenation order.
    pub const ALL: [Signal; 3] = [Signal::Ps, Signal::Pcp, Signal::Phi];

    /// Short name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Ps => "ps",
            Signal::Pcp => "pcp",
            Signal::Phi => "phi",
        }
    }

    /// SI unit of the signal.
    pub fn unit(self) -> &'static str {
        match self {
            Signal::Ps | Signal::Pcp => "Pa",
            Signal::Phi => "rad",
        }
    }

    /// Position in concatenation order.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl std::str::FromStr for Signal {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Signal::ALL
            .into_iter()
            .find(|g| g.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| format!("unknown signal `{s}` (expected ps, pcp or phi)"))
    }
}

/// Parse a comma-separated signal list such as `ps,pcp,phi` (sorted, without duplicates).
pub fn parse_signal_set(text: &str) -> Result<Vec<Signal>, String> {
    let mut set: Vec<Signal> = text
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    set.sort();
    set.dedup();
    if set.is_empty() {
        return Err("the signal set is empty (expected e.g. ps,pcp,phi)".into());
    }
    Ok(set)
}

/// The onset threshold as a fraction of the step height (10 %): where the grid's window starts
/// on a step, and where [`crate::steps`] puts a detected step's onset.
pub const DEFAULT_ONSET_FRACTION: f64 = 0.1;

/// How a window is placed on a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum Alignment {
    /// The instant the load orifice switched is at `t_step_s`. Simulation only: a log does not
    /// record when the valve moved, so estimators trained this way are not used on logs.
    StepTime,
    /// The onset rule of [`crate::steps`]: the pump pressure passes `fraction` of its step at
    /// `t_step_s`, on simulated and measured data alike.
    Onset {
        /// Fraction of the step height, – (0.1).
        fraction: f64,
    },
}

impl Alignment {
    /// The onset rule at its default fraction (10 %).
    pub const ONSET: Alignment = Alignment::Onset {
        fraction: DEFAULT_ONSET_FRACTION,
    };

    fn step_time() -> Self {
        Alignment::StepTime
    }
}

/// A uniform grid over the step-test window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Window end, s (the window starts at 0; the step is at `t_step_s`).
    pub t_end_s: f64,
    /// Time of the step inside the window, s.
    pub t_step_s: f64,
    /// Uniform points over the window including both ends, before dropping the first.
    pub points: usize,
    /// How the window sits on the step (artifacts without the field were step-time aligned).
    #[serde(default = "Alignment::step_time")]
    pub alignment: Alignment,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            t_end_s: 0.4,
            t_step_s: 0.05,
            points: 300,
            alignment: Alignment::ONSET,
        }
    }
}

impl Grid {
    /// Samples per signal (the first point of the window is dropped): 299 by default.
    pub fn len(&self) -> usize {
        self.points.saturating_sub(1)
    }

    /// True for a degenerate grid.
    pub fn is_empty(&self) -> bool {
        self.points < 2
    }

    /// The sample times, s (first point dropped).
    pub fn times_s(&self) -> Vec<f64> {
        (1..self.points)
            .map(|i| self.t_end_s * i as f64 / (self.points - 1) as f64)
            .collect()
    }

    /// Sample spacing, s.
    pub fn dt_s(&self) -> f64 {
        self.t_end_s / (self.points - 1) as f64
    }
}
