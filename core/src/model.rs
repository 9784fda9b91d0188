//! The 7-state nonlinear model of the PCLS pump and its test circuit (thesis Ch. 2, eqs. 3.1–3.7,
//! as fixed by `MODEL.md`): right-hand side, analytic Jacobian and flow breakdown.
//!
//! State order (all SI): `[x_ls m, v_ls m/s, P_cp Pa, x_cp m, v_cp m/s, P_L Pa, P_s Pa]`.
//! End stops are penalty springs with dampers (`MODEL.md`: k_s = 1e8 N/m, c_s = 7.0e3 / 1.9e3 N·s/m)
//! that act only while a piston penetrates its stop; the fixtures use exactly this stop model.

use crate::params::{CpLeakageInPumpVolume, PumpParams};
use std::f64::consts::PI;

/// Number of states.
pub const N_STATES: usize = 7;
/// Index of the load-sense spool position x_ls, m.
pub const X_LS: usize = 0;
/// Index of the spool velocity v_ls, m/s.
pub const V_LS: usize = 1;
/// Index of the control-piston pressure P_cp, Pa.
pub const P_CP: usize = 2;
/// Index of the control-piston position x_cp, m (0 = full stroke, Y_max = zero flow).
pub const X_CP: usize = 3;
/// Index of the control-piston velocity v_cp, m/s.
pub const V_CP: usize = 4;
/// Index of the load pressure P_L, Pa.
pub const P_L: usize = 5;
/// Index of the pump outlet pressure P_s, Pa.
pub const P_S: usize = 6;

/// Names of the states with their units, in state order.
pub const STATE_NAMES: [&str; N_STATES] = [
    "x_ls_m", "v_ls_m_s", "pcp_pa", "x_cp_m", "v_cp_m_s", "pload_pa", "ps_pa",
];

/// A state vector in the order above.
pub type State = [f64; N_STATES];
/// A dense Jacobian, `jac[i][j] = ∂f_i/∂x_j`.
pub type Jacobian = [[f64; N_STATES]; N_STATES];

/// The pump and circuit with one load orifice setting: the right-hand side `dx/dt = f(x)`.
///
/// Constants derived from the parameters are computed once here, not per call.
#[derive(Debug, Clone)]
pub struct PumpModel {
    params: PumpParams,
    /// Load orifice constant K_load, m².
    k_load_m2: f64,
    /// sqrt(2/ρ), (m³/kg)^½.
    s: f64,
    a_ls: f64,
    /// Flow-force coefficient 2·Cd²/Cc·cos α, –.
    c_f: f64,
    lp_slope: f64,
    o3: f64,
    m_cp_total: f64,
    x_ls_min: f64,
    x_ls_max: f64,
}

/// Every flow of the model at one state, m³/s (signs as in `MODEL.md`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Flows {
    /// Geometric pump flow f_gain·φ.
    pub pump_m3_s: f64,
    /// Through the load-sense orifice, pump → load volume.
    pub load_sense_m3_s: f64,
    /// Through the load orifice, load volume → tank.
    pub load_m3_s: f64,
    /// Case-drain leakage R_slope·P_s + y_int.
    pub case_drain_m3_s: f64,
    /// Compensator flow into the control volume (negative when discharging to tank).
    pub compensator_m3_s: f64,
    /// Control-piston leakage to the case.
    pub cp_leakage_m3_s: f64,
    /// Net flow into the pump volume (zero at steady state).
    pub pump_volume_net_m3_s: f64,
}

/// Signed square root with a finite slope at zero: `Δp / (Δp² + d²)^¼`, and its derivative.
#[inline]
fn signed_sqrt(dp: f64, d: f64) -> (f64, f64) {
    let u = dp * dp + d * d;
    let q = u.sqrt().sqrt();
    // One division for both (the model evaluates this three times per right-hand side).
    let inverse_u_q = 1.0 / (u * q);
    let value = dp * u * inverse_u_q;
    let slope = (0.5 * dp * dp + d * d) * inverse_u_q;
    (value, slope)
}

