"""Oscillation of a crack path y_tip(x_tip): detection, wavelength λ, amplitude A, onset.

Pure functions of saved tip histories. Units: lengths (x, y, λ, A) in ξ,
times in ξ/c_s, speeds in c_s.

Method (``analyze_path``):

1. Sort the samples by x, average samples sharing an x, keep the requested
   x range (the "steady part"), and resample y(x) uniformly (linear
   interpolation; the tip history is usually non-uniform in x because the tip
   speed varies).
2. Estimate the measurement noise σ from the residual of each sample about
   the chord through its two neighbours (robust, median-based).
3. Remove a linear trend and find the dominant wavelength λ_FFT as the peak
   of the Hann-windowed power spectrum (parabolic peak refinement), among
   wavelengths between 4 samples and (range / min_cycles).
4. Remove a slowly varying baseline: a running mean over one λ_FFT (which
   annihilates a sinusoid of that wavelength exactly), so that a slowly
   drifting crack still has well-defined zero crossings; crossings within
   half a window of either end, where the running mean is biased, are
   dropped.
5. Zero crossings with hysteresis h (the signal must travel from below −h to
   above +h; the crossing itself is the last sign change, linearly
   interpolated) so noise cannot create spurious crossings. Consecutive
   upward crossings bound full cycles; each cycle's period is their distance
   and its amplitude half its peak-to-peak, with the extremes refined by a
   local quartic least-squares fit over ±λ/8 (unbiased for a sinusoid, noise
   averaged).
6. The path oscillates when at least ``min_cycles`` consecutive cycles have
   amplitude above ``threshold`` (default max(0.05 ξ, 5 σ_noise): a classification
   rule only) and periods within ±30 % of their median. The longest such run defines λ (mean period) and
   the cycle onset ``onset_x`` (the upward crossing that starts the run's first cycle).

Amplitude and onset without a threshold (``path_envelope``, step 7):

7. The detrended, uniformly resampled path is band-passed around the dominant
   wavenumber by a Gaussian window in wavenumber (relative width
   ``BAND_WIDTH``; zero-padded, so no wrap-around) and its analytic signal
   (``scipy.signal.hilbert``) gives the envelope A(x) — the local amplitude,
   continuous down to the noise. The noise floor is estimated from the path
   itself: the white-noise σ of step 2 carried through the same band-pass
   (rms envelope σ √(4 Δx σ_k √π), σ_k the window's width). ``amplitude`` (when
   oscillating) and ``amplitude_saturated`` are the median envelope where it is
   above half its 95th percentile (the saturated A); the envelope is
   kept in ``envelope_x``/``envelope``. Exponential growth: where A rises from
   ``GROWTH_LO`` × its pre-growth level A_base (max of the floor and the 10th
   percentile before growth) to ``GROWTH_HI`` × its saturation, log A is fitted by
   a line: slope = ``growth_rate`` (1/ξ); the Gaussian window multiplies a growing
   e^{gx} exactly by e^{g²σ_x²/2}, which is removed; ``onset_x_envelope`` is where
   the fitted exponential leaves A_base — the Hopf onset, measured without any
   amplitude threshold.

``path_measurements(ts)`` applies ``analyze_path`` to a run's time series (up to a split point) and adds the
speeds there: v_c at the onset, v_split ``SPLIT_LEAD`` before the split, v_fork at it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d, uniform_filter1d
from scipy.signal import hilbert

from .tip import SAVGOL_WINDOW, savgol_speed

#: ξ before the split point (fork) at which ``path_measurements`` reads v_split
SPLIT_LEAD = 5.0
#: absolute floor of the cycle threshold that *classifies* a path as oscillating (ξ): a lattice-pinned straight
#: crack wanders by ~1e-3 ξ at long wavelengths (measured on ℓ = 0, H = 60–100ξ strips). It is not used by the
#: amplitude, the growth rate or the onset (``path_envelope``), which have no threshold.
DEFAULT_THRESHOLD_FLOOR = 0.05
#: relative width σ_k/k₀ of the Gaussian band-pass of the envelope
BAND_WIDTH = 0.25
#: the exponential-growth fit starts where the envelope exceeds this × its pre-growth level …
GROWTH_LO = 10.0
#: … and ends where it first reaches this × its saturation
GROWTH_HI = 0.1
#: the envelope must rise this far above its noise floor for a growth (and an onset) to be measured
GROWTH_SNR = 30.0
#: the automatic threshold is at least this many noise standard deviations
NOISE_FACTOR = 5.0
#: relative tolerance on the periods of one run of cycles
PERIOD_TOLERANCE = 0.3


@dataclass(frozen=True, eq=False)
class PathAnalysis:
    """Result of ``analyze_path`` (lengths in ξ).

    oscillating: True when ≥ ``min_cycles`` consecutive, regular cycles exceed ``threshold``.
    wavelength: λ, mean period of the oscillating run (nan if not oscillating).
    amplitude: A, mean half peak-to-peak over the run's full cycles (nan if not oscillating).
    onset_x: x of the upward zero crossing that starts the run's first cycle (nan if not oscillating).
    wavelength_fft: dominant wavelength of the power spectrum over the analysed range (always set
      when the range holds ≥ 8 samples; meaningless for a non-oscillating path).
    n_cycles: cycles in the oscillating run.
    noise: estimated standard deviation of the measurement noise of y.
    threshold: amplitude threshold used.
    x_range: (x_min, x_max) analysed.
    cycle_start, cycle_end, cycle_period, cycle_amplitude: every detected full cycle, in order.
    run: slice into the cycle arrays selecting the oscillating run (empty slice if none).
    min_cycles: the ``min_cycles`` used.
    """

    oscillating: bool
    wavelength: float
    amplitude: float
    onset_x: float
    wavelength_fft: float
    n_cycles: int
    noise: float
    threshold: float
    x_range: tuple[float, float]
    cycle_start: np.ndarray = field(repr=False)
    cycle_end: np.ndarray = field(repr=False)
    cycle_period: np.ndarray = field(repr=False)
    cycle_amplitude: np.ndarray = field(repr=False)
    run: slice = field(default_factory=lambda: slice(0, 0))
    min_cycles: int = 2
    noise_floor: float = float("nan")
    amplitude_saturated: float = float("nan")
    growth_rate: float = float("nan")
    onset_x_envelope: float = float("nan")
    base_amplitude: float = float("nan")
    envelope_x: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    envelope: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def amplitude_at(self, x: float) -> float:
        """The envelope A(x) (ξ) at ``x`` (nan outside the measured range)."""
        if self.envelope_x.size < 2 or not self.envelope_x[0] <= x <= self.envelope_x[-1]:
            return float("nan")
        return float(np.interp(x, self.envelope_x, self.envelope))

    def cycles_before(self, x: float) -> int:
        """Number of cycles of the oscillating run that end at or before ``x``."""
        if not self.oscillating:
            return 0
        ends = self.cycle_end[self.run]
        return int(np.sum(ends <= x))

    def as_dict(self) -> dict:
        return {
            "oscillating": self.oscillating,
            "wavelength": self.wavelength,
            "amplitude": self.amplitude,
            "onset_x": self.onset_x,
            "wavelength_fft": self.wavelength_fft,
            "n_cycles": self.n_cycles,
            "noise": self.noise,
            "threshold": self.threshold,
            "x_range": self.x_range,
            "noise_floor": self.noise_floor,
            "amplitude_saturated": self.amplitude_saturated,
            "growth_rate": self.growth_rate,
            "onset_x_envelope": self.onset_x_envelope,
            "base_amplitude": self.base_amplitude,
        }


def _clean(x, y):
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"analyze_path: x and y must have the same length, got {x.size} and {y.size}")
    m = np.isfinite(x) & np.isfinite(y)
    x, y = x[m], y[m]
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    ux, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
    if ux.size != x.size:
        y = np.bincount(inv, weights=y) / counts
        x = ux
    return x, y


def estimate_noise(x: np.ndarray, y: np.ndarray) -> float:
    """Robust σ of white noise on y(x): residuals about the chord through each sample's neighbours.

    For a sample between neighbours with weights (w₁, w₂), w₁ + w₂ = 1, the residual of pure
    noise has variance σ²(1 + w₁² + w₂²); a smooth signal contributes only O(Δx² y″).
    """
    if x.size < 5:
        return 0.0
    xl, xm, xr = x[:-2], x[1:-1], x[2:]
    wr = (xm - xl) / (xr - xl)
    wl = 1.0 - wr
    res = y[1:-1] - (wl * y[:-2] + wr * y[2:])
    scale = np.sqrt(1.0 + wl * wl + wr * wr)
    z = res / scale
    return float(1.4826 * np.median(np.abs(z - np.median(z))))


def _fft_wavelength(s: np.ndarray, dx: float, max_wavelength: float) -> float:
    n = s.size
    if n < 8:
        return float("nan")
    win = np.hanning(n)
    spec = np.abs(np.fft.rfft((s - s.mean()) * win)) ** 2
    freqs = np.fft.rfftfreq(n, dx)
    ok = (freqs > 0) & (freqs <= 1.0 / (4.0 * dx)) & (freqs >= 1.0 / max_wavelength)
    if not ok.any():
        return float("nan")
    idx = np.nonzero(ok)[0]
    k = idx[np.argmax(spec[idx])]
    fk = freqs[k]
    if 0 < k < spec.size - 1:
        a, b, c = np.log(spec[k - 1] + 1e-300), np.log(spec[k] + 1e-300), np.log(spec[k + 1] + 1e-300)
        den = a - 2.0 * b + c
        if den < 0:
            d = 0.5 * (a - c) / den
            fk = freqs[k] + max(min(d, 0.5), -0.5) * (freqs[1] - freqs[0])
    return float(1.0 / fk) if fk > 0 else float("nan")


def _crossings(s: np.ndarray, xs: np.ndarray, h: float):
    """Upward and downward zero crossings of s with hysteresis h (x positions, interpolated)."""
    up, down = [], []
    state = 0  # -1 low, +1 high, 0 undecided
    last_sign_change = None  # index k: sign change between k and k+1
    for k in range(s.size):
        if k > 0 and (s[k - 1] < 0.0) != (s[k] < 0.0):
            last_sign_change = k - 1
        if s[k] > h:
            if state == -1 and last_sign_change is not None:
                up.append(_interp_zero(s, xs, last_sign_change))
            state = 1
        elif s[k] < -h:
            if state == 1 and last_sign_change is not None:
                down.append(_interp_zero(s, xs, last_sign_change))
            state = -1
    return np.array(up), np.array(down)


def _interp_zero(s, xs, k):
    a, b = s[k], s[k + 1]
    t = a / (a - b) if a != b else 0.5
    return xs[k] + t * (xs[k + 1] - xs[k])


def _local_detrend(xs, s, a, b):
    """s minus the linear part of a least-squares fit c + d x + p cos + q sin (period b − a) over [a, b].

    A drifting baseline (slope β) would otherwise bias the half peak-to-peak by ≈ βλ/4.
    The fit uses the cycle plus half a cycle on each side; values outside are left as s − trend.
    """
    per = b - a
    m = (xs >= a - 0.5 * per) & (xs <= b + 0.5 * per)
    if m.sum() < 6:
        return s
    t = xs[m] - 0.5 * (a + b)
    w = 2.0 * np.pi / per
    M = np.vstack([np.ones_like(t), t, np.cos(w * t), np.sin(w * t)]).T
    c, *_ = np.linalg.lstsq(M, s[m], rcond=None)
    return s - (c[0] + c[1] * (xs - 0.5 * (a + b)))


def _extreme(xs, raw, smooth, lo, hi, half_width, sign):
    """Refined extreme (sign=+1 max, −1 min) of raw in [lo, hi] by a local quartic least-squares fit."""
    m = (xs >= lo) & (xs <= hi)
    if m.sum() < 1:
        return float("nan")
    idx = np.nonzero(m)[0]
    k = idx[np.argmax(sign * smooth[idx])]
    w = (xs >= xs[k] - half_width) & (xs <= xs[k] + half_width)
    if w.sum() < 7:
        return float(raw[k])
    t = (xs[w] - xs[k]) / half_width
    coef = np.polynomial.polynomial.polyfit(t, raw[w], 4)
    tt = np.linspace(-1.0, 1.0, 401)
    vals = np.polynomial.polynomial.polyval(tt, coef)
    return float(sign * np.max(sign * vals))


def path_envelope(xs: np.ndarray, s: np.ndarray, dx: float, wavelength: float, noise: float) -> dict:
    """Envelope A(x) of a uniformly sampled, detrended path ``s`` around ``wavelength`` (step 7 of the module
    docstring), its noise floor and the exponential-growth fit. Returns a dict: x, envelope (interior points
    only: 2.5 σ_x from either end are dropped), noise_floor, sigma_x, saturated, base, growth_rate,
    onset_x (nan where not measurable), fit_range."""
    nan = float("nan")
    out = {"x": np.zeros(0), "envelope": np.zeros(0), "noise_floor": nan, "sigma_x": nan, "saturated": nan,
           "base": nan, "growth_rate": nan, "onset_x": nan, "fit_range": (nan, nan)}
    n = s.size
    if not (np.isfinite(wavelength) and wavelength > 0 and n >= 8):
        return out
    k0 = 1.0 / wavelength
    sig_k = BAND_WIDTH * k0
    sig_x = 1.0 / (2.0 * np.pi * sig_k)
    pad = int(np.ceil(8.0 * sig_x / dx))
    z = np.concatenate([np.zeros(pad), s, np.zeros(pad)])
    N = z.size
    f = np.fft.rfftfreq(N, dx)
    band = np.fft.irfft(np.fft.rfft(z) * np.exp(-0.5 * ((f - k0) / sig_k) ** 2), N)
    env = np.abs(hilbert(band))[pad:pad + n]
    floor = float(noise * np.sqrt(4.0 * dx * sig_k * np.sqrt(np.pi)))
    edge = int(np.ceil(2.5 * sig_x / dx))
    if n - 2 * edge < 4:
        return out
    xv, ev = xs[edge:n - edge], env[edge:n - edge]
    out.update({"x": xv, "envelope": ev, "noise_floor": floor, "sigma_x": float(sig_x)})
    a_sat = float(np.percentile(ev, 95))
    out["saturated"] = float(np.median(ev[ev >= 0.5 * a_sat]))
    if not a_sat > GROWTH_SNR * floor or a_sat <= 0.0:
        return out
    above = np.nonzero(ev >= GROWTH_HI * a_sat)[0]
    i_hi = int(above[0]) if above.size else ev.size
    pre = ev[:i_hi]
    base = max(floor, float(np.percentile(pre, 10))) if pre.size >= 3 else floor
    out["base"] = base
    if not GROWTH_LO * base < GROWTH_HI * a_sat:
        return out
    low = np.nonzero(pre < GROWTH_LO * base)[0]
    i_lo = int(low[-1]) + 1 if low.size else 0
    if i_hi - i_lo < 5 or (xv[i_hi - 1] - xv[i_lo]) < 0.5 * wavelength:
        return out
    g, c = np.polyfit(xv[i_lo:i_hi], np.log(ev[i_lo:i_hi]), 1)
    if not g > 0:
        return out
    c -= 0.5 * (g * sig_x) ** 2  # the Gaussian band-pass multiplies e^{gx} by e^{g²σ_x²/2}
    out.update({"growth_rate": float(g), "onset_x": float((np.log(base) - c) / g),
                "fit_range": (float(xv[i_lo]), float(xv[i_hi - 1]))})
    return out


def analyze_path(x, y, *, min_cycles: int = 2, threshold: float | None = None, x_min: float | None = None,
                 x_max: float | None = None, resolution: float | None = None) -> PathAnalysis:
    """Detect and measure the oscillation of a crack path y(x) (ξ).

    Args:
      x, y: tip positions (any order, possibly noisy and non-uniform in x).
      min_cycles: consecutive full cycles above threshold required to call it oscillating.
      threshold: amplitude threshold A_min (ξ); default max(0.05 ξ, 5 σ_noise).
      x_min, x_max: restrict the analysis to this x range (the steady part of the run).
      resolution: uniform resampling step (ξ); default the median sample spacing.

    Returns a ``PathAnalysis``; see the module docstring for the method.
    """
    if min_cycles < 1:
        raise ValueError(f"analyze_path: min_cycles must be ≥ 1, got {min_cycles}")
    x, y = _clean(x, y)
    if x_min is not None or x_max is not None:
        lo = -np.inf if x_min is None else x_min
        hi = np.inf if x_max is None else x_max
        m = (x >= lo) & (x <= hi)
        x, y = x[m], y[m]
    noise = estimate_noise(x, y)
    thr = float(max(DEFAULT_THRESHOLD_FLOOR, NOISE_FACTOR * noise) if threshold is None else threshold)
    empty = np.zeros(0)
    nan = float("nan")
    if x.size < 8:
        return PathAnalysis(False, nan, nan, nan, nan, 0, noise, thr,
                            (float(x[0]) if x.size else nan, float(x[-1]) if x.size else nan),
                            empty, empty, empty, empty, slice(0, 0), min_cycles)
    span = x[-1] - x[0]
    dx = float(np.median(np.diff(x))) if resolution is None else float(resolution)
    dx = max(dx, span / 200000.0)
    n = int(np.floor(span / dx)) + 1
    xs = x[0] + dx * np.arange(n)
    ys = np.interp(xs, x, y)

    # linear detrend, dominant wavelength
    A = np.vstack([np.ones_like(xs), xs - xs.mean()]).T
    coef, *_ = np.linalg.lstsq(A, ys, rcond=None)
    s0 = ys - A @ coef
    lam_fft = _fft_wavelength(s0, dx, max(span / min_cycles, 4 * dx))

    # slowly varying baseline: running mean over one wavelength
    s = s0
    valid = np.ones(n, dtype=bool)
    if np.isfinite(lam_fft):
        wn = int(round(lam_fft / dx))
        if wn >= 3 and 2 * wn < n:
            s = s0 - uniform_filter1d(s0, wn, mode="nearest")
            # the running mean is biased within half a window of either end: no crossings there
            valid[: wn // 2 + 1] = False
            valid[n - wn // 2 - 1:] = False
    # light smoothing for crossing detection only
    sig = 0.0 if not np.isfinite(lam_fft) else lam_fft / dx / 40.0
    ss = gaussian_filter1d(s, sig) if sig >= 0.5 else s
    # noise left in the smoothed signal (resampling + smoothing only lower it)
    h = max(3.0 * noise, 0.5 * thr)
    up, _down = _crossings(ss, xs, h)
    if up.size:
        xv = xs[valid]
        up = up[(up >= xv[0]) & (up <= xv[-1])] if xv.size else up[:0]

    starts, ends, periods, amps = [], [], [], []
    for a, b in zip(up[:-1], up[1:]):
        per = b - a
        hw = per / 8.0
        # remove a local linear baseline, fitted together with the cycle's fundamental
        local = _local_detrend(xs, s0, a, b)
        mx = _extreme(xs, local, ss, a, b, hw, +1)
        mn = _extreme(xs, local, ss, a, b, hw, -1)
        starts.append(a)
        ends.append(b)
        periods.append(per)
        amps.append(0.5 * (mx - mn))
    starts, ends = np.array(starts), np.array(ends)
    periods, amps = np.array(periods), np.array(amps)

    # longest run of regular cycles above threshold
    best = (0, 0)
    i = 0
    nc = amps.size
    while i < nc:
        if not amps[i] > thr:
            i += 1
            continue
        j = i + 1
        while j < nc and amps[j] > thr:
            med = np.median(periods[i:j + 1])
            if np.all(np.abs(periods[i:j + 1] - med) <= PERIOD_TOLERANCE * med):
                j += 1
            else:
                break
        if j - i > best[1] - best[0]:
            best = (i, j)
        i = j
    run = slice(*best)
    ncyc = best[1] - best[0]
    osc = ncyc >= min_cycles
    if osc:
        lam = float(np.mean(periods[run]))
        amp = float(np.mean(amps[run]))
        onset = float(starts[best[0]])
    else:
        lam = amp = onset = nan
        run = slice(0, 0)
        ncyc = 0 if not osc else ncyc
    lam_env = lam if osc else lam_fft
    env = path_envelope(xs, s0, dx, lam_env, noise)
    if osc and np.isfinite(env["saturated"]):  # the saturated envelope replaces the cycles' half peak-to-peak
        amp = float(env["saturated"])
    return PathAnalysis(bool(osc), lam, amp, onset, float(lam_fft), int(ncyc), noise, thr,
                        (float(x[0]), float(x[-1])), starts, ends, periods, amps, run, min_cycles,
                        env["noise_floor"], env["saturated"], env["growth_rate"], env["onset_x"], env["base"],
                        env["x"], env["envelope"])


def onset_velocity(t, x, v, onset_x: float, *, window: float = 0.0) -> float:
    """Crack speed v_c (c_s) when the tip first reaches ``onset_x`` (ξ).

    Args:
      t, x, v: time (ξ/c_s), tip x (ξ) and tip speed (c_s) series, in time order.
      onset_x: e.g. ``PathAnalysis.onset_x``.
      window: if > 0, average v over |t − t_on| ≤ window/2 instead of interpolating.

    Returns nan when onset_x is nan or never reached.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    if not np.isfinite(onset_x) or t.size == 0:
        return float("nan")
    reached = np.nonzero(x >= onset_x)[0]
    if reached.size == 0:
        return float("nan")
    k = int(reached[0])
    if k == 0:
        t_on = t[0]
    else:
        xa, xb = x[k - 1], x[k]
        frac = (onset_x - xa) / (xb - xa) if xb != xa else 1.0
        t_on = t[k - 1] + frac * (t[k] - t[k - 1])
    if window > 0:
        m = np.abs(t - t_on) <= 0.5 * window
        if m.any():
            return float(np.mean(v[m]))
    return float(np.interp(t_on, t, v))


