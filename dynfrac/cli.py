"""The ``dynfrac`` command.

  dynfrac run [CONFIG] [--out DIR] [--set section.key=value ...] [--backend B] [--resume RUN] [--force]
  dynfrac plot RUN
  dynfrac analyze RUN [--json]  (a ≤ 15-line summary; --json: every measurement)
  dynfrac sweep SWEEP.toml [--out DIR] [--workers N] [--dask ADDRESS] [--backend B]
  dynfrac sweep --list-presets
  dynfrac info
  dynfrac config            (the configuration reference, Markdown)
  dynfrac export RUN --to netcdf|vtk [--out PATH]      (dynfrac.cli_tools, docs/outputs.md)
  dynfrac movie RUN [--field phi|strain] [--out PATH]
  dynfrac compare RUN RUN… [--out PATH]

Exit status: 0 done (or stopped by a rule), 2 bad input (one line on stderr,
nothing written), 3 the run stopped on a non-finite or runaway state
(or its static relaxation did not converge: nothing run), 4 an
output error (e.g. disk full; the last checkpoint is intact), 130 interrupted
(a checkpoint was written; resume with --resume), 141 stdout's reader closed
the pipe (``dynfrac config | head``; nothing printed).

Run directories (docs/cli.md): a directory that holds a run is never written by a
command that will not run in it; every check happens before anything is written.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import sys
from pathlib import Path

EXIT_OK, EXIT_INPUT, EXIT_STOPPED, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 2, 3, 4, 130
EXIT_PIPE = 141  # 128 + SIGPIPE: stdout's reader closed the pipe (nothing is printed about it)


def _err(msg: str) -> None:
    print(f"dynfrac: error: {msg}", file=sys.stderr, flush=True)


class _Version(argparse.Action):
    """``--version``: dynfrac and numba versions (numba imported only when asked)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from . import __version__

        try:
            import numba

            nb = numba.__version__
        except Exception as exc:  # noqa: BLE001 - a broken numba is worth saying, not a traceback
            nb = f"unavailable ({type(exc).__name__})"
        print(f"dynfrac {__version__} (numba {nb}, python {sys.version.split()[0]})")
        parser.exit()


def _parser() -> argparse.ArgumentParser:
    from .kernels import BACKENDS  # the one registry of backend names (dynfrac.kernels.REGISTRY)

    p = argparse.ArgumentParser(prog="dynfrac", description="2D dynamic brittle fracture, Lagrangian phase field.",
                                epilog="Exit status: 0 done, 2 bad input (nothing written), 3 non-finite or runaway "
                                       "state, 4 output error, 130 interrupted (resumable), 141 output pipe closed. "
                                       "'dynfrac COMMAND -h' describes each command.")
    p.add_argument("--version", action=_Version, help="print the dynfrac and numba versions and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("run", help="run a simulation (no CONFIG: the embedded default strip)",
                       epilog="--out DIR must be absent or empty. A DIR that holds a run: same configuration -> "
                              "refused (use --resume to continue, --force to start over); different configuration "
                              "-> refused, naming the differing keys, unless --force. --force moves the old run "
                              "aside to DIR.old-<UTC time>. A non-empty DIR that is not a run is always refused. "
                              "Refusals exit 2 and write nothing.")
    r.add_argument("config", nargs="?", help="TOML configuration file (keys: dynfrac config); with --resume: "
                                             "the configuration to continue with (default RUN/config.toml)")
    r.add_argument("--out", metavar="DIR", help="run directory: absent or empty (default runs/run-<UTC time>); one "
                                                "that holds a run is refused unless --force")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one configuration key, e.g. --set model.beta=2.8 (repeatable; applied after CONFIG)")
    r.add_argument("--backend", choices=BACKENDS, help="set run.backend (the same as --set run.backend=B)")
    r.add_argument("--resume", metavar="RUN", help="continue the run in directory RUN from its newest good checkpoint")
    r.add_argument("--force", action="store_true",
                   help="with --resume: continue even if the configuration changed; without: move the run in DIR "
                        "aside to DIR.old-<UTC time> (nothing is deleted) and start over")
    r.add_argument("--quiet", action="store_true", help="no progress bar (sets run.progress = false)")
    pl = sub.add_parser("plot", help="(re)draw the figures of a run directory")
    pl.add_argument("run", metavar="RUN", help="a run directory (written by dynfrac run)")
    an = sub.add_parser("analyze", help="recompute the crack measurements of a run directory (no re-run) and "
                                        "print a summary")
    an.add_argument("run", metavar="RUN", help="a run directory (written by dynfrac run)")
    an.add_argument("--json", action="store_true",
                    help="print every measurement as JSON (the 'analysis' of summary.json) instead of the summary")
    sw = sub.add_parser("sweep", help="run a parameter sweep (SWEEP.toml: base configuration + axes)")
    sw.add_argument("sweep_file", nargs="?", metavar="SWEEP_FILE",
                    help="sweep file (TOML: [sweep], [base], [axes]); with --preset: a preset name")
    sw.add_argument("--list-presets", action="store_true",
                    help="list the built-in study presets (name, points, what each one measures) and exit")
    sw.add_argument("--out", help="sweep directory (default: beside SWEEP.toml, named after it)")
    sw.add_argument("--workers", type=int, default=0, help="local worker processes (0 = one per core)")
    sw.add_argument("--dask", metavar="ADDRESS", help="run on a Dask distributed scheduler at ADDRESS")
    sw.add_argument("--backend", choices=BACKENDS, help="set run.backend of every point")
    sw.add_argument("--preset", action="store_true",
                    help="SWEEP_FILE names a built-in study preset (see --list-presets)")
    sub.add_parser("info", help="backends, versions, threads")
    sub.add_parser("config", help="print the configuration reference (Markdown)")
    from .cli_tools import add_parsers as _add_tool_parsers  # export, movie, compare

    _add_tool_parsers(sub)
    return p


