"""Void fraction per height: the ``void_fraction_profile`` analysis::

    analyses:
      - type: void_fraction_profile
        region: {lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.3]}   # a box [m]
        thickness: 0.005       # slab thickness [m]; the top slab may be thinner
        per_material: true     # also each material's solid fraction (default false)
        volume: mass           # or sphere (see below)
        name: void_fraction    # output group (several profiles need several names)

On every state its ``when`` selects (default: the output frames) the box is cut into
horizontal slabs ``[z_j, z_{j+1})`` from its ``lower`` z up (``z_j = z_lower + j t``,
the last one ending at the box's top), and the group ``name`` of the output gets a record
with, per slab ``j``,

    phi_j = sum_i w_i V_i(slab j and the box) / V_j        solid fraction [1]
    epsilon_j = 1 - phi_j                                   void fraction [1]

with ``V_j = (x_1 - x_0)(y_1 - y_0)(z_{j+1} - z_j)`` [m^3] the slab's volume and
``V_i(...)`` the volume of sphere i inside the slab and the box (exact, see
:mod:`granflow_analyses.volumes`); with ``per_material`` also each material's ``phi_j``
along the dimension ``material`` (their sum is ``phi_j``). The slabs' lower and upper
heights ``z_lower``, ``z_upper`` [m] are static variables of the group.

``volume``: which solid a particle stands for, the weight ``w_i``. ``sphere``: the sphere
itself (``w_i = 1``; the sub-spheres of a multi-sphere body overlap, and would be counted
twice where they do); ``mass`` (default): its mass over its material's density, spread
over the heights like the sphere's own volume (``w_i = m_i / (rho_i (4/3) pi R_i^3)``).
For a free sphere the two are the same; for a member of a rigid body it is the member's
share of the union's volume (overlaps counted once); for a lattice fill (Natsui's ore,
and its softening bodies) it is the lattice cube each point stands for, so the solid is
the body and not the pi/6 of it its spheres fill.

Heights are along z (gravity, if any, along -z). In a periodic domain the part of a
sphere outside the box is not counted and its images are not seen: use a box inside the
period. Frozen particles count like any other. It reads only positions, radii, masses and
materials, so it also runs on a written trajectory (``granflow analyse``).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.geometry.regions import BoxRegion
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)
from granflow.io.study import StudyError
from granflow.plugin.fields import Positive

from .solid_volume import SolidVolumeRule, particle_solid_volume, weights_of_volumes
from .volumes import GAUSS_T, GAUSS_W, slab_solid_volumes

#: slab count rounded to an integer when the box height is within this many slab
#: thicknesses of a multiple of it (so 0.3 / 0.005 makes 60 slabs, not 60 and a sliver)
SLAB_ROUNDING = 1e-9


def slab_edges(z_lower: float, z_upper: float, thickness: float) -> np.ndarray:
    """Slab boundaries [m] from ``z_lower`` up by ``thickness``; the top slab ends at
    ``z_upper`` (thinner when the height is not a multiple of the thickness)."""
    if not (z_upper > z_lower and thickness > 0):
        raise ValueError(f"slabs need z_upper > z_lower and thickness > 0; got "
                         f"{z_lower}, {z_upper}, {thickness}")
    n_float = (z_upper - z_lower) / thickness
    n = int(math.floor(n_float + SLAB_ROUNDING))
    if n_float - n > SLAB_ROUNDING:
        n += 1
    edges = z_lower + thickness * np.arange(n + 1, dtype=np.float64)
    edges[-1] = z_upper
    return edges


def solid_volumes(position: np.ndarray, radius: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray, edges: np.ndarray, volume: np.ndarray | None = None,
                  group: np.ndarray | None = None, n_groups: int = 1) -> np.ndarray:
    """Solid volume [m^3] per slab (rows; boundaries ``edges``) and group (columns) of
    spheres inside the box ``lower``..``upper`` (only its x/y extent is used; the
    slabs give the heights). ``volume`` per sphere: the solid it stands for, spread like
    the sphere's volume (default: the sphere's own)."""
    position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
    radius = np.ascontiguousarray(radius, dtype=np.float64).reshape(-1)
    weight = weights_of_volumes(radius, volume)
    grp = (np.zeros(len(radius), np.int64) if group is None
           else np.ascontiguousarray(group, dtype=np.int64))
    return slab_solid_volumes(position, radius, np.ascontiguousarray(weight), grp,
                              int(n_groups), np.asarray(lower, dtype=np.float64),
                              np.asarray(upper, dtype=np.float64),
                              np.ascontiguousarray(edges, dtype=np.float64), GAUSS_T,
                              GAUSS_W)


def slab_volumes(lower: np.ndarray, upper: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Volume of each slab of the box [m^3]."""
    return (float(upper[0] - lower[0]) * float(upper[1] - lower[1])) * np.diff(edges)


