//! Pump and circuit parameters, in SI units, with the defaults of `MODEL.md`.
//!
//! Every field names its unit and its source: Table A.1 of the thesis unless noted, with the
//! corrections and fitted values of `MODEL.md`. Values are plain data; [`PumpParams::validate`]
//! rejects non-physical ones with the name of the offending field.

use serde::{Deserialize, Serialize};

/// Which equation set to use for the control-piston leakage in the pump volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CpLeakageInPumpVolume {
    /// As published (eq. 3.7): `Q_cpl` is subtracted from the pump volume as well as from the
    /// control volume. It double counts about 0.2 % of the flow.
    #[default]
    Published,
    /// Consistent form: `Q_cpl` leaves only the control volume.
    Consistent,
}

/// Every parameter of the 7-state PCLS pump and its test circuit. SI units, gauge pressures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PumpParams {
    /// Oil density ρ, kg/m³ (A.1).
    pub rho_kg_m3: f64,
    /// Kinematic viscosity ν, m²/s (A.1 prints 0.3897 m²/s; it is 0.3897 St, ISO VG 68 at 50 °C).
    /// Informational: the laminar leakages are lumped into `c_cp` and `r_slope`.
    pub nu_m2_s: f64,
    /// Discharge coefficient C_d, – (A.1).
    pub cd: f64,
    /// Contraction coefficient C_c, – (A.1).
    pub cc: f64,
    /// Charging flow correction gain C_cc, – (A.2).
    pub ccc: f64,
    /// Discharging flow correction gain C_dc, – (A.2).
    pub cdc: f64,
    /// Jet angle α of the compensator flow force, rad (A.1).
    pub jet_angle_rad: f64,
    /// Load-sense spool mass m_ls, kg (A.1).
    pub m_ls_kg: f64,
    /// Load-sense spool radius r_ls, m (A.1; A_ls = π r_ls²).
    pub r_ls_m: f64,
    /// Margin spring rate k_ls, N/m (A.1).
    pub k_ls_n_m: f64,
    /// Spool viscous damping d_ls, N·s/m (A.1).
    pub d_ls_n_s_m: f64,
    /// Margin spring preload expressed as a pressure P_m, Pa (Tables 2.1, C.4; not in A.1).
    pub p_margin_pa: f64,
    /// Supply-port hole radius r_pso (orifice O1), m (A.1).
    pub r_pso_m: f64,
    /// Supply-port offset O_s (orifice O1), m (A.1).
    pub o_s_m: f64,
    /// Load-sense port hole radius r_pls (orifices O2, O4), m (A.1).
    pub r_pls_m: f64,
    /// Spool land overlap O_l, m (Section 2.4 sets 0; A.1 measures 0.12 mm).
    pub o_l_m: f64,
    /// Control-piston orifice radius r_cpo (fixed orifice O3), m (A.1).
    pub r_cpo_m: f64,
    /// Control-piston mass m_cp, kg (A.1).
    pub m_cp_kg: f64,
    /// Bias-piston mass m_bias, kg (A.1; swashplate inertia neglected as in the thesis).
    pub m_bias_kg: f64,
    /// Control-piston area A_cp, m² (fitted to Table 3.1: a 17.00 mm piston).
    pub a_cp_m2: f64,
    /// Effective pump-pressure area on the swash B = A_bias − C2/L, m² (fitted with A_cp).
    pub b_m2: f64,
    /// Piston-inertia swash moment coefficient C1, N·m/rad (N·m_p·r²·ω²/2).
    pub c1_nm_rad: f64,
    /// Bias spring rate k_bias, N/m (A.1).
    pub k_bias_n_m: f64,
    /// Bias spring preload F_bias, N (A.1).
    pub f_bias_n: f64,
    /// Swashplate/control-piston viscous damping K_ag, N·s/m (A.1).
    pub k_ag_n_s_m: f64,
    /// Control-piston lever arm L, m (A.1).
    pub lever_m: f64,
    /// Control-piston travel Y_max (x_cp = Y_max is zero flow), m (A.1).
    pub y_max_m: f64,
    /// Pump flow gain f_gain (flow per swash angle), m³/(s·rad) (A.1).
    pub f_gain_m3_s_rad: f64,
    /// Control-piston leakage coefficient C_cp, m⁴/(Pa·s) (fitted to Table 3.1).
    pub c_cp_m4_pa_s: f64,
    /// Control-piston leakage length at x_cp = 0, LP_max, m (A.1).
    pub lp_max_m: f64,
    /// Control-piston leakage length at x_cp = Y_max, LP_min, m (A.1).
    pub lp_min_m: f64,
    /// Pump (outlet) volume VB_pump, m³ (A.1).
    pub vb_pump_m3: f64,
    /// Load volume VB_load, m³ (A.1).
    pub vb_load_m3: f64,
    /// Control volume at x_cp = 0, V_cp, m³ (A.1 prints 2 mm³; it is 2 cm³).
    pub v_cp_m3: f64,
    /// Bulk modulus of the pump volume β_ps, Pa (Table 4.2 median).
    pub beta_ps_pa: f64,
    /// Bulk modulus of the load volume β_l, Pa (Table 4.2 median).
    pub beta_l_pa: f64,
    /// Bulk modulus of the control volume β_cp, Pa (Table 4.2 median).
    pub beta_cp_pa: f64,
    /// Laminar case-drain leakage conductance R_slope, m³/(s·Pa) (Table 4.2 median).
    pub r_slope_m3_s_pa: f64,
    /// Case-drain leakage intercept y_int, m³/s (Table C.1 median).
    pub y_int_m3_s: f64,
    /// Load-sense orifice constant K_ls (flow = K_ls·sqrt(2Δp/ρ)), m² (Table C.4).
    pub k_ls_orifice_m2: f64,
    /// Number of pistons N, – (A.1).
    pub n_pistons: u32,
    /// Shaft speed, rev/min (A.1).
    pub shaft_speed_rpm: f64,
    /// Regularisation pressure d of the signed square root, Pa (`MODEL.md`).
    pub sqrt_regularisation_pa: f64,
    /// End-stop penalty stiffness k_s, N/m (`MODEL.md`).
    pub stop_stiffness_n_m: f64,
    /// Control-piston end-stop damping c_s, N·s/m (`MODEL.md`).
    pub stop_damping_cp_n_s_m: f64,
    /// Spool end-stop damping c_s, N·s/m (`MODEL.md`).
    pub stop_damping_ls_n_s_m: f64,
    /// Where the control-piston leakage leaves the pump volume.
    pub cp_leakage_in_pump_volume: CpLeakageInPumpVolume,
}

