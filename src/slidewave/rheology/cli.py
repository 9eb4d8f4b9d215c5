"""``slidewave rheology ...``: the element test (Table I.1) and the rheology figures."""
from __future__ import annotations

import json
from pathlib import Path

import typer

app = typer.Typer(help="Granular rheology library: element test (Table I.1) and figures.",
                  no_args_is_help=True)

_COLUMNS = (("eta_D_over_p", "eta|D|/p"), ("Tdev_over_p", "|Tdev|/p"), ("Tdev_rel", "rel"),
            ("T_over_p", "|T|/p"), ("T_rel", "rel"))


@app.command("element-test")
def element_test_cmd(
    phi: float = typer.Option(36.5, "--phi", help="friction angle [deg]"),
    as_json: bool = typer.Option(False, "--json", help="print a JSON list of rows"),
):
    """Print Table I.1: DP, MC and MN stresses for triaxial compression, shear, extension."""
    from .element_test import element_test

    if not 0.0 < phi < 90.0:
        raise typer.BadParameter(f"value {phi} is not allowed (must be > 0 and < 90)",
                                 param_hint="--phi")
    rows = element_test(phi)
    if as_json:
        typer.echo(json.dumps(rows, indent=1))
        return
    typer.echo(f"Element test (Table I.1), phi = {phi:g} deg; |T|/p = sqrt((|Tdev|/p)^2 + 1/6) "
               "as in the thesis")
    typer.echo(f"{'Lode':>5} {'model':>5} " + " ".join(f"{h:>9}" for _, h in _COLUMNS))
    for r in rows:
        typer.echo(f"{r['lode_deg']:>4}° {r['model']:>5} "
                   + " ".join(f"{r[k]:>9.3f}" for k, _ in _COLUMNS))


@app.command("plot")
def plot_cmd(
    outdir: Path = typer.Argument(..., help="folder for the PNG files (created)"),
    phi: float = typer.Option(36.5, "--phi", help="friction angle [deg] for Figs. I.2, I.3"),
):
    """Draw Figs. I.2, I.3, II.4, II.5 and II.6 as PNG files into OUTDIR."""
    from .plots import plot_all

    for path in plot_all(outdir, phi):
        typer.echo(str(path))
