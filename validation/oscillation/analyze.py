"""Issue 12: measure the tip path of every oscillation-study run, without an amplitude threshold.

Usage:  .venv/bin/python validation/oscillation/analyze.py RUN [RUN ...]
Writes validation/oscillation/results.json (one entry per run: the fields issue 12 asks for plus the
measurements below) and the figures named in README.md.

Per run, from timeseries.csv (tip x, y every 25 steps) and summary.json:
- v(t): Savitzky–Golay derivative of x_tip(t) over a centred 4ξ/c_s window (cubic); v against d/H.
- δy(x): y_tip resampled at 0.1ξ of lab-frame travel, minus its running median over 60ξ (removes the
  tip's row offset, ±Δ/2, and drifts longer than any oscillation the paper reports).
- band: δy band-passed to wavelengths 5–40ξ (zero-phase Butterworth); its envelope |hilbert(band)|; the envelope's
  median over 20ξ windows is the amplitude A(x) — no threshold, so A → 0 is measurable down to
  the floor, which is estimated from the same path: the RMS of δy at wavelengths 0.5–2ξ (the tip
  measurement's own noise) scaled to the 5–40ξ band's width.
- growth: the slope of log A(x) over the last half of the travel (per ξ); the strongest wavelength of
  the band over the last 40 % of the travel.
- kick runs (setup.kick_time set): the response δy(x) after the kick fitted to a damped sinusoid
  A0 exp(σ s) sin(2π s/λ + ψ) + c, s = x − x_kick, over the 3–150ξ after the kick: σ < 0 decays.
"""
from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
from scipy.optimize import curve_fit
from scipy.signal import hilbert, savgol_filter

HERE = Path(__file__).resolve().parent
DX = 0.1          # ξ, resampling of the path
MEDIAN_SPAN = 60.0
BAND = (5.0, 40.0)
NOISE_BAND = (0.5, 2.0)
V_WINDOW = 4.0    # ξ/c_s


def _cfg(run: Path) -> dict:
    return tomllib.loads((run / "config.toml").read_text())


def _get(cfg: dict, sec: str, key: str, default=None):
    return cfg.get(sec, {}).get(key, default)


def _running_median(y: np.ndarray, n: int) -> np.ndarray:
    from scipy.ndimage import median_filter

    return median_filter(y, size=max(3, n | 1), mode="nearest")