impl Default for PumpParams {
    fn default() -> Self {
        Self {
            rho_kg_m3: 882.0,
            nu_m2_s: 3.897e-5,
            cd: 0.62,
            cc: 0.61,
            ccc: 8.5,
            cdc: 3.5,
            jet_angle_rad: 1.204,
            m_ls_kg: 9.22e-3,
            r_ls_m: 3.5e-3,
            k_ls_n_m: 47306.0,
            d_ls_n_s_m: 4.5,
            p_margin_pa: 1.0e6,
            r_pso_m: 1.9e-3,
            o_s_m: 1.1e-3,
            r_pls_m: 2.1e-3,
            o_l_m: 0.0,
            r_cpo_m: 0.53e-3,
            m_cp_kg: 51.3e-3,
            m_bias_kg: 72e-3,
            a_cp_m2: 2.26986e-4,
            b_m2: 7.14946e-5,
            c1_nm_rad: 4.05,
            k_bias_n_m: 12470.0,
            f_bias_n: 100.0,
            k_ag_n_s_m: 1000.0,
            lever_m: 0.055,
            y_max_m: 0.018,
            f_gain_m3_s_rad: 0.0018,
            c_cp_m4_pa_s: 3.584e-15,
            lp_max_m: 33.9e-3,
            lp_min_m: 12.7e-3,
            vb_pump_m3: 1.1e-3,
            vb_load_m3: 9.0e-5,
            v_cp_m3: 2.0e-6,
            beta_ps_pa: 1.75e9,
            beta_l_pa: 1.4e9,
            beta_cp_pa: 1.0e9,
            r_slope_m3_s_pa: R_SLOPE_MEDIAN_M3_S_PA,
            y_int_m3_s: 5.06e-6,
            k_ls_orifice_m2: 6.09e-6,
            n_pistons: 9,
            shaft_speed_rpm: 1740.0,
            sqrt_regularisation_pa: 1.0e4,
            stop_stiffness_n_m: 1.0e8,
            stop_damping_cp_n_s_m: 7.0e3,
            stop_damping_ls_n_s_m: 1.9e3,
            cp_leakage_in_pump_volume: CpLeakageInPumpVolume::Published,
        }
    }
}

