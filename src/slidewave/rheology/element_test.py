"""The element test of Paper I (Table I.1): stresses of DP, MC and MN for three strain rates.

Strain rates (normalised, ||D|| = 1): triaxial compression (-1.155, 0.577, 0.577), theta =
-30 deg; isochoric shear (-1, 0, 1), theta = 0; triaxial extension (1.155, -0.577, -0.577),
theta = +30 deg. Stresses follow from T = -p I + 2 eta D with the viscosities (I.24), (I.28)
and (I.30) (here their branch-free equivalent, see ``yield_surfaces``), untruncated.

Columns: eta ||D|| / p, ||T_dev|| / p = 2 eta ||D|| / p, ||T|| / p, and the relative values
with respect to Drucker-Prager. Caution on ||T|| / p: the thesis' column equals
sqrt((||T_dev|| / p)^2 + 1/6), i.e. the norm (I.8) of T_dev - (p/3) I: the isotropic part
enters as p/3 rather than p (the norm of T = T_dev - p I itself would be
sqrt((||T_dev||/p)^2 + 3/2), 1.36 for DP). We reproduce the thesis' column.
"""
from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp

from .friction import ConstantFriction
from .viscosity import FrictionalViscosity

__all__ = ["ELEMENT_STRAINS", "THESIS_TABLE_I1", "element_test", "element_strain"]

_S3 = 1.0 / math.sqrt(3.0)

# Lode angle [deg] -> principal strain rates D / ||D|| of Table I.1.
ELEMENT_STRAINS = {
    -30: (-2.0 * _S3, _S3, _S3),
    0: (-1.0, 0.0, 1.0),
    30: (2.0 * _S3, -_S3, -_S3),
}

# Table I.1 as printed (phi = 36.5 deg): (lode_deg, model) -> (eta||D||/p, Tdev/p, Tdev rel,
# T/p, T rel). Note: the MN row at -30 deg prints Tdev/p = 0.756 and relative 1.27, whereas
# 2 x 0.380 = 0.760 (relative 1.277) and its own T/p = 0.862 = sqrt(0.760^2 + 1/6) (0.756
# would give 0.859): the 0.756 / 1.27 pair is a misprint in the thesis.
THESIS_TABLE_I1 = {
    (-30, "DP"): (0.297, 0.595, 1.0, 0.721, 1.0),
    (-30, "MC"): (0.428, 0.857, 1.44, 0.949, 1.32),
    (-30, "MN"): (0.380, 0.756, 1.27, 0.862, 1.20),
    (0, "DP"): (0.297, 0.595, 1.0, 0.721, 1.0),
    (0, "MC"): (0.297, 0.595, 1.0, 0.721, 1.0),
    (0, "MN"): (0.297, 0.595, 1.0, 0.721, 1.0),
    (30, "DP"): (0.297, 0.595, 1.0, 0.721, 1.0),
    (30, "MC"): (0.287, 0.573, 0.96, 0.703, 0.98),
    (30, "MN"): (0.264, 0.528, 0.89, 0.667, 0.925),
}


@partial(jax.jit, static_argnums=0)
def _eta_unit_pressure(model, D):
    return model.eta_raw(D, 1.0)


def element_strain(lode_deg: int):
    """Diagonal D (3, 3) with ||D|| = 1 for the Lode angle -30, 0 or 30 deg of Table I.1."""
    return jnp.diag(jnp.array(ELEMENT_STRAINS[lode_deg]))


def element_test(phi_deg: float = 36.5) -> list[dict]:
    """Rows of Table I.1 for friction angle ``phi_deg``: dicts with keys lode_deg, model
    ("DP", "MC", "MN"), eta_D_over_p, Tdev_over_p, Tdev_rel, T_over_p, T_rel (p = 1 Pa,
    ||D|| = 1/s; all columns are dimensionless ratios)."""
    mu = math.sin(math.radians(phi_deg))
    lodes = (-30, 0, 30)
    D = jnp.stack([element_strain(lode) for lode in lodes])
    x = {}  # eta ||D|| / p with p = 1, ||D|| = 1, for the three strains at once
    for surface in ("DP", "MC", "MN"):
        model = FrictionalViscosity(surface, ConstantFriction(mu), 0.0, math.inf, D_reg=0.0)
        x[surface] = [float(v) for v in _eta_unit_pressure(model, D)]
    rows = []
    for i, lode in enumerate(lodes):
        values = {}
        for surface in ("DP", "MC", "MN"):
            tdev = 2.0 * x[surface][i]
            values[surface] = (x[surface][i], tdev, math.sqrt(tdev * tdev + 1.0 / 6.0))
        ref = values["DP"]
        for surface, (xi, tdev, t) in values.items():
            rows.append({"lode_deg": lode, "model": surface, "eta_D_over_p": xi,
                         "Tdev_over_p": tdev, "Tdev_rel": tdev / ref[1],
                         "T_over_p": t, "T_rel": t / ref[2]})
    return rows