def path_measurements(ts: dict, split_x: float = float("nan"), window: float = SAVGOL_WINDOW):
    """``analyze_path`` of the time series' tip path (up to ``split_x`` when finite) and v_c.

    Speeds are the centred Savitzky–Golay derivative of x_tip(t) over ``window`` ξ/c_s
    (``diagnostics.tip.savgol_speed``; the run's trailing ``v`` column where the series is too short).
    v_c is the speed at the envelope onset (``onset_x_envelope``: where the amplitude starts to grow
    exponentially) when that is measured, else at the cycle onset; v_c_cycles is always the latter.
    """
    x = np.asarray(ts.get("x_tip", []), dtype=float)
    y = np.asarray(ts.get("y_tip", []), dtype=float)
    x_max = float(split_x) if np.isfinite(split_x) else None
    pa = analyze_path(x, y, x_max=x_max)
    d = pa.as_dict()
    t = np.asarray(ts.get("t", []), dtype=float)
    v = np.asarray(ts.get("v", []), dtype=float)
    if t.size:
        vs_ = savgol_speed(t, x, window)
        if np.isfinite(vs_).any():
            v = vs_
    vc = vs = vf = vcc = float("nan")
    m = np.isfinite(v) & np.isfinite(x)
    if pa.oscillating and t.size:
        vcc = onset_velocity(t[m], x[m], v[m], pa.onset_x, window=1.0)
        vc = vcc
    if np.isfinite(pa.onset_x_envelope) and t.size:  # measured growth: v_c whatever the classification
        vc = onset_velocity(t[m], x[m], v[m], pa.onset_x_envelope, window=1.0)
    d["v_c_cycles"] = vcc
    d["speed_window"] = float(window)
    if x_max is not None and t.size:
        # the fork of the φ = ½ contours lies ~3ξ past where the tip starts to deviate and slow down:
        # v_split is the approach speed SPLIT_LEAD before the fork, v_fork the speed at the fork
        vs = onset_velocity(t[m], x[m], v[m], x_max - SPLIT_LEAD, window=1.0)
        vf = onset_velocity(t[m], x[m], v[m], x_max, window=1.0)
    d["v_c"] = vc
    d["v_split"] = vs
    d["v_fork"] = vf
    return pa, d