/// Area of a round hole of radius `r` uncovered to depth `h` by a straight land, m², and its
/// derivative d(area)/dh (the chord length).
#[inline]
pub fn circular_segment(r: f64, h: f64) -> (f64, f64) {
    if h <= 0.0 {
        (0.0, 0.0)
    } else if h >= 2.0 * r {
        (PI * r * r, 0.0)
    } else {
        let c = (h * (2.0 * r - h)).sqrt();
        // acos(1 − h/r) written as 2·asin(sqrt(h/2r)): acos is ill-conditioned near 1, and the
        // spool works at h ≈ 5 µm on a 2 mm hole.
        let area = 2.0 * r * r * (h / (2.0 * r)).sqrt().asin() - (r - h) * c;
        (area, 2.0 * c)
    }
}

/// Area of orifices in series, `(Σ Aᵢ⁻²)^(−½)`, and its derivative from the areas' derivatives.
#[inline]
fn series_area(areas: &[(f64, f64)]) -> (f64, f64) {
    if areas.iter().any(|&(a, _)| a <= 0.0) {
        return (0.0, 0.0);
    }
    // Each area's reciprocal once: Σ Aᵢ⁻² and Σ A'ᵢ·Aᵢ⁻³ from it.
    let (sum, d_sum_weighted) = areas.iter().fold((0.0, 0.0), |(s, w), &(a, da)| {
        let inverse = 1.0 / a;
        let inverse_sq = inverse * inverse;
        (s + inverse_sq, w + da * inverse_sq * inverse)
    });
    let area = 1.0 / sum.sqrt();
    (area, area * area * area * d_sum_weighted)
}

/// Compensator flow and flow force with their partial derivatives.
#[derive(Debug, Clone, Copy, Default)]
struct Compensator {
    /// Flow into the control volume, m³/s.
    q: f64,
    dq_dxls: f64,
    dq_dps: f64,
    dq_dpcp: f64,
    /// Axial flow force on the spool, N.
    force: f64,
    df_dxls: f64,
    df_dps: f64,
    df_dpcp: f64,
    /// True while charging (flow taken from the pump volume).
    charging: bool,
}

/// Penalty end stop: force and its derivatives wrt position and velocity.
#[inline]
fn stop_force(x: f64, v: f64, lo: f64, hi: f64, k: f64, c: f64) -> (f64, f64, f64) {
    if x < lo {
        (-k * (x - lo) - c * v, -k, -c)
    } else if x > hi {
        (-k * (x - hi) - c * v, -k, -c)
    } else {
        (0.0, 0.0, 0.0)
    }
}

