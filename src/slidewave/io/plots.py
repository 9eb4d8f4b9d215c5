"""Quick-look PNG plots of a finished (or running) run directory, with matplotlib's Agg canvas
(no pyplot, no global backend change).

:func:`plot_run` writes into ``out_dir/plots/``:

- ``<series>_NNNNNN.png`` for a few output times of every ``*.pvd`` series in ``out_dir``: one
  panel per component (fraction as a colour map with the 0.5 contour) and one with the
  velocity magnitude, quiver arrows and the 0.5 contours of all components. 2D grids show the
  x-z (or r-z) plane, 3D grids the x-z plane through the middle of y. Embedded solids (a run
  with solids writes their cells' ``open_frac``) are mid grey, outlined at open_frac = 0.5.
- ``probe_<name>.png`` for every ``out_dir/probes/*.csv``: time series (one panel per column);
  line probes (second column ``s``) as profiles along the line at several times; gauges with
  their first crest marked (sec. III.3.3).
- for a run with ``output.analysis``: ``analysis_<series>_NNNNNN.png`` (Lode angle, ||D||, the
  stress ratios MC/DP and MN/DP, the shear-band classes of Fig. I.16, in the slide) at the same
  times as the snapshots, ``pile_profile.png`` and ``dissipation_by_lode.png`` (Fig. I.17).
"""
from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np

from ..probes.writer import read_probe_csv
from .atomic import atomic_write_bytes
from .vtk import read_pvd, read_vtr, read_vtr_meta

__all__ = ["plot_run", "plot_snapshot", "plot_probe_csv", "plot_analysis_snapshot", "plot_analysis_files"]


def _unit_label(name: str, unit: str | None) -> str:
    if unit is None:
        from ..probes.core import _field_unit
        unit = _field_unit(name.rsplit("_", 1)[0] if name.startswith("u") and "_" in name else name)
    if unit in ("1", "-"):
        unit = "-"
    return f"{name} ({unit})" if unit else name


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(path, buf.getvalue())
    return path


def _pick(n: int, k: int) -> list[int]:
    if n <= k:
        return list(range(n))
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, k)})


def _section(coords):
    """(cut, x nodes, z nodes): the x-z plane of a 2D grid, the mid-y x-z plane of a 3D one."""
    if len(coords) == 3:
        j = (len(coords[1]) - 1) // 2
        return (lambda a: a[..., j, :]), coords[0], coords[2]
    return (lambda a: a), coords[0], coords[1]


def _panel_size(lx: float, lz: float, width: float = 8.0) -> tuple[float, float]:
    """(width, height) in inches of one x-z panel of a domain lx x lz (m): aspect kept, clipped."""
    return width, min(max(width * 0.8 * lz / max(lx, 1e-300), 1.2), 6.0) + 0.6


def _with_solid(name: str):
    """Colour map ``name`` with NaN (closed, solid cells) drawn mid grey."""
    import matplotlib

    return matplotlib.colormaps[name].with_extremes(bad="0.6")


