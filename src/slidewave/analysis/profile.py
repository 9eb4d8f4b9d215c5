"""Pile profiles of granular collapses: deposit thickness h(x), free-surface height z_s(x),
runout and height (final shapes of Figs. I.6, I.9, I.13, II.16, II.17). NumPy, host side.

Arrays are cell-centred with the last axis vertical, as on the solver grid: (nx, nz) in 2D
(planar x-z or axisymmetric r-z) and (nx, ny, nz) in 3D (a y slice is taken).
"""
from __future__ import annotations

import io

import numpy as np

from ..io.atomic import atomic_write_text

__all__ = ["pile_profile", "write_profile_csv", "read_profile_csv", "runout_and_height", "main_body",
           "on_ref_columns", "shape_difference", "film_free_difference", "front_at_thickness"]

CSV_COLUMNS = ("x", "h", "z_surface")


def _z_nodes(z_nodes_or_dz, nz):
    z = np.asarray(z_nodes_or_dz, dtype=float)
    if z.ndim == 0:  # uniform spacing, floor of the domain at z = 0
        return np.arange(nz + 1) * float(z)
    if z.shape != (nz + 1,):
        raise ValueError(f"z nodes must have nz + 1 = {nz + 1} entries, got {z.shape}")
    return z


def _surface(alpha, zc, z_top):
    """Highest z where alpha crosses 0.5 in each column, linear between cell centres.

    Above the top cell an empty ghost cell is assumed, so a full top cell gives z_top. NaN for
    a column without any cell at alpha >= 0.5.
    """
    nx, nz = alpha.shape
    full = alpha >= 0.5
    has = full.any(axis=1)
    k = nz - 1 - np.argmax(full[:, ::-1], axis=1)  # highest cell with alpha >= 0.5
    zc_ext = np.append(zc, 2.0 * z_top - zc[-1])  # ghost centre mirrored at the top node
    a_ext = np.concatenate([alpha, np.zeros((nx, 1))], axis=1)
    rows = np.arange(nx)
    a0, a1 = a_ext[rows, k], a_ext[rows, k + 1]  # a0 >= 0.5 > a1
    t = (a0 - 0.5) / np.where(a0 > a1, a0 - a1, 1.0)
    z = zc_ext[k] + t * (zc_ext[k + 1] - zc_ext[k])
    return np.where(has, z, np.nan)


def pile_profile(x_centers, z_nodes_or_dz, alpha_slide, open_frac=None, y_index=None) -> dict:
    """Deposit thickness and surface height per column.

    x_centers (nx,) [m]: column centres (the radius r in axisymmetric mode).
    z_nodes_or_dz: vertical cell nodes (nz + 1,) [m], or a scalar uniform dz [m] (nodes then
    start at z = 0). alpha_slide: (nx, nz) or (nx, ny, nz) slide fraction [-], last axis
    vertical. open_frac: optional cut-cell open fraction of the same shape; alpha is a fraction
    of the open volume (as in the solver), so the slide occupies alpha * open_frac of a cell.
    y_index: the y slice of a 3D array (required there).

    Returns {"x": x (nx,), "h": h (nx,), "z_surface": z_s (nx,)} with
    h = sum_k alpha_k open_k dz_k [m], the volume-equivalent thickness, and z_s [m] the
    highest point where alpha crosses 0.5 (linear interpolation between cell centres; exact
    for a sharp interface in a cell whose alpha is 0.5 or whose neighbours are 1 and 0);
    NaN where no cell of the column reaches 0.5.
    """
    alpha = np.asarray(alpha_slide, dtype=float)
    opn = None if open_frac is None else np.asarray(open_frac, dtype=float)
    if alpha.ndim == 3:
        if y_index is None:
            raise ValueError("3D alpha (nx, ny, nz) needs y_index for the slice")
        alpha = alpha[:, y_index, :]
        opn = None if opn is None else opn[:, y_index, :]
    if alpha.ndim != 2:
        raise ValueError(f"alpha must be (nx, nz) or (nx, ny, nz), got shape {alpha.shape}")
    x = np.asarray(x_centers, dtype=float)
    if x.shape != (alpha.shape[0],):
        raise ValueError(f"x_centers must have nx = {alpha.shape[0]} entries, got {x.shape}")
    zn = _z_nodes(z_nodes_or_dz, alpha.shape[1])
    dz = np.diff(zn)
    vol = alpha if opn is None else alpha * opn
    h = vol @ dz
    return {"x": x, "h": h, "z_surface": _surface(alpha, 0.5 * (zn[1:] + zn[:-1]), zn[-1])}


def write_profile_csv(path, profile):
    """Write a profile as CSV with header ``x,h,z_surface`` (m; nan for no surface),
    atomically (``slidewave.io.atomic.atomic_write_text``). The first column is called ``x``
    also in axisymmetric mode, where it holds the radius r. Full float precision (%.17g), so
    ``read_profile_csv`` gives the same numbers back."""
    data = np.column_stack([np.asarray(profile[c], dtype=float) for c in CSV_COLUMNS])
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", fmt="%.17g", header=",".join(CSV_COLUMNS),
               comments="")
    return atomic_write_text(path, buf.getvalue())