def _bandpass(y: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Wavelengths lo–hi ξ of y (sampled every DX): a 4th-order Butterworth band-pass run forward and
    backward (zero phase; local, so a large late oscillation does not leak into the early path as a
    global FFT mask would)."""
    from scipy.signal import butter, sosfiltfilt

    nyq = 0.5 / DX
    sos = butter(4, [1.0 / hi / nyq, 1.0 / lo / nyq], btype="band", output="sos")
    return sosfiltfilt(sos, y - y.mean())


def _damped(s, a, sig, lam, psi, c):
    return a * np.exp(sig * s) * np.sin(2 * np.pi * s / lam + psi) + c


def measure(run: Path) -> dict:
    from dynfrac.io import read_timeseries

    summ = json.loads((run / "summary.json").read_text())
    cfg = _cfg(run)
    ts = read_timeseries(run / "timeseries.csv")
    t, x, y = (np.asarray(ts[k], float) for k in ("t", "x_tip", "y_tip"))
    ok = np.isfinite(x) & np.isfinite(y)
    t, x, y = t[ok], x[ok], y[ok]
    H = float(_get(cfg, "grid", "height", 40.0))
    W = float(_get(cfg, "grid", "width", 80.0))
    dts = float(np.median(np.diff(t)))
    nwin = max(5, int(round(V_WINDOW / dts)) | 1)
    v = savgol_filter(x, nwin, 3, deriv=1, delta=dts, mode="interp")
    d = (x - x[0]) / H
    # the path in lab-frame travel (x is monotone up to the stick-slip; keep the running maximum)
    keep = np.concatenate([[True], np.diff(np.maximum.accumulate(x)) > 0])
    xs = np.arange(x[keep][0] + 20.0, x[keep][-1], DX)  # the seed's first 20ξ (settling) left out
    ys = np.interp(xs, x[keep], y[keep])
    dy = ys - _running_median(ys, int(MEDIAN_SPAN / DX))
    # the split: where the package's branch finder (``dynfrac analyze``, on the last snapshot) sees two or
    # more branches, at its split x. Otherwise a tip that left the crack line by more than 2ξ has split (its
    # branches run off) — unless the snapshot's one branch ends within 5ξ of the line: then the excursion
    # (``x_excursion``) was a short side branch or a wide swing of an oscillation, not a split. (The
    # snapshot alone cannot say: the treadmill drops a fork that lies far behind the tip.) Measure before
    # the split only.
    from dynfrac.analysis import analyze_run

    try:
        an = analyze_run(run, figures=False)["analysis"]
        state, pkg_split = an.get("state"), an.get("split")
    except Exception as exc:  # a half-written run must not stop the table
        state, pkg_split = f"unanalysed ({exc})", None
    y_line = float(np.median(ys[: max(10, ys.size // 10)]))
    off = np.nonzero(np.abs(ys - y_line) > 2.0)[0]
    x_excursion = float(xs[off[0]]) if off.size else None
    x_split = x_excursion
    if isinstance(pkg_split, dict) and pkg_split.get("split") is not None:
        sx = pkg_split.get("split_x")
        tips = pkg_split.get("branch_tips") or []
        if pkg_split["split"]:
            x_split = float(sx) if sx is not None and np.isfinite(sx) else (x_excursion or float(xs[-1]))
        elif len(tips) == 1 and abs(float(tips[0][1]) - y_line) <= 5.0:
            x_split = None
    pre_split = None
    if x_split is not None:  # the growing oscillation before the split: A e^{σ s} sin(2π s/λ + ψ) + c
        seg = (xs >= x_split - 60.0) & (xs <= x_split - 1.0)
        if seg.sum() > 100:
            s_ = xs[seg] - (x_split - 60.0)
            y_ = ys[seg] - np.median(ys[seg])
            best = None
            for lam0 in (8.0, 12.0, 16.0, 20.0, 25.0, 30.0):
                for sig0 in (0.02, 0.05, 0.1):
                    try:
                        p_, _ = curve_fit(_damped, s_, y_, p0=[0.01, sig0, lam0, 0.0, 0.0], maxfev=20000)
                    except Exception:
                        continue
                    r_ = float(np.sqrt(np.mean((_damped(s_, *p_) - y_) ** 2)))
                    if 2.0 < p_[2] < 60.0 and (best is None or r_ < best[0]):
                        best = (r_, p_)
            if best is not None:
                r_, p_ = best
                vv = np.interp(xs[seg], x, v)
                pre_split = {"x_split": x_split, "wavelength": float(p_[2]), "growth_per_xi": float(p_[1]),
                             "amplitude_5xi_before": float(abs(p_[0]) * np.exp(p_[1] * 55.0)),
                             "fit_rms": r_, "y_rms": float(np.sqrt(np.mean(y_ ** 2))), "v_mean": float(np.mean(vv))}
        cut = xs < x_split - 5.0
        xs, ys, dy = xs[cut], ys[cut], dy[cut]
    band = _bandpass(dy, *BAND)
    env = np.abs(hilbert(band))
    noise = _bandpass(dy, *NOISE_BAND)
    k_all = 1.0 / np.array(BAND[::-1])
    k_noise = 1.0 / np.array(NOISE_BAND[::-1])
    floor = float(np.sqrt(np.mean(noise ** 2)) * np.sqrt((k_all[1] - k_all[0]) / (k_noise[1] - k_noise[0])))
    nw = int(20.0 / DX)
    centres, amps = [], []
    for a in range(0, env.size - nw + 1, nw):
        centres.append(float(xs[a + nw // 2]))
        amps.append(float(np.median(env[a:a + nw])))
    centres, amps = np.array(centres), np.array(amps)
    growth = None
    if centres.size >= 6:
        half = centres >= centres[0] + 0.5 * (centres[-1] - centres[0])
        growth = float(np.polyfit(centres[half], np.log(np.maximum(amps[half], 1e-12)), 1)[0])
    late = xs >= xs[0] + 0.6 * (xs[-1] - xs[0])
    seg = band[late] * np.hanning(late.sum())
    spec = np.abs(np.fft.rfft(seg)) * 2.0 / np.hanning(late.sum()).sum()
    kk = np.fft.rfftfreq(seg.size, d=DX)
    j = int(np.argmax(spec))
    lam_spec = float(1.0 / kk[j]) if kk[j] > 0 else None
    amp_late = float(np.median(amps[centres >= xs[late][0]])) if amps.size else None

    # kick response
    kick = None
    kt = _get(cfg, "setup", "kick_time")
    if kt is not None and kt <= t[-1]:
        xk = float(np.interp(kt, t, x))
        s_all = xs - xk
        m = (s_all >= 3.0) & (s_all <= 150.0)
        if m.sum() > 200:
            yk = dy[m] - np.median(dy[m])
            s = s_all[m]
            best = None
            for lam0 in (8.0, 13.0, 20.0, 30.0, 50.0):
                for sig0 in (-0.05, -0.01, 0.0):
                    try:
                        p, cov = curve_fit(_damped, s, yk, p0=[np.max(np.abs(yk)), sig0, lam0, 0.0, 0.0], maxfev=20000)
                    except Exception:
                        continue
                    r = float(np.sqrt(np.mean((_damped(s, *p) - yk) ** 2)))
                    if p[2] > 0 and (best is None or r < best[0]):
                        best = (r, p)
            # recovery: after the peak deflection, the distance at which |δy| stays below 10 % of it for 5ξ
            mk = (s_all >= 0.0) & (s_all <= 150.0)
            sk, yk_all = s_all[mk], np.abs(dy[mk] - np.median(dy[m]))
            jpk = int(np.argmax(yk_all))
            peak = float(yk_all[jpk])
            below = yk_all < 0.1 * peak
            n5 = int(5.0 / DX)
            rec = None
            for q in range(jpk, below.size - n5):
                if below[q:q + n5].all():
                    rec = float(sk[q])
                    break
            if best is not None:
                r, p = best
                kick = {"t_kick": float(kt), "x_kick": xk, "amplitude_kick": float(_get(cfg, "setup", "kick_amplitude", 0.01)),
                        "A0": float(abs(p[0])), "sigma_per_xi": float(p[1]), "wavelength": float(p[2]),
                        "fit_rms": r, "response_max_abs": float(np.max(np.abs(yk))),
                        "decay_length": float(-1.0 / p[1]) if p[1] < 0 else None,
                        "peak_deflection": peak, "peak_at": float(sk[jpk]), "recovery_distance": rec}
    # the state label needs a size: a tenth of a grid spacing (below it the φ = ½ contour's sub-grid motion,
    # not a path), a growing or steady envelope and a spectral line standing 3× above the band's median
    line = spec.size > 0 and spec[j] > 3.0 * np.median(spec[(kk >= 1 / BAND[1]) & (kk <= 1 / BAND[0])])
    oscill = (growth is not None and growth >= 0 and amp_late is not None and line
              and amp_late > 0.1 * float(_get(cfg, "grid", "spacing", 0.2)))
    # an oscillating path: λ from the zero crossings of the band over the last 40 %, the onset from the
    # envelope A(x) (``onset``)
    osc = None
    if oscill:
        bl = band[late]
        zc = xs[late][1:][np.diff(np.sign(bl)) != 0]
        lam_zc = float(2.0 * np.mean(np.diff(zc))) if zc.size > 3 else None
        osc = {"wavelength_zero_crossings": lam_zc, **onset(centres, amps, x, v)}
    # the package's state is used for tip-splitting only; straight/oscillating is decided here (above)
    split = x_split is not None or (pkg_split is None and isinstance(state, str) and "split" in state)
    state = "tip-split" if split else ("oscillating" if oscill else "straight")
    if summ["status"] in ("runaway", "non-finite"):  # stopped by the run's guard: the state so far, and that
        state = f"stopped ({summ['status']}) while {state}"
    res = {
        "run": run.name, "energy": _get(cfg, "model", "energy", "neo-hookean"),
        "degradation": _get(cfg, "model", "degradation", "kkl"), "height": H, "width": W,
        "w_over_gamma0": _get(cfg, "loading", "w_over_gamma0"), "g_delta": summ["model"]["g_delta"], "mass": summ["model"].get("mass", "nodal"),
        "noise": _get(cfg, "setup", "noise", 1e-6), "spacing": float(_get(cfg, "grid", "spacing", 0.2)),
        "behind_tip": float(_get(cfg, "damping", "behind_tip", 20.0)), "eta": float(_get(cfg, "damping", "eta", 0.05)),
        "dt": summ["time_step"]["dt"], "phi_substeps": summ["time_step"]["phi_substeps"],
        "state": state, "status": summ["status"], "reason": summ["reason"],
        "d_over_H": float(d[-1]), "travel": float(x[-1] - x[0]), "t": float(t[-1]),
        "v_end": float(np.mean(v[-nwin:])), "v_max": float(np.max(v[t > 20.0])) if (t > 20).any() else None,
        "wavelength": lam_spec if oscill else None, "amplitude": amp_late if oscill else None,
        "v_c": (osc or {}).get("v_at_onset"), "path_wavelength_late": lam_spec, "path_amplitude_late": amp_late,
        "path_noise_floor": floor, "x_split": x_split, "x_excursion": x_excursion, "pre_split": pre_split, "oscillation": osc, "path_growth_per_xi": growth, "kick": kick,
        "wall_s": summ.get("wall_seconds_total"), "c_R_prestretched": summ.get("c_R_prestretched"),
        "_series": dict(t=t, x=x, y=y, v=v, d=d, xs=xs, dy=dy, band=band, centres=centres, amps=amps,
                        kk=kk, spec=spec),
    }
    if split:
        apply_split_episode(res, split_episode(xs, band, centres, amps, x, v, res["spacing"]))
    return res


NAMES = {"height": "H = {:g}ξ", "w_over_gamma0": "W/Γ0 = {:g}", "g_delta": "g_δ = {:g}", "noise": "noise {:g}ξ",
         "spacing": "Δ = {:g}ξ", "dt": "Δt = {:.3g}", "behind_tip": "wake damping from {:g}ξ"}


def differing(results, keys=tuple(NAMES)) -> tuple:
    """The keys whose values differ within ``results`` (what a legend must show)."""
    return tuple(k for k in keys if len({r.get(k) for r in results}) > 1)


def label(r: dict, keys=("height", "w_over_gamma0", "g_delta")) -> str:
    out = [("no wake damping" if k == "behind_tip" and r[k] == 0 else NAMES[k].format(r[k]))
           for k in keys if r.get(k) is not None]
    if r.get("kick"):
        out.append("kicked")
    return ", ".join(out)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_overview(results: list[dict], path: Path, title: str, keys) -> None:
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(9.0, 12.0))
    labels = [label(r, keys) for r in results]
    for n, r in enumerate(results):
        S, lab, c = r["_series"], labels[n], f"C{n}"
        if labels.count(lab) > 1:  # two runs of the same physics (e.g. one run on further): say which
            lab += f" ({r['run']}, to d/H = {r['d_over_H']:.1f})"
        axes[0].plot(S["d"], S["v"], lw=1.0, color=c, label=lab)
        axes[1].plot(S["xs"], S["dy"], lw=0.6, color=c, label=lab)
        axes[2].semilogy(S["centres"], np.maximum(S["amps"], 1e-7), "o-", ms=2.5, lw=0.8, color=c, label=lab)
        axes[2].axhline(max(r["path_noise_floor"], 1e-7), color=c, ls=":", lw=0.8)
        axes[3].loglog(1.0 / np.maximum(S["kk"][1:], 1e-9), np.maximum(S["spec"][1:], 1e-9), lw=1.0, color=c, label=lab)
    if all(r["energy"] == "linear" for r in results):
        axes[0].axhline(0.9325, color="0.5", ls=":", lw=1.0, label="linear $c_R$ = 0.9325 $c_s$")
    for n, r in enumerate(results):  # c_R of each run's prestretched far field (summary.json)
        c = r.get("c_R_prestretched")
        if c and r["energy"] != "linear":
            axes[0].axhline(c, color=f"C{n}", ls=":", lw=0.9, label=f"$c_R$ prestretched = {c:.4f} $c_s$")
    axes[0].axhline(0.92, color="0.3", ls="--", lw=0.8, label="paper $v_c$ ≈ 0.92 $c_s$")
    axes[0].set(xlabel="d / H (crack travel over strip height)", ylabel="v / $c_s$  (4ξ/$c_s$ centred S–G)",
                ylim=(0.5, 1.0), title=title)
    axes[0].legend(fontsize=7, loc="lower right")
    axes[1].set(xlabel="$x_{tip}$, lab frame (ξ)", ylabel="δy (ξ): $y_{tip}$ − 60ξ running median")
    axes[1].legend(fontsize=7)
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator
    # minor ticks at 2 and 5 only: over a narrow range matplotlib labels every minor tick, overlapping
    axes[2].yaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axes[2].yaxis.set_minor_formatter(LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(2, 1)))
    axes[2].set(xlabel="$x_{tip}$, lab frame (ξ)",
                ylabel="A(x): envelope of the 5–40ξ band (ξ)",
                title="dotted: each run's noise floor, estimated from the path's 0.5–2ξ band", )
    axes[2].title.set_fontsize(9)
    axes[2].legend(fontsize=7)
    axes[3].axvline(13.0, color="0.4", ls="--", lw=0.8, label="paper λ ≈ 13ξ (ℓ = 0)")
    axes[3].set(xlim=(5, 40), xlabel="wavelength of δy (ξ), last 40 % of the travel", ylabel="amplitude (ξ)")
    axes[3].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_kicks(results: list[dict], path: Path) -> None:
    plt = _plt()
    ks = [r for r in results if r.get("kick")]
    if not ks:
        return
    fig, axes = plt.subplots(len(ks), 1, figsize=(9.0, 3.2 * len(ks)), squeeze=False)
    for ax, r in zip(axes[:, 0], ks):
        S, K = r["_series"], r["kick"]
        s = S["xs"] - K["x_kick"]
        m = (s > -30) & (s < 200)
        ax.plot(s[m], S["dy"][m], lw=0.7, color="C0", label="δy (tip path)")
        if K.get("recovery_distance") is not None:
            ax.axvline(K["recovery_distance"], color="k", ls="--", lw=0.8,
                       label=f"|δy| < 10 % of the peak {K['peak_deflection']:.2f}ξ from {K['recovery_distance']:.1f}ξ on")
        ax.axvline(0, color="r", lw=0.8, label=f"kick, v_y ≤ {K['amplitude_kick']:g} $c_s$")
        ax.set(xlabel="distance after the kick (ξ)", ylabel="δy (ξ)",
               title=label(r, ("height", "w_over_gamma0", "g_delta", "spacing", "dt")) + f"; v = {r['v_end']:.3f} $c_s$")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_amplitude_load(results: list[dict], path: Path, title: str) -> None:
    """A (envelope over the last 40 %, ξ) against 𝒲/Γ0, marker by state (paper Fig. 5d style); split runs
    are drawn at the amplitude their path had before the split, open."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    style = {"straight": ("D", "C0"), "oscillating": ("o", "C2"), "tip-split": ("s", "C1")}
    done = set()
    for r in sorted(results, key=lambda r: r["w_over_gamma0"]):
        m, c = style.get(r["state"], ("x", "k"))
        a = r["path_amplitude_late"]
        ax.semilogy([r["w_over_gamma0"]], [max(a, 1e-5)], m, color=c, ms=8,
                    mfc=c if r["state"] != "tip-split" else "none",
                    label=r["state"] if r["state"] not in done else None)
        done.add(r["state"])
        ax.semilogy([r["w_over_gamma0"]], [max(r["path_noise_floor"], 1e-6)], "_", color="0.5", ms=12)
    ax.set(xlabel="W/Γ0", ylabel="A/ξ (envelope, last 40 % of the travel)", title=title)
    ax.text(0.02, 0.03, "grey bars: each run's noise floor; open squares: tip-split (A before the split)",
            transform=ax.transAxes, fontsize=7, color="0.3")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


SERIES = HERE / "series"  # each measured run's series (compressed): figures can be redrawn without the run


def onset(centres, amps, x, v) -> dict:
    """Where the growth that the path ends with starts: the first envelope window from which A(x) stays above
    10× its early level (the median of the first third of the windows; relative to the path's own noise, no
    absolute size) to the end of the run, and the speed v(x) there (``v_c``). (Session 5 took the first window
    above 10×; a start-up transient then counted as the onset: H = 150ξ, 𝒲/Γ0 = 2.1 gave x = 181ξ, v = 0.75.)"""
    base = float(np.median(amps[: max(3, amps.size // 3)]))
    above = amps > 10.0 * base
    first = None
    for i in range(above.size - 1, -1, -1):
        if not above[i]:
            break
        first = i
    x0 = float(centres[first]) if first is not None else None
    return {"onset_x": x0, "v_at_onset": float(np.interp(x0, x, v)) if x0 is not None else None, "early_envelope": base}


def split_episode(xs, band, centres, amps, x, v, spacing: float) -> dict | None:
    """What came before a tip-split (the path cut 5ξ before the fork): the growth that the path ends with,
    from its onset (``onset``) to the end, and whether it saturated first. The plateau is the run of envelope
    windows (20ξ) from the first at ≥ ½ of the episode's largest to the end; the split came **from an
    oscillation** when that plateau spans ≥ 3 windows (60ξ, ≈ 3–4 wavelengths), grows by less than 0.01/ξ (a
    growth that has stopped: the runs that grow into their fork grow at 0.04–0.06/ξ) and its amplitude exceeds a
    tenth of a grid spacing (the size rule of the state label), else **from a straight crack** (a deviation
    that grew into the fork).
    λ: twice the mean zero-crossing spacing of the band from 10ξ before the onset to the end. None when the
    path has no growth to measure."""
    on = onset(centres, amps, x, v)
    if on["onset_x"] is None:
        return None
    e = centres >= on["onset_x"]
    ce, ae = centres[e], np.maximum(amps[e], 1e-12)
    if ae.size < 2:
        return None
    j0 = int(np.nonzero(ae >= 0.5 * ae.max())[0][0])
    pc, pa = ce[j0:], ae[j0:]
    m = xs >= on["onset_x"] - 10.0
    zc = xs[m][1:][np.diff(np.sign(band[m])) != 0]
    lam = float(2.0 * np.mean(np.diff(zc))) if zc.size > 3 else None
    a_plat = float(np.median(pa))
    g_plat = float(np.polyfit(pc, np.log(pa), 1)[0]) if pc.size >= 2 else None
    osc = pc.size >= 3 and g_plat < 0.01 and a_plat > 0.1 * spacing and lam is not None
    return {**on, "x_end": float(xs[-1]),
            "growth_per_xi": float(np.polyfit(ce[: j0 + 1], np.log(ae[: j0 + 1]), 1)[0]) if j0 >= 1 else None,
            "plateau_from": float(pc[0]), "plateau_windows": int(pc.size),
            "plateau_growth_per_xi": g_plat,
            "amplitude_plateau": a_plat, "amplitude_max": float(ae.max()), "wavelength_zero_crossings": lam,
            "plateau_cycles": (float(xs[-1]) - float(pc[0])) / lam if lam else None,
            "split_from": "oscillation" if osc else "straight"}


def apply_split_episode(r: dict, ep: dict | None) -> None:
    """Book ``split_episode`` in a result: ``pre_split_oscillation``, ``split_from``; where the split came
    from an oscillation, its λ, plateau amplitude and onset speed are the run's ``wavelength``, ``amplitude``
    and ``v_c`` (the paper's "oscillatory to tip-split" state)."""
    r["pre_split_oscillation"] = ep
    r["split_from"] = ep["split_from"] if ep else "straight"
    if ep and ep["split_from"] == "oscillation":
        r["wavelength"], r["amplitude"], r["v_c"] = ep["wavelength_zero_crossings"], ep["amplitude_plateau"], ep["v_at_onset"]


def save_series(r: dict) -> None:
    SERIES.mkdir(exist_ok=True)
    np.savez_compressed(SERIES / f"{r['run']}.npz", **{k: np.asarray(v, np.float32) for k, v in r["_series"].items()})


def load_series(r: dict) -> dict | None:
    p = SERIES / f"{r['run']}.npz"
    if not p.exists():
        return None
    with np.load(p) as z:
        return {k: z[k].astype(float) for k in z.files}


def main(argv) -> int:
    """``analyze.py [--merge] RUN …``: measure the runs; with ``--merge`` the recorded results.json entries of
    runs not given (their directories are gone: a new machine) are kept, those given are replaced, and the
    figures are drawn from every run whose series is recorded under series/; ``--tag=NAME`` appends _NAME to
    the figure files (so a partial redraw does not replace figures that hold runs without recorded series)."""
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__.split("\n\n")[0] + "\n\n" + main.__doc__)
        return 0
    bad = [a for a in argv if a.startswith("-") and a != "--merge" and not a.startswith("--tag=")]
    runs = [Path(a) for a in argv if not a.startswith("-")]
    if bad or not runs:  # never rewrite results.json from nothing (an unknown flag once emptied it)
        print(f"analyze.py: {'unknown option ' + bad[0] if bad else 'no RUN given'}; "
              "usage: analyze.py [--merge] [--tag=NAME] RUN [RUN ...]", file=sys.stderr)
        return 2
    merge = "--merge" in argv
    tag = next((a.split("=", 1)[1] for a in argv if a.startswith("--tag=")), "")
    results = [measure(r) for r in runs if (r / "summary.json").exists()]
    for r in results:
        save_series(r)
    if merge and (HERE / "results.json").exists():
        new = {r["run"] for r in results}
        for old in json.loads((HERE / "results.json").read_text()):
            if old["run"] not in new:
                ser = load_series(old)
                if ser is not None:
                    old["_series"] = ser
                    if old.get("oscillation"):  # the onset rule may have changed since it was measured
                        old["oscillation"].update(onset(ser["centres"], ser["amps"], ser["x"], ser["v"]))
                        old["v_c"] = old["oscillation"]["v_at_onset"]
                    if (old.get("x_split") is not None and "split" in old["state"]
                            and ser["xs"][-1] >= old["x_split"] - 10.0):  # as measure() does (where the recorded
                        # series reaches the fork: session 9's KKL H = 200ξ series stops at an earlier excursion)
                        old.pop("state_note", None)  # (hand entries of session 10 that the episode now measures)
                        if (old.get("oscillation") or {}).get("amplitude_saturated") is not None:
                            old["oscillation"] = None
                        apply_split_episode(old, split_episode(ser["xs"], ser["band"], ser["centres"], ser["amps"],
                                                               ser["x"], ser["v"], old.get("spacing", 0.2)))
                    results.append(old)
                else:
                    old["_series"] = None
                    results.append(old)
    drawable = [r for r in results if r.get("_series") is not None]
    recorded_only = [r for r in results if r.get("_series") is None]
    results = drawable
    h200 = sorted([r for r in results if r["height"] == 200 and r["energy"] == "linear"],
                  key=lambda r: (r["w_over_gamma0"], r["g_delta"], r["run"]))
    ell0_scan = sorted([r for r in results if r["energy"] == "linear" and not r.get("kick") and r["noise"] <= 1e-6
                        and r["w_over_gamma0"] == 1.16],
                       key=lambda r: (r["g_delta"], r["height"]))
    kkl = sorted([r for r in results if r["energy"] != "linear" and r["w_over_gamma0"] == 2.5],
                 key=lambda r: r["height"])
    if h200:
        figure_overview(h200, HERE / f"h200_ell0{'_' + tag if tag else ''}.png", "ℓ = 0 (linear), modified degradation, W = H = 200ξ, β = 0.28",
                        ("w_over_gamma0", "g_delta", "noise"))
    if ell0_scan:
        partial = " (only the runs with a recorded series)" if recorded_only else ""
        figure_overview(ell0_scan, HERE / f"size_scan_ell0{'_' + tag if tag else ''}.png",
                        "ℓ = 0, modified, W/Γ0 = 1.16, W = H: the size scan" + partial,
                        ("height", "g_delta"))
    if kkl:
        figure_overview(kkl, HERE / f"size_scan_kkl{'_' + tag if tag else ''}.png", "KKL neo-Hookean, W/Γ0 = 2.5, W = 2H: the size scan",
                        ("height", "g_delta"))
    for hk in (100, 150):  # KKL at one size, several loads
        kh = sorted([r for r in results if r["energy"] != "linear" and r["height"] == hk],
                    key=lambda r: r["w_over_gamma0"])
        if len(kh) > 1:
            figure_overview(kh, HERE / f"kkl_H{hk}_loads{'_' + tag if tag else ''}.png",
                            f"KKL neo-Hookean, H = {hk}ξ, W = {2 * hk}ξ: the load", ("w_over_gamma0",))
    iso = sorted([r for r in results if r["energy"] == "linear" and r["height"] == 60], key=lambda r: r["run"])
    if len(iso) > 1:
        figure_overview(iso, HERE / f"isolation_H60{'_' + tag if tag else ''}.png", "ℓ = 0, modified, W = H = 60ξ: one suspect changed per run",
                        differing(iso) or ("w_over_gamma0",))
    kkl60 = [r for r in results if r["energy"] != "linear" and r["height"] == 60]
    if len(kkl60) > 1:
        figure_amplitude_load(kkl60, HERE / f"kkl_H60_amplitude_load{'_' + tag if tag else ''}.png",
                              "KKL neo-Hookean, H = 60ξ, W = 120ξ: amplitude against load")
    figure_kicks(results, HERE / f"kick_response{'_' + tag if tag else ''}.png")
    clean = [{k: v for k, v in r.items() if k != "_series"} for r in results + recorded_only]
    (HERE / "results.json").write_text(json.dumps(clean, indent=1))
    for r in clean:
        print(f"{r['run']:34s} H={r['height']:5.0f} W/G0={r['w_over_gamma0']} gd={r['g_delta']:g} {r['state']:12s} "
              f"d/H={r['d_over_H']:.2f} v_end={r['v_end']:.3f} A_late={r['path_amplitude_late']:.2e} "
              f"floor={r['path_noise_floor']:.1e} growth={r['path_growth_per_xi']} lam={r['path_wavelength_late']} "
              f"kick={json.dumps(r['kick'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
