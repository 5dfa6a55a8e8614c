"""The ``dynfrac export``, ``dynfrac movie`` and ``dynfrac compare`` subcommands (registered by dynfrac.cli).

  dynfrac export RUN --to netcdf|vtk [--out PATH]
  dynfrac movie RUN [--field phi|strain] [--out PATH] [--fps N]
  dynfrac compare RUN RUN… [--out PATH]

Each reads finished (or stopped) run directories only and writes one output, printing its path.
Exit 0; 2 with one line on stderr when RUN is not a run directory or has nothing to show; 4 when
the output cannot be written.
"""
from __future__ import annotations

import sys
from pathlib import Path

EXIT_OK, EXIT_INPUT, EXIT_OUTPUT = 0, 2, 4


def _err(msg: str) -> None:
    print(f"dynfrac: error: {msg}", file=sys.stderr, flush=True)


def add_parsers(sub) -> None:
    """Add the three subcommands to ``sub`` (argparse subparsers)."""
    ex = sub.add_parser("export", help="write a run's field snapshots as NetCDF (xarray) or VTK (ParaView)")
    ex.add_argument("run", metavar="RUN", help="a run directory (written by dynfrac run) with fields.zarr")
    ex.add_argument("--to", required=True, choices=["netcdf", "vtk"],
                    help="netcdf: one .nc file, dims (time, y, x); vtk: one .vti per snapshot plus a .pvd series")
    ex.add_argument("--out", metavar="PATH",
                    help="output file (netcdf; default RUN/export/fields.nc) or directory (vtk; default RUN/export/vtk)")
    mv = sub.add_parser("movie", help="a movie of a run, one frame per field snapshot (lab frame, fixed colours)")
    mv.add_argument("run", metavar="RUN", help="a run directory (written by dynfrac run) with fields.zarr")
    mv.add_argument("--field", choices=["phi", "strain"], default="phi",
                    help="phi: φ, undeformed frame; strain: e_strain/μ, deformed frame, log scale (default phi)")
    mv.add_argument("--out", metavar="PATH",
                    help="movie file, .mp4 (needs imageio-ffmpeg; else written as .gif) or .gif "
                         "(default RUN/figures/movie_FIELD.mp4)")
    mv.add_argument("--fps", type=int, default=5, help="frames per second (default 5)")
    cp = sub.add_parser("compare", help="one figure with v(d/H), tip paths and Γ(v) of several runs overlaid")
    cp.add_argument("runs", nargs="+", metavar="RUN", help="run directories (legends name what differs between them)")
    cp.add_argument("--out", metavar="PATH", default="compare.png", help="figure file (default ./compare.png)")


def _check_run(run: str) -> bool:
    if not (Path(run) / "config.toml").is_file():
        _err(f"{run}: not a dynfrac run directory (no config.toml)")
        return False
    return True


def _check_fields(run: str) -> bool:
    if not _check_run(run):
        return False
    if not (Path(run) / "fields.zarr").is_dir():
        _err(f"{run}: no field snapshots (fields.zarr; output.fields_every = 0?)")
        return False
    return True


def _guard(fn):
    """ValueError (nothing to show) → exit 2; OSError (cannot write) → exit 4; one line each."""
    def wrapped(a) -> int:
        try:
            return fn(a)
        except ValueError as exc:
            _err(str(exc))
            return EXIT_INPUT
        except OSError as exc:
            _err(f"cannot write the output: {exc}")
            return EXIT_OUTPUT

    return wrapped


@_guard
def cmd_export(a) -> int:
    from .io.export import export_run

    if not _check_fields(a.run):
        return EXIT_INPUT
    print(export_run(a.run, a.to, a.out))
    return EXIT_OK


@_guard
def cmd_movie(a) -> int:
    from .movie import make_movie

    if not _check_fields(a.run):
        return EXIT_INPUT
    if a.fps < 1:
        raise ValueError(f"--fps: must be ≥ 1, got {a.fps}")
    print(make_movie(a.run, a.field, a.out, fps=a.fps))
    return EXIT_OK


@_guard
def cmd_compare(a) -> int:
    from .compare import compare_runs

    if not all(_check_run(r) for r in a.runs):
        return EXIT_INPUT
    print(compare_runs(a.runs, a.out))
    return EXIT_OK


COMMANDS = {"export": cmd_export, "movie": cmd_movie, "compare": cmd_compare}