def check_vertical_gravity(gravity: np.ndarray, where: str) -> None:
    """Slabs are horizontal: refuse a gravity that does not point to -z (or is zero)."""
    g = np.asarray(gravity, dtype=np.float64)
    if np.linalg.norm(g) > 0 and not (abs(g[0]) + abs(g[1]) <= 1e-12 * abs(g[2])
                                      and g[2] < 0):
        raise StudyError(f"{where}: slabs are horizontal (along z), so gravity must point "
                         f"to -z; got {g.tolist()}")


class VoidFractionProfile(Analysis):
    summary = "solid and void fraction in horizontal slabs of a box (exact sphere volumes)"

    class Config(AnalysisConfig):
        type: Literal["void_fraction_profile"] = "void_fraction_profile"
        region: BoxRegion = Field(description="the box cut into slabs: lower, upper [m] "
                                  "(shape: box may be left out)")
        thickness: Positive = Field(description="slab thickness [m], > 0; the top slab may "
                                    "be thinner")
        per_material: bool = Field(False, description="also each material's solid fraction")
        volume: SolidVolumeRule = "mass"
        name: str = Field("void_fraction", pattern=r"^[A-Za-z][A-Za-z0-9_.-]*$",
                          description="output group (several profiles need several names)")

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        lo, hi = np.array(config.region.lower), np.array(config.region.upper)
        self.lower, self.upper = lo, hi
        self.edges = slab_edges(float(lo[2]), float(hi[2]), config.thickness)
        self.slab_volume = slab_volumes(lo, hi, self.edges)

    def attach(self, sim: Any) -> None:
        check_vertical_gravity(sim.gravity, "analyses: void_fraction_profile")

    def profile(self, view: ParticleView) -> dict[str, np.ndarray]:
        """Solid and void fraction per slab of the state ``view`` (and per material:
        ``by_material``, (slabs, materials))."""
        nm = len(view.material_names)
        mat = np.asarray(view.material)
        volume = particle_solid_volume(view, self.config.volume)
        v = solid_volumes(view.position, view.radius, self.lower, self.upper, self.edges,
                          volume, mat, nm)
        by = v / self.slab_volume[:, None]
        solid = by.sum(axis=1)
        return {"solid_fraction": solid, "void_fraction": 1.0 - solid, "by_material": by}

    def declare(self, view: ParticleView) -> OutputDeclaration:
        check_vertical_gravity(view.gravity, "analyses: void_fraction_profile")
        slab, t_slab = ("slab",), ("time", "slab")
        variables = [
            OutputVariable("z_lower", slab, "m", "lower height of the slab"),
            OutputVariable("z_upper", slab, "m", "upper height of the slab"),
            OutputVariable("solid_fraction", t_slab, "1",
                           "solid volume in the slab over the slab volume"),
            OutputVariable("void_fraction", t_slab, "1",
                           "1 - solid volume in the slab over the slab volume"),
        ]
        static: dict[str, Any] = {"z_lower": self.edges[:-1], "z_upper": self.edges[1:]}
        dims = [OutputDimension("slab", len(self.edges) - 1)]
        if self.config.per_material:
            dims.append(OutputDimension("material", len(view.material_names)))
            variables += [
                OutputVariable("material_name", ("material",), "1", "material name", "str"),
                OutputVariable("solid_fraction_by_material", t_slab + ("material",), "1",
                               "solid volume of the material in the slab over the slab "
                               "volume")]
            static["material_name"] = list(view.material_names)
        return OutputDeclaration(variables=variables, dimensions=dims, static=static)

    def compute(self, view: ParticleView) -> dict[str, Any]:
        p = self.profile(view)
        out: dict[str, Any] = {"solid_fraction": p["solid_fraction"],
                               "void_fraction": p["void_fraction"]}
        if self.config.per_material:
            out["solid_fraction_by_material"] = p["by_material"]
        return out
