"""Calibrating the normal damping so a clamped contact gives the requested restitution.

Why calibrate
-------------
Both built-in laws add a viscous term to an elastic normal force and clamp the sum at
zero, because a contact between dry grains never pulls. The textbook damping ratio
``beta = -ln e / sqrt(ln^2 e + pi^2)`` is exact only for the *unclamped* linear
oscillator: near the end of a damped contact the viscous term outweighs the spring and
the unclamped force turns attractive. Clamping removes that attractive impulse, so the
grains separate earlier and faster than the textbook assumes and the restitution
obtained is higher than the one asked for (e = 0.1 asked gives 0.253 for both laws,
e = 0.5 gives 0.550).

Method
------
For both laws the obtained restitution is independent of impact speed, masses, radii
and stiffness; it depends only on one dimensionless damping coefficient ``c``.
Scaling the overlap by ``L`` and time by ``T`` with ``L / T = v0`` (the impact speed)
turns the equation of motion of the overlap into

* Hertz (``Fn = kn d^{3/2} + 2 sqrt(5/6) beta sqrt(Sn m*) d'``, ``Sn = 3/2 kn d^{1/2}``,
  ``T = (m* / (kn v0^{1/2}))^{2/5}``)::

      x'' = -max(0, x^{3/2} + c x^{1/4} x'),    c = sqrt(5) beta

* linear spring-dashpot (``Fn = kn d + 2 zeta sqrt(kn m*) d'``, ``T = sqrt(m*/kn)``)::

      x'' = -max(0, x + c x'),                   c = 2 zeta

with ``x(0) = 0, x'(0) = 1``. We integrate this ODE (scipy ``solve_ivp``, DOP853,
rtol 1e-12) until the clamped force first vanishes. From then on the force stays zero
(the grains fly apart at constant speed while the overlap, still positive, shrinks), so
the rebound speed is ``-x'`` at that instant and equals the obtained restitution.
The obtained restitution falls monotonically from 1 at ``c = 0``; ``brentq`` finds the
``c`` that gives the requested ``e`` (to 1e-12 in ``c``). Results are cached per ``e``
(``functools.lru_cache``) and kept between processes in a file beside the contact laws'
generated kernels (:class:`_Store`): a run that asks for a restitution calibrated before
imports neither scipy.integrate nor scipy.optimize, nor integrates.

Two checks of the integration (both in the tests): the clamped linear oscillator has the
closed form ``e = exp(-zeta t_r)`` with ``omega t_r = atan2(2 zeta omega, 2 zeta^2 - 1)``,
``omega = sqrt(1 - zeta^2)`` (Schwager and Poeschel 2007; ``atanh`` for ``zeta > 1``);
and the Hertz equation maps exactly onto the linear one: with ``X = 2/sqrt(5) x^{5/4}``
its phase-plane equation ``dv/dX = -(X + 2 beta v) / v`` is the linear one with
``zeta = beta`` (that is what the ``2 sqrt(5/6)`` prefactor does), so the calibrated
Hertz ``beta(e)`` equals the calibrated linear ``zeta(e)``.

The same integration gives the nondimensional contact duration (time with a nonzero
force) and the largest overlap of a damped collision, which :meth:`contact_time` and
:meth:`max_overlap` of the laws use when ``e < 1``; with ``e = 1`` they use the closed
forms. ``e = 1`` gives exactly zero damping.

Time-step error
---------------
The calibration is exact for the continuous equations (to about 1e-11 in e). A
velocity-Verlet run adds an O(dt) error: the dashpot sees the half-step velocity, and
the contact starts somewhere inside a step (for the linear law the force jumps at first
touch). Measured on head-on collisions over all positions of the first touch within a
step, relative error of the obtained e with dt a fraction of the contact time (the
laws' ``contact_time()``, the duration of the nonzero force):

=========  ==========  ===============  ===============  ===============
law        e           dt = 2 %         dt = 1 %         dt = 0.2 %
=========  ==========  ===============  ===============  ===============
Hertz      0.1         -3.8 .. -1.3 %   -1.8 .. -0.8 %   -0.34 .. -0.20 %
Hertz      0.5         -0.6 .. +0.1 %   -0.3 .. +0.0 %   -0.05 .. -0.01 %
Hertz      0.9         -0.04 .. +0.06%  -0.02 .. +0.02%  < 0.01 %
linear     0.1         -7.8 .. +1.2 %   -3.9 .. +0.6 %   -0.78 .. +0.11 %
linear     0.5         -1.7 .. +1.0 %   -0.9 .. +0.5 %   -0.17 .. +0.09 %
linear     0.9         -0.2 .. +0.2 %   -0.1 .. +0.1 %   -0.02 .. +0.02 %
=========  ==========  ===============  ===============  ===============

so 1 % on e down to 0.1 needs dt <= 0.5 % (Hertz) or 0.2 % (linear) of the contact
time; at the usual 2 % it holds for e >= 0.5 (Hertz) and e >= 0.7 (linear).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np

Model = Literal["hertz", "linear"]

#: tolerances of the nondimensional integration; tight because the root-find
#: differentiates e(c) and the result is reused for every contact of a run
_RTOL = 1e-12
_ATOL = 1e-14


@dataclass(frozen=True)
class NondimensionalCollision:
    """A clamped head-on collision in the scaled variables of the module docstring."""

    #: rebound speed / impact speed: the obtained restitution
    restitution: float
    #: time during which the normal force is nonzero (contact duration)
    contact_time: float
    #: largest overlap
    max_overlap: float
    #: overlap left when the force first vanishes (0 when undamped)
    overlap_at_release: float


def textbook_damping_ratio(e: float) -> float:
    """``-ln e / sqrt(ln^2 e + pi^2)``: exact for an unclamped linear oscillator only."""
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(le * le + math.pi * math.pi)


def _signed_pow(x: float, p: float) -> float:
    return math.copysign(abs(x) ** p, x)


#: the file beside the contact laws' generated kernels that keeps calibrations and
#: collisions between processes (see :class:`_Store`)
STORE_NAME = "restitution_calibrations.json"


class _Store:
    """Calibrations and nondimensional collisions kept between processes.

    Each is a pure function of ``(model, e)`` or ``(model, c)``, this module's code and
    scipy's integrator, so a run that asks for a restitution already calibrated by an
    earlier run reads the numbers (floats written by ``repr``: the same to the bit)
    instead of importing scipy and integrating again (0.6 s of a CLI start). The file
    is keyed by a digest of this module and scipy's version; a missing, unreadable or
    foreign file is ignored and rewritten, and a folder that cannot be written leaves
    the numbers computed in every process, as before."""

    def __init__(self) -> None:
        self._entries: dict[str, Any] | None = None

    @staticmethod
    def path() -> Path:
        from granflow.contact.batch import kernel_dir

        return kernel_dir() / STORE_NAME

    @staticmethod
    @cache
    def key() -> str:
        h = hashlib.sha256(Path(__file__).read_bytes())
        try:
            h.update(importlib.metadata.version("scipy").encode())
        except importlib.metadata.PackageNotFoundError:
            pass
        return h.hexdigest()

    def _load(self) -> dict[str, Any]:
        if self._entries is None:
            self._entries = {}
            try:
                data = json.loads(self.path().read_text())
                if isinstance(data, dict) and data.get("key") == self.key() \
                        and isinstance(data.get("entries"), dict):
                    self._entries = data["entries"]
            except (OSError, ValueError):
                pass
        return self._entries

    def get(self, name: str) -> Any:
        return self._load().get(name)

    def put(self, name: str, value: Any) -> None:
        entries = self._load()
        entries[name] = value
        path = self.path()
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"key": self.key(), "entries": entries}))
            os.replace(tmp, path)  # atomic: a process reading beside this one sees either
        except OSError:
            pass


_store = _Store()


@lru_cache(maxsize=4096)
def solve_collision(model: Model, c: float) -> NondimensionalCollision:
    """Integrate the clamped nondimensional collision with damping coefficient ``c``
    (or read it from the store of an earlier process)."""
    if c < 0.0:
        raise ValueError(f"damping coefficient must be >= 0, got {c}")
    if model not in ("hertz", "linear"):
        raise ValueError(f"unknown model {model!r}")
    name = f"collision {model} {float(c)!r}"
    kept = _store.get(name)
    if isinstance(kept, dict):
        try:
            return NondimensionalCollision(**{k: float(v) for k, v in kept.items()})
        except (TypeError, ValueError):
            pass
    collision = _integrate_collision(model, float(c))
    _store.put(name, dataclasses.asdict(collision))
    return collision


@lru_cache(maxsize=4096)
def _integrate_collision(model: Model, c: float) -> NondimensionalCollision:
    """The integration behind :func:`solve_collision`, without the store: the root-find's
    trial collisions are needed in this process only (a later one reads the calibration
    itself), so they are neither looked up nor written one file rewrite each."""
    hertz = model == "hertz"

    def release(t: float, y: np.ndarray) -> float:
        # sign of the unclamped force (Hertz: divided by x^{1/4} > 0); crossing zero
        # downwards is the release. With c = 0 it is the overlap itself.
        x, v = y
        return (_signed_pow(x, 1.25) if hertz else x) + c * v

    release.terminal = True
    release.direction = -1.0

    def turning(t: float, y: np.ndarray) -> float:
        return y[1]

    turning.direction = -1.0

    def rhs(t: float, y: np.ndarray) -> list[float]:
        x, v = y
        xp = max(x, 0.0)
        if hertz:
            f = xp ** 1.5 + c * xp ** 0.25 * v
        else:
            f = xp + c * v
        return [v, -max(f, 0.0)]

    from scipy.integrate import solve_ivp  # here: 0.12 s of every CLI start otherwise

    # the undamped Hertz contact lasts 3.218, the linear one pi; 20 is ample
    sol = solve_ivp(rhs, (0.0, 20.0 + 20.0 * c), [0.0, 1.0], method="DOP853",
                    events=(release, turning), rtol=_RTOL, atol=_ATOL)
    if sol.status != 1 or len(sol.t_events[0]) == 0:
        raise RuntimeError(f"nondimensional {model} collision with c={c} did not end")
    t_end = float(sol.t_events[0][0])
    x_end, v_end = (float(u) for u in sol.y_events[0][0])
    x_max = float(sol.y_events[1][0][0]) if len(sol.t_events[1]) else 0.0
    return NondimensionalCollision(restitution=-v_end, contact_time=t_end,
                                   max_overlap=x_max, overlap_at_release=max(x_end, 0.0))


def _calibrate(model: Model, e: float) -> float:
    """Dimensionless ``c`` of ``model`` whose clamped collision rebounds with ``e``."""
    e = float(e)
    if not (0.0 < e <= 1.0) or math.isnan(e):
        raise ValueError(f"restitution must be in (0, 1], got {e}")
    if e == 1.0:
        return 0.0
    name = f"calibration {model} {e!r}"
    kept = _store.get(name)
    if isinstance(kept, float):
        return kept
    c = _root_find(model, e)
    _store.put(name, c)
    return c


def _root_find(model: Model, e: float) -> float:
    def miss(c: float) -> float:
        return _integrate_collision(model, c).restitution - e

    hi = 1.0
    while miss(hi) > 0.0:
        hi *= 2.0
        if hi > 1e6:
            raise ValueError(f"restitution {e} too small to calibrate")
    from scipy.optimize import brentq

    return float(brentq(miss, 0.0, hi, xtol=1e-13, rtol=1e-13))


@lru_cache(maxsize=1024)
def hertz_damping_coefficient(e: float) -> float:
    """Calibrated ``beta`` of the Hertz damping ``2 sqrt(5/6) beta sqrt(Sn m*)``."""
    return _calibrate("hertz", e) / math.sqrt(5.0)


@lru_cache(maxsize=1024)
def linear_damping_ratio(e: float) -> float:
    """Calibrated damping ratio ``zeta`` of the linear dashpot ``2 zeta sqrt(kn m*)``."""
    return _calibrate("linear", e) / 2.0


def hertz_collision(e: float) -> NondimensionalCollision:
    """Nondimensional Hertz collision with the damping calibrated for ``e``."""
    return solve_collision("hertz", math.sqrt(5.0) * hertz_damping_coefficient(float(e)))


def linear_collision(e: float) -> NondimensionalCollision:
    """Nondimensional linear collision with the damping calibrated for ``e``."""
    return solve_collision("linear", 2.0 * linear_damping_ratio(float(e)))


def pair_damping(materials: Any, calibrate: Callable[[float], float]) -> np.ndarray:
    """``calibrate(e)`` for every material pair, (n, n); pairs without e stay NaN."""
    n = materials.count
    out = np.full((n, n), np.nan)
    for a in range(n):
        for b in range(n):
            e = float(materials.restitution[a, b])
            if math.isnan(e):
                continue  # undefined pair: the kernel never runs it (missing_pairs)
            try:
                out[a, b] = calibrate(e)
            except ValueError as err:
                raise ValueError(f"material pair {materials.names[a]!r}-"
                                 f"{materials.names[b]!r}: {err}") from None
    return out
