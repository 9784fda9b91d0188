#!/usr/bin/env python3
"""The SciPy anchor for `pumpwatch bench simulate`: one standard step transient with LSODA.

The same work as the Rust benchmark: the 7-state model of MODEL.md with the default parameters
(`core/src/params.rs`), the load orifice switched from 3.939e-6 to 1.598e-6 m² at t = 0.05 s,
integrated to 0.4 s with output at the 300-point grid's times after the step, rtol 1e-6 and
atol 1e-5 × each state's typical magnitude, from the steady state before the step (found by
`scipy.optimize.fsolve` from the fixture's first row). The right-hand side is plain Python on
floats (a NumPy-array version is slower at 7 states); the analytic Jacobian is not passed, so
LSODA differences it, as a SciPy user would. LSODA runs through `odeint` (ODEPACK's Fortran
driver); `solve_ivp`'s LSODA wraps each step in Python and took about twice as long.

Usage: python3 tests/bench/scipy_transient.py [--runs 20] [--method LSODA]
Prints the median, min and max wall time per transient and LSODA's counters. Needs numpy and
scipy (`pip install numpy scipy`).
"""

import argparse
import csv
import math
import os
import statistics
import time

import numpy as np
from scipy.integrate import odeint, solve_ivp
from scipy.optimize import fsolve

P = dict(
    rho=882.0, cd=0.62, cc=0.61, ccc=8.5, cdc=3.5, jet=1.204, m_ls=9.22e-3, r_ls=3.5e-3,
    k_ls=47306.0, d_ls=4.5, p_margin=1.0e6, r_pso=1.9e-3, o_s=1.1e-3, r_pls=2.1e-3, o_l=0.0,
    r_cpo=0.53e-3, m_cp=51.3e-3, m_bias=72e-3, a_cp=2.26986e-4, b=7.14946e-5, c1=4.05,
    k_bias=12470.0, f_bias=100.0, k_ag=1000.0, lever=0.055, y_max=0.018, f_gain=0.0018,
    c_cp=3.584e-15, lp_max=33.9e-3, lp_min=12.7e-3, vb_pump=1.1e-3, vb_load=9.0e-5,
    v_cp=2.0e-6, beta_ps=1.75e9, beta_l=1.4e9, beta_cp=1.0e9, r_slope=5.965e-12,
    y_int=5.06e-6, k_ls_orifice=6.09e-6, d_reg=1.0e4, k_stop=1.0e8, c_stop_cp=7.0e3,
    c_stop_ls=1.9e3,
)
SCALE = [1e-5, 2e-2, 1e6, 1e-2, 0.2, 1e7, 1e7]
K_BEFORE, K_AFTER, T_STEP, T_END, POINTS = 3.939e-6, 1.598e-6, 0.05, 0.4, 300


def segment(r, h):
    if h <= 0.0:
        return 0.0
    if h >= 2.0 * r:
        return math.pi * r * r
    c = math.sqrt(h * (2.0 * r - h))
    return 2.0 * r * r * math.asin(math.sqrt(h / (2.0 * r))) - (r - h) * c


def series(*areas):
    if any(a <= 0.0 for a in areas):
        return 0.0
    return 1.0 / math.sqrt(sum(1.0 / (a * a) for a in areas))


def ssqrt(dp, d):
    return dp / math.sqrt(math.sqrt(dp * dp + d * d))


