"""The drag laws (kind ``drag``): one dimensionless coefficient each, in one normalisation.

Every law returns ``F = F_d / (3 pi mu d eps |u - v|)`` as a function of the superficial
particle Reynolds number ``Re = rho eps |u - v| d / mu`` and the void fraction ``eps``
(:class:`granflow.interfaces.DragLaw`): ``F_d`` is the drag of Model A, the fluid force
on the particle without its mean-pressure-gradient part ``-V_p grad p``; an isolated
Stokes sphere has ``F = 1``; ``beta = 18 mu eps (1 - eps) F / d^2``. The kernel applies
the Model A or Model B pressure-gradient and buoyancy terms itself
(:mod:`granflow.engine.drag`); no law here does.

Laws of the same name compute different things in different codes (a factor ``eps``
between a total-force and a drag-only normalisation, simplified and blended Koch-Hill):
each class below gives its published source, how that source's own quantity converts to
``F``, and a table of ``F`` at six (Re, eps) points. The tables were computed from each
source's formula in its own dimensional form (force or ``beta`` for air-like gas
properties, then divided by ``3 pi mu d eps |u - v|``), independently of the kernels in
:mod:`granflow_gas.drag_kernels`; ``tests/plugins/granflow_gas/test_drag_laws.py`` checks every
law against its table.
"""

from __future__ import annotations

from typing import Literal

from granflow.interfaces import DragLaw, PluginConfig

from . import drag_kernels as k

#: the (Re, eps) points of every law's table, in the order of its values
TABLE_POINTS: tuple[tuple[float, float], ...] = (
    (1.0, 0.4), (10.0, 0.6), (100.0, 0.8), (100.0, 0.9), (400.0, 0.5), (20.0, 0.99))


class SchillerNaumann(DragLaw):
    """Schiller and Naumann (1933), Z. Ver. Dtsch. Ing. 77, 318 (as given by Clift, Grace
    and Weber 1978, *Bubbles, drops and particles*, Table 5.2): an isolated sphere,
    ``C_D = 24 / Re_p (1 + 0.15 Re_p^0.687)`` for ``Re_p < 1000`` and 0.44 above, with the
    interstitial ``Re_p = rho |u - v| d / mu = Re / eps``. The law has no function of the
    void fraction: ``F_d = C_D (pi d^2 / 8) rho |u - v| (u - v)``, so
    ``F = (1 + 0.15 Re_p^0.687) / eps``. Use it for dilute particles (a single sphere
    settling); in a bed it under-predicts the drag by an order of magnitude.

    ======  =====  ========
    Re      eps    F
    ======  =====  ========
    1       0.4    3.203746
    10      0.6    3.393896
    100     0.8    6.421047
    100     0.9    5.350313
    400     0.5    31.61721
    20      0.99   2.204810
    ======  =====  ========
    """

    class Config(PluginConfig):
        type: Literal["schiller_naumann"] = "schiller_naumann"

    summary = "isolated sphere (Schiller-Naumann 1933), no void-fraction function"
    kernel = k.schiller_naumann_kernel


class DiFelice(DragLaw):
    """Di Felice (1994), Int. J. Multiphase Flow 20, 153, Eqs (8)-(9) with Dallavalle's
    ``C_D0 = (0.63 + 4.8 / sqrt(Re))^2``: ``F_d = C_D0 (pi d^2 / 8) rho U^2 eps^-chi``
    with the superficial slip ``U = eps |u - v|`` and ``Re`` on it,
    ``chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2)``. So
    ``F = C_D0 Re / 24 eps^-chi`` (the Richardson-Zaki exponent is ``chi + 1``: 4.7 in
    Stokes flow). At ``eps = 1`` this is Dallavalle's sphere, not Schiller-Naumann (the
    two differ by several per cent at Re 1-100). Adema's slot (Model B) uses the force
    ``F_d / eps = C_D0 (pi d^2 / 8) rho U^2 eps^-(chi + 1)``: the same law.

    ======  =====  ========
    Re      eps    F
    ======  =====  ========
    1       0.4    30.04634
    10      0.6    9.492858
    100     0.8    10.31364
    100     0.9    7.136576
    400     0.5    128.2597
    20      0.99   2.493307
    ======  =====  ========
    """

    class Config(PluginConfig):
        type: Literal["di_felice"] = "di_felice"

    summary = "Di Felice (1994) with Dallavalle's C_D0"
    kernel = k.di_felice_kernel


