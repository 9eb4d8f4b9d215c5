"""Conservative momentum advection on the MAC grid, consistent with the VOF mass fluxes.

Each velocity component has its own staggered control volume. The mass that crosses its
faces is interpolated from the mass fluxes of the VOF step (sum_k rho_k F_k), and the
staggered density is advanced with exactly the same fluxes as the momentum:

    (rho V)_* = (rho V)_n - sum_e diff_e(F_e),
    (rho u V)_* = (rho u V)_n - sum_e diff_e(F_e q_e),      u_* = (rho u V)_* / (rho V)_*,

with q_e the van Leer-limited upwind velocity at the control-volume face. Because density and
momentum move together, a uniform velocity stays uniform across a 1:1000 (or larger) density
jump: the heavy fluid's momentum is never handed to a light-fluid cell with the light density
(the classic cause of blow-up at air/water interfaces; Rudman 1998, Vaudor et al. 2017).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..grid.mac import Grid
from . import stencil as st
from .boundary import Sides, periodic_axes, pressure_dirichlet, tangential_sign, wall_pair
from .viscous import _volume


def _vanleer(a, b):
    return jnp.where(a * b > 0, 2.0 * a * b / jnp.where(a + b == 0, 1.0, a + b), 0.0)


def _face_value(q, axis: int, flux, limiter: str, periodic_faces: bool = False):
    """Upwind-biased value at the n-1 interfaces between n values of q along ``axis``.

    ``periodic_faces``: q holds periodic face values (last == first), so the outer
    neighbours wrap around instead of being replicated.
    """
    n = q.ndim
    if periodic_faces:
        lo, hi = q[st.sl(n, axis, slice(-2, -1))], q[st.sl(n, axis, slice(1, 2))]
    else:
        lo, hi = q[st.sl(n, axis, slice(0, 1))], q[st.sl(n, axis, slice(-1, None))]
    qe = jnp.concatenate([lo, q, hi], axis=axis)
    qll = qe[st.sl(n, axis, slice(0, -3))]
    ql = qe[st.sl(n, axis, slice(1, -2))]
    qr = qe[st.sl(n, axis, slice(2, -1))]
    qrr = qe[st.sl(n, axis, slice(3, None))]
    if limiter == "central":
        return 0.5 * (ql + qr)
    if limiter == "upwind":
        return jnp.where(flux > 0, ql, qr)
    up = ql + 0.5 * _vanleer(ql - qll, qr - ql)
    dn = qr - 0.5 * _vanleer(qrr - qr, qr - ql)
    return jnp.where(flux > 0, up, dn)


def _local_range(q, periodic, outer=None):
    """Min and max of q over each point and its 2*ndim neighbours (replicated at the ends).

    ``outer``: per axis None or (lo, hi), each None or the value beyond that end instead of the
    replicated one (a moving wall's or an oblique inlet's velocity, which inflow brings in)."""
    lo, hi = q, q
    n = q.ndim
    for a in range(n):
        if periodic[a]:
            ext = jnp.concatenate([q[st.sl(n, a, slice(-2, -1))], q, q[st.sl(n, a, slice(1, 2))]], axis=a)
        else:
            ext = st.edge_pad(q, a)
            for k, end in ((0, slice(0, 1)), (1, slice(-1, None))):
                if outer is not None and outer[a] is not None and outer[a][k] is not None:
                    ext = ext.at[st.sl(n, a, end)].set(jnp.broadcast_to(outer[a][k], ext[st.sl(n, a, end)].shape))
        for sh in (slice(0, -2), slice(2, None)):
            nb = ext[st.sl(n, a, sh)]
            lo, hi = jnp.minimum(lo, nb), jnp.maximum(hi, nb)
    return lo, hi


def face_density(rho, periodic: tuple = ()):
    """Arithmetic mean of the two cells beside each face (the adjacent cell on the boundary;
    on a periodic axis both seam faces get the mean of the last and the first cell)."""
    return tuple(st.face_mean(rho, d, bool(periodic and periodic[d])) for d in range(rho.ndim))


def advect_momentum(grid: Grid, sides: Sides, u: tuple, rho_face: tuple, mass_flux: tuple,
                    mask: tuple, limiter: str = "van_leer", rho_floor: float = 0.0, wall=None):
    """One explicit step of momentum transport.

    u, rho_face, mask: per axis on faces; mass_flux: per axis, mass crossing each face during
    the step (kg, per radian if axisymmetric); ``wall``: tangential velocities on the domain
    sides (``boundary.wall_pair``; None: at rest). Returns (u_star, rho_star) on faces; fixed
    faces (mask 0) keep their velocity and density.

    The normal velocity on an open side (an unknown: ``Model.unknown_mask``) lives
    in the half cell inside the side; what crosses the side carries that face's own velocity
    (zero normal gradient), out or in.

    On inlets the tangential velocity carried across the side is the inlet's own (0 or its
    tangential velocity), not an upwind value from the mirrored ghost: the inflow brings exactly
    the velocity the inlet prescribes (other walls have no mass flux through them).
    """
    nd = grid.ndim
    signs = tuple((tangential_sign(a), tangential_sign(b)) for a, b in sides)
    periodic = periodic_axes(sides)
    pad = lambda x, a: st.wrap_pad(x, a) if periodic[a] else st.pad0(x, a)
    u_out, rho_out = [], []
    for d in range(nd):
        Vn = np.array(_volume(grid, (d,)))
        if periodic[d]:  # the seam face has a whole control volume, not two halves
            Vn[st.sl(nd, d, 0)] *= 2.0
            Vn[st.sl(nd, d, -1)] *= 2.0
        V = jnp.asarray(Vn)
        mom = rho_face[d] * u[d] * V
        mass = rho_face[d] * V
        for e in range(nd):
            if e == d:
                F = st.avg(mass_flux[d], d)  # at cell centres
                q = _face_value(u[d], d, F, limiter, periodic[d])
                Fq, Fm = pad(F * q, d), pad(F, d)
                if not periodic[d]:  # open sides: the side's own flux and velocity beyond
                    for k, idx in ((0, 0), (1, -1)):
                        if pressure_dirichlet(sides[d][k]):
                            b = st.sl(nd, d, slice(idx, None) if k else slice(0, 1))
                            Fb = mass_flux[d][b]
                            Fq = Fq.at[b].set(Fb * u[d][b])
                            Fm = Fm.at[b].set(Fb)
                mom = mom - st.diff(Fq, d)
                mass = mass - st.diff(Fm, d)
            else:
                F = st.avg(pad(mass_flux[e], d), d)  # on (d, e) edges
                wp = wall_pair(wall, d, e)
                line = st.ghost_pad(u[d], e, *signs[e], wp)
                q = _face_value(line, e, F, limiter)
                for k, end in ((0, slice(0, 1)), (1, slice(-1, None))):
                    if sides[e][k] == "inlet":  # the inflow's own tangential velocity
                        g = 0.0 if wp is None or wp[k] is None else wp[k]
                        q = q.at[st.sl(nd, e, end)].set(jnp.broadcast_to(g, q[st.sl(nd, e, end)].shape))
                mom = mom - st.diff(F * q, e)
                mass = mass - st.diff(F, e)
        mass = jnp.maximum(mass, rho_floor * V)
        ok = mask[d] > 0
        ud = jnp.where(ok, mom / jnp.where(ok, mass, 1.0), u[d])
        # transport cannot create new extrema; where the interpolated staggered mass fluxes
        # empty a control volume faster than its momentum (thin films, corners), clip to the
        # local range of the old velocity instead of letting mom/mass spike
        lo_b, hi_b = _local_range(u[d], periodic, None if wall is None else wall[d])
        ud = jnp.clip(ud, lo_b, hi_b)
        rd = jnp.where(ok, mass / V, rho_face[d])
        if periodic[d]:
            ud, rd = st.sync_faces(ud, d), st.sync_faces(rd, d)
        u_out.append(ud)
        rho_out.append(rd)
    return tuple(u_out), tuple(rho_out)
