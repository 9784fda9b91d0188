#!/usr/bin/env python3
"""The pandas + SciPy anchor for `pumpwatch bench log`: the same 60 s, 10 kHz rig log, the same work.

`pumpwatch bench log --csv-out FILE` writes the bench's log (a `RigConfig` with Y_rslope 1.2,
29 steps, 60 s at 10 kHz; time + Ps + Pcp + swash angle, comma dialect in psi: 600 001 rows,
19.1 MB). This script holds its bytes in memory, as the bench does, and times per run:

- reading: `pandas.read_csv` (C engine) from the bytes, the header found after the preamble,
  the columns converted to SI (psi → Pa, ° → rad);
- the analysis, as `core::assessment::analyse` does it: Welch spectra of the three raw channels
  (Hann, 2^14-sample segments, half overlap), the piston line as the strongest peak of Ps in
  60 Hz … min(0.45 fs, 2 kHz), a 4th-order Butterworth low-pass at 0.9 × that line applied
  zero-phase (`sosfiltfilt`) to the three channels, Welch spectra of the three filtered ones,
  the steps of the filtered Ps (crossings of 40 % / 60 % of its 5–95 % percentile span, with
  hysteresis), each step's levels (medians before and after), its 10 % onset (interpolated),
  and the three channels resampled onto the estimator's 300-point, 0.4 s window at each step.

Usage: python3 tests/bench/pandas_log.py FILE [--runs 5]
Prints the median (min–max) of the whole and of each part. Needs pandas and scipy
(`python3 -m venv VENV && VENV/bin/pip install pandas scipy`).
"""

import argparse
import io
import statistics
import time

import numpy as np
import pandas as pd
from scipy import signal

PSI_PA = 6894.757293168361
FS_SEGMENT = 1 << 14
GRID_POINTS = 300
T_END_S = 0.4
T_STEP_S = 0.05


def read(data: bytes):
    # The header is the first line that starts with a letter after the preamble's "key: value"
    # lines (and the comment line).
    skip = 0
    for line in data[:4096].split(b"\n"):
        if line.startswith(b"#") or b": " in line:
            skip += 1
        else:
            break
    df = pd.read_csv(io.BytesIO(data), skiprows=skip, engine="c")
    t = df.iloc[:, 0].to_numpy(dtype=np.float64)
    ps = df.iloc[:, 1].to_numpy(dtype=np.float64) * PSI_PA
    pcp = df.iloc[:, 2].to_numpy(dtype=np.float64) * PSI_PA
    phi = np.deg2rad(df.iloc[:, 3].to_numpy(dtype=np.float64))
    return t, [ps, pcp, phi]


def welch(x, fs):
    n = min(FS_SEGMENT, len(x))
    return signal.welch(x, fs, window="hann", nperseg=n, noverlap=n // 2, detrend="constant",
                        scaling="spectrum")


def steps(t, ps, fs, channels):
    lo, hi = np.percentile(ps, [5, 95])
    span = hi - lo
    if span < 2.0e6:
        return []
    up, down = lo + 0.6 * span, lo + 0.4 * span
    # Hysteresis without a Python loop: 1 above `up`, 0 below `down`, carried forward between.
    state = np.full(len(ps), np.nan)
    state[ps > up] = 1.0
    state[ps < down] = 0.0
    state[0] = 1.0 if ps[0] > lo + 0.5 * span else 0.0
    state = pd.Series(state).ffill().to_numpy()
    crossings = np.flatnonzero(np.diff(state) != 0) + 1
    found = []
    grid = np.linspace(0.0, T_END_S, GRID_POINTS + 1)[1:]
    for k, i in enumerate(crossings):
        rising = state[i] > 0.5
        prev_i = crossings[k - 1] if k > 0 else 0
        next_i = crossings[k + 1] if k + 1 < len(crossings) else len(ps)
        b0 = max(prev_i + int(0.005 * fs), i - int(0.045 * fs))
        before = np.median(ps[b0:i]) if i > b0 else ps[max(i - 1, 0)]
        a0, a1 = i + int(0.03 * fs), min(next_i - int(0.06 * fs), i + int(0.35 * fs))
        after = np.median(ps[a0:a1]) if a1 > a0 else np.nan
        sign = 1.0 if rising else -1.0
        threshold = sign * (before + 0.1 * (after - before))
        seg = sign * ps[b0:i + 1]
        below = np.flatnonzero(seg < threshold)
        if len(below) == 0 or not np.isfinite(after):
            continue
        j = below[-1]
        if j + 1 < len(seg):
            frac = (threshold - seg[j]) / (seg[j + 1] - seg[j])
        else:
            frac = 0.0
        onset = t[b0 + j] + frac / fs
        start = onset - T_STEP_S
        windows = [np.interp(start + grid, t, c) for c in channels]
        found.append((onset, before, after, windows))
    return found


def run_once(data: bytes):
    t0 = time.perf_counter()
    t, channels = read(data)
    t1 = time.perf_counter()
    fs = 1.0 / np.median(np.diff(t[:1000]))
    raw = [welch(c, fs) for c in channels]
    f, p = raw[0]
    band = (f >= 60.0) & (f <= min(0.45 * fs, 2000.0))
    piston_hz = f[band][np.argmax(p[band])]
    sos = signal.butter(4, 0.9 * piston_hz, fs=fs, output="sos")
    filtered = [signal.sosfiltfilt(sos, c) for c in channels]
    spectra = [welch(c, fs) for c in filtered]
    found = steps(t, filtered[0], fs, filtered)
    t2 = time.perf_counter()
    return t2 - t0, t1 - t0, t2 - t1, len(found), piston_hz, spectra


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    with open(args.file, "rb") as fh:
        data = fh.read()
    first = run_once(data)
    print(f"{len(data) / 1e6:.1f} MB, {first[3]} steps found, piston line {first[4]:.1f} Hz")
    runs = [run_once(data) for _ in range(args.runs)]

    def line(name, xs):
        xs = [x * 1e3 for x in xs]
        return f"{name:<40} median {statistics.median(xs):8.1f} ms  min {min(xs):8.1f}  max {max(xs):8.1f}"

    print(line("read + filter + spectra + steps", [r[0] for r in runs]))
    print(line("  of which reading (read_csv, to SI)", [r[1] for r in runs]))
    print(line("  of which filter + spectra + steps", [r[2] for r in runs]))
    read_med = statistics.median(r[1] for r in runs)
    print(f"reading: {len(data) / 1e6 / read_med:.0f} MB/s")


if __name__ == "__main__":
    main()