/// Median leakage conductance of Table 4.2, m³/(s·Pa): `Y_rslope = 1` means this value.
pub const R_SLOPE_MEDIAN_M3_S_PA: f64 = 5.965e-12;

/// Multiplicative factors on the Table 4.2 medians (dimensionless; 1.0 = the median).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Factors {
    /// Leakage factor Y_rslope (R_slope = Y_rslope · 5.965e-12 m³/(s·Pa)).
    pub r_slope: f64,
    /// Pump-volume bulk-modulus factor Y_bps.
    pub beta_ps: f64,
    /// Load-volume bulk-modulus factor Y_bl.
    pub beta_l: f64,
    /// Control-volume bulk-modulus factor Y_bcp.
    pub beta_cp: f64,
}

impl Default for Factors {
    fn default() -> Self {
        Self {
            r_slope: 1.0,
            beta_ps: 1.0,
            beta_l: 1.0,
            beta_cp: 1.0,
        }
    }
}

impl Factors {
    /// The factor box of Table 4.2 as (min, max) per factor, in the order r_slope, β_ps, β_l, β_cp.
    pub const TABLE_4_2_BOX: [(f64, f64); 4] = [(0.01, 1.99), (0.8, 1.2), (0.8, 1.2), (0.8, 1.2)];

    /// The 16 corners of the Table 4.2 box.
    pub fn table_4_2_corners() -> Vec<Factors> {
        let b = Self::TABLE_4_2_BOX;
        (0..16u32)
            .map(|i| {
                let pick =
                    |bit: u32, (lo, hi): (f64, f64)| if i & (1 << bit) == 0 { lo } else { hi };
                Factors {
                    r_slope: pick(0, b[0]),
                    beta_ps: pick(1, b[1]),
                    beta_l: pick(2, b[2]),
                    beta_cp: pick(3, b[3]),
                }
            })
            .collect()
    }
}

