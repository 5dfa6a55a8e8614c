"""A movie of a run: one frame per field snapshot, in the lab frame, on one colour scale.

``dynfrac movie RUN [--field phi|strain] [--out PATH] [--fps N]``

- ``phi``: φ on the undeformed lab-frame grid (x + x_offset of each snapshot), grey, 0…1.
- ``strain``: e_strain/μ in the deformed lab frame (x + x_offset + u_x, y + u_y), broken nodes
  (φ < ½) blank, on a log scale fixed over all frames: from a third of the grips' far-field
  energy density (or the 5th percentile) to the 99.9th percentile of every frame together.

The axes span the lab-frame x range of all snapshots, so the treadmill's window is seen moving
with the crack. Written as MP4 (H.264) through imageio-ffmpeg when installed, else as an
animated GIF (Pillow); the default name is ``RUN/figures/movie_<field>.mp4`` (or ``.gif``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["make_movie", "have_ffmpeg", "FIELDS"]

FIELDS = ("phi", "strain")


def have_ffmpeg() -> bool:
    """imageio with the imageio-ffmpeg binary available."""
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
        return True
    except Exception:  # noqa: BLE001 - not installed, or no binary for this platform
        return False


def _strain_frames(ds, params, spacing):
    from .plots import node_strain_energy

    for k in range(ds.sizes["time"]):
        s = ds.isel(time=k)
        ux, uy = s["ux"].values.astype(float), s["uy"].values.astype(float)
        e = node_strain_energy(ux, uy, params, spacing)
        yield np.where(s["phi"].values < 0.5, np.nan, e)


def _far_field(cfg, params) -> float | None:
    try:
        from .model.parameters import uniaxial_energy_density

        return float(uniaxial_energy_density(params.physics.energy, cfg.far_field_strain(), params.j_min))
    except Exception:  # noqa: BLE001 - the scale then comes from the data alone
        return None


def make_movie(run_dir: str | Path, field: str = "phi", out: str | Path | None = None, fps: int = 5) -> Path:
    """Write the movie of ``run_dir``'s snapshots; returns its path (``.mp4`` or ``.gif`` as written)."""
    from .io import RunDirectory, open_fields
    from .plots import _plt

    if field not in FIELDS:
        raise ValueError(f"movie: field must be one of {', '.join(FIELDS)}, got {field!r}")
    rd = RunDirectory(run_dir)
    cfg = rd.load_config()
    params = cfg.model_params()
    ds = open_fields(rd.fields)
    n = ds.sizes.get("time", 0)
    if n == 0:
        raise ValueError(f"{rd.fields}: no snapshots")
    spacing = float(ds.attrs.get("spacing", cfg.grid.spacing))
    mp4 = have_ffmpeg()
    if out is None:
        out = rd.figures / f"movie_{field}.{'mp4' if mp4 else 'gif'}"
    out = Path(out)
    if out.suffix.lower() == ".mp4" and not mp4:
        out = out.with_suffix(".gif")  # no ffmpeg: say so through the name that comes back
    out.parent.mkdir(parents=True, exist_ok=True)

    x = ds["x"].values
    y = ds["y"].values
    offs = ds["x_offset"].values.astype(float)
    times = ds["time"].values.astype(float)
    xlim = (float(x[0] + offs.min()), float(x[-1] + offs.max()))
    pad = 0.15 * (y[-1] - y[0])
    ylim = (float(y[0] - pad), float(y[-1] + pad)) if field == "strain" else (float(y[0]), float(y[-1]))
    norm = None
    strains = None
    if field == "strain":
        from matplotlib.colors import LogNorm

        strains = list(_strain_frames(ds, params, spacing))
        good = np.concatenate([e[np.isfinite(e) & (e > 0)] for e in strains])
        hi = float(np.percentile(good, 99.9)) if good.size else 1.0
        ff = _far_field(cfg, params)
        lo = ff / 3.0 if ff and ff > 0 else (float(np.percentile(good, 5)) if good.size else hi / 100)
        norm = LogNorm(vmin=min(lo, hi / 10.0), vmax=hi)

    plt = _plt()
    width_in = 10.0
    aspect = (ylim[1] - ylim[0]) / max(xlim[1] - xlim[0], 1e-9)
    height_in = min(8.0, max(2.4, width_in * aspect * 0.85 + 1.3))
    fig, ax = plt.subplots(figsize=(width_in, height_in), dpi=100)
    title0 = (f"{params.energy}, {params.degradation}, H = {cfg.grid.height:g}ξ"
              + (f", W/Γ0 = {cfg.loading.w_over_gamma0:.3g}" if cfg.loading.w_over_gamma0 else ""))
    cbar = []  # the one colour bar, made with the first frame

    def frames():  # rendered one at a time: a long run's movie is not held in memory (except a GIF's)
        for k in range(n):
            yield frame(k)

    def frame(k):
        s = ds.isel(time=k)
        ax.clear()
        xl = x + offs[k]
        if field == "phi":
            im = ax.pcolormesh(xl, y, s["phi"].values, shading="auto", cmap="gray", vmin=0.0, vmax=1.0)
            label = "φ (1 intact, 0 broken)"
            ax.set(xlabel="x/ξ (lab frame)", ylabel="y/ξ")
        else:
            X, Y = np.meshgrid(xl, y)
            e = np.clip(strains[k], norm.vmin, norm.vmax)
            im = ax.pcolormesh(X + s["ux"].values, Y + s["uy"].values, e, shading="gouraud", cmap="viridis", norm=norm)
            label = "e_strain/μ (log scale)"
            ax.set(xlabel="(x + u_x)/ξ (lab frame)", ylabel="(y + u_y)/ξ")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal")
        ax.set_title(f"{title0}\n{'φ' if field == 'phi' else 'e_strain/μ, deformed frame'}, "
                     f"t = {times[k]:.4g} ξ/c_s (snapshot {k + 1}/{n})", fontsize=9)
        if not cbar:
            cbar.append(fig.colorbar(im, ax=ax, shrink=0.85, label=label))
            fig.tight_layout()
        else:
            cbar[0].update_normal(im)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()

    try:
        _write(frames(), out, fps)
    finally:
        plt.close(fig)
    return out


def _write(frames, out: Path, fps: int) -> None:
    """Write the RGB frames of the iterable ``frames`` to ``out`` (mp4 or gif, by suffix), atomically."""
    tmp = out.with_name(f".{out.stem}.tmp{out.suffix}")
    if out.suffix.lower() == ".mp4":
        import imageio.v2 as iio

        with iio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", pixelformat="yuv420p",
                            macro_block_size=1, ffmpeg_log_level="error") as wr:
            for f in frames:
                h, w = f.shape[:2]
                wr.append_data(np.ascontiguousarray(f[: h - h % 2, : w - w % 2]))  # H.264 wants even sizes
    else:
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames]
        imgs[0].save(tmp, format="GIF", save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0,
                     optimize=False, disposal=1)
    tmp.replace(out)


def count_frames(path: str | Path) -> int:
    """Frames in a movie written by :func:`make_movie` (mp4 through imageio-ffmpeg, gif through Pillow)."""
    path = Path(path)
    if path.suffix.lower() == ".mp4":
        import imageio_ffmpeg

        return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])
    from PIL import Image

    with Image.open(path) as im:
        return int(im.n_frames)