impl PumpModel {
    /// The model with load orifice constant `k_load_m2` (m²). Parameters are assumed validated.
    pub fn new(params: &PumpParams, k_load_m2: f64) -> Self {
        let p = params;
        Self {
            params: p.clone(),
            k_load_m2,
            s: (2.0 / p.rho_kg_m3).sqrt(),
            a_ls: p.a_ls_m2(),
            c_f: 2.0 * p.cd * p.cd / p.cc * p.jet_angle_rad.cos(),
            lp_slope: (p.lp_max_m - p.lp_min_m) / p.y_max_m,
            o3: PI * p.r_cpo_m * p.r_cpo_m,
            m_cp_total: p.m_cp_kg + p.m_bias_kg,
            x_ls_min: -2.0 * p.r_pls_m,
            x_ls_max: p.o_s_m + 2.0 * p.r_pso_m,
        }
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &PumpParams {
        &self.params
    }

    /// Load orifice constant K_load, m².
    pub fn k_load_m2(&self) -> f64 {
        self.k_load_m2
    }

    /// The same model with another load orifice constant, m².
    pub fn with_k_load(&self, k_load_m2: f64) -> Self {
        Self {
            k_load_m2,
            ..self.clone()
        }
    }

    /// sqrt(2/ρ): orifice flow is `K·s·sqrt(Δp)`.
    pub fn orifice_factor(&self) -> f64 {
        self.s
    }

    fn compensator(&self, x_ls: f64, ps: f64, pcp: f64) -> Compensator {
        let p = &self.params;
        let d = p.sqrt_regularisation_pa;
        if x_ls > 0.0 {
            let (o1, do1) = circular_segment(p.r_pso_m, 2.0 * p.r_pso_m + p.o_s_m - x_ls);
            let (o2, do2) = circular_segment(p.r_pls_m, x_ls - p.o_l_m);
            let (a, da) = series_area(&[(o1, -do1), (o2, do2), (self.o3, 0.0)]);
            let dp = ps - pcp;
            let (sq, dsq) = signed_sqrt(dp, d);
            let g = p.cd * p.ccc * self.s;
            let h = self.c_f * p.ccc;
            Compensator {
                q: g * a * sq,
                dq_dxls: g * da * sq,
                dq_dps: g * a * dsq,
                dq_dpcp: -g * a * dsq,
                force: -h * a * dp,
                df_dxls: -h * da * dp,
                df_dps: -h * a,
                df_dpcp: h * a,
                charging: true,
            }
        } else if x_ls < 0.0 {
            let (o4, do4) = circular_segment(p.r_pls_m, -x_ls - p.o_l_m);
            let (a, da) = series_area(&[(self.o3, 0.0), (o4, -do4)]);
            let (sq, dsq) = signed_sqrt(pcp, d);
            let g = p.cd * p.cdc * self.s;
            let h = self.c_f * p.cdc;
            Compensator {
                q: -g * a * sq,
                dq_dxls: -g * da * sq,
                dq_dps: 0.0,
                dq_dpcp: -g * a * dsq,
                force: h * a * pcp,
                df_dxls: h * da * pcp,
                df_dps: 0.0,
                df_dpcp: h * a,
                charging: false,
            }
        } else {
            Compensator::default()
        }
    }

    fn cp_leakage_in_pump_volume(&self) -> f64 {
        match self.params.cp_leakage_in_pump_volume {
            CpLeakageInPumpVolume::Published => 1.0,
            CpLeakageInPumpVolume::Consistent => 0.0,
        }
    }

    /// All flows at state `x`, m³/s.
    pub fn flows(&self, x: &State) -> Flows {
        let p = &self.params;
        let d = p.sqrt_regularisation_pa;
        let comp = self.compensator(x[X_LS], x[P_S], x[P_CP]);
        let phi = p.swash_angle_rad(x[X_CP]);
        let pump = p.f_gain_m3_s_rad * phi;
        let load_sense = p.k_ls_orifice_m2 * self.s * signed_sqrt(x[P_S] - x[P_L], d).0;
        let load = self.k_load_m2 * self.s * signed_sqrt(x[P_L], d).0;
        let case_drain = p.case_drain_flow_m3_s(x[P_S]);
        let cp_leakage = p.c_cp_m4_pa_s * x[P_CP] / (p.lp_max_m - self.lp_slope * x[X_CP]);
        let charging = if comp.charging { comp.q } else { 0.0 };
        Flows {
            pump_m3_s: pump,
            load_sense_m3_s: load_sense,
            load_m3_s: load,
            case_drain_m3_s: case_drain,
            compensator_m3_s: comp.q,
            cp_leakage_m3_s: cp_leakage,
            pump_volume_net_m3_s: pump
                - load_sense
                - charging
                - case_drain
                - self.cp_leakage_in_pump_volume() * cp_leakage,
        }
    }

    /// The right-hand side `dx/dt = f(x)`.
    pub fn rhs(&self, x: &State, dx: &mut State) {
        self.eval(x, dx, None);
    }

    /// The analytic Jacobian `∂f/∂x` at `x`.
    pub fn jacobian(&self, x: &State, jac: &mut Jacobian) {
        let mut dx = [0.0; N_STATES];
        self.eval(x, &mut dx, Some(jac));
    }

    /// The right-hand side and the analytic Jacobian at `x`, from one evaluation.
    pub fn rhs_and_jacobian(&self, x: &State, dx: &mut State, jac: &mut Jacobian) {
        self.eval(x, dx, Some(jac));
    }

    /// Jacobian-vector product `(∂f/∂x)·v`, via the analytic Jacobian.
    pub fn jacobian_times(&self, x: &State, v: &State, out: &mut State) {
        let mut jac = [[0.0; N_STATES]; N_STATES];
        self.jacobian(x, &mut jac);
        for (o, row) in out.iter_mut().zip(jac.iter()) {
            *o = row.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
        }
    }

    /// `∂f/∂K_load` at `x`: how a change of the load orifice drives the states (only P_L moves).
    pub fn load_orifice_input(&self, x: &State) -> State {
        let p = &self.params;
        let mut b = [0.0; N_STATES];
        b[P_L] =
            -p.beta_l_pa / p.vb_load_m3 * self.s * signed_sqrt(x[P_L], p.sqrt_regularisation_pa).0;
        b
    }

    fn eval(&self, x: &State, dx: &mut State, jac: Option<&mut Jacobian>) {
        let p = &self.params;
        let d = p.sqrt_regularisation_pa;
        let [x_ls, v_ls, pcp, x_cp, v_cp, pl, ps] = *x;

        let comp = self.compensator(x_ls, ps, pcp);
        let (f_stop_ls, dfs_ls_dx, dfs_ls_dv) = stop_force(
            x_ls,
            v_ls,
            self.x_ls_min,
            self.x_ls_max,
            p.stop_stiffness_n_m,
            p.stop_damping_ls_n_s_m,
        );
        let (f_stop_cp, dfs_cp_dx, dfs_cp_dv) = stop_force(
            x_cp,
            v_cp,
            0.0,
            p.y_max_m,
            p.stop_stiffness_n_m,
            p.stop_damping_cp_n_s_m,
        );

        // Control-piston leakage through a gap whose length shrinks with travel (2.9–2.10).
        let gap = p.lp_max_m - self.lp_slope * x_cp;
        let q_cpl = p.c_cp_m4_pa_s * pcp / gap;
        let dqcpl_dpcp = p.c_cp_m4_pa_s / gap;
        let dqcpl_dxcp = p.c_cp_m4_pa_s * pcp * self.lp_slope / (gap * gap);

        let u = (p.y_max_m - x_cp) / p.lever_m;
        let phi = u.atan();
        let dphi_dxcp = -1.0 / (p.lever_m * (1.0 + u * u));

        let (sq_ls, dsq_ls) = signed_sqrt(ps - pl, d);
        let q_ls = p.k_ls_orifice_m2 * self.s * sq_ls;
        let dqls_d = p.k_ls_orifice_m2 * self.s * dsq_ls;
        let (sq_load, dsq_load) = signed_sqrt(pl, d);
        let q_load = self.k_load_m2 * self.s * sq_load;
        let dqload_dpl = self.k_load_m2 * self.s * dsq_load;

        let v_ctl = p.v_cp_m3 + p.a_cp_m2 * x_cp;
        let cp_net = comp.q - p.a_cp_m2 * v_cp - q_cpl;
        let k_cp = p.beta_cp_pa / v_ctl;
        let k_l = p.beta_l_pa / p.vb_load_m3;
        let k_ps = p.beta_ps_pa / p.vb_pump_m3;
        let w_cpl = self.cp_leakage_in_pump_volume();
        let q_charge = if comp.charging { comp.q } else { 0.0 };

        dx[X_LS] = v_ls;
        dx[V_LS] = (self.a_ls * (ps - pl)
            - p.p_margin_pa * self.a_ls
            - p.k_ls_n_m * x_ls
            - p.d_ls_n_s_m * v_ls
            + comp.force
            + f_stop_ls)
            / p.m_ls_kg;
        dx[P_CP] = k_cp * cp_net;
        dx[X_CP] = v_cp;
        dx[V_CP] = (pcp * p.a_cp_m2
            - ps * p.b_m2
            - p.k_bias_n_m * x_cp
            - p.k_ag_n_s_m * v_cp
            - p.f_bias_n
            - p.c1_nm_rad / p.lever_m * phi
            + f_stop_cp)
            / self.m_cp_total;
        dx[P_L] = k_l * (q_ls - q_load);
        dx[P_S] = k_ps
            * (p.f_gain_m3_s_rad * phi
                - q_ls
                - q_charge
                - p.case_drain_flow_m3_s(ps)
                - w_cpl * q_cpl);

        let Some(j) = jac else { return };
        *j = [[0.0; N_STATES]; N_STATES];
        j[X_LS][V_LS] = 1.0;

        let m = p.m_ls_kg;
        j[V_LS][X_LS] = (-p.k_ls_n_m + comp.df_dxls + dfs_ls_dx) / m;
        j[V_LS][V_LS] = (-p.d_ls_n_s_m + dfs_ls_dv) / m;
        j[V_LS][P_CP] = comp.df_dpcp / m;
        j[V_LS][P_L] = -self.a_ls / m;
        j[V_LS][P_S] = (self.a_ls + comp.df_dps) / m;

        j[P_CP][X_LS] = k_cp * comp.dq_dxls;
        j[P_CP][P_CP] = k_cp * (comp.dq_dpcp - dqcpl_dpcp);
        j[P_CP][X_CP] = -p.beta_cp_pa * p.a_cp_m2 / (v_ctl * v_ctl) * cp_net - k_cp * dqcpl_dxcp;
        j[P_CP][V_CP] = -k_cp * p.a_cp_m2;
        j[P_CP][P_S] = k_cp * comp.dq_dps;

        j[X_CP][V_CP] = 1.0;

        let mc = self.m_cp_total;
        j[V_CP][P_CP] = p.a_cp_m2 / mc;
        j[V_CP][X_CP] = (-p.k_bias_n_m - p.c1_nm_rad / p.lever_m * dphi_dxcp + dfs_cp_dx) / mc;
        j[V_CP][V_CP] = (-p.k_ag_n_s_m + dfs_cp_dv) / mc;
        j[V_CP][P_S] = -p.b_m2 / mc;

        j[P_L][P_L] = k_l * (-dqls_d - dqload_dpl);
        j[P_L][P_S] = k_l * dqls_d;

        let (dqc_dxls, dqc_dps, dqc_dpcp) = if comp.charging {
            (comp.dq_dxls, comp.dq_dps, comp.dq_dpcp)
        } else {
            (0.0, 0.0, 0.0)
        };
        j[P_S][X_LS] = -k_ps * dqc_dxls;
        j[P_S][P_CP] = k_ps * (-dqc_dpcp - w_cpl * dqcpl_dpcp);
        j[P_S][X_CP] = k_ps * (p.f_gain_m3_s_rad * dphi_dxcp - w_cpl * dqcpl_dxcp);
        j[P_S][P_L] = k_ps * dqls_d;
        j[P_S][P_S] = k_ps * (-dqls_d - dqc_dps - p.r_slope_m3_s_pa);
    }
}

/// Central finite-difference Jacobian of `model` at `x`, for checking the analytic one.
pub fn finite_difference_jacobian(model: &PumpModel, x: &State) -> Jacobian {
    let mut jac = [[0.0; N_STATES]; N_STATES];
    for j in 0..N_STATES {
        let h = 1e-6 * x[j].abs().max(typical_scale(j));
        let (mut xp, mut xm) = (*x, *x);
        xp[j] += h;
        xm[j] -= h;
        let (mut fp, mut fm) = ([0.0; N_STATES], [0.0; N_STATES]);
        model.rhs(&xp, &mut fp);
        model.rhs(&xm, &mut fm);
        for i in 0..N_STATES {
            jac[i][j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// A typical magnitude of each state, SI: used for absolute tolerances and difference steps.
pub fn typical_scale(index: usize) -> f64 {
    [1e-5, 2e-2, 1e6, 1e-2, 0.2, 1e7, 1e7][index]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circular_segment_limits_and_derivative() {
        let r = 2.1e-3;
        assert_eq!(circular_segment(r, -1e-4).0, 0.0);
        assert!((circular_segment(r, r).0 - PI * r * r / 2.0).abs() < 1e-18);
        assert_eq!(circular_segment(r, 3.0 * r).0, PI * r * r);
        for h in [1e-7, 1e-5, 1e-3, 3e-3, 4.1e-3] {
            let dh = 1e-5 * h;
            let fd = (circular_segment(r, h + dh).0 - circular_segment(r, h - dh).0) / (2.0 * dh);
            let (_, d) = circular_segment(r, h);
            assert!(
                (fd - d).abs() < 1e-6 * d.abs().max(1e-6),
                "h={h}: {fd} vs {d}"
            );
        }
        // Near null the area goes as (4/3)·sqrt(2r)·h^1.5 (MODEL.md).
        let h: f64 = 5e-6;
        let approx = 4.0 / 3.0 * (2.0 * r).sqrt() * h.powf(1.5);
        assert!((circular_segment(r, h).0 / approx - 1.0).abs() < 1e-3);
    }

    #[test]
    fn signed_sqrt_is_a_square_root_above_a_megapascal() {
        let d = 1e4;
        for dp in [1e6, 5e6, 2e7] {
            let (v, _) = signed_sqrt(dp, d);
            assert!((v / dp.sqrt() - 1.0).abs() < 3e-5);
            assert!((signed_sqrt(-dp, d).0 + v).abs() < 1e-9);
        }
        assert_eq!(signed_sqrt(0.0, d).0, 0.0);
        assert!(signed_sqrt(0.0, d).1.is_finite());
    }
}
