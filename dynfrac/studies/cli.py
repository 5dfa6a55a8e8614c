"""``dynfrac sweep``: run a sweep file (or a built-in preset) and print one line per finished point.

  dynfrac sweep SWEEP.toml [--out DIR] [--workers N] [--dask ADDRESS] [--backend B]
  dynfrac sweep --preset NAME [--out DIR] …      (NAME: see dynfrac.studies.presets)
  dynfrac sweep --list-presets                    (name, points and a one-line description of each preset)

Default output directory: beside SWEEP.toml, named after it (``runs/load-scan.toml`` →
``runs/load-scan/``); for a preset, ``sweeps/NAME`` in the current directory. Re-running the same
command continues an interrupted sweep (finished points are skipped, the others resume).

Exit status: 0 no point failed (each finished, or stopped by a wall-clock limit); 2 bad input (one line on stderr, nothing run); 3 some point
failed (invalid values, an error, a non-finite or runaway state: see results.csv) or was left
incomplete (interrupted); 4 an output error;
130 interrupted (the running points checkpointed; run the same command again to continue).
"""
from __future__ import annotations

import sys
from pathlib import Path

EXIT_OK, EXIT_INPUT, EXIT_FAILED, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 2, 3, 4, 130


def _err(msg: str) -> None:
    print(f"dynfrac: error: {' '.join(str(msg).split())}", file=sys.stderr, flush=True)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def print_presets(file=None) -> None:
    """One line per built-in preset: name, number of points, figure of the paper, what it measures."""
    from .presets import list_presets, load_preset

    names = list_presets()
    width = max((len(n) for n in names), default=0)
    for n in names:
        spec = load_preset(n)
        fig = spec.preset.get("figure")
        what = " ".join(str(spec.preset.get("summary") or spec.description or "").split())
        print(f"{n:{width}s}  {spec.n_points:3d} points  {f'Fig. {fig}: ' if fig else ''}{what}", file=file or sys.stdout)


def run_sweep_command(args) -> int:
    """Run ``dynfrac sweep`` for the parsed ``args`` (sweep_file, out, workers, dask, backend, preset,
    list_presets)."""
    from .presets import load_preset
    from .results import open_results
    from .spec import SweepError, load_sweep
    from .sweep import run_sweep

    name = getattr(args, "sweep_file", None)
    out_arg = getattr(args, "out", None)
    workers = getattr(args, "workers", 0) or 0
    dask = getattr(args, "dask", None)
    backend = getattr(args, "backend", None)
    preset = bool(getattr(args, "preset", False))
    try:
        if getattr(args, "list_presets", False) or (preset and name == "list"):
            print_presets()
            return EXIT_OK
        if workers < 0:
            raise SweepError("--workers", f"must be ≥ 0 (0 = one per core), got {workers}")
        if preset:
            if not name:
                raise SweepError("--preset", "give a preset name (dynfrac sweep --list-presets lists them)")
            spec = load_preset(name)
            out = Path(out_arg) if out_arg else Path("sweeps") / name
        else:
            if not name:
                raise SweepError("sweep", "give a sweep file (or --preset NAME; --list-presets lists the presets)")
            spec = load_sweep(name)
            out = Path(out_arg) if out_arg else Path(name).with_suffix("")
            if out == Path(name):  # a sweep file without .toml
                out = Path(f"{name}.sweep")
        if out.exists() and not out.is_dir():
            raise SweepError(str(out), "exists and is not a directory")
    except SweepError as e:
        _err(str(e))
        return EXIT_INPUT
    executor = "dask" if dask else "local"
    where = f"Dask scheduler {dask}" if dask else (f"{workers} local worker(s)" if workers else "local workers, one per core")
    _say(f"dynfrac: sweep {spec.name!r}: {spec.n_points} point(s) ({spec.mode} over "
         f"{', '.join(a.key for a in spec.axes)}) into {out} on {where}")
    try:
        res = run_sweep(spec, out, executor=executor, workers=workers, dask_address=dask, backend=backend,
                        log=_say, command_line=list(sys.argv))
    except SweepError as e:
        _err(str(e))
        return EXIT_INPUT
    except KeyboardInterrupt:
        _err(f"sweep interrupted; the table so far is in {out / 'results.csv'}; run the same command again "
             "to continue")
        return EXIT_INTERRUPTED
    except OSError as e:
        _err(f"{out}: output error: {e}")
        return EXIT_OUTPUT
    if spec.plot:
        try:
            from .figures import plot_study

            png = plot_study(open_results(out), out / "figure.png", spec.plot)
            _say(f"dynfrac: sweep figure {png}")
        except Exception as e:  # noqa: BLE001 - a figure must never fail a sweep
            _say(f"dynfrac: sweep figure not drawn ({type(e).__name__}: {e})")
    counts = ", ".join(f"{n} {st}" for st, n in sorted(res.counts.items()))
    _say(f"dynfrac: sweep done: {len(res.rows)} point(s): {counts} ({len(res.skipped)} skipped as already "
         f"finished); table {res.table}")
    if res.failed:
        _say(f"dynfrac: {len(res.failed)} point(s) failed: "
             + "; ".join(f"{r['point']}: {r['error'] or r['status']}" for r in res.failed[:3])
             + (" …" if len(res.failed) > 3 else ""))
        return EXIT_FAILED
    incomplete = [r for r in res.rows if r["status"] in ("interrupted", "pending")]
    if incomplete:
        _say(f"dynfrac: {len(incomplete)} point(s) not completed ({', '.join(r['point'] for r in incomplete[:3])}"
             f"{' …' if len(incomplete) > 3 else ''}); run the same command again to continue")
        return EXIT_FAILED
    return EXIT_OK