class ErgunWenYu(DragLaw):
    """Gidaspow (1994), *Multiphase flow and fluidization*, Academic Press, Eqs (5.77)
    and (5.80)-(5.81): Ergun's equation for ``eps <= 0.8``,
    ``beta = 150 (1 - eps)^2 mu / (eps d^2) + 1.75 (1 - eps) rho |u - v| / d``, and
    Wen and Yu (1966) above it, ``beta = 3/4 C_D eps (1 - eps) rho |u - v| / d
    eps^-2.65`` with ``C_D = 24 / Re (1 + 0.15 Re^0.687)`` (0.44 for ``Re >= 1000``) on
    the superficial ``Re``. With ``beta = 18 mu eps (1 - eps) F / d^2``:
    ``F = (150 (1 - eps) + 1.75 Re) / (18 eps^2)`` (Ergun) and
    ``F = (1 + 0.15 Re^0.687) eps^-3.65`` (Wen-Yu). The switch is discontinuous, as
    published (Yang and Ding's column, seed 003, uses it; their Eq 5 prints eps^-1.7
    where Gidaspow's form gives eps^-1.65 for ``beta / (1 - eps)``).

    ======  =====  ========
    Re      eps    F
    ======  =====  ========
    1       0.4    31.85764
    10      0.6    11.95988
    100     0.8    17.79514
    100     0.9    6.682197
    400     0.5    172.2222
    20      0.99   2.255879
    ======  =====  ========
    """

    class Config(PluginConfig):
        type: Literal["ergun_wen_yu"] = "ergun_wen_yu"

    summary = "Ergun below eps = 0.8, Wen-Yu above (Gidaspow 1994)"
    kernel = k.ergun_wen_yu_kernel


class Beetstra(DragLaw):
    """Beetstra, van der Hoef and Kuipers (2007), AIChE J. 53, 489, Eq (11), fitted to
    lattice-Boltzmann simulations of random arrays (``phi = 1 - eps``)::

        F = 10 phi / eps^2 + eps^2 (1 + 1.5 sqrt(phi))
            + 0.413 Re / (24 eps^2) (1/eps + 3 eps phi + 8.4 Re^-0.343)
              / (1 + 10^(3 phi) Re^-(1 + 4 phi)/2)

    on the superficial ``Re``; the paper's ``F`` is in this normalisation (drag without
    the pressure-gradient part), so it is used as published (the factor is 1.5, not the
    1.15 some documentation prints).

    ======  =====  ========
    Re      eps    F
    ======  =====  ========
    1       0.4    37.86540
    10      0.6    13.46426
    100     0.8    12.94777
    100     0.9    8.553746
    400     0.5    125.4402
    20      0.99   2.388346
    ======  =====  ========
    """

    class Config(PluginConfig):
        type: Literal["beetstra"] = "beetstra"

    summary = "Beetstra, van der Hoef and Kuipers (2007), lattice-Boltzmann fit"
    kernel = k.beetstra_kernel


class KochHill(DragLaw):
    """Koch and Hill (2001), Annu. Rev. Fluid Mech. 33, 619, from the lattice-Boltzmann
    data of Hill, Koch and Ladd (2001), J. Fluid Mech. 448, 213 and 243: the moderate-Re
    form ``F_KH = F0(phi) + F3(phi) Re / 2`` (``Re / 2`` is their radius-based Reynolds
    number), with ``F0 = (1 + 3 sqrt(phi/2) + 135/64 phi ln phi + 16.14 phi) / (1 +
    0.681 phi - 8.48 phi^2 + 8.16 phi^3)`` for ``phi < 0.4``, ``10 phi / eps^3`` above,
    and ``F3 = 0.0673 + 0.212 phi + 0.0232 / eps^5``. Their ``F`` is the total force
    (with the pressure-gradient part) per ``3 pi mu d U``, so ``F = eps F_KH``. This is
    the unblended form: no low-Re ``F1 Re^2`` branch and no blending with a dilute law
    (the variant of Benyahia, Syamlal and O'Brien 2006 differs in both).

    ======  =====  ========
    Re      eps    F
    ======  =====  ========
    1       0.4    37.99202
    10      0.6    12.46247
    100     0.8    11.39288
    100     0.9    8.291429
    400     0.5    111.5700
    20      0.99   2.184903
    ======  =====  ========
    """

    class Config(PluginConfig):
        type: Literal["koch_hill"] = "koch_hill"

    summary = "Koch and Hill (2001), unblended moderate-Re form"
    kernel = k.koch_hill_kernel


class Tenneti(DragLaw):
    """Tenneti, Garg and Subramaniam (2011), Int. J. Multiphase Flow 37, 1072, Eqs
    (18)-(21), fitted to particle-resolved simulations of fixed random arrays for
    ``Re <= 300`` and ``phi <= 0.5``: ``F_TGS = (1 + 0.15 Re^0.687) / eps^3 + 5.81 phi /
    eps^3 + 0.48 phi^(1/3) / eps^4 + phi^3 Re (0.95 + 0.61 phi^3 / eps^2)`` on the
    superficial ``Re``. Their ``F`` is the total fluid force per ``3 pi mu d U`` (the
    pressure-gradient part included), so ``F = eps F_TGS``.

    ======  =====  ========
    Re      eps    F
    ======  =====  ========
    1       0.4    35.45398
    10      0.6    13.30382
    100     0.8    10.08438
    100     0.9    6.724371
    400     0.5    86.83592
    20      0.99   2.384654
    ======  =====  ========
    """

    class Config(PluginConfig):
        type: Literal["tenneti"] = "tenneti"

    summary = "Tenneti, Garg and Subramaniam (2011), particle-resolved fit"
    kernel = k.tenneti_kernel


DRAG_LAWS: tuple[type[DragLaw], ...] = (SchillerNaumann, DiFelice, ErgunWenYu, Beetstra,
                                        KochHill, Tenneti)
