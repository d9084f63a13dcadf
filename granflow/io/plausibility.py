"""Values that are almost surely a unit mistake, and output cadences that cost a run.

Nothing here refuses a study for an unusual value: a density of 2.5 is valid input that
no granular solid has (it is 2.5 g/cm^3 written without the factor 1000), so it gets a
warning naming the field, the value and the unit it looks like. A study that means such a
value (density scaling, a very soft model material) lists its dotted path in the
study-level ``accept_unusual`` (e.g. ``[materials.glass.density, particles[0].radius]``;
a path also accepts everything below it, ``materials.glass`` every field of glass).

Three entry points:

* :func:`unusual_material_values` (study model only) runs at load time
  (:func:`granflow.io.study.load_study` stores its lines in ``LoadedStudy.warnings``);
* :func:`unusual_values` (radii of the particles built and planned) runs in the
  simulation setup once the insertions have made their particles;
* :func:`output_cadence` (the time step and the output interval in steps) runs in the
  simulation setup once the time step is known; it refuses ``output.every`` < ``dt``.

Each returns ``warning: path: ...`` lines for ``Simulation.messages``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

# The ranges: what real granular solids span (EDEM's and the handbooks' material data),
# with a margin, so that a value outside them is a unit slip far more often than a
# material.
#
# Particle (solid) density [kg/m^3]: the lightest granular solids modelled are porous
# ones such as expanded perlite or aerogel granules (~100); the densest solid, osmium, is
# 22,590. Below 100 sits every density written in g/cm^3 (plastics 0.9-2.2, glass 2.5,
# steel 7.8, tungsten 19.3). Polystyrene foam beads (~20) and density scaling (raising
# the density to raise the time step in quasi-static runs) are deliberate: accept_unusual.
DENSITY_RANGE = (100.0, 25_000.0)
# Young's modulus [Pa]: the softest particles modelled are hydrogel beads (~1e4); the
# stiffest solid, diamond, has 1.05-1.2e12. Below 1e4 sits every modulus written in GPa
# (70 for aluminium, 210 for steel) and most written in MPa. Stiffness reduced for speed
# (Lommen et al. 2014) rarely goes below 1e5 and stays inside.
YOUNGS_MODULUS_RANGE = (1.0e4, 1.3e12)
# Particle radius [m]: from fine powders (~1 um; below that van der Waals forces and
# Brownian motion make it no longer a granular material) to boulders of rock fill and
# rockfall studies (~1 m). Above 1 sits a radius written in mm (5 for a 10 mm bead), far
# below 1e-6 a slip of the exponent (1e-9 for 1e-3).
RADIUS_RANGE = (1.0e-6, 1.0)
# Sliding friction coefficient [-]: measured dry pairs span ~0.04 (PTFE) to ~1.5 (rubber
# on rough surfaces). Above 2 (= tan 63 deg) sits a friction *angle* in degrees.
FRICTION_MAX = 2.0

# Output cost. A frame stores position, velocity and angular velocity, 9 float64 = 72
# bytes a particle (zlib takes ~15 % off random-looking data). Writing one costs a fixed
# ~16 ms (measured: the two-sphere study over 10,000 steps took 166 s with a frame every
# step, 2.7 s with one every 100, on a shared 2-core machine) plus ~1.5 us a particle
# (granflow/io/output.py: 26-42 ms for 20,000 particles); a step costs ~0.1 ms plus
# ~0.11 us a particle-step (P1, one thread). So a frame costs ~10-150 steps.
BYTES_PER_PARTICLE_FRAME = 72
FRAME_SECONDS = (16e-3, 1.5e-6)       # fixed, per particle
STEP_SECONDS = (1e-4, 1.1e-7)         # fixed, per particle
#: writing that takes less than this [s] is not worth a warning whatever its cadence
WRITE_SECONDS_CHEAP = 10.0
#: an output file larger than this is worth a warning [bytes]
FILE_SIZE_WARN = 20e9


def parse_path(text: str) -> tuple[str | int, ...]:
    """``particles[0].radius`` or ``particles.0.radius`` -> ("particles", 0, "radius")."""
    parts: list[str | int] = []
    for part in str(text).replace("[", ".").replace("]", "").split("."):
        if part == "":
            continue
        parts.append(int(part) if part.isdigit() else part)
    return tuple(parts)


def format_path(parts: Iterable[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + str(p)
    return out


def _accepted(study: Any) -> list[tuple[str | int, ...]]:
    return [parse_path(p) for p in (getattr(study, "accept_unusual", None) or [])]


def is_accepted(study: Any, path: str) -> bool:
    """Whether ``path`` or a path above it is listed in the study's accept_unusual."""
    want = parse_path(path)
    return any(want[: len(a)] == a for a in _accepted(study))