def plot_snapshot(vtr_path: str | os.PathLike, png_path: str | os.PathLike) -> Path:
    """One PNG of the component fractions and the velocity of one ``.vtr`` file."""
    from matplotlib.figure import Figure

    meta = read_vtr_meta(vtr_path)
    coords, fields = read_vtr(vtr_path)
    ndim = len(coords)
    hname = "r" if meta["axisymmetric"] else "x"
    cut, xn, zn = _section(coords)
    xc, zc = 0.5 * (xn[1:] + xn[:-1]), 0.5 * (zn[1:] + zn[:-1])
    alphas = {k: cut(v) for k, v in fields.items() if k.startswith("alpha.") and v.ndim == ndim}
    # one material (no interface): its fraction is 1 everywhere, nothing to show; with a velocity
    # field the |u| panel is the picture (a lid-driven cavity)
    panels = [(k, v) for k, v in alphas.items()] if len(alphas) > 1 or "u" not in fields else []
    vel = None
    if "u" in fields and fields["u"].shape[0] == ndim:
        u = fields["u"]
        uh, uz = cut(u[0]), cut(u[-1])
        vel = (np.sqrt(np.sum(u * u, axis=0)), uh, uz)
        panels.append(("|u|", cut(vel[0])))
    if not panels:  # nothing standard: show the scalar fields there are
        panels = [(k, cut(v)) for k, v in fields.items() if v.ndim == ndim and k != "open_frac"][:4]
    # embedded solids (runs with solids write open_frac): grey and outlined, not shown as
    # empty cells (every alpha is 0 there)
    open_frac = cut(fields["open_frac"]) if "open_frac" in fields else None
    closed = open_frac == 0.0 if open_frac is not None else None

    width, ph = _panel_size(float(xn[-1] - xn[0]), float(zn[-1] - zn[0]))
    fig = Figure(figsize=(width, ph * max(len(panels), 1)), layout="constrained")
    t = meta["time"]
    tlabel = f"t = {t:.4g} s" if t is not None else ""
    for i, (name, a) in enumerate(panels):
        ax = fig.add_subplot(len(panels), 1, i + 1)
        if closed is not None:
            a = np.where(closed, np.nan, a)
        if name == "|u|":
            m = ax.pcolormesh(xn, zn, a.T, cmap=_with_solid("magma"), shading="flat")
            fig.colorbar(m, ax=ax, label="|u| (m/s)")
            _, uh, uz = vel
            sx = max(1, len(xc) // 24)
            sz = max(1, len(zc) // 12)
            qh, qz = uh[::sx, ::sz], uz[::sx, ::sz]
            if closed is not None:  # no arrow dots in the solids
                qh, qz = (np.ma.masked_where(closed[::sx, ::sz], q) for q in (qh, qz))
            if np.any(qh) or np.any(qz):  # a fluid at rest has no arrows (the scale would divide by 0)
                # the fastest arrow spans 0.9 of the arrow spacing (matplotlib's autoscale, set by
                # the mean speed, drew arrows across half the domain where most fluid is still)
                gap = min(sx * (xn[1] - xn[0]), sz * (zn[1] - zn[0]))
                top = float(np.max(np.hypot(qh, qz)))
                ax.quiver(xc[::sx], zc[::sz], qh.T, qz.T, color="white", angles="xy", pivot="mid",
                          scale_units="xy", scale=top / (0.9 * gap))
            for aa in alphas.values():
                if min(aa.shape) >= 2 and aa.min() < 0.5 < aa.max():
                    ax.contour(xc, zc, aa.T, levels=[0.5], colors="cyan", linewidths=0.8)
        else:
            is_alpha = name.startswith("alpha.")
            m = ax.pcolormesh(xn, zn, a.T, cmap=_with_solid("Blues" if is_alpha else "viridis"), shading="flat",
                              vmin=0.0 if is_alpha else None, vmax=1.0 if is_alpha else None)
            fig.colorbar(m, ax=ax, label=_unit_label(name, "1" if is_alpha else None))
            if is_alpha and min(a.shape) >= 2 and np.nanmin(a) < 0.5 < np.nanmax(a):
                ax.contour(xc, zc, a.T, levels=[0.5], colors="red", linewidths=1.0)
        if open_frac is not None and min(open_frac.shape) >= 2 and open_frac.min() < 0.5 < open_frac.max():
            ax.contour(xc, zc, open_frac.T, levels=[0.5], colors="0.25", linewidths=1.0)
        ax.set_title(f"{name}   {tlabel}")
        ax.set_xlabel(f"{hname} (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal")
        ax.set_xlim(xn[0], xn[-1])
        ax.set_ylim(zn[0], zn[-1])
    return _save(fig, Path(png_path))


def plot_probe_csv(csv_path: str | os.PathLike, png_path: str | os.PathLike,
                   units: list[str] | None = None, n_profiles: int = 5, kind: str | None = None) -> Path | None:
    """PNG of one probe CSV (None if it has no rows); a gauge (``kind = "gauge"``) marks its
    first crest and arrival time (``analysis.waves.first_crest``, sec. III.3.3) where it has one."""
    from matplotlib.figure import Figure

    header, rows = read_probe_csv(csv_path)
    if not rows or len(header) < 2:
        return None
    data = np.array(rows, dtype=float)
    cols = header[1:]
    unit_of = dict(zip(cols, units)) if units and len(units) == len(cols) else {}
    name = Path(csv_path).stem
    is_line = cols[0] == "s"
    vcols = cols[1:] if is_line else cols
    fig = Figure(figsize=(7.0, 2.4 * len(vcols) + 0.6), layout="constrained")
    if is_line:
        times = np.unique(data[:, 0])
        pick = [times[i] for i in _pick(len(times), n_profiles)]
        for i, c in enumerate(vcols):
            ax = fig.add_subplot(len(vcols), 1, i + 1)
            for tt in pick:
                sel = data[:, 0] == tt
                ax.plot(data[sel, 1], data[sel, 2 + i], label=f"t = {tt:.4g} s")
            ax.set_xlabel(_unit_label("s", "m"))
            ax.set_ylabel(_unit_label(c, unit_of.get(c)))
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.legend(fontsize="small")
                ax.set_title(f"line probe {name}")
    else:
        for i, c in enumerate(vcols):
            ax = fig.add_subplot(len(vcols), 1, i + 1)
            ax.plot(data[:, 0], data[:, 1 + i], lw=1.0)
            ax.set_xlabel("t (s)")
            ax.set_ylabel(_unit_label(c, unit_of.get(c)))
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.set_title(f"probe {name}")
            if kind == "gauge":
                from ..analysis.waves import first_crest

                a, ta = first_crest(data[:, 0], data[:, 1 + i])
                if np.isfinite(a):
                    ax.plot([ta], [a], "o", color="C3",
                            label=f"first crest {a:.4g} m at t = {ta:.4g} s (sec. III.3.3)")
                    ax.legend(fontsize="small")
    return _save(fig, Path(png_path))


# the granular analysis maps (output.analysis): field, title, colour map, colour range
ANALYSIS_PANELS = (
    ("lode_angle_slide", "Lode angle (deg, slide-side strain rate), Figs. I.7, I.14", "coolwarm", (-30.0, 30.0)),
    ("lode_angle", "Lode angle (deg), Figs. I.7, I.14", "coolwarm", (-30.0, 30.0)),  # runs before lode_angle_slide
    ("D_norm", "||D|| (1/s), log scale", "viridis", None),
    ("stress_ratio_mc_dp", "yield stress MC / DP, Figs. I.8, I.15", "magma", (1.0, 1.45)),
    ("stress_ratio_mn_dp", "yield stress MN / DP, Figs. I.8, I.15", "magma", (1.0, 1.45)),
    ("band_class", "shear band ||D|| > 1/s (blue), |Lode| <= 5 deg (red), both (purple), Fig. I.16", None, (-0.5, 3.5)),
)


def plot_analysis_snapshot(vtr_path: str | os.PathLike, png_path: str | os.PathLike,
                           component: str | None = None) -> Path | None:
    """One PNG of the granular analysis fields of one ``.vtr`` file (a run with
    ``output.analysis``), shown in the slide (``alpha.<component>`` > 0.5) only, with its
    0.5 contour; None if the file has no analysis fields (``D_norm`` alone, which every run
    writes, is not one: a dam break gets no granular maps)."""
    from matplotlib.colors import ListedColormap, LogNorm
    from matplotlib.figure import Figure

    meta = read_vtr_meta(vtr_path)
    coords, fields = read_vtr(vtr_path)
    cut, xn, zn = _section(coords)
    panels = [p for p in ANALYSIS_PANELS if p[0] in fields]
    if all(p[0] == "D_norm" for p in panels):  # every run writes ||D||; only output.analysis the rest
        return None
    if "lode_angle_slide" in fields:  # one Lode map: the slide's own (the cell's is in the VTK file)
        panels = [p for p in panels if p[0] != "lode_angle"]
    if not panels:
        return None
    alpha = cut(fields[f"alpha.{component}"]) if f"alpha.{component}" in fields else None
    slide = alpha > 0.5 if alpha is not None else np.ones(cut(fields[panels[0][0]]).shape, bool)
    xc, zc = 0.5 * (xn[1:] + xn[:-1]), 0.5 * (zn[1:] + zn[:-1])
    # the slide and a little air above it: the maps are about the slide, not the domain
    ztop = float(zn[-1])
    if slide.any():
        ztop = min(ztop, float(zn[0] + 1.25 * (zn[1:][slide.any(axis=0)].max() - zn[0])))
    width, ph = _panel_size(float(xn[-1] - xn[0]), ztop - float(zn[0]))
    fig = Figure(figsize=(width, ph * len(panels)), layout="constrained")
    t = meta["time"]
    hname = "r" if meta["axisymmetric"] else "x"
    for i, (name, title, cmap, lim) in enumerate(panels):
        ax = fig.add_subplot(len(panels), 1, i + 1)
        a = np.where(slide, cut(fields[name]), np.nan)
        kw = {"vmin": lim[0], "vmax": lim[1]} if lim else {}
        if name == "D_norm":
            top = np.nanmax(a) if np.any(a > 0) else 1.0
            kw = {"norm": LogNorm(vmin=max(top * 1e-4, 1e-3), vmax=max(top, 2e-3))}
            a = np.where(a > 0, a, np.nan)
        if name == "band_class":
            cmap = ListedColormap(["0.92", "tab:blue", "tab:red", "purple"])
        m = ax.pcolormesh(xn, zn, a.T, cmap=cmap, shading="flat", **kw)
        cb = fig.colorbar(m, ax=ax)
        if name == "band_class":
            cb.set_ticks([0, 1, 2, 3], labels=["neither", "band", "Lode~0", "both"])
        if alpha is not None and min(alpha.shape) >= 2 and alpha.min() < 0.5 < alpha.max():
            ax.contour(xc, zc, alpha.T, levels=[0.5], colors="black", linewidths=0.8)
        ax.set_title(f"{title}   t = {t:.4g} s" if t is not None else title, fontsize=9)
        ax.set(xlabel=f"{hname} (m)", ylabel="z (m)", xlim=(xn[0], xn[-1]), ylim=(zn[0], ztop))
        ax.set_aspect("equal")
    return _save(fig, Path(png_path))


def plot_analysis_files(out_dir: str | os.PathLike) -> list[Path]:
    """The final pile profile (``analysis/pile_profile.csv``) and the dissipated energy over
    the Lode angle (``analysis/dissipation_by_lode.csv``, Fig. I.17) as PNGs in ``plots/``."""
    from ..analysis.plots import plot_dissipation_histogram, plot_profile
    from ..analysis.profile import read_profile_csv

    out = Path(out_dir)
    written = []
    prof = out / "analysis" / "pile_profile.csv"
    if prof.exists():
        written.append(plot_profile(out / "plots" / "pile_profile.png", read_profile_csv(prof),
                                    title=f"{out.name}: final pile profile (alpha = 0.5 surface)"))
    diss = out / "analysis" / "dissipation_by_lode.csv"
    if diss.exists():
        d = np.loadtxt(diss, delimiter=",", skiprows=1, ndmin=2)
        if d.size:
            edges = np.append(d[:, 0], d[-1, 1])
            written.append(plot_dissipation_histogram(out / "plots" / "dissipation_by_lode.png", edges, d[:, 2]))
    return written


def _analysis_component(out: Path) -> str | None:
    try:
        return json.loads((out / "summary.json").read_text(encoding="utf-8"))["analysis"]["component"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def plot_run(out_dir: str | os.PathLike, max_snapshots: int = 4) -> list[Path]:
    """Write the quick-look PNGs of a run directory into ``out_dir/plots/``; returns their paths."""
    out = Path(out_dir)
    plots = out / "plots"
    written: list[Path] = []
    component = _analysis_component(out)
    for pvd in sorted(out.glob("*.pvd")):
        entries = [(t, p) for t, p in read_pvd(pvd) if p.exists()]
        for i in _pick(len(entries), max_snapshots):
            _, vtr = entries[i]
            written.append(plot_snapshot(vtr, plots / f"{vtr.stem}.png"))
            a = plot_analysis_snapshot(vtr, plots / f"analysis_{vtr.stem}.png", component)
            if a is not None:
                written.append(a)
    written += plot_analysis_files(out)
    pdir = out / "probes"
    meta = {}
    if (pdir / "probes.json").exists():
        try:
            meta = json.loads((pdir / "probes.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            meta = {}
    for csv in sorted(pdir.glob("*.csv")) if pdir.is_dir() else []:
        p = plot_probe_csv(csv, plots / f"probe_{csv.stem}.png",
                           units=meta.get(csv.stem, {}).get("units"), kind=meta.get(csv.stem, {}).get("type"))
        if p is not None:
            written.append(p)
    return written
