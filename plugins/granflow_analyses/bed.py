"""Metrics of a packed bed: bed height, solid fraction, coordination number, wall forces.

The functions are the one definition granflow has of each (``granflow accuracy`` and the
benchmarks use them on granflow's own state and on other codes' output, so the numbers
compare); the analyses record them during a run or on a written trajectory::

    analyses:
      - {type: bed_height}
      - {type: solid_fraction, region: {shape: box, lower: [0.02, 0.02, 0.01],
                                        upper: [0.08, 0.08, 0.05]}}
      - {type: coordination, region: {shape: cylinder, center: [0, 0], radius: 0.04,
                                       z_min: 0.01, z_max: 0.05}}
      - {type: wall_force, walls: [floor]}     # group wall_forces

Notation: sphere i has centre ``x_i`` [m], radius ``r_i`` [m], mass ``m_i`` [kg];
``d`` = the mean diameter; gravity ``g`` [m/s^2], "up" is ``-g / |g|`` (z when there is
none). Heights are along z (gravity along -z).

* **bed height** ``H`` [m]: the particles' lateral extent (of their centres) is cut into
  square columns of side ``column`` (default ``2 d``); ``H`` is the mean over the
  non-empty columns of the highest sphere top ``max(z_i + r_i)`` of the spheres whose
  centre lies in the column, minus the floor height ``z_f`` (default the lowest sphere
  bottom, ``min(z_i - r_i)``).
* **solid fraction** ``phi`` [1] of a region ``Omega`` (box, cylinder or sphere):
  ``phi = sum_i w_i |B_i intersect Omega| / |Omega|``, with ``B_i`` the ball of sphere i
  and its volume inside the region exact (:mod:`granflow_analyses.volumes`), not counted
  by centres; ``w_i = 1`` (``volume: sphere``) or ``m_i / (rho_i (4/3) pi r_i^3)``
  (``volume: mass``: the solid a member of a rigid body or a lattice fill stands for).
  Overlaps between spheres (lenses of order ``delta^2 r``) count twice: a relative
  error below 1e-4 at DEM overlaps.
* **coordination number** ``Z`` [1]: the mean, over the particles whose centre lies in
  the region (default: all), of the number of particles ``j`` each overlaps, ``|x_i -
  x_j| < r_i + r_j`` (overlap > 0), from positions and radii alone (so it runs after the
  fact and on other codes' output); a simple cubic lattice of touching spheres, slightly
  pressed, has ``Z = 6`` inside.
* **wall load** ``L_w`` [N]: the force the particles exert on wall ``w`` (the run's
  ``wall_force``, the sum over its contacts) along gravity, ``L_w = F_w . g / |g|``
  (``F_w . (-z)`` without gravity); on a floor that carries the bed it is the **floor
  force**, and ``L_w / W`` with the particles' weight ``W = |g| sum_i m_i`` the share of
  the weight the wall carries (below 1 where side walls carry part of it by friction).
* **floor force of a simulation** (:func:`floor_normal_force`, for walls such as a box
  whose faces share one wall): the sum over the particle-wall contacts whose wall normal
  lies within 25 degrees of up of the normal force times ``n . up`` [N].
* **Hertz floor force** (:func:`hertz_floor_force`, for codes whose wall forces are not at
  hand): ``sum 4/3 E* sqrt(r_i) delta_i^{3/2}`` [N] over the spheres overlapping the plane
  ``z = z_f`` by ``delta_i = r_i - (z_i - z_f)``.
* **central region** (:func:`central_region`, the region ``granflow accuracy`` measures):
  x and y from the lowest sphere surface ``min(x_i - r_i)`` + margin to the highest
  ``max(x_i + r_i)`` - margin; z from ``z_f`` + margin to ``z_f + H`` - margin; margin
  ``4 d`` by default (shrunk to a quarter of the extent for small beds).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.geometry.regions import BaseRegion, BoxRegion, FillRegion, Region
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)
from granflow.io.study import StudyError
from granflow.plugin.fields import Finite, Positive

from .solid_volume import SolidVolumeRule, particle_solid_volume
from .volumes import volumes_inside

# ----------------------------------------------------------------------------- functions


def bed_height(position: np.ndarray, radius: np.ndarray, floor: float | None = None,
               column: float | None = None) -> float:
    """Bed height [m]: mean over lateral columns of side ``column`` (default 2 mean
    diameters) of the highest sphere top in each, minus ``floor`` (default min(z - r))."""
    position = np.asarray(position, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    if len(radius) == 0:
        return math.nan
    if floor is None:
        floor = float((position[:, 2] - radius).min())
    if column is None:
        column = 4.0 * float(radius.mean())
    xy = position[:, :2]
    lo = xy.min(axis=0)
    extent = xy.max(axis=0) - lo
    n_cols = np.maximum(1, np.round(extent / column).astype(np.int64))
    width = np.where(extent > 0, extent / n_cols, 1.0)
    idx = np.minimum(((xy - lo) / width).astype(np.int64), n_cols - 1)
    flat = idx[:, 0] * n_cols[1] + idx[:, 1]
    top = np.full(int(n_cols.prod()), -np.inf)
    np.maximum.at(top, flat, position[:, 2] + radius)
    return float(top[np.isfinite(top)].mean()) - floor


def central_region(position: np.ndarray, radius: np.ndarray, height: float, floor: float,
                   margin: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) corners [m] of the central region (see the module docstring)."""
    position = np.asarray(position, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    if margin is None:
        margin = 8.0 * float(radius.mean())
    lo = np.empty(3)
    hi = np.empty(3)
    lo[:2] = (position[:, :2] - radius[:, None]).min(axis=0)
    hi[:2] = (position[:, :2] + radius[:, None]).max(axis=0)
    lo[2], hi[2] = floor, floor + height
    margin = min(margin, 0.25 * float((hi - lo).min()))
    return lo + margin, hi - margin


def solid_fraction(position: np.ndarray, radius: np.ndarray, region: BaseRegion,
                   volume: np.ndarray | None = None) -> float:
    """Solid volume inside ``region`` over its volume [1] (exact sphere volumes).
    ``volume`` per sphere: the solid it stands for, spread like the sphere's volume
    (default: the sphere itself)."""
    size = region.volume()
    if not (math.isfinite(size) and size > 0):
        raise ValueError(f"a solid fraction needs a region of finite volume (got a "
                         f"{region.shape} of volume {size})")
    radius = np.asarray(radius, dtype=np.float64).reshape(-1)
    inside = volumes_inside(region, position, radius)
    if volume is not None:
        inside = inside * (np.asarray(volume, dtype=np.float64)
                           / (4.0 / 3.0 * np.pi * radius**3))
    return float(inside.sum()) / size


def box_solid_fraction(position: np.ndarray, radius: np.ndarray, lo: Sequence[float],
                       hi: Sequence[float]) -> float:
    """:func:`solid_fraction` of the box [lo, hi]; NaN for an empty box."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    if not np.all(hi > lo):
        return math.nan
    return solid_fraction(position, radius, BoxRegion(lower=lo.tolist(), upper=hi.tolist()))


def contact_counts(position: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Per particle, the number of particles it overlaps (``|x_i - x_j| < r_i + r_j``).

    Particles are grouped in size classes (radius doubling from the smallest) and each
    pair of classes is searched within the sum of their largest radii, so that fines next
    to coarse particles do not list every fine within a coarse diameter.
    """
    from scipy.spatial import cKDTree

    position = np.asarray(position, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    n = len(position)
    counts = np.zeros(n, np.int64)
    if n < 2:
        return counts
    level = np.floor(np.log2(radius / radius.min())).astype(np.int64)
    classes = [np.flatnonzero(level == v) for v in np.unique(level)]
    trees = [cKDTree(position[c]) for c in classes]
    r_max = [float(radius[c].max()) for c in classes]
    for a in range(len(classes)):
        for b in range(a, len(classes)):
            reach = r_max[a] + r_max[b]
            if a == b:
                pairs = trees[a].query_pairs(reach, output_type="ndarray")
                i, j = classes[a][pairs[:, 0]], classes[a][pairs[:, 1]]
            else:
                near = trees[a].sparse_distance_matrix(trees[b], reach, output_type="ndarray")
                i, j = classes[a][near["i"]], classes[b][near["j"]]
            if len(i) == 0:
                continue
            d = np.linalg.norm(position[i] - position[j], axis=1)
            touching = d < radius[i] + radius[j]
            counts += np.bincount(i[touching], minlength=n)
            counts += np.bincount(j[touching], minlength=n)
    return counts


def coordination(position: np.ndarray, radius: np.ndarray,
                 region: BaseRegion | None = None) -> tuple[float, int]:
    """Mean contact count [1] of the particles whose centre lies in ``region`` (default:
    all; contacts with every particle count) and how many particles that is."""
    position = np.asarray(position, dtype=np.float64).reshape(-1, 3)
    counts = contact_counts(position, radius)
    select = (np.ones(len(counts), bool) if region is None
              else region.contains_centre(position))
    k = int(select.sum())
    return (float(counts[select].mean()) if k else math.nan), k


def bed_metrics(position: np.ndarray, radius: np.ndarray, floor: float | None = None,
                margin: float | None = None) -> dict[str, Any]:
    """Bed height, solid fraction and coordination number of the central region."""
    position = np.asarray(position, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    if floor is None:
        floor = float((position[:, 2] - radius).min())
    height = bed_height(position, radius, floor)
    lo, hi = central_region(position, radius, height, floor, margin)
    in_region = np.all((position >= lo) & (position <= hi), axis=1)
    counts = contact_counts(position, radius)
    return {
        "bed_height": height,
        "solid_fraction": box_solid_fraction(position, radius, lo, hi),
        "coordination": float(counts[in_region].mean()) if in_region.any() else math.nan,
        "region_lo": lo.tolist(),
        "region_hi": hi.tolist(),
        "particles_in_region": int(in_region.sum()),
    }


def up_direction(gravity: np.ndarray) -> np.ndarray:
    """``-g / |g|``; z without gravity."""
    g = np.asarray(gravity, dtype=np.float64)
    norm = float(np.linalg.norm(g))
    return -g / norm if norm > 0 else np.array([0.0, 0.0, 1.0])


def wall_loads(wall_force: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """Per wall, the force the particles exert on it along gravity [N] (``F_w . g/|g|``)."""
    return -np.asarray(wall_force, dtype=np.float64).reshape(-1, 3) @ up_direction(gravity)


def floor_normal_force(sim: Any, cone_degrees: float = 25.0) -> float:
    """Vertical force [N] of the particles on the wall faces that face up (this step),
    from the simulation's wall contacts."""
    up = up_direction(sim.gravity)
    wc = sim.wall_contacts
    n = wc.count
    if n == 0:
        return 0.0
    cos = wc.normal[:n] @ up
    sel = cos > math.cos(math.radians(cone_degrees))
    return float((sim.wc_fn[:n][sel] * cos[sel]).sum())


def hertz_floor_force(position: np.ndarray, radius: np.ndarray, youngs_eff: float,
                      floor: float = 0.0) -> float:
    """Elastic Hertz force ``4/3 E* sqrt(r) delta^1.5`` [N] of the spheres overlapping the
    plane z = floor, from positions alone (for codes whose wall forces are not at hand)."""
    delta = np.asarray(radius) - (np.asarray(position)[:, 2] - floor)
    touch = delta > 0
    return float((4.0 / 3.0 * youngs_eff * np.sqrt(np.asarray(radius)[touch])
                  * delta[touch] ** 1.5).sum())


# ----------------------------------------------------------------------------- analyses


def _selected(view: ParticleView, region: BaseRegion | None) -> np.ndarray | slice:
    return slice(None) if region is None else region.contains_centre(view.position)


_NAME = r"^[A-Za-z][A-Za-z0-9_.-]*$"


class BedHeight(Analysis):
    summary = "bed height: mean highest sphere top over lateral columns, above the floor"

    class Config(AnalysisConfig):
        type: Literal["bed_height"] = "bed_height"
        floor: Finite | None = Field(None, description="floor height [m] (default: the "
                                     "lowest sphere bottom of each state)")
        column: Positive | None = Field(None, description="side of the lateral columns "
                                        "[m], > 0 (default: 2 mean diameters)")
        region: Region | None = Field(None, description="only the particles whose centre "
                                      "lies in this region (default: all)")
        name: str | None = Field(None, pattern=_NAME, description="output group (default: "
                                 "bed_height)")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        return OutputDeclaration(variables=[
            OutputVariable("bed_height", ("time",), "m",
                           "mean highest sphere top over lateral columns above the floor"),
            OutputVariable("floor", ("time",), "m", "floor height the bed height is "
                           "measured from")])

    def compute(self, view: ParticleView) -> dict[str, Any]:
        sel = _selected(view, self.config.region)
        pos, rad = view.position[sel], view.radius[sel]
        if len(rad) == 0:
            return {"bed_height": math.nan, "floor": self.config.floor}
        floor = (float((pos[:, 2] - rad).min()) if self.config.floor is None
                 else self.config.floor)
        return {"bed_height": bed_height(pos, rad, floor, self.config.column),
                "floor": floor}


class SolidFraction(Analysis):
    summary = "solid fraction of a region (exact sphere volumes inside it)"

    class Config(AnalysisConfig):
        type: Literal["solid_fraction"] = "solid_fraction"
        region: FillRegion = Field(description="the region measured: box, cylinder or "
                                   "sphere [m]")
        volume: SolidVolumeRule = "mass"
        name: str | None = Field(None, pattern=_NAME, description="output group (default: "
                                 "solid_fraction)")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        return OutputDeclaration(variables=[
            OutputVariable("solid_fraction", ("time",), "1",
                           "solid volume in the region over the region's volume"),
            OutputVariable("solid_volume", ("time",), "m3", "solid volume in the region")])

    def compute(self, view: ParticleView) -> dict[str, Any]:
        region = self.config.region
        volume = particle_solid_volume(view, self.config.volume)
        phi = solid_fraction(view.position, view.radius, region, volume)
        return {"solid_fraction": phi, "solid_volume": phi * region.volume()}


class Coordination(Analysis):
    summary = "mean number of contacts per particle (overlap > 0, from positions)"

    class Config(AnalysisConfig):
        type: Literal["coordination"] = "coordination"
        region: Region | None = Field(None, description="average over the particles whose "
                                      "centre lies in this region (default: all)")
        name: str | None = Field(None, pattern=_NAME, description="output group (default: "
                                 "coordination)")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        return OutputDeclaration(variables=[
            OutputVariable("coordination", ("time",), "1",
                           "mean number of overlapping particles per particle"),
            OutputVariable("particles", ("time",), "1", "particles averaged over", "i8")])

    def compute(self, view: ParticleView) -> dict[str, Any]:
        z, k = coordination(view.position, view.radius, self.config.region)
        return {"coordination": z, "particles": k}


class WallForce(Analysis):
    summary = "force of the particles on walls, and its component along gravity (load)"

    class Config(AnalysisConfig):
        type: Literal["wall_force"] = "wall_force"
        walls: list[str] | None = Field(None, min_length=1, description="names of the walls "
                                        "(default: every wall)")
        name: str = Field("wall_forces", pattern=_NAME, description="output group (not "
                          "wall_force: the frames' variable has that name)")

    def _indices(self, names: Sequence[str], where: str) -> list[int]:
        asked = self.config.walls
        if asked is None:
            if not names:
                raise StudyError(f"{where}: wall_force needs walls; the study has none")
            return list(range(len(names)))
        unknown = [w for w in asked if w not in names]
        if unknown:
            raise StudyError(f"{where}.walls: no wall named {unknown[0]!r}; the walls are "
                             f"{list(names)}")
        return [list(names).index(w) for w in asked]

    def attach(self, sim: Any) -> None:
        self._indices([w.name for w in sim.walls], "analyses: wall_force")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        self.index = self._indices(view.wall_names, "analyses: wall_force")
        names = [view.wall_names[i] for i in self.index]
        w = ("walls",)
        return OutputDeclaration(
            variables=[
                OutputVariable("wall_name", w, "1", "wall name", "str"),
                OutputVariable("force", ("time", "walls", "spatial"), "N",
                               "force of the particles on the wall"),
                OutputVariable("load", ("time", "walls"), "N",
                               "force of the particles on the wall along gravity"),
                OutputVariable("weight", ("time",), "N", "weight of the particles")],
            dimensions=[OutputDimension("walls", len(names))],
            static={"wall_name": names})

    def compute(self, view: ParticleView) -> dict[str, Any]:
        if view.wall_force is None:
            force = np.full((len(self.index), 3), np.nan)
        else:
            force = np.asarray(view.wall_force, dtype=np.float64).reshape(-1, 3)[self.index]
        return {"force": force, "load": wall_loads(force, view.gravity),
                "weight": float(np.sum(view.mass)) * float(np.linalg.norm(view.gravity))}