def check_accept_paths(data: Mapping[str, Any]) -> list[str]:
    """Problems with the entries of ``accept_unusual`` in the raw study ``data``: each
    must name an entry of the study (its last part may be ``radius``, which the
    insertions may give through ``size:`` instead of a ``radius`` key)."""
    entries = data.get("accept_unusual") or []
    if not isinstance(entries, list):
        return []  # the model says what is wrong with it
    problems = []
    for k, entry in enumerate(entries):
        if not isinstance(entry, str):
            continue
        parts = parse_path(entry)
        node: Any = data
        missing = None
        for depth, p in enumerate(parts):
            last = depth == len(parts) - 1
            if isinstance(node, dict) and p in node:
                node = node[p]
            elif isinstance(node, list) and isinstance(p, int) and p < len(node):
                node = node[p]
            elif last and p == "radius" and isinstance(node, dict):
                break
            else:
                missing = format_path(parts[: depth + 1])
                break
        if not parts or missing is not None:
            problems.append(
                f"accept_unusual[{k}]: {entry!r} names no entry of the study"
                + (f" ({missing} does not exist)" if parts else "")
                + "; give dotted paths such as materials.glass.density or "
                "particles[0].radius")
    return problems


def _g(x: float) -> str:
    return f"{x:.4g}"


def _line(study: Any, path: str, text: str) -> list[str]:
    if is_accepted(study, path):
        return []
    return [f"warning: {path}: {text}; if it is meant, add {path} to accept_unusual"]


def _range_warning(study: Any, path: str, value: float, bounds: tuple[float, float],
                   below: Callable[[float, float, float], str],
                   above: Callable[[float, float, float], str]) -> list[str]:
    """One line when ``value`` is outside ``bounds``: the text of ``below`` or ``above``
    (called with the value and the bounds)."""
    lo, hi = bounds
    if lo <= value <= hi:
        return []
    return _line(study, path, (below if value < lo else above)(value, lo, hi))


def density_warning(study: Any, path: str, value: float) -> list[str]:
    return _range_warning(
        study, path, value, DENSITY_RANGE,
        lambda v, lo, hi: (f"{_g(v)} kg/m^3 is below any granular solid ({_g(lo)}-"
                           f"{hi:,.0f} kg/m^3); in g/cm^3 it would be {_g(1000.0 * v)} "
                           f"kg/m^3"),
        lambda v, lo, hi: (f"{_g(v)} kg/m^3 is above any solid (osmium, the densest, has "
                           f"22,590 kg/m^3; range {_g(lo)}-{hi:,.0f}); a density scaled up "
                           f"on purpose?"))


def modulus_warning(study: Any, path: str, value: float) -> list[str]:
    return _range_warning(
        study, path, value, YOUNGS_MODULUS_RANGE,
        lambda v, lo, hi: (f"{_g(v)} Pa is softer than any granular material ({_g(lo)}-"
                           f"{_g(hi)} Pa); in GPa it would be {_g(1e9 * v)} Pa, in MPa "
                           f"{_g(1e6 * v)} Pa"),
        lambda v, lo, hi: f"{_g(v)} Pa is stiffer than diamond (1.2e12 Pa; range "
                          f"{_g(lo)}-{_g(hi)} Pa)")


def radius_warning(study: Any, path: str, values: np.ndarray) -> list[str]:
    """One line for the radii of one source that fall outside RADIUS_RANGE."""
    r = np.asarray(values, dtype=np.float64).ravel()
    r = r[np.isfinite(r)]
    lo, hi = RADIUS_RANGE
    bad = r[(r < lo) | (r > hi)]
    if bad.size == 0:
        return []
    value = float(bad.max()) if bad.max() > hi else float(bad.min())
    count = (f"{bad.size} of {r.size} radii" if r.size > 1 else "radius")
    if value > hi:
        guess = (f"in mm it would be {_g(value / 1e3)} m" if value < 1e3
                 else f"in um it would be {_g(value * 1e-6)} m")
        text = (f"{count} outside {_g(lo)}-{_g(hi)} m, e.g. {_g(value)} m, larger than "
                f"any granular particle; {guess}")
    else:
        text = (f"{count} outside {_g(lo)}-{_g(hi)} m, e.g. {_g(value)} m, smaller than "
                f"any granular particle (fine powders start at ~1 um)")
    return _line(study, f"{path}.radius", text)


def friction_warning(study: Any, path: str, value: float | None) -> list[str]:
    if value is None or not value > FRICTION_MAX:
        return []
    text = (f"a sliding friction coefficient of {_g(value)} is far above measured ones "
            f"(~0.04-1.5); a friction angle in degrees? The coefficient is tan(angle)")
    if value < 90.0:
        text += f": tan({_g(value)} deg) = {_g(math.tan(math.radians(value)))}"
    return _line(study, path, text)


