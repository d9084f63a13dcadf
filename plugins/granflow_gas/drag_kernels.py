"""Numba kernels of the drag laws: ``F(Re, eps)`` in the normalisation of
:class:`granflow.interfaces.DragLaw` (``F = F_d / (3 pi mu d eps |u - v|)``, ``Re = rho eps
|u - v| d / mu``). Each law is a scalar function and a loop ``kernel(n, re, eps, out)``;
the sources, the conversions from each paper's own normalisation and tables of values are
in :mod:`granflow_gas.drag_laws`.
"""

from __future__ import annotations

import math

import numba

_jit = numba.njit(cache=True, nogil=True)

#: Gidaspow's switch between Ergun and Wen-Yu
GIDASPOW_SWITCH = 0.8


@_jit
def schiller_naumann(re: float, eps: float) -> float:
    # the isolated sphere's C_D Re_p / 24 at the interstitial Re_p = Re / eps; no
    # function of eps beyond the slip, so F_d = 3 pi mu d |u - v| (1 + 0.15 Re_p^0.687)
    re_p = re / eps
    if re_p < 1000.0:
        return (1.0 + 0.15 * re_p**0.687) / eps
    return 0.44 * re_p / 24.0 / eps


@_jit
def di_felice(re: float, eps: float) -> float:
    # Dallavalle's C_D0 at the superficial Re times Re / 24, written as
    # (0.63 sqrt(Re) + 4.8)^2 / 24 so that Re = 0 is finite; times eps^-chi
    chi = 3.7
    if re > 0.0:
        chi -= 0.65 * math.exp(-0.5 * (1.5 - math.log10(re)) ** 2)
    return (0.63 * math.sqrt(re) + 4.8) ** 2 / 24.0 * eps ** (-chi)


@_jit
def _wen_yu(re: float, eps: float) -> float:
    if re < 1000.0:
        return (1.0 + 0.15 * re**0.687) * eps ** (-3.65)
    return 0.44 * re / 24.0 * eps ** (-3.65)


@_jit
def _ergun(re: float, eps: float) -> float:
    phi = 1.0 - eps
    return (150.0 * phi + 1.75 * re) / (18.0 * eps * eps)


@_jit
def ergun_wen_yu(re: float, eps: float) -> float:
    if eps <= GIDASPOW_SWITCH:
        return _ergun(re, eps)
    return _wen_yu(re, eps)


@_jit
def beetstra(re: float, eps: float) -> float:
    phi = 1.0 - eps
    stokes = 10.0 * phi / (eps * eps) + eps * eps * (1.0 + 1.5 * math.sqrt(phi))
    if re <= 0.0:
        return stokes
    inertial = (0.413 * re / (24.0 * eps * eps)
                * (1.0 / eps + 3.0 * eps * phi + 8.4 * re ** (-0.343))
                / (1.0 + 10.0 ** (3.0 * phi) * re ** (-0.5 - 2.0 * phi)))
    return stokes + inertial


@_jit
def koch_hill(re: float, eps: float) -> float:
    phi = 1.0 - eps
    if phi < 0.4:
        f0 = ((1.0 + 3.0 * math.sqrt(0.5 * phi) + 135.0 / 64.0 * phi * math.log(phi)
               + 16.14 * phi) / (1.0 + 0.681 * phi - 8.48 * phi**2 + 8.16 * phi**3)
              if phi > 0.0 else 1.0)
    else:
        f0 = 10.0 * phi / eps**3
    f3 = 0.0673 + 0.212 * phi + 0.0232 / eps**5
    # Hill, Koch and Ladd's total-force normalisation: F_d = eps F_total
    return eps * (f0 + 0.5 * f3 * re)


@_jit
def tenneti(re: float, eps: float) -> float:
    phi = 1.0 - eps
    isolated = (1.0 + 0.15 * re**0.687) / eps**3
    stokes = 5.81 * phi / eps**3 + 0.48 * phi ** (1.0 / 3.0) / eps**4
    inertial = phi**3 * re * (0.95 + 0.61 * phi**3 / eps**2)
    # the paper's total-force normalisation: F_d = eps F_total
    return eps * (isolated + stokes + inertial)


@_jit
def schiller_naumann_kernel(n, re, eps, out):
    for i in range(n):
        out[i] = schiller_naumann(re[i], eps[i])


@_jit
def di_felice_kernel(n, re, eps, out):
    for i in range(n):
        out[i] = di_felice(re[i], eps[i])


@_jit
def ergun_wen_yu_kernel(n, re, eps, out):
    for i in range(n):
        out[i] = ergun_wen_yu(re[i], eps[i])


@_jit
def beetstra_kernel(n, re, eps, out):
    for i in range(n):
        out[i] = beetstra(re[i], eps[i])


@_jit
def koch_hill_kernel(n, re, eps, out):
    for i in range(n):
        out[i] = koch_hill(re[i], eps[i])


@_jit
def tenneti_kernel(n, re, eps, out):
    for i in range(n):
        out[i] = tenneti(re[i], eps[i])