/// A parameter that is not physical.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamsError {
    /// The field is NaN or infinite.
    #[error("parameter `{field}` is not a finite number (got {value})")]
    NotFinite { field: &'static str, value: f64 },
    /// The field must be strictly positive.
    #[error("parameter `{field}` must be greater than zero (got {value})")]
    NotPositive { field: &'static str, value: f64 },
    /// The field must be zero or positive.
    #[error("parameter `{field}` must not be negative (got {value})")]
    Negative { field: &'static str, value: f64 },
    /// Two fields contradict each other.
    #[error("parameters are inconsistent: {reason}")]
    Inconsistent { reason: String },
    /// A parameter file could not be parsed.
    #[error("parameter file: {message}")]
    Parse { message: String },
}

impl PumpParams {
    /// The Appendix A.1 reading of the bulk moduli (β_ps and β_cp swapped: 1.0 / 1.75 GPa).
    ///
    /// `MODEL.md` explains why the Table 4.2 reading is the default: with this one the swash sits
    /// on its stop about 30 ms after the step.
    pub fn with_table_a1_bulk_moduli(mut self) -> Self {
        self.beta_ps_pa = 1.0e9;
        self.beta_cp_pa = 1.75e9;
        self
    }

    /// These parameters with the bulk moduli and the leakage multiplied by `factors`.
    pub fn with_factors(&self, factors: &Factors) -> Self {
        let mut p = self.clone();
        p.r_slope_m3_s_pa *= factors.r_slope;
        p.beta_ps_pa *= factors.beta_ps;
        p.beta_l_pa *= factors.beta_l;
        p.beta_cp_pa *= factors.beta_cp;
        p
    }

    /// Parse from TOML text (any subset of fields; the rest keep their defaults), then validate.
    pub fn from_toml_str(text: &str) -> Result<Self, ParamsError> {
        let p: Self = toml::from_str(text).map_err(|e| ParamsError::Parse {
            message: e.to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Parse from JSON text (any subset of fields; the rest keep their defaults), then validate.
    pub fn from_json_str(text: &str) -> Result<Self, ParamsError> {
        let p: Self = serde_json::from_str(text).map_err(|e| ParamsError::Parse {
            message: format!("line {} column {}: {e}", e.line(), e.column()),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Reject non-physical values, naming the first offending field.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let positive: [(&'static str, f64); 37] = [
            ("rho_kg_m3", self.rho_kg_m3),
            ("nu_m2_s", self.nu_m2_s),
            ("cd", self.cd),
            ("cc", self.cc),
            ("ccc", self.ccc),
            ("cdc", self.cdc),
            ("m_ls_kg", self.m_ls_kg),
            ("r_ls_m", self.r_ls_m),
            ("k_ls_n_m", self.k_ls_n_m),
            ("r_pso_m", self.r_pso_m),
            ("r_pls_m", self.r_pls_m),
            ("r_cpo_m", self.r_cpo_m),
            ("m_cp_kg", self.m_cp_kg),
            ("a_cp_m2", self.a_cp_m2),
            ("b_m2", self.b_m2),
            ("lever_m", self.lever_m),
            ("y_max_m", self.y_max_m),
            ("f_gain_m3_s_rad", self.f_gain_m3_s_rad),
            ("lp_max_m", self.lp_max_m),
            ("lp_min_m", self.lp_min_m),
            ("vb_pump_m3", self.vb_pump_m3),
            ("vb_load_m3", self.vb_load_m3),
            ("v_cp_m3", self.v_cp_m3),
            ("beta_ps_pa", self.beta_ps_pa),
            ("beta_l_pa", self.beta_l_pa),
            ("beta_cp_pa", self.beta_cp_pa),
            ("k_ls_orifice_m2", self.k_ls_orifice_m2),
            ("shaft_speed_rpm", self.shaft_speed_rpm),
            ("sqrt_regularisation_pa", self.sqrt_regularisation_pa),
            ("stop_stiffness_n_m", self.stop_stiffness_n_m),
            ("stop_damping_cp_n_s_m", self.stop_damping_cp_n_s_m),
            ("stop_damping_ls_n_s_m", self.stop_damping_ls_n_s_m),
            ("k_ag_n_s_m", self.k_ag_n_s_m),
            ("d_ls_n_s_m", self.d_ls_n_s_m),
            ("jet_angle_rad", self.jet_angle_rad),
            ("p_margin_pa", self.p_margin_pa),
            ("k_bias_n_m", self.k_bias_n_m),
        ];
        let non_negative: [(&'static str, f64); 7] = [
            ("o_s_m", self.o_s_m),
            ("o_l_m", self.o_l_m),
            ("m_bias_kg", self.m_bias_kg),
            ("c1_nm_rad", self.c1_nm_rad),
            ("c_cp_m4_pa_s", self.c_cp_m4_pa_s),
            ("r_slope_m3_s_pa", self.r_slope_m3_s_pa),
            ("f_bias_n", self.f_bias_n),
        ];
        for (field, value) in positive.iter().chain(non_negative.iter()).copied() {
            if !value.is_finite() {
                return Err(ParamsError::NotFinite { field, value });
            }
        }
        if !self.y_int_m3_s.is_finite() {
            return Err(ParamsError::NotFinite {
                field: "y_int_m3_s",
                value: self.y_int_m3_s,
            });
        }
        for (field, value) in positive {
            if value <= 0.0 {
                return Err(ParamsError::NotPositive { field, value });
            }
        }
        for (field, value) in non_negative {
            if value < 0.0 {
                return Err(ParamsError::Negative { field, value });
            }
        }
        if self.n_pistons == 0 {
            return Err(ParamsError::NotPositive {
                field: "n_pistons",
                value: 0.0,
            });
        }
        if self.lp_min_m > self.lp_max_m {
            return Err(ParamsError::Inconsistent {
                reason: format!(
                    "lp_min_m ({}) exceeds lp_max_m ({}): the control-piston leakage length must shrink with travel",
                    self.lp_min_m, self.lp_max_m
                ),
            });
        }
        if self.jet_angle_rad >= std::f64::consts::FRAC_PI_2 {
            return Err(ParamsError::Inconsistent {
                reason: format!("jet_angle_rad ({}) must be below π/2", self.jet_angle_rad),
            });
        }
        Ok(())
    }

    /// Piston frequency N·rpm/60, Hz (261 Hz at the defaults).
    pub fn piston_frequency_hz(&self) -> f64 {
        f64::from(self.n_pistons) * self.shaft_speed_rpm / 60.0
    }

    /// Shaft frequency rpm/60, Hz (29 Hz at the defaults).
    pub fn shaft_frequency_hz(&self) -> f64 {
        self.shaft_speed_rpm / 60.0
    }

    /// Swash angle φ for a control-piston position, rad: `atan((Y_max − x_cp)/L)`.
    pub fn swash_angle_rad(&self, x_cp_m: f64) -> f64 {
        ((self.y_max_m - x_cp_m) / self.lever_m).atan()
    }

    /// Control-piston position for a swash angle, m (inverse of [`Self::swash_angle_rad`]).
    pub fn x_cp_for_swash_angle_m(&self, phi_rad: f64) -> f64 {
        self.y_max_m - self.lever_m * phi_rad.tan()
    }

    /// Spool area A_ls = π r_ls², m².
    pub fn a_ls_m2(&self) -> f64 {
        std::f64::consts::PI * self.r_ls_m * self.r_ls_m
    }

    /// Case-drain leakage flow `R_slope·P_s + y_int` at a pump pressure, m³/s.
    pub fn case_drain_flow_m3_s(&self, ps_pa: f64) -> f64 {
        self.r_slope_m3_s_pa * ps_pa + self.y_int_m3_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_json_and_toml() {
        let p = PumpParams::default();
        p.validate().unwrap();
        let json = serde_json::to_string(&p).unwrap();
        assert_eq!(PumpParams::from_json_str(&json).unwrap(), p);
        let toml_text = toml::to_string(&p).unwrap();
        assert_eq!(PumpParams::from_toml_str(&toml_text).unwrap(), p);
    }

    #[test]
    fn a_partial_file_keeps_the_other_defaults() {
        let p = PumpParams::from_toml_str("beta_ps_pa = 1.5e9\n").unwrap();
        assert_eq!(p.beta_ps_pa, 1.5e9);
        assert_eq!(p.beta_l_pa, PumpParams::default().beta_l_pa);
    }

    #[test]
    fn validation_names_the_field() {
        let p = PumpParams {
            vb_pump_m3: -1e-3,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(
            e,
            ParamsError::NotPositive {
                field: "vb_pump_m3",
                value: -1e-3
            }
        );
        assert!(e.to_string().contains("vb_pump_m3"));

        let p = PumpParams {
            beta_l_pa: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(ParamsError::NotPositive {
                field: "beta_l_pa",
                ..
            })
        ));

        let p = PumpParams {
            r_slope_m3_s_pa: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(ParamsError::NotFinite {
                field: "r_slope_m3_s_pa",
                ..
            })
        ));
    }

    #[test]
    fn unknown_fields_and_bad_syntax_are_rejected_with_a_place() {
        let e = PumpParams::from_toml_str("beta_pss_pa = 1.0\n").unwrap_err();
        assert!(e.to_string().contains("beta_pss_pa"), "{e}");
        let e = PumpParams::from_json_str("{\"beta_ps_pa\": }").unwrap_err();
        assert!(e.to_string().contains("line 1 column"), "{e}");
    }

    #[test]
    fn derived_quantities_match_model_md() {
        let p = PumpParams::default();
        assert!((p.a_ls_m2() - 3.848e-5).abs() < 1e-8);
        assert!((p.piston_frequency_hz() - 261.0).abs() < 1e-9);
        assert!((p.shaft_frequency_hz() - 29.0).abs() < 1e-9);
        let phi = 0.2;
        assert!((p.swash_angle_rad(p.x_cp_for_swash_angle_m(phi)) - phi).abs() < 1e-15);
    }

    #[test]
    fn factors_scale_the_medians() {
        let f = Factors {
            r_slope: 1.99,
            beta_ps: 0.8,
            beta_l: 1.2,
            beta_cp: 1.0,
        };
        let p = PumpParams::default().with_factors(&f);
        assert!((p.r_slope_m3_s_pa - 1.187e-11).abs() < 1e-14);
        assert!((p.beta_ps_pa - 1.4e9).abs() < 1.0);
        assert_eq!(Factors::table_4_2_corners().len(), 16);
    }
}