def read_profile_csv(path) -> dict:
    """Read a CSV written by ``write_profile_csv`` back into {"x", "h", "z_surface"} arrays."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(CSV_COLUMNS)}


def runout_and_height(profile, h_min_rel=0.01):
    """(runout, height) of a profile [m].

    runout: the largest x (column centre; r in axisymmetric mode: the final radius r_inf of
    Lube et al. 2004) whose thickness h exceeds h_min_rel * max(h), so a thin smear of
    numerical diffusion at the front does not count; height: max(h), the largest deposit
    thickness (h_inf). (nan, 0.0) for an empty profile.
    """
    h = np.asarray(profile["h"], dtype=float)
    x = np.asarray(profile["x"], dtype=float)
    height = float(h.max()) if h.size else 0.0
    if height <= 0.0:
        return float("nan"), 0.0
    return float(x[h > h_min_rel * height].max()), height


def front_at_thickness(profile, thickness: float) -> float:
    """Front of the deposit at a given thickness [m]: going outward from the thickest column,
    the x (r in axisymmetric mode) where h first falls below ``thickness``, linear between
    column centres. A runout that leaves out layers thinner than ``thickness``: where the
    front is a film a cell or two thick, which thins as the grid is refined, a fixed
    threshold above the film converges while the alpha > 0.5 extent does not. NaN if no
    column is that thick; the last column's centre if h never falls below it.
    """
    h = np.asarray(profile["h"], dtype=float)
    x = np.asarray(profile["x"], dtype=float)
    if h.size == 0 or h.max() < thickness:
        return float("nan")
    top = int(np.argmax(h))
    below = np.flatnonzero(h[top:] < thickness)
    if below.size == 0:
        return float(x[-1])
    i = top + int(below[0])  # h[i - 1] >= thickness > h[i]
    return float(x[i - 1] + (h[i - 1] - thickness) / (h[i - 1] - h[i]) * (x[i] - x[i - 1]))


def main_body(p):
    """(z_s, h) of a profile with no surface as 0 and everything outside the main pile (the
    longest run of columns with h > 1 % of max h, one column added each side) zeroed: detached
    drops are left out."""
    z, h = np.nan_to_num(p["z_surface"]), np.asarray(p["h"], dtype=float)
    on = np.concatenate([[0], (h > 0.01 * h.max()).astype(int), [0]])
    edges = np.flatnonzero(np.diff(on))
    if edges.size == 0:
        return np.zeros_like(z), np.zeros_like(h)
    j = int(np.argmax(edges[1::2] - edges[::2]))
    keep = np.zeros(h.size, bool)
    keep[max(edges[2 * j] - 1, 0):edges[2 * j + 1] + 1] = True
    return np.where(keep, z, 0.0), np.where(keep, h, 0.0)


def on_ref_columns(p, ref):
    """(z_s, h) of p's and of ref's main piles on the columns of ref (p interpolated there if its
    grid differs)."""
    (za, ha), (zb, hb) = main_body(p), main_body(ref)
    if p["x"].shape != ref["x"].shape or not np.allclose(p["x"], ref["x"]):
        za, ha = np.interp(ref["x"], p["x"], za), np.interp(ref["x"], p["x"], ha)
    return (za, ha), (zb, hb)


def shape_difference(p, ref, h0, axisymmetric=False):
    """Three measures of how the main pile of profile p differs from ref's, on ref's columns:

    (max |z_s - z_s,ref| / h0, L1(h) = sum |h - h_ref| / sum h_ref, V = sum w |h - h_ref| /
    sum w h_ref) with w = x (the radius r) in axisymmetric mode, so that V is the volume between
    the two surfaces over ref's pile volume; in planar mode w = 1 and V = L1(h). h0 [m] is the
    initial height the largest local difference is scaled by.
    """
    (za, ha), (zb, hb) = on_ref_columns(p, ref)
    w = np.asarray(ref["x"], dtype=float) if axisymmetric else np.ones_like(hb)
    dh = np.abs(ha - hb)
    return (float(np.max(np.abs(za - zb)) / h0), float(dh.sum() / hb.sum()),
            float(np.sum(w * dh) / np.sum(w * hb)))


def film_free_difference(p, ref, h0, film):
    """max |z_s - z_s,ref| / h0 over the columns where both main piles are at least ``film`` [m]
    thick: the largest local difference without the front's sub-cell film column, which at
    coarse grids decides that number alone (one pile has a film one cell high there, the other
    none). NaN if no column is that thick in both."""
    (za, _), (zb, _) = on_ref_columns(p, ref)
    keep = (za >= film) & (zb >= film)
    return float(np.max(np.abs(za - zb)[keep]) / h0) if keep.any() else float("nan")
