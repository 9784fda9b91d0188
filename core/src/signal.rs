//! Signal processing for test logs (thesis 5.2): Butterworth low-pass filters as second-order
//! sections, zero-phase forward-backward filtering, and windowed magnitude spectra.

use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One second-order section `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sos {
    /// Numerator b0, b1, b2.
    pub b: [f64; 3],
    /// Denominator 1, a1, a2.
    pub a: [f64; 3],
}

/// A filter or spectrum request that cannot be met.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SignalError {
    /// The cutoff must lie strictly between 0 and the Nyquist frequency.
    #[error(
        "cutoff {cutoff_hz} Hz must lie between 0 and the Nyquist frequency {nyquist_hz} Hz (sample rate {sample_rate_hz} Hz)"
    )]
    BadCutoff {
        cutoff_hz: f64,
        nyquist_hz: f64,
        sample_rate_hz: f64,
    },
    /// Filter order 0 or absurdly high.
    #[error("filter order must be 1 to 20 (got {0})")]
    BadOrder(usize),
    /// Too few samples for the filter's start-up padding.
    #[error("zero-phase filtering needs more than {needed} samples (got {got})")]
    TooShort { needed: usize, got: usize },
}

/// Digital Butterworth low-pass of `order` with −3 dB at `cutoff_hz`, by the bilinear transform
/// with pre-warping, as second-order sections ordered like SciPy's `butter(…, output='sos')` for
/// even orders: poles farthest from the unit circle first, the overall gain in the first section.
pub fn butterworth_lowpass(
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
) -> Result<Vec<Sos>, SignalError> {
    if order == 0 || order > 20 {
        return Err(SignalError::BadOrder(order));
    }
    let nyquist_hz = sample_rate_hz / 2.0;
    if !(cutoff_hz > 0.0 && cutoff_hz < nyquist_hz) {
        return Err(SignalError::BadCutoff {
            cutoff_hz,
            nyquist_hz,
            sample_rate_hz,
        });
    }
    let fs2 = 2.0 * sample_rate_hz;
    let wc = fs2 * (PI * cutoff_hz / sample_rate_hz).tan();
    // Analog prototype poles in the upper half plane (and the real pole for odd orders), mapped by
    // z = (2fs + s)/(2fs − s).
    let bilinear = |re: f64, im: f64| {
        let (nr, ni) = (fs2 + re, im);
        let (dr, di) = (fs2 - re, -im);
        let d = dr * dr + di * di;
        ((nr * dr + ni * di) / d, (ni * dr - nr * di) / d)
    };
    let mut sections: Vec<(f64, Sos)> = Vec::new();
    for k in 0..order / 2 {
        let theta = PI * (2 * k + order + 1) as f64 / (2 * order) as f64;
        let (pr, pi) = bilinear(wc * theta.cos(), wc * theta.sin());
        let a = [1.0, -2.0 * pr, pr * pr + pi * pi];
        let g = (1.0 + a[1] + a[2]) / 4.0;
        sections.push((
            pr * pr + pi * pi,
            Sos {
                b: [g, 2.0 * g, g],
                a,
            },
        ));
    }
    if order % 2 == 1 {
        let (pr, _) = bilinear(-wc, 0.0);
        let g = (1.0 - pr) / 2.0;
        sections.push((
            pr * pr,
            Sos {
                b: [g, g, 0.0],
                a: [1.0, -pr, 0.0],
            },
        ));
    }
    sections.sort_by(|x, y| x.0.total_cmp(&y.0));
    let gain: f64 = sections.iter().map(|(_, s)| s.b[0]).product();
    let mut out: Vec<Sos> = sections
        .into_iter()
        .map(|(_, s)| {
            let unit = if s.a[2] == 0.0 && s.b[2] == 0.0 {
                [1.0, 1.0, 0.0]
            } else {
                [1.0, 2.0, 1.0]
            };
            Sos { b: unit, a: s.a }
        })
        .collect();
    for b in out[0].b.iter_mut() {
        *b *= gain;
    }
    Ok(out)
}

/// Complex frequency response of a cascade at `freq_hz`: (magnitude, phase rad).
pub fn frequency_response(sos: &[Sos], freq_hz: f64, sample_rate_hz: f64) -> (f64, f64) {
    let w = 2.0 * PI * freq_hz / sample_rate_hz;
    let (mut re, mut im) = (1.0, 0.0);
    for s in sos {
        let poly = |c: &[f64; 3]| {
            (
                c[0] + c[1] * w.cos() + c[2] * (2.0 * w).cos(),
                -c[1] * w.sin() - c[2] * (2.0 * w).sin(),
            )
        };
        let (nr, ni) = poly(&s.b);
        let (dr, di) = poly(&s.a);
        let d = dr * dr + di * di;
        let (hr, hi) = ((nr * dr + ni * di) / d, (ni * dr - nr * di) / d);
        (re, im) = (re * hr - im * hi, re * hi + im * hr);
    }
    ((re * re + im * im).sqrt(), im.atan2(re))
}

/// Run the cascade over `x` in place (direct form II transposed) from state `zi` (per section).
fn sosfilt(sos: &[Sos], x: &mut [f64], zi: &mut [[f64; 2]]) {
    for (s, z) in sos.iter().zip(zi.iter_mut()) {
        for v in x.iter_mut() {
            let y = s.b[0] * *v + z[0];
            z[0] = s.b[1] * *v - s.a[1] * y + z[1];
            z[1] = s.b[2] * *v - s.a[2] * y;
            *v = y;
        }
    }
}

/// Steady-state section states for a constant input of 1 (like SciPy's `sosfilt_zi`).
fn steady_states(sos: &[Sos]) -> Vec<[f64; 2]> {
    let mut input = 1.0;
    sos.iter()
        .map(|s| {
            let g = (s.b[0] + s.b[1] + s.b[2]) / (1.0 + s.a[1] + s.a[2]);
            let z1 = (s.b[2] - s.a[2] * g) * input;
            let z0 = (s.b[1] - s.a[1] * g) * input + z1;
            input *= g;
            [z0, z1]
        })
        .collect()
}

/// Zero-phase filtering: forward then backward through the cascade, with odd-extension padding
/// of `3·(2·sections + 1)` samples at both ends and steady-state initial conditions (the method of
/// SciPy's `sosfiltfilt`). The magnitude response is squared (−6 dB at the design cutoff); the
/// phase is zero.
pub fn filtfilt(sos: &[Sos], x: &[f64]) -> Result<Vec<f64>, SignalError> {
    let pad = 3 * (2 * sos.len() + 1);
    if x.len() <= pad {
        return Err(SignalError::TooShort {
            needed: pad,
            got: x.len(),
        });
    }
    let n = x.len();
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    let zi = steady_states(sos);
    let mut z: Vec<[f64; 2]> = zi.iter().map(|s| [s[0] * ext[0], s[1] * ext[0]]).collect();
    sosfilt(sos, &mut ext, &mut z);
    ext.reverse();
    let mut z: Vec<[f64; 2]> = zi.iter().map(|s| [s[0] * ext[0], s[1] * ext[0]]).collect();
    sosfilt(sos, &mut ext, &mut z);
    ext.reverse();
    // Cut the padding off in place: no second buffer of the signal's length at the peak.
    ext.truncate(pad + n);
    ext.drain(..pad);
    Ok(ext)
}

/// A one-sided amplitude spectrum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    /// Bin frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// Amplitude per bin, in the signal's unit (a sinusoid of amplitude A on a bin reads A).
    pub amplitude: Vec<f64>,
}

/// Hann-windowed, mean-removed, one-sided amplitude spectrum of `x` sampled at `sample_rate_hz`.
pub fn amplitude_spectrum(x: &[f64], sample_rate_hz: f64) -> Spectrum {
    let n = x.len();
    if n < 2 {
        return Spectrum {
            freq_hz: vec![0.0; n],
            amplitude: vec![0.0; n],
        };
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect();
    let coherent_gain: f64 = window.iter().sum();
    let mut input: Vec<f64> = x.iter().zip(&window).map(|(v, w)| (v - mean) * w).collect();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut out = fft.make_output_vec();
    fft.process(&mut input, &mut out)
        .expect("buffer sizes come from the plan");
    let amplitude = out
        .iter()
        .enumerate()
        .map(|(k, c)| {
            c.norm()
                * if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                    1.0
                } else {
                    2.0
                }
                / coherent_gain
        })
        .collect();
    let freq_hz = (0..out.len())
        .map(|k| k as f64 * sample_rate_hz / n as f64)
        .collect();
    Spectrum { freq_hz, amplitude }
}

/// Welch's averaged amplitude spectrum: Hann-windowed segments of `segment_len` samples with
/// 50 % overlap, each mean-removed, their power averaged, reported as amplitude in the signal's
/// unit (a sinusoid of amplitude A on a bin reads A). Smoother and far smaller than one FFT of a
/// long log; `segment_len` is clamped to the signal's length.
pub fn welch_spectrum(x: &[f64], sample_rate_hz: f64, segment_len: usize) -> Spectrum {
    let n = segment_len.min(x.len());
    if n < 2 {
        return amplitude_spectrum(x, sample_rate_hz);
    }
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect();
    let coherent_gain: f64 = window.iter().sum();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut input = fft.make_input_vec();
    let mut out = fft.make_output_vec();
    let mut power = vec![0.0; out.len()];
    let hop = (n / 2).max(1);
    let mut segments = 0usize;
    let mut start = 0;
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        for ((dst, v), w) in input.iter_mut().zip(seg).zip(&window) {
            *dst = (v - mean) * w;
        }
        fft.process(&mut input, &mut out)
            .expect("buffer sizes come from the plan");
        for (p, c) in power.iter_mut().zip(&out) {
            *p += c.norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let amplitude = power
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let one_sided = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                1.0
            } else {
                2.0
            };
            (p / segments as f64).sqrt() * one_sided / coherent_gain
        })
        .collect();
    let freq_hz = (0..out.len())
        .map(|k| k as f64 * sample_rate_hz / n as f64)
        .collect();
    Spectrum { freq_hz, amplitude }
}

/// A line of a spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Its frequency, Hz.
    pub freq_hz: f64,
    /// Its amplitude, in the signal's unit.
    pub amplitude: f64,
}

impl Spectrum {
    /// The `count` largest local maxima at or above `min_hz`, strongest first.
    pub fn peaks(&self, min_hz: f64, count: usize) -> Vec<Peak> {
        let a = &self.amplitude;
        let mut peaks: Vec<Peak> = (1..a.len().saturating_sub(1))
            .filter(|&k| self.freq_hz[k] >= min_hz && a[k] > a[k - 1] && a[k] >= a[k + 1])
            .map(|k| Peak {
                freq_hz: self.freq_hz[k],
                amplitude: a[k],
            })
            .collect();
        peaks.sort_by(|p, q| q.amplitude.total_cmp(&p.amplitude));
        peaks.truncate(count);
        peaks
    }

    /// At most `bins` points for plotting: each output bin keeps the largest amplitude of the
    /// input bins it covers (peaks survive) at that bin's frequency.
    pub fn decimated(&self, bins: usize) -> Spectrum {
        let n = self.amplitude.len();
        if bins == 0 || n <= bins {
            return self.clone();
        }
        let per = n.div_ceil(bins);
        let mut freq_hz = Vec::with_capacity(bins);
        let mut amplitude = Vec::with_capacity(bins);
        for start in (0..n).step_by(per) {
            let k = (start..(start + per).min(n))
                .max_by(|&i, &j| self.amplitude[i].total_cmp(&self.amplitude[j]))
                .expect("chunks are non-empty");
            freq_hz.push(self.freq_hz[k]);
            amplitude.push(self.amplitude[k]);
        }
        Spectrum { freq_hz, amplitude }
    }
}

/// Where the pump's shaft and piston frequencies came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrequencySource {
    /// From a measured or stated shaft speed.
    Speed,
    /// From the strongest ripple line of the pump-pressure spectrum.
    Spectrum,
    /// The parameter set's nominal speed (no speed given and no clear ripple line).
    Nominal,
}

/// The pump's ripple frequencies (thesis 5.2: shaft ≈ 30 Hz, piston = N × shaft ≈ 270 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PumpFrequencies {
    /// Shaft (rotational) frequency, Hz.
    pub shaft_hz: f64,
    /// Piston (pumping) frequency N·rpm/60, Hz.
    pub piston_hz: f64,
    /// How they were found.
    pub source: FrequencySource,
}

impl PumpFrequencies {
    /// From the shaft speed in rev/min and the number of pistons.
    pub fn from_speed_rpm(speed_rpm: f64, n_pistons: u32) -> Self {
        let shaft_hz = speed_rpm / 60.0;
        Self {
            shaft_hz,
            piston_hz: shaft_hz * f64::from(n_pistons),
            source: FrequencySource::Speed,
        }
    }

    /// From the pump-pressure spectrum: the strongest line between `band_hz.0` and `band_hz.1` is
    /// taken as the piston frequency when it stands at least `min_prominence` times above the
    /// median amplitude of the band; the shaft frequency is that over `n_pistons`. `None` when no
    /// line is clear.
    pub fn from_spectrum(
        spectrum: &Spectrum,
        n_pistons: u32,
        band_hz: (f64, f64),
        min_prominence: f64,
    ) -> Option<Self> {
        let mut band: Vec<(f64, f64)> = spectrum
            .freq_hz
            .iter()
            .zip(&spectrum.amplitude)
            .filter(|(f, _)| **f >= band_hz.0 && **f <= band_hz.1)
            .map(|(f, a)| (*f, *a))
            .collect();
        if band.len() < 8 || n_pistons == 0 {
            return None;
        }
        let (piston_hz, peak) = band.iter().copied().max_by(|p, q| p.1.total_cmp(&q.1))?;
        band.sort_by(|p, q| p.1.total_cmp(&q.1));
        let median = band[band.len() / 2].1;
        if !(peak > min_prominence * median) {
            return None;
        }
        Some(Self {
            shaft_hz: piston_hz / f64::from(n_pistons),
            piston_hz,
            source: FrequencySource::Spectrum,
        })
    }
}

/// The frequency of a line near `near_hz` in `x` (sampled at `fs_hz`), finer than a spectrum's
/// bins: the maximum of the Hann-windowed discrete-time Fourier amplitude of the whole record
/// over `near_hz ± half_width_hz`, searched on a grid of half the record's resolution, then of a
/// twentieth around the best, and refined by a parabola through the three best points. The record's mean is removed first.
/// `None` for a record too short to resolve the band (fewer than 4 periods of `near_hz`).
pub fn refine_line_hz(x: &[f64], fs_hz: f64, near_hz: f64, half_width_hz: f64) -> Option<f64> {
    let n = x.len();
    if !(fs_hz > 0.0 && near_hz > 0.0 && half_width_hz > 0.0) || (n as f64) < 4.0 * fs_hz / near_hz
    {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|k| {
            let h = 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / (n - 1).max(1) as f64).cos();
            h * (x[k] - mean)
        })
        .collect();
    // Coarse at half the resolution (the Hann main lobe is four resolutions wide), then fine at
    // a twentieth around the coarse best.
    let best_on = |from: f64, step: f64, count: usize| {
        let freqs: Vec<f64> = (0..count).map(|i| from + i as f64 * step).collect();
        let p = goertzel_power(&w, fs_hz, &freqs);
        let best = (0..count).max_by(|&i, &j| p[i].total_cmp(&p[j]))?;
        let at = freqs[best];
        if best == 0 || best + 1 == count {
            return Some(at);
        }
        let (a, b, c) = (p[best - 1], p[best], p[best + 1]);
        let denom = a - 2.0 * b + c;
        let shift = if denom < 0.0 {
            0.5 * (a - c) / denom
        } else {
            0.0
        };
        Some(at + shift.clamp(-1.0, 1.0) * step)
    };
    let resolution = fs_hz / n as f64;
    let coarse = 0.5 * resolution;
    let count = (2.0 * half_width_hz / coarse).ceil() as usize + 1;
    let rough = best_on(near_hz - half_width_hz, coarse, count)?;
    let fine = 0.05 * resolution;
    best_on(rough - coarse, fine, 41)
}

/// |Σ w_k e^{−iωk}|² at each of `freqs_hz` by the Goertzel recurrence. The frequencies go
/// [`GOERTZEL_LANES`] at a time through one pass over `w`: each lane's recurrence is a chain of
/// dependent multiply-adds, so one frequency per pass waits on that chain while independent
/// lanes fill it (and vectorise), and `w` is read once per batch instead of once per frequency.
/// Each lane computes exactly what a pass of its own would.
fn goertzel_power(w: &[f64], fs_hz: f64, freqs_hz: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(freqs_hz.len());
    for batch in freqs_hz.chunks(GOERTZEL_LANES) {
        let mut c = [0.0; GOERTZEL_LANES];
        for (c, &f) in c.iter_mut().zip(batch) {
            *c = 2.0 * (std::f64::consts::TAU * f / fs_hz).cos();
        }
        let (mut s1, mut s2) = ([0.0; GOERTZEL_LANES], [0.0; GOERTZEL_LANES]);
        for &v in w {
            for lane in 0..GOERTZEL_LANES {
                let s0 = v + c[lane] * s1[lane] - s2[lane];
                s2[lane] = s1[lane];
                s1[lane] = s0;
            }
        }
        out.extend((0..batch.len()).map(|l| s1[l] * s1[l] + s2[l] * s2[l] - c[l] * s1[l] * s2[l]));
    }
    out
}

/// Frequencies per pass of [`goertzel_power`].
const GOERTZEL_LANES: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= tol * y.abs().max(1e-300))
    }

    #[test]
    fn goertzel_lanes_compute_what_one_pass_per_frequency_does() {
        let fs = 10_000.0;
        let w: Vec<f64> = (0..5000)
            .map(|k| ((k * 7919 % 1000) as f64 / 1000.0 - 0.5) + (0.165 * k as f64).sin())
            .collect();
        let freqs: Vec<f64> = (0..13).map(|i| 250.0 + 0.37 * i as f64).collect();
        let one_pass = |f: f64| {
            let c = 2.0 * (std::f64::consts::TAU * f / fs).cos();
            let (mut s1, mut s2) = (0.0, 0.0);
            for &v in &w {
                let s0 = v + c * s1 - s2;
                s2 = s1;
                s1 = s0;
            }
            s1 * s1 + s2 * s2 - c * s1 * s2
        };
        let batched = goertzel_power(&w, fs, &freqs);
        assert_eq!(batched.len(), freqs.len());
        for (&f, &p) in freqs.iter().zip(&batched) {
            assert_eq!(p.to_bits(), one_pass(f).to_bits(), "{f} Hz");
        }
    }

    #[test]
    fn a_line_is_refined_well_below_the_bin() {
        // A 263.37 Hz line with noise, a step and a second harmonic, 8 s at 2 kHz.
        let fs = 2000.0;
        let x: Vec<f64> = (0..16_000)
            .map(|k| {
                let t = k as f64 / fs;
                let level = if t > 3.0 { 15e6 } else { 3.4e6 };
                level
                    + 1.2e5 * (std::f64::consts::TAU * 263.37 * t + 0.3).sin()
                    + 4e4 * (std::f64::consts::TAU * 526.74 * t).sin()
                    + 2e4 * ((k * 7919 % 1000) as f64 / 1000.0 - 0.5)
            })
            .collect();
        let f = refine_line_hz(&x, fs, 263.0, 1.5).unwrap();
        assert!((f - 263.37).abs() < 0.01, "{f}");
        assert_eq!(refine_line_hz(&x[..5], fs, 263.0, 1.5), None);
    }

    #[test]
    fn even_order_coefficients_equal_scipy() {
        // scipy.signal.butter(N, fc, fs=fs, output='sos'), SciPy 1.x.
        let s2 = butterworth_lowpass(2, 234.9, 10_000.0).unwrap();
        assert_eq!(s2.len(), 1);
        assert!(
            close(
                &s2[0].b,
                &[
                    0.004923955966531839,
                    0.009847911933063678,
                    0.004923955966531839
                ],
                1e-10
            ),
            "{s2:?}"
        );
        assert!(
            close(
                &s2[0].a[1..],
                &[-1.7919232648276975, 0.8116190886938248],
                1e-12
            ),
            "{s2:?}"
        );
        let s4 = butterworth_lowpass(4, 234.9, 10_000.0).unwrap();
        let expected = [
            (
                [
                    2.4629250503688025e-05,
                    4.925850100737605e-05,
                    2.4629250503688025e-05,
                ],
                [-1.7416330778990676, 0.7607761400016849],
            ),
            ([1.0, 2.0, 1.0], [-1.8728587594450987, 0.8934441812520484]),
        ];
        for (s, (b, a)) in s4.iter().zip(expected) {
            assert!(
                close(&s.b, &b, 1e-10) && close(&s.a[1..], &a, 1e-12),
                "{s4:?}"
            );
        }
    }

    #[test]
    fn odd_order_response_equals_scipy() {
        // SciPy pairs the odd order's sections differently; the cascade's response is the same.
        let scipy = [
            Sos {
                b: [
                    0.001282581078960685,
                    0.00256516215792137,
                    0.001282581078960685,
                ],
                a: [1.0, -0.5095254494944288, 0.0],
            },
            Sos {
                b: [1.0, 2.0, 1.0],
                a: [1.0, -1.0965794655679617, 0.3554467621723905],
            },
            Sos {
                b: [1.0, 1.0, 0.0],
                a: [1.0, -1.3693171946832927, 0.6925691353878634],
            },
        ];
        let ours = butterworth_lowpass(5, 100.0, 1000.0).unwrap();
        for f in [1.0, 50.0, 100.0, 150.0, 300.0, 499.0] {
            let (a, b) = (
                frequency_response(&ours, f, 1000.0).0,
                frequency_response(&scipy, f, 1000.0).0,
            );
            assert!((a - b).abs() < 1e-10 * b.max(1e-12), "{f} Hz: {a} vs {b}");
        }
    }

    #[test]
    fn minus_3_db_at_the_cutoff_and_unity_at_dc() {
        for order in [1, 2, 3, 4, 6, 8] {
            let sos = butterworth_lowpass(order, 234.9, 10_000.0).unwrap();
            assert!(
                (frequency_response(&sos, 234.9, 10_000.0).0 - 0.5f64.sqrt()).abs() < 1e-9,
                "order {order}"
            );
            assert!((frequency_response(&sos, 0.0, 10_000.0).0 - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn forward_backward_filtering_has_zero_phase_and_squared_magnitude() {
        let fs = 10_000.0;
        let sos = butterworth_lowpass(4, 234.9, fs).unwrap();
        let n = 20_000;
        for (f, expect) in [
            (20.0, frequency_response(&sos, 20.0, fs).0.powi(2)),
            (234.9, 0.5),
        ] {
            let x: Vec<f64> = (0..n)
                .map(|i| (2.0 * PI * f * i as f64 / fs).sin())
                .collect();
            let y = filtfilt(&sos, &x).unwrap();
            // Middle of the record: y = expect·x exactly in phase.
            for i in n / 4..3 * n / 4 {
                assert!(
                    (y[i] - expect * x[i]).abs() < 1e-6,
                    "{f} Hz at {i}: {} vs {}",
                    y[i],
                    expect * x[i]
                );
            }
        }
        // A constant passes unchanged from the first sample (steady-state start-up).
        let y = filtfilt(&sos, &vec![3.5; 500]).unwrap();
        assert!(y.iter().all(|v| (v - 3.5).abs() < 1e-9));
        assert!(matches!(
            filtfilt(&sos, &[1.0; 10]),
            Err(SignalError::TooShort { .. })
        ));
    }

    #[test]
    fn bad_designs_are_rejected() {
        assert!(matches!(
            butterworth_lowpass(4, 6000.0, 10_000.0),
            Err(SignalError::BadCutoff { .. })
        ));
        assert!(matches!(
            butterworth_lowpass(0, 100.0, 10_000.0),
            Err(SignalError::BadOrder(0))
        ));
    }

    #[test]
    fn a_sinusoid_on_a_bin_reads_its_amplitude() {
        let (fs, n) = (1000.0, 1000);
        let x: Vec<f64> = (0..n)
            .map(|i| 2.5 * (2.0 * PI * 261.0 * i as f64 / fs).sin() + 7.0)
            .collect();
        let s = amplitude_spectrum(&x, fs);
        let k = s
            .amplitude
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert_eq!(s.freq_hz[k], 261.0);
        assert!((s.amplitude[k] - 2.5).abs() < 1e-9, "{}", s.amplitude[k]);
    }

    #[test]
    fn welch_reads_a_sinusoid_and_finds_the_piston_line() {
        let fs = 10_000.0;
        // 9 pistons at 1800 rpm: shaft 30 Hz, piston 270 Hz; a load step underneath.
        let x: Vec<f64> = (0..60_000)
            .map(|i| {
                let t = i as f64 / fs;
                let step = if t > 2.0 { 12e6 } else { 3.5e6 };
                step + 0.1e6 * (2.0 * PI * 270.0 * t).sin() + 0.02e6 * (2.0 * PI * 30.0 * t).sin()
            })
            .collect();
        let s = welch_spectrum(&x, fs, 10_000);
        assert_eq!(s.amplitude.len(), 5001);
        let Peak {
            freq_hz: f,
            amplitude: a,
        } = s.peaks(100.0, 1)[0];
        assert_eq!(f, 270.0);
        // Welch segments straddling the step leak a little power into every bin.
        assert!((a - 0.1e6).abs() < 0.01e6, "{a}");
        let found = PumpFrequencies::from_spectrum(&s, 9, (60.0, 2000.0), 10.0).unwrap();
        assert_eq!(found.piston_hz, 270.0);
        assert!((found.shaft_hz - 30.0).abs() < 1e-9);
        assert_eq!(found.source, FrequencySource::Spectrum);
        let by_speed = PumpFrequencies::from_speed_rpm(1800.0, 9);
        assert!((by_speed.piston_hz - 270.0).abs() < 1e-9);
        // A flat spectrum has no clear line.
        let flat = Spectrum {
            freq_hz: (0..100).map(f64::from).collect(),
            amplitude: vec![1.0; 100],
        };
        assert!(PumpFrequencies::from_spectrum(&flat, 9, (10.0, 90.0), 10.0).is_none());
        let d = s.decimated(500);
        assert!(d.amplitude.len() <= 500);
        assert_eq!(d.peaks(100.0, 1)[0].freq_hz, 270.0);
    }
}

/// A signal reduced for plotting: per bucket of equal time span, its first time, smallest and
/// largest value (so spikes and ripple envelopes survive decimation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MinMaxBuckets {
    /// Start of each bucket, s.
    pub t_s: Vec<f64>,
    /// Smallest value in each bucket, in the signal's unit.
    pub min: Vec<f64>,
    /// Largest value in each bucket.
    pub max: Vec<f64>,
}

/// Samples `first..last` (indices into a signal sampled at `sample_rate_hz` from t = 0) reduced
/// to at most `buckets` min/max buckets; with `buckets` at least the sample count every sample
/// is its own bucket (min = max).
///
/// # Panics
/// If `first > last` or `last > x.len()`.
pub fn min_max_buckets(
    x: &[f64],
    sample_rate_hz: f64,
    first: usize,
    last: usize,
    buckets: usize,
) -> MinMaxBuckets {
    assert!(first <= last && last <= x.len(), "bad sample range");
    let n = last - first;
    let buckets = buckets.max(1).min(n.max(1));
    let mut out = MinMaxBuckets {
        t_s: Vec::with_capacity(buckets),
        min: Vec::with_capacity(buckets),
        max: Vec::with_capacity(buckets),
    };
    if n == 0 {
        return out;
    }
    for b in 0..buckets {
        let lo = first + b * n / buckets;
        let hi = first + (b + 1) * n / buckets;
        if hi <= lo {
            continue;
        }
        let (mn, mx) = x[lo..hi]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), &v| {
                (a.min(v), c.max(v))
            });
        out.t_s.push(lo as f64 / sample_rate_hz);
        out.min.push(mn);
        out.max.push(mx);
    }
    out
}

#[cfg(test)]
mod min_max_tests {
    use super::*;

    #[test]
    fn buckets_keep_the_extremes() {
        let mut x: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.01).sin()).collect();
        x[437] = 50.0;
        x[801] = -50.0;
        let b = min_max_buckets(&x, 100.0, 0, 1000, 10);
        assert_eq!(b.t_s.len(), 10);
        assert_eq!(b.t_s[4], 4.0);
        assert_eq!(b.max[4], 50.0);
        assert_eq!(b.min[8], -50.0);
        let whole = b.max.iter().cloned().fold(f64::MIN, f64::max);
        assert_eq!(whole, 50.0);
    }

    #[test]
    fn few_samples_are_their_own_buckets() {
        let x = [1.0, 3.0, 2.0];
        let b = min_max_buckets(&x, 10.0, 1, 3, 100);
        assert_eq!(b.t_s, vec![0.1, 0.2]);
        assert_eq!(b.min, vec![3.0, 2.0]);
        assert_eq!(b.max, b.min);
        assert!(min_max_buckets(&x, 10.0, 2, 2, 5).t_s.is_empty());
    }
}