def unusual_material_values(study: Any) -> list[str]:
    """Warnings for material and interaction values outside what granular materials
    have (see the ranges above). Needs only the study model: runs at load time."""
    out: list[str] = []
    for name, mat in (getattr(study, "materials", None) or {}).items():
        out += density_warning(study, f"materials.{name}.density", mat.density)
        out += modulus_warning(study, f"materials.{name}.youngs_modulus", mat.youngs_modulus)
    defaults = getattr(study, "interaction_defaults", None)
    if defaults is not None:
        out += friction_warning(study, "interaction_defaults.friction", defaults.friction)
    for i, pair in enumerate(getattr(study, "interactions", None) or []):
        out += friction_warning(study, f"interactions[{i}].friction", pair.friction)
    return out


def unusual_values(study: Any, radii: Mapping[str, Any] | np.ndarray) -> list[str]:
    """Warnings for particle radii outside RADIUS_RANGE.

    ``radii`` maps where the particles come from in the study (``"particles[0]"``,
    ``"operations[2]"``) to their radii [m]: the particles an insertion built, or the
    smallest and largest radius an operation plans to charge
    (``PlannedParticles.min_radius, max_radius``). A bare array counts as ``particles``.
    The warning names ``<source>.radius``, which is also what accept_unusual takes.
    """
    if not isinstance(radii, Mapping):
        radii = {"particles": radii}
    out: list[str] = []
    for where, values in radii.items():
        out += radius_warning(study, where, np.asarray(values, dtype=np.float64))
    return out


def output_every_problem(every: float | None, dt: float | None) -> str | None:
    """Why ``output.every`` cannot be used with time step ``dt`` (None: it can): an
    interval shorter than one step would write a frame every step."""
    if every is None or dt is None or not (every < dt * (1.0 - 1e-9)):
        return None
    return (f"output.every: {_g(every)} s is shorter than the time step {_g(dt)} s, "
            f"which would write a frame at every step ({_g(1.0 / dt)} frames per simulated "
            f"second); give output.every >= {_g(dt)} s, or output.every_steps: 1 to write "
            f"every step on purpose")


def output_cadence(study: Any, dt: float, total_steps: int, output_every: int,
                   n_particles: int) -> list[str]:
    """Check the output cadence once the time step is known.

    Raises :class:`granflow.io.study.StudyError` for ``output.every`` < ``dt`` (also when
    dt came from ``dt_rayleigh_fraction``). Returns warnings with the cost when frames
    come so often that writing them takes longer than the steps between them, or the file
    grows beyond FILE_SIZE_WARN, and when ``output.every`` is longer than the run.
    ``output_every`` is the interval in steps the simulation uses; ``n_particles`` the
    particles at the start (a run that charges more writes larger frames later).
    """
    from granflow.io.study import StudyError

    out_cfg = getattr(study, "output", None)
    if out_cfg is None:
        return []
    problem = output_every_problem(out_cfg.every, dt)
    if problem:
        raise StudyError(problem)
    frames = total_steps // max(output_every, 1) + 1
    per_second = 1.0 / (output_every * dt)
    n = max(n_particles, 1)
    size = frames * BYTES_PER_PARTICLE_FRAME * n
    writing = frames * (FRAME_SECONDS[0] + FRAME_SECONDS[1] * n)
    stepping = total_steps * (STEP_SECONDS[0] + STEP_SECONDS[1] * n)
    which = "output.every_steps" if out_cfg.every_steps is not None else (
        "output.every" if out_cfg.every is not None else "output")
    lines = []
    cost = (f"{frames:,} frames, {_g(per_second)} per simulated second, about "
            f"{_human_bytes(size)} for {n_particles:,} particles")
    if writing > stepping and writing > WRITE_SECONDS_CHEAP:
        lines.append(
            f"warning: {which}: a frame every {output_every} step(s) ({cost}); writing "
            f"them takes about {_g(writing)} s against about {_g(stepping)} s of stepping "
            f"(a frame costs as much as {_g(writing / frames / (stepping / total_steps))} "
            f"steps); give a longer interval")
    elif size > FILE_SIZE_WARN:
        lines.append(f"warning: {which}: the output will be large ({cost})")
    if out_cfg.every is not None and out_cfg.every_steps is None \
            and out_cfg.every > total_steps * dt * (1.0 + 1e-9):
        lines.append(
            f"warning: output.every: {_g(out_cfg.every)} s is longer than the run "
            f"({_g(total_steps * dt)} s): only the first and the last frame are written")
    return lines


def _human_bytes(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"
