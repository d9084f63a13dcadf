"""Profiles across a bed or a column: solid fraction along the axis and across the radius
(``solid_fraction_profile``), and where across a column's radius chosen particles spend
their time (``radial_occupancy``)::

    analyses:
      - type: solid_fraction_profile        # axial: horizontal slabs of a box or cylinder
        region: {shape: cylinder, center: [0, 0], radius: 0.05, z_min: 0, z_max: 0.2}
        bin_width: 0.005                    # slab thickness [m]
        per_material: true
      - type: solid_fraction_profile        # radial: coaxial annuli of a cylinder
        name: radial_solid_fraction
        region: {shape: cylinder, center: [0, 0], radius: 0.05, z_min: 0.02, z_max: 0.18}
        direction: radial
        bin_width: 0.001                    # annulus width [m], from the wall inward
      - type: radial_occupancy
        region: {center: [0, 0], radius: 0.00475, z_min: 0, z_max: 0.02}   # the column
        bin_width: 1.0e-4                   # [m], from the wall inward
        materials: [fines]

Heights are along z and radii about the cylinder's vertical axis (regions:
:mod:`granflow.geometry.regions`).

**Solid fraction profile** [1]. The region is cut into bins ``B_k``: along z, slabs
``[z_k, z_{k+1})`` of thickness ``bin_width`` from the region's bottom up (the top one
thinner when the height is not a multiple); across the radius (cylinder only), coaxial
annuli ``r_k <= r < r_{k+1}`` of width ``bin_width`` from the wall inward (the innermost
one, at the axis or the ``inner_radius``, thinner). Per bin

    phi_k = sum_i w_i |S_i intersect B_k| / |B_k|

with ``S_i`` the ball of sphere i and ``|S_i intersect B_k|`` its volume inside the bin,
computed exactly, not by centres (:mod:`granflow_analyses.volumes`: the sphere-slab
volume for a box's slabs, the height integral of the exact disc-circle lens areas for a
cylinder's slabs and for sphere-annulus shells); ``|B_k|`` is the bin's volume
(``pi (r_{k+1}^2 - r_k^2) h`` for an annulus of height ``h``). ``w_i`` as for
``solid_fraction``: 1 (``volume: sphere``) or ``m_i / (rho_i (4/3) pi R_i^3)`` (``volume:
mass``, default: the solid a member of a rigid body or a lattice fill stands for). With
``per_material`` also each material's ``phi_k`` (they sum to ``phi_k``). Radial bins are
ordered from the wall inward; ``wall_distance_lower`` / ``_upper`` (``R - r``, [m]) and
``r_lower`` / ``r_upper`` [m] say where each lies (axial: ``z_lower`` / ``z_upper``).

**Radial occupancy** [1] (Yang, Yang & Ding 2008, Fig. 6: "the occupancy is defined as
the time ratio of fine particles spending in an annular voxel to the total time that the
particles spend in the column"). The column (a cylinder region of radius ``R_c``) is cut
into annuli by wall distance ``s = R_c - r`` in steps of ``bin_width`` from the wall
inward. Each record counts the chosen particles (``materials``, default all) whose centre
lies in the column, ``N``, and in each annulus, ``N_k`` (centres: the followed particles
are the fines, much smaller than the annuli); ``fraction_k = N_k / N`` (NaN when the
column holds none of them). On an even schedule (``when: {kind: every, ...}``, or the
frames) each record stands for the same time, so the seed's occupancy over a run is

    occupancy_k = sum_t N_k(t) / sum_t N(t)

``ds.count.sum("time") / ds.particles.sum("time")`` of the group; the records carry the
counts rather than a running sum so that a resumed run and ``granflow analyse`` give the
same records as an uninterrupted run. The horizontal axis of the seed's figure is
``wall_distance / d_p`` with ``d_p`` the packed particles' diameter.

Both read only positions, radii, masses and materials, so they also run on a written
trajectory (``granflow analyse``).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from granflow.geometry.regions import BoxRegion, CylinderRegion
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)
from granflow.plugin.fields import Positive

from .solid_volume import SolidVolumeRule, sphere_weights
from .tracking import material_lookup
from .void_fraction import slab_edges, solid_volumes
from .volumes import GAUSS_T, GAUSS_W, cylinder_volumes

_NAME = r"^[A-Za-z][A-Za-z0-9_.-]*$"

#: the regions a profile cuts into bins
ProfileRegion = Annotated[BoxRegion | CylinderRegion, Field(discriminator="shape")]


# ----------------------------------------------------------------------------- functions


def annulus_edges(radius: float, inner_radius: float, width: float) -> np.ndarray:
    """Wall distances ``R - r`` [m] of the annuli's boundaries, from the wall (0) inward by
    ``width`` to ``radius - inner_radius`` (the innermost annulus thinner)."""
    return slab_edges(0.0, radius - inner_radius, width)


def cylinder_bin_volumes(position: np.ndarray, radius: np.ndarray, weight: np.ndarray,
                         group: np.ndarray, n_groups: int, region: CylinderRegion,
                         r_edges: np.ndarray | None = None,
                         z_edges: np.ndarray | None = None) -> np.ndarray:
    """Solid volume [m^3] per bin (rows) and group (columns) of a cylinder region: bins
    are annuli between the radii ``r_edges`` (ascending, over the region's height) or
    slabs between the heights ``z_edges`` (over the region's annulus); exact sphere
    volumes (:func:`granflow_analyses.volumes.cylinder_volumes`)."""
    position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
    radius = np.ascontiguousarray(radius, dtype=np.float64).reshape(-1)
    cx, cy = (float(c) for c in region.center)
    # only the spheres that can reach the region
    lo, hi = region.bounds()
    near = np.all((position + radius[:, None] > lo) & (position - radius[:, None] < hi),
                  axis=1)
    pos, rad = np.ascontiguousarray(position[near]), np.ascontiguousarray(radius[near])
    w, g = weight[near], np.asarray(group)[near]
    if r_edges is not None:
        # each annulus as the difference of the cylinders of its two radii: a sphere is
        # integrated once per boundary it crosses, not once per annulus it reaches
        below = np.zeros(len(rad))
        out = np.zeros((len(r_edges) - 1, n_groups))
        for k, r in enumerate(r_edges):
            inside = (cylinder_volumes(pos, rad, cx, cy, float(r), 0.0, region.z_min,
                                       region.z_max, GAUSS_T, GAUSS_W) if r > 0.0
                      else np.zeros(len(rad)))
            if k:
                shell = np.maximum(inside - below, 0.0)   # per sphere: no cancellation
                out[k - 1] = np.bincount(g, weights=w * shell, minlength=n_groups)
            below = inside
        return out
    assert z_edges is not None
    out = np.zeros((len(z_edges) - 1, n_groups))
    for k in range(len(z_edges) - 1):
        v = cylinder_volumes(pos, rad, cx, cy, region.radius, region.inner_radius,
                             float(z_edges[k]), float(z_edges[k + 1]), GAUSS_T, GAUSS_W)
        out[k] = np.bincount(g, weights=w * v, minlength=n_groups)
    return out


# ----------------------------------------------------------------------------- analyses


class SolidFractionProfile(Analysis):
    summary = ("solid fraction in slabs along z or annuli across the radius, by material "
               "(exact sphere volumes)")

    class Config(AnalysisConfig):
        type: Literal["solid_fraction_profile"] = "solid_fraction_profile"
        region: ProfileRegion = Field(description="the region cut into bins: a box (axial "
                                      "only) or a cylinder [m]")
        direction: Literal["axial", "radial"] = Field(
            "axial", description="axial: horizontal slabs from the bottom up; radial: "
            "coaxial annuli of a cylinder from the wall inward")
        bin_width: Positive = Field(description="slab thickness or annulus width [m], > 0; "
                                    "the last bin (top slab, innermost annulus) may be "
                                    "thinner")
        per_material: bool = Field(False, description="also each material's solid fraction")
        volume: SolidVolumeRule = "mass"
        name: str = Field("solid_fraction_profile", pattern=_NAME,
                          description="output group (several profiles need several names)")

        @model_validator(mode="after")
        def _radial_needs_cylinder(self) -> SolidFractionProfile.Config:
            if self.direction == "radial" and not isinstance(self.region, CylinderRegion):
                raise ValueError(f"direction: radial needs a cylinder region (shape: "
                                 f"cylinder); got shape {self.region.shape!r}")
            return self

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        region = config.region
        if config.direction == "radial":
            self.wall_distance = annulus_edges(region.radius, region.inner_radius,
                                               config.bin_width)
            r = region.radius - self.wall_distance          # descending radii
            self.r_edges = np.ascontiguousarray(r[::-1])      # ascending, for the volumes
            self.bin_volume = (np.pi * (r[:-1] ** 2 - r[1:] ** 2)
                               * (region.z_max - region.z_min))
        else:
            lo, hi = region.bounds()
            self.z_edges = slab_edges(float(lo[2]), float(hi[2]), config.bin_width)
            area = (float(hi[0] - lo[0]) * float(hi[1] - lo[1])
                    if isinstance(region, BoxRegion)
                    else np.pi * (region.radius**2 - region.inner_radius**2))
            self.bin_volume = area * np.diff(self.z_edges)

    def profile(self, view: ParticleView) -> np.ndarray:
        """Solid fraction per bin and material, (bins, materials)."""
        cfg = self.config
        nm = len(view.material_names)
        mat = np.asarray(view.material, dtype=np.int64)
        weight = sphere_weights(view, cfg.volume)
        region = cfg.region
        if cfg.direction == "radial":
            v = cylinder_bin_volumes(view.position, view.radius, weight, mat, nm, region,
                                     r_edges=self.r_edges)[::-1]  # from the wall inward
        elif isinstance(region, BoxRegion):
            lo, hi = region.bounds()
            v = solid_volumes(view.position, view.radius, lo, hi, self.z_edges,
                              weight * (4.0 / 3.0 * np.pi * np.asarray(view.radius) ** 3),
                              mat, nm)
        else:
            v = cylinder_bin_volumes(view.position, view.radius, weight, mat, nm, region,
                                     z_edges=self.z_edges)
        return v / self.bin_volume[:, None]

    def declare(self, view: ParticleView) -> OutputDeclaration:
        cfg = self.config
        if cfg.direction == "radial":
            dim = "annulus"
            s = self.wall_distance
            r = cfg.region.radius - s
            static: dict[str, Any] = {"wall_distance_lower": s[:-1],
                                      "wall_distance_upper": s[1:],
                                      "r_lower": r[1:], "r_upper": r[:-1]}
            variables = [
                OutputVariable("wall_distance_lower", (dim,), "m",
                               "distance of the annulus' outer boundary from the wall"),
                OutputVariable("wall_distance_upper", (dim,), "m",
                               "distance of the annulus' inner boundary from the wall"),
                OutputVariable("r_lower", (dim,), "m", "inner radius of the annulus"),
                OutputVariable("r_upper", (dim,), "m", "outer radius of the annulus")]
        else:
            dim = "slab"
            static = {"z_lower": self.z_edges[:-1], "z_upper": self.z_edges[1:]}
            variables = [OutputVariable("z_lower", (dim,), "m", "lower height of the slab"),
                         OutputVariable("z_upper", (dim,), "m", "upper height of the slab")]
        n_bins = len(self.bin_volume)
        variables.append(OutputVariable("solid_fraction", ("time", dim), "1",
                                        f"solid volume in the {dim} over its volume"))
        dims = [OutputDimension(dim, n_bins)]
        if cfg.per_material:
            dims.append(OutputDimension("material", len(view.material_names)))
            variables += [
                OutputVariable("material_name", ("material",), "1", "material name", "str"),
                OutputVariable("solid_fraction_by_material", ("time", dim, "material"),
                               "1", f"solid volume of the material in the {dim} over its "
                               "volume")]
            static["material_name"] = list(view.material_names)
        return OutputDeclaration(variables=variables, dimensions=dims, static=static)

    def compute(self, view: ParticleView) -> dict[str, Any]:
        by = self.profile(view)
        out: dict[str, Any] = {"solid_fraction": by.sum(axis=1)}
        if self.config.per_material:
            out["solid_fraction_by_material"] = by
        return out


class RadialOccupancy(Analysis):
    summary = ("where across a column's radius chosen particles are: counts per annulus "
               "by wall distance (Yang et al. 2008 radial occupancy)")

    class Config(AnalysisConfig):
        type: Literal["radial_occupancy"] = "radial_occupancy"
        region: CylinderRegion = Field(description="the column: a vertical cylinder [m] "
                                       "(shape: cylinder may be left out)")
        bin_width: Positive = Field(description="annulus width [m], > 0, from the wall "
                                    "inward; the innermost may be thinner")
        materials: list[str] | None = Field(None, min_length=1, description="the materials "
                                            "followed (default: every material)")
        name: str = Field("radial_occupancy", pattern=_NAME,
                          description="output group (several need several names)")

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        region = config.region
        self.edges = annulus_edges(region.radius, region.inner_radius, config.bin_width)
        self.selected: np.ndarray | None = None

    def attach(self, sim: Any) -> None:
        material_lookup(self.config.materials, list(sim.materials.names),
                        "analyses: radial_occupancy.materials")

    def counts(self, view: ParticleView) -> tuple[np.ndarray, int]:
        """Followed particles with their centre in each annulus (from the wall inward), and
        in the column."""
        region = self.config.region
        pos = np.asarray(view.position, dtype=np.float64).reshape(-1, 3)
        inside = region.contains_centre(pos)
        if self.selected is not None:
            inside &= np.isin(np.asarray(view.material), self.selected)
        rho = np.hypot(pos[inside, 0] - region.center[0], pos[inside, 1] - region.center[1])
        s = region.radius - rho
        k = np.clip(np.searchsorted(self.edges, s, side="right") - 1, 0, len(self.edges) - 2)
        return np.bincount(k, minlength=len(self.edges) - 1), int(inside.sum())

    def declare(self, view: ParticleView) -> OutputDeclaration:
        self.selected = material_lookup(self.config.materials, view.material_names,
                                        "analyses: radial_occupancy.materials")
        s = self.edges
        r = self.config.region.radius - s
        a, ta = ("annulus",), ("time", "annulus")
        return OutputDeclaration(
            variables=[
                OutputVariable("wall_distance_lower", a, "m",
                               "distance of the annulus' outer boundary from the wall"),
                OutputVariable("wall_distance_upper", a, "m",
                               "distance of the annulus' inner boundary from the wall"),
                OutputVariable("r_lower", a, "m", "inner radius of the annulus"),
                OutputVariable("r_upper", a, "m", "outer radius of the annulus"),
                OutputVariable("count", ta, "1", "followed particles with their centre in "
                               "the annulus", "i8"),
                OutputVariable("particles", ("time",), "1", "followed particles with their "
                               "centre in the column", "i8"),
                OutputVariable("fraction", ta, "1", "share of the followed particles in the "
                               "column that are in the annulus")],
            dimensions=[OutputDimension("annulus", len(s) - 1)],
            static={"wall_distance_lower": s[:-1], "wall_distance_upper": s[1:],
                    "r_lower": r[1:], "r_upper": r[:-1]})

    def compute(self, view: ParticleView) -> dict[str, Any]:
        count, total = self.counts(view)
        fraction = count / total if total else np.full(len(count), math.nan)
        return {"count": count, "particles": total, "fraction": fraction}