def make_rhs(k_load, p=P):
    s = math.sqrt(2.0 / p["rho"])
    a_ls = math.pi * p["r_ls"] ** 2
    c_f = 2.0 * p["cd"] ** 2 / p["cc"] * math.cos(p["jet"])
    lp_slope = (p["lp_max"] - p["lp_min"]) / p["y_max"]
    o3 = math.pi * p["r_cpo"] ** 2
    m_cp = p["m_cp"] + p["m_bias"]
    x_min, x_max = -2.0 * p["r_pls"], p["o_s"] + 2.0 * p["r_pso"]
    d = p["d_reg"]

    def stop(x, v, lo, hi, c):
        if x < lo:
            return -p["k_stop"] * (x - lo) - c * v
        if x > hi:
            return -p["k_stop"] * (x - hi) - c * v
        return 0.0

    def rhs(_t, x):
        # Python floats: arithmetic on NumPy scalars is several times slower.
        x_ls, v_ls, pcp, x_cp, v_cp, pl, ps = x.tolist() if hasattr(x, "tolist") else x
        if x_ls > 0.0:
            a = series(segment(p["r_pso"], 2.0 * p["r_pso"] + p["o_s"] - x_ls),
                       segment(p["r_pls"], x_ls - p["o_l"]), o3)
            q_c = p["cd"] * p["ccc"] * s * a * ssqrt(ps - pcp, d)
            f_c = -c_f * p["ccc"] * a * (ps - pcp)
            charge = q_c
        elif x_ls < 0.0:
            a = series(o3, segment(p["r_pls"], -x_ls - p["o_l"]))
            q_c = -p["cd"] * p["cdc"] * s * a * ssqrt(pcp, d)
            f_c = c_f * p["cdc"] * a * pcp
            charge = 0.0
        else:
            q_c = f_c = charge = 0.0
        q_cpl = p["c_cp"] * pcp / (p["lp_max"] - lp_slope * x_cp)
        phi = math.atan((p["y_max"] - x_cp) / p["lever"])
        q_ls = p["k_ls_orifice"] * s * ssqrt(ps - pl, d)
        q_load = k_load * s * ssqrt(pl, d)
        v_ctl = p["v_cp"] + p["a_cp"] * x_cp
        return [
            v_ls,
            (a_ls * (ps - pl) - p["p_margin"] * a_ls - p["k_ls"] * x_ls - p["d_ls"] * v_ls + f_c
             + stop(x_ls, v_ls, x_min, x_max, p["c_stop_ls"])) / p["m_ls"],
            p["beta_cp"] / v_ctl * (q_c - p["a_cp"] * v_cp - q_cpl),
            v_cp,
            (pcp * p["a_cp"] - ps * p["b"] - p["k_bias"] * x_cp - p["k_ag"] * v_cp - p["f_bias"]
             - p["c1"] / p["lever"] * phi
             + stop(x_cp, v_cp, 0.0, p["y_max"], p["c_stop_cp"])) / m_cp,
            p["beta_l"] / p["vb_load"] * (q_ls - q_load),
            p["beta_ps"] / p["vb_pump"] * (p["f_gain"] * phi - q_ls - charge
                                            - (p["r_slope"] * ps + p["y_int"]) - q_cpl),
        ]

    return rhs


def steady_state():
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "..", "core", "tests", "fixtures", "reference_transients.csv")
    with open(path, newline="") as f:
        row = next(r for r in csv.DictReader(f) if r["case"] == "median")
    names = ["x_ls_m", "v_ls_m_s", "pcp_pa", "x_cp_m", "v_cp_m_s", "pload_pa", "ps_pa"]
    guess = np.array([float(row[n]) for n in names]) / SCALE
    rhs = make_rhs(K_BEFORE)
    scaled = fsolve(lambda z: np.array(rhs(0.0, z * SCALE)) / SCALE, guess, xtol=1e-13)
    return list(scaled * SCALE)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--method", default="LSODA",
                    help="LSODA through `odeint` (the Fortran driver), or a `solve_ivp` method")
    args = ap.parse_args()
    x0 = steady_state()
    grid = [T_END * i / (POINTS - 1) for i in range(POINTS)]
    t_eval = [t for t in grid if t > T_STEP]
    rhs = make_rhs(K_AFTER)
    atol = [1e-5 * s for s in SCALE]

    if args.method == "LSODA":
        def once():
            return odeint(rhs, x0, [T_STEP] + t_eval, rtol=1e-6, atol=atol, tfirst=True,
                          mxstep=100_000, full_output=True)
    else:
        def once():
            return solve_ivp(rhs, (T_STEP, T_END), x0, method=args.method, t_eval=t_eval,
                             rtol=1e-6, atol=atol)

    sol = once()
    if args.method == "LSODA":
        ys, info = sol
        assert info["message"].startswith("Integration successful"), info["message"]
        ps = ys[1:, 6]
        counts = f"steps {info['nst'][-1]}  rhs {info['nfe'][-1]}  jac {info['nje'][-1]}"
    else:
        assert sol.success, sol.message
        ps = sol.y[6]
        counts = f"rhs {sol.nfev}  jac {sol.njev}  lu {sol.nlu}"
    times = []
    for _ in range(args.runs):
        t = time.perf_counter()
        once()
        times.append(time.perf_counter() - t)
    print(f"SciPy {args.method}, one standard step transient (0.05 -> 0.4 s, {len(t_eval)} output "
          f"points after the step, rtol 1e-6, atol 1e-5 x typical scale), {args.runs} runs")
    print(f"median {statistics.median(times) * 1e3:.2f} ms  min {min(times) * 1e3:.2f} ms  "
          f"max {max(times) * 1e3:.2f} ms  {counts}")
    print(f"P_s at 0.4 s: {ps[-1]:.1f} Pa (before the step {x0[6]:.1f} Pa)")


if __name__ == "__main__":
    main()
