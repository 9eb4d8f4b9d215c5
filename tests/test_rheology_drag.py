"""Kozeny-Carman drag and permeability (II.45-II.48)."""
import pytest

from slidewave.rheology.drag import (drag_from_permeability, hydraulic_conductivity,
                                     intrinsic_permeability, kozeny_carman_drag)
from slidewave.rheology.registry import RheologyError, make_drag

RONDON = make_drag({"model": "kozeny_carman", "d": 2.25e-4, "nu_c": 1.2e-5, "rho_c": 1000.0})


def test_rondon_permeability_is_of_order_1e_minus_10():
    """Paper II (II.4): d = 0.225 mm, phi = 0.6 gives kappa "of about 1e-10 m^2"."""
    kappa = float(RONDON.permeability(0.6))
    assert kappa == pytest.approx(0.4 * 2.25e-4 ** 2 / (150 * 0.36), rel=1e-14)
    assert kappa == pytest.approx(3.75e-10, rel=1e-12)
    assert 1e-10 <= kappa < 1e-9


def test_drag_by_hand_and_consistency():
    k = float(RONDON.k_gc(0.6))
    assert k == pytest.approx(150 * 0.36 * 1.2e-5 * 1000 / (0.4 * 2.25e-4 ** 2), rel=1e-14)
    assert k == pytest.approx(3.2e7, rel=1e-12)
    assert float(intrinsic_permeability(k, 1.2e-5, 1000.0)) == pytest.approx(
        float(RONDON.permeability(0.6)), rel=1e-14)                                  # II.47
    assert float(drag_from_permeability(3.75e-10, 1.2e-5, 1000.0)) == pytest.approx(k)  # II.48
    K = float(RONDON.hydraulic_conductivity(0.6))
    assert K == pytest.approx(1000 * 9.81 / k, rel=1e-14)                            # II.46
    assert K == pytest.approx(3.75e-10 * 9.81 / 1.2e-5, rel=1e-12)
    assert float(kozeny_carman_drag(0.0, 1e-3, 1e-6, 1000.0)) == 0.0
    assert float(hydraulic_conductivity(0.0, 1000.0)) == float("inf")


def test_constant_permeability_and_errors():
    m = make_drag({"model": "permeability", "kappa": 1e-10, "nu_c": 1e-6, "rho_c": 1000.0})
    assert float(m.k_gc(0.5)) == pytest.approx(1e7)
    with pytest.raises(RheologyError) as e:
        make_drag({"model": "kozeny_carman", "d": 0.0, "nu_c": 1e-6, "rho_c": 1000.0})
    assert str(e.value) == "drag.d: value 0.0 is not allowed (must be > 0)"
    with pytest.raises(RheologyError, match=r"drag.model: value 'ergun' .*kozeny_carman"):
        make_drag({"model": "ergun"})
