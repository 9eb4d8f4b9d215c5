"""The ``slidewave`` command line: run, check and plot cases, run the benchmarks.

    slidewave check cases/dam_break.toml --set domain.cells=[256,128]
    slidewave run cases/dam_break.toml --out runs/dam_break [--restart] [--quiet]
    slidewave plot runs/dam_break
    slidewave bench [--quick]
    slidewave cases [--copy DIR]      (the thesis cases C1-C8, their examples and thesis grids)
    slidewave rheology ...            (when the rheology tools are installed)

Case problems print ``error: <one line>`` on stderr and exit with status 2; a simulation
failure prints its one-line message and exits with status 1.  Heavy modules (the runner,
JAX kernels, plotting) are imported inside the commands that need them.
"""
from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, Iterator, Optional

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from slidewave import __version__
from slidewave.io.case import Case, CaseError, load_case

app = typer.Typer(
    name="slidewave",
    help="Multiphase Navier-Stokes simulator for granular landslides and landslide tsunamis.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

console = Console()

try:  # the rheology tools are optional
    from slidewave.rheology.cli import app as rheology_app
except ImportError:
    rheology_app = None
else:
    app.add_typer(rheology_app, name="rheology", help="Rheology tools (element tests, model tables).")


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------
def _fail(message: str, code: int) -> typer.Exit:
    """Print a one-line error on stderr (plain text: no markup, no wrapping)."""
    typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    return typer.Exit(code)


@contextmanager
def _case_errors() -> Iterator[None]:
    try:
        yield
    except CaseError as e:
        raise _fail(str(e), 2) from None


def _load(case: Path, overrides: Optional[list[str]]) -> Case:
    with _case_errors():
        return load_case(case, overrides or [])


def _optional(module: str):
    """Import ``module``; None only if that module itself does not exist (not if it is broken)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name and (module == e.name or module.startswith(e.name + ".")):
            return None
        raise


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) for x in v):
        return " x ".join(_fmt(x) for x in v) if v else "-"
    if isinstance(v, (list, tuple)):
        return ", ".join(str(x) for x in v)
    if isinstance(v, dict):
        return json.dumps(v, default=str)
    return str(v)


def _table(title: str, rows: dict[str, Any]) -> Table:
    t = Table(title=title, show_header=False, title_justify="left")
    t.add_column("key", style="bold")
    t.add_column("value")
    for k, v in rows.items():
        t.add_row(str(k), _fmt(v))
    return t


def _basic_description(case: Case) -> dict[str, Any]:
    g = case.grid()
    return {
        "mode": case.domain.mode + f" {case.ndim}D",
        "cells": list(g.shape),
        "ncells": g.ncells,
        "dx (m)": list(g.dx),
        "components": list(case.component_names),
        "end (s)": case.time.end,
        "probes": [p.name for p in case.probes] or "-",
    }


def _version(value: bool) -> None:
    if value:
        typer.echo(f"slidewave {__version__}")
        raise typer.Exit()


CaseArg = Annotated[Path, typer.Argument(help="Case file (TOML).", show_default=False)]
SetOpt = Annotated[Optional[list[str]], typer.Option(
    "--set", "-s", help="Override a case entry: dotted.key=TOML value, e.g. domain.cells=[256,128]. Repeatable.",
    show_default=False)]


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Multiphase Navier-Stokes simulator for granular landslides and landslide tsunamis."""


# --------------------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------------------
@app.command()
def check(case: CaseArg, set_: SetOpt = None) -> None:
    """Validate a case and describe the run it sets up (grid, memory, first step)."""
    c = _load(case, set_)
    runner = _optional("slidewave.runner")
    if runner is None or not hasattr(runner, "describe_case"):
        info = _basic_description(c)
        note = "(slidewave.runner not available: grid and components only)"
    else:
        with _case_errors():
            info = runner.describe_case(c)
        note = None
    console.print(_table(f"{c.name}: ok", info))
    if note:
        console.print(note, style="dim", markup=False)


@app.command()
def run(
    case: CaseArg,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default runs/<case name>).",
                                                show_default=False)] = None,
    set_: SetOpt = None,
    restart: Annotated[bool, typer.Option("--restart", help="Continue from the last checkpoint in --out.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Run a case; fields, probes, checkpoints and summary.json go to --out."""
    c = _load(case, set_)
    out_dir = out if out is not None else Path("runs") / c.name
    runner = _optional("slidewave.runner")
    if runner is None:
        raise _fail("slidewave.runner is not available in this installation", 1)
    sim_error = getattr(runner, "SimulationError", None)
    sim_errors = (sim_error,) if isinstance(sim_error, type) and issubclass(sim_error, BaseException) else ()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:  # an existing file, no permission, a read-only disk: bad input, before any work
        raise _fail(f"--out: cannot use {str(out_dir)!r} as the output folder: {e.strerror or e} "
                    "(allowed: a folder that exists or can be created, writable)", 2) from None
    warn = getattr(runner, "pressure_level_warning", None)
    message = warn(c) if callable(warn) else None
    if message:  # runs all the same: the level is the solver's zero mean, as before the option existed
        typer.echo(f"warning: {message}", err=True)
    try:
        result = runner.run_case(c, out_dir=out_dir, restart=restart, progress=not quiet)
    except CaseError as e:
        raise _fail(str(e), 2) from None
    except sim_errors as e:
        raise _fail(str(e), 1) from None
    except OSError as e:  # e.g. the disk filled up: the outputs written so far stay readable (atomic writes)
        raise _fail(f"writing the outputs failed: {e.filename or out_dir}: {e.strerror or e}", 1) from None
    if not quiet and isinstance(result, dict):
        scalars = {k: v for k, v in result.items() if isinstance(v, (int, float, str)) and not isinstance(v, bool)}
        if scalars:
            console.print(_table(f"{c.name}: finished", scalars))
    console.print(f"outputs in {out_dir}", markup=False, soft_wrap=True)


@app.command()
def plot(run_dir: Annotated[Path, typer.Argument(help="A run's output folder.", show_default=False)]) -> None:
    """Plot a finished run (probe histories, final fields) as PNG files in the run folder."""
    if not run_dir.is_dir():
        raise _fail(f"{run_dir}: no such run folder (got {str(run_dir)!r}; allowed: an output folder of "
                    "slidewave run)", 2)
    plots = _optional("slidewave.io.plots")
    if plots is None:
        raise _fail("slidewave.io.plots is not available in this installation", 1)
    with _case_errors():
        pngs = plots.plot_run(Path(run_dir))
    if isinstance(pngs, dict):
        pngs = list(pngs.values())
    pngs = list(pngs or ())
    if not pngs:
        console.print(f"no fields or probes to plot in {run_dir}", markup=False, soft_wrap=True)
    for p in pngs:
        console.print(str(p), markup=False, soft_wrap=True)


@app.command()
def cases(copy: Annotated[Optional[Path], typer.Option("--copy", help="Copy the example case files into this "
                                                                       "folder (existing files are kept).",
                                                       show_default=False)] = None) -> None:
    """List the thesis' cases (C1-C8) and the core's, with their example files and thesis grids."""
    from slidewave.cases import CASES, example_path

    if copy is not None:
        try:
            copy.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise _fail(f"--copy: cannot use {str(copy)!r} as a folder: {e.strerror or e} "
                        "(allowed: a folder that exists or can be created, writable)", 2) from None
    t = Table(title="slidewave cases (slidewave run <example file> --set <thesis grid>)", show_lines=True)
    t.add_column("id", no_wrap=True)
    t.add_column("case (thesis section)", ratio=1)
    t.add_column("example file / thesis grid", no_wrap=True)
    for c in CASES.values():
        what = Text(f"{c.title} ({c.thesis})" if c.thesis else c.title)  # Text, not markup: "[300,120]" must print as is
        if c.note:
            what.append(f"\n{c.note}", style="dim")
        where = f"{c.example}.toml" if c.built else "-"
        if c.thesis_cells:
            where += f"\ndomain.cells=[{','.join(map(str, c.thesis_cells))}]"
        t.add_row(Text(c.id), what, Text(where))
    console.print(t)
    if copy is None:
        return
    from slidewave.io.atomic import atomic_write_bytes

    for c in CASES.values():
        if not c.built:
            continue
        src, dst = example_path(c.id), copy / f"{c.example}.toml"
        if dst.exists():
            console.print(f"kept {dst} (exists)", markup=False, soft_wrap=True)
            continue
        try:
            atomic_write_bytes(dst, src.read_bytes())
        except OSError as e:
            raise _fail(f"--copy: cannot write {dst}: {e.strerror or e}", 1) from None
        console.print(f"wrote {dst}", markup=False, soft_wrap=True)


@app.command()
def bench(quick: Annotated[bool, typer.Option("--quick", help="Small grids only (a minute or so).")] = False,
          json_out: Annotated[Optional[Path], typer.Option("--json", help="Also write the figures as JSON here.")] = None,
          case: Annotated[Optional[Path], typer.Option("--case", help="Time this case file instead of the dam break.")] = None,
          cells: Annotated[Optional[str], typer.Option("--cells", help="With --case: cell counts, e.g. 288x112 "
                                                                         "(default: the case's own).")] = None,
          warm_time: Annotated[float, typer.Option("--warm-time", help="Time the steps from the state at this "
                                                                         "simulated time (s).")] = 0.1,
          ) -> None:
    """Time the solver stages and whole steps: the dam break at three resolutions, or one case."""
    bench_mod = _optional("slidewave.bench")
    if bench_mod is None:
        raise _fail("slidewave.bench is not available in this installation", 1)
    if cells is not None and case is None:
        raise _fail("--cells needs --case (the standard bench has its own three grids)", 2)
    if quick and case is not None:
        raise _fail("--quick picks the standard bench's small grids; with --case use --cells", 2)
    counts = None
    if cells is not None:
        parts = cells.lower().split("x")
        if not (2 <= len(parts) <= 3 and all(p.isdigit() and int(p) > 0 for p in parts)):
            raise _fail(f"--cells: expected positive counts like 288x112 or 64x8x24, got {cells!r}", 2)
        counts = tuple(int(p) for p in parts)
    if warm_time < 0:
        raise _fail(f"--warm-time: must be >= 0, got {warm_time}", 2)
    if case is not None:
        _load(case, [f"domain.cells=[{','.join(map(str, counts))}]"] if counts else [])  # bad file: one line, exit 2
    with _case_errors():
        bench_mod.main(quick=quick, json_out=json_out, case=case, cells=counts, warm_time=warm_time)


if __name__ == "__main__":  # pragma: no cover
    app()
