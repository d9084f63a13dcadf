"""The drag laws against their published formulas.

Each law's docstring holds a table of F at six (Re, eps) points, computed from the
published formula in its own form; the law must give those values to the table's seven
significant digits (relative 1e-6). Independently, each law is compared with its source's
dimensional form written out here (a force or a beta, for given gas properties and slip,
divided by 3 pi mu d eps |u - v|) at random points: the two are the same algebra
arranged differently, so they agree to rounding (relative 1e-11).
"""

from __future__ import annotations

import math
import re as regex

import numpy as np
import pytest

from granflow.plugin.registry import load_registry
from granflow_gas.drag_laws import DRAG_LAWS, TABLE_POINTS

RHO, MU, D = 1.2, 1.8e-5, 2e-3


def _table(law) -> list[tuple[float, float, float]]:
    rows = []
    for line in law.__doc__.splitlines():
        parts = line.split()
        if len(parts) == 3 and all(regex.fullmatch(r"[0-9.]+", p) for p in parts):
            rows.append(tuple(float(p) for p in parts))
    return rows


@pytest.mark.parametrize("law", DRAG_LAWS, ids=lambda c: c.type_name())
def test_law_matches_its_docstring_table(law):
    rows = _table(law)
    assert [(r, e) for r, e, _ in rows] == list(TABLE_POINTS)
    re, eps, expected = (np.array(c) for c in zip(*rows, strict=True))
    got = law(law.Config()).coefficient(re, eps)
    np.testing.assert_allclose(got, expected, rtol=1e-6)


def _slip(re: float, eps: float) -> float:
    """Interstitial slip speed giving the superficial Reynolds number ``re``."""
    return re * MU / (RHO * eps * D)


def _normalise(drag_force: float, re: float, eps: float) -> float:
    return drag_force / (3.0 * math.pi * MU * D * eps * _slip(re, eps))


def _sphere_cd(re_p: float) -> float:
    return 24.0 / re_p * (1.0 + 0.15 * re_p**0.687) if re_p < 1000.0 else 0.44


def oracle_schiller_naumann(re, eps):
    w = _slip(re, eps)
    cd = _sphere_cd(RHO * w * D / MU)
    return _normalise(cd * math.pi * D**2 / 8.0 * RHO * w * w, re, eps)


def oracle_di_felice(re, eps):
    u = eps * _slip(re, eps)  # superficial
    re_s = RHO * u * D / MU
    cd0 = (0.63 + 4.8 / math.sqrt(re_s)) ** 2
    chi = 3.7 - 0.65 * math.exp(-((1.5 - math.log10(re_s)) ** 2) / 2.0)
    return _normalise(cd0 * RHO * math.pi * D**2 / 8.0 * u * u * eps ** (-chi), re, eps)


def oracle_ergun_wen_yu(re, eps):
    w, phi = _slip(re, eps), 1.0 - eps
    if eps <= 0.8:
        beta = 150.0 * phi**2 * MU / (eps * D**2) + 1.75 * phi * RHO * w / D
    else:
        beta = 0.75 * _sphere_cd(eps * RHO * w * D / MU) * eps * phi * RHO * w / D \
            * eps**-2.65
    # beta (u - v) is the drag per unit volume: per particle V_p / phi of it
    return _normalise(beta * w * math.pi * D**3 / 6.0 / phi, re, eps)


def oracle_beetstra(re, eps):
    phi = 1.0 - eps
    return (10 * phi / eps**2 + eps**2 * (1 + 1.5 * phi**0.5)
            + 0.413 * re / (24 * eps**2) * (1 / eps + 3 * eps * phi + 8.4 * re**-0.343)
            / (1 + 10 ** (3 * phi) * re ** (-(1 + 4 * phi) / 2)))


def oracle_koch_hill(re, eps):
    phi = 1.0 - eps
    f0 = ((1 + 3 * (phi / 2) ** 0.5 + 135 / 64 * phi * math.log(phi) + 16.14 * phi)
          / (1 + 0.681 * phi - 8.48 * phi**2 + 8.16 * phi**3)) if phi < 0.4 \
        else 10 * phi / eps**3
    f3 = 0.0673 + 0.212 * phi + 0.0232 / eps**5
    re_radius = RHO * eps * _slip(re, eps) * (D / 2) / MU
    total = f0 + f3 * re_radius
    return eps * total


def oracle_tenneti(re, eps):
    phi = 1.0 - eps
    total = ((1 + 0.15 * re**0.687) / eps**3 + 5.81 * phi / eps**3
             + 0.48 * phi ** (1 / 3) / eps**4 + phi**3 * re * (0.95 + 0.61 * phi**3 / eps**2))
    return eps * total


ORACLES = {"schiller_naumann": oracle_schiller_naumann, "di_felice": oracle_di_felice,
           "ergun_wen_yu": oracle_ergun_wen_yu, "beetstra": oracle_beetstra,
           "koch_hill": oracle_koch_hill, "tenneti": oracle_tenneti}


@pytest.mark.parametrize("law", DRAG_LAWS, ids=lambda c: c.type_name())
def test_law_matches_dimensional_oracle(law):
    rng = np.random.default_rng(3)
    re = 10.0 ** rng.uniform(-1.0, 2.7, 200)
    eps = rng.uniform(0.36, 0.999, 200)
    got = law(law.Config()).coefficient(re, eps)
    oracle = ORACLES[law.type_name()]
    expected = np.array([oracle(r, e) for r, e in zip(re, eps, strict=True)])
    np.testing.assert_allclose(got, expected, rtol=1e-11)


@pytest.mark.parametrize("law", DRAG_LAWS, ids=lambda c: c.type_name())
def test_isolated_stokes_sphere(law):
    """eps -> 1 and Re -> 0: Stokes' drag 3 pi mu d U, F = 1; Di Felice's Dallavalle
    C_D0 Re / 24 tends to 4.8^2 / 24 = 0.96 instead."""
    expected = 0.96 if law.type_name() == "di_felice" else 1.0
    got = float(law(law.Config()).coefficient(1e-12, 1.0))
    assert got == pytest.approx(expected, rel=1e-5)


def test_gidaspow_switch_is_at_eps_0_8():
    law = DRAG_LAWS[2](DRAG_LAWS[2].Config())
    below, above = law.coefficient([50.0, 50.0], [0.8, 0.8 + 1e-12])
    assert below == pytest.approx((150 * 0.2 + 1.75 * 50) / (18 * 0.64), rel=1e-12)
    assert above == pytest.approx((1 + 0.15 * 50**0.687) * 0.8**-3.65, rel=1e-9)


def test_drag_laws_are_registered_as_kind_drag():
    registry = load_registry()
    names = {p.name for p in registry.all() if p.kind == "drag"}
    assert names == {law.type_name() for law in DRAG_LAWS}