def _cmd_run(a) -> int:
    from .io import ConfigError, load_config

    overrides = list(a.set)
    if a.backend:
        overrides.append(f"run.backend={a.backend!r}".replace("'", '"'))
    if a.quiet:
        overrides.append("run.progress=false")
    try:
        if a.resume:
            if a.out:
                raise ConfigError("--out", "not with --resume (the run continues in RUN)")
            run_dir = Path(a.resume)
            src = a.config or (run_dir / "config.toml")
            if not Path(src).is_file():
                raise ConfigError(str(src), "no configuration to resume from (is RUN a dynfrac run directory?)")
            cfg = load_config(src, overrides)
            out = run_dir
        else:
            cfg = load_config(a.config, overrides)
            out = Path(a.out) if a.out else Path("runs") / _dt.datetime.now(_dt.timezone.utc).strftime(
                "run-%Y%m%d-%H%M%S")
    except ConfigError as exc:
        _err(str(exc))
        return EXIT_INPUT
    return _execute(cfg, out, resume=bool(a.resume), force=a.force)


def _execute(cfg, out, resume=False, force=False) -> int:
    from .io import CheckpointMismatch, ConfigMismatch, OutputError
    from .io.rundir import RunDirRefused, plan_run_dir
    from .kernels import BackendUnavailable
    from .model import ParameterError
    from .simulation import Simulation

    try:
        # the run-directory contract (docs/cli.md), checked before anything is written
        plan = plan_run_dir(out, cfg, resume=resume, force=force)
        sim = Simulation(cfg, out, resume=resume, force=force, command_line=sys.argv,
                         before_create=lambda: plan.apply(log=lambda m: print(m, file=sys.stderr, flush=True)))
    except (ParameterError, BackendUnavailable, ConfigMismatch, CheckpointMismatch, RunDirRefused,
            FileExistsError) as exc:
        _err(str(exc))
        return EXIT_INPUT
    except OutputError as exc:
        _err(str(exc))
        return EXIT_OUTPUT
    except OSError as exc:  # e.g. the run directory cannot be listed
        _err(f"{exc.filename or out}: {exc.strerror or exc}")
        return EXIT_INPUT
    print(f"dynfrac: run directory {out}", file=sys.stderr, flush=True)
    from .setups.relax import RelaxationNotConverged

    try:
        summary = sim.run()
    except CheckpointMismatch as exc:
        _err(str(exc))
        return EXIT_INPUT
    except RelaxationNotConverged as exc:  # nothing written beyond config.toml and version.json
        _err(str(exc))
        return EXIT_STOPPED
    except OutputError as exc:
        _err(f"{exc} — the run stopped; the last checkpoint in {out}/checkpoints is intact")
        return EXIT_OUTPUT
    st = summary["status"]
    d = summary.get("d_over_H")
    v = summary.get("v")
    print(f"dynfrac: {st}: {summary['reason']}; step {summary['step']}, t = {summary['t']:.2f}, "
          f"d/H = {d if d is None else round(d, 3)}, v/c_s = {v if v is None else round(v, 3)}, "
          f"v_max = {summary.get('v_max', float('nan')):.3f}", file=sys.stderr)
    if st in ("non-finite", "runaway", "error"):
        return EXIT_STOPPED
    if st == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK


def _cmd_plot(a) -> int:
    from .plots import run_figures

    if not (Path(a.run) / "config.toml").is_file():
        _err(f"{a.run}: not a dynfrac run directory (no config.toml)")
        return EXIT_INPUT
    for p in run_figures(a.run):
        print(p)
    return EXIT_OK


def _cmd_info(a) -> int:
    import numba
    import numpy

    from . import __version__
    from .kernels import BACKENDS, BackendUnavailable, check_backend

    print(f"dynfrac {__version__}")
    print(f"python {sys.version.split()[0]}, numpy {numpy.__version__}, numba {numba.__version__}")
    print(f"threads: {numba.get_num_threads()} (numba), cores: {numba.config.NUMBA_NUM_THREADS}")
    for b in BACKENDS:
        try:
            check_backend(b)
            print(f"backend {b}: available")
        except BackendUnavailable as exc:
            print(f"backend {b}: unavailable ({exc})")
    return EXIT_OK


def _cmd_config(a) -> int:
    from .io import describe_config

    print(describe_config())
    return EXIT_OK


def _cmd_analyze(a) -> int:
    from .analysis import analyze_run

    if not (Path(a.run) / "config.toml").is_file():
        _err(f"{a.run}: not a dynfrac run directory (no config.toml)")
        return EXIT_INPUT
    summary = analyze_run(a.run)
    if getattr(a, "json", False):
        import json

        print(json.dumps(summary.get("analysis", summary), indent=2, default=str))
    else:
        from .report import summary_lines

        print("\n".join(summary_lines(summary, str(a.run))))
    return EXIT_OK


def _cmd_sweep(a) -> int:
    from .studies.cli import run_sweep_command

    return run_sweep_command(a)


def _broken_pipe() -> int:
    """The reader of stdout went away (``dynfrac config | head``): stop quietly, as a SIGPIPE'd tool does.

    stdout is pointed at /dev/null so that the interpreter's final flush cannot fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout already closed or not a real file
        pass
    return EXIT_PIPE


def main(argv=None) -> int:
    try:
        try:
            return _main(argv)
        finally:  # also after --help / --version (SystemExit): a closed pipe shows up here or in print
            sys.stdout.flush()
    except BrokenPipeError:
        return _broken_pipe()


def _tool_commands() -> dict:
    from .cli_tools import COMMANDS

    return COMMANDS


def _joined_overrides(argv: list[str]) -> list[str]:
    """``--set VALUE`` → ``--set=VALUE``, so that an override that starts with '-' (a mistyped section, say)
    reaches the configuration's one-line error instead of argparse's usage message."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--set" and i + 1 < len(argv):
            out.append("--set=" + argv[i + 1])
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def _main(argv=None) -> int:
    a = _parser().parse_args(_joined_overrides(list(sys.argv[1:] if argv is None else argv)))
    fn = {"run": _cmd_run, "plot": _cmd_plot, "info": _cmd_info, "config": _cmd_config,
          "analyze": _cmd_analyze, "sweep": _cmd_sweep, **_tool_commands()}[a.command]
    try:
        return fn(a)
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
