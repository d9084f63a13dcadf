"""Voxel phase map: which material fills each voxel of a grid, and how much::

    analyses:
      - type: voxel_phase_map
        region: {lower: [0, 0, 0], upper: [0.1, 0.1, 0.1]}    # a box [m]
        divisions: [50, 50, 50]      # voxels along x, y, z (voxel size: extent / divisions)
        solid_threshold: 0.5         # a voxel less full than this is void
        when: {kind: every, interval: 0.5}

The box is cut into ``n_x x n_y x n_z`` equal voxels ``V_abc`` (side ``h_x = (x_upper -
x_lower) / n_x`` etc., [m]). Per voxel and material ``m``

    phi_abc,m = sum_{i of material m} w_i |S_i intersect V_abc| / (h_x h_y h_z)     [1]

with ``|S_i intersect V_abc|`` the exact volume of sphere i in the voxel (the
sphere-slab volume of :mod:`granflow_analyses.volumes` over the voxel's rectangle:
exact for a sphere whose horizontal extent lies inside it, to ~1e-13 of the sphere's
volume otherwise) and ``w_i`` as for ``solid_fraction`` (``volume: mass`` by default,
or ``sphere``). Each record has

* ``solid_fraction`` (time, voxel_x, voxel_y, voxel_z) [1]: ``phi_abc = sum_m phi_abc,m``;
* ``phase`` (same dims) : ``-1`` (void) where ``phi_abc < solid_threshold``, else the
  index of the material with the largest ``phi_abc,m`` (ties go to the lower index;
  the attribute ``material_names`` lists them in index order);
* with ``per_material`` (default true) ``solid_fraction_by_material`` (..., material).

Static ``x_center``, ``y_center``, ``z_center`` [m] give the voxel centres, so
``ds.phase.isel(time=-1).sel(z_center=0.05, method="nearest")`` is a horizontal section.
A voxel map of the settled bed is what a voxelised gas solver (the seed of Natsui et al.
2019) starts from: ``phase >= 0`` is its solid. It reads only positions, radii, masses
and materials, so it also runs on a written trajectory. A record holds ``n_x n_y n_z``
values per variable (and as many per material): choose the divisions and the schedule
with the file size in mind.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator

from granflow.geometry.regions import BoxRegion
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)

from .solid_volume import SolidVolumeRule, sphere_weights
from .volumes import GAUSS_T, GAUSS_W
from .voxel_kernels import voxel_solid_volumes

_NAME = r"^[A-Za-z][A-Za-z0-9_.-]*$"
#: the most voxels one map may have (a record is 8 bytes a voxel per variable)
MAX_VOXELS = 10_000_000
VOID = -1


def voxel_volumes(position: np.ndarray, radius: np.ndarray, weight: np.ndarray,
                  group: np.ndarray, n_groups: int, lower: np.ndarray, upper: np.ndarray,
                  divisions: tuple[int, int, int]) -> np.ndarray:
    """Solid volume [m^3] per voxel and group, (n_x, n_y, n_z, n_groups), of the grid of
    ``divisions`` voxels over the box ``lower``..``upper`` (see the module docstring)."""
    lower = np.asarray(lower, dtype=np.float64)
    size = (np.asarray(upper, dtype=np.float64) - lower) / np.asarray(divisions)
    return voxel_solid_volumes(
        np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(radius, dtype=np.float64).reshape(-1),
        np.ascontiguousarray(weight, dtype=np.float64),
        np.ascontiguousarray(group, dtype=np.int64), int(n_groups), lower, size,
        np.asarray(divisions, dtype=np.int64), GAUSS_T, GAUSS_W)


def phases(by_material: np.ndarray, threshold: float) -> np.ndarray:
    """Per voxel the material with the most solid, or :data:`VOID` below ``threshold``
    (``by_material``: solid fractions, materials last)."""
    total = by_material.sum(axis=-1)
    phase = np.argmax(by_material, axis=-1).astype(np.int32)
    phase[total < threshold] = VOID
    return phase


class VoxelPhaseMap(Analysis):
    summary = "3D voxel map of a box: solid fraction and the material of each voxel"

    class Config(AnalysisConfig):
        type: Literal["voxel_phase_map"] = "voxel_phase_map"
        region: BoxRegion = Field(description="the box the grid covers: lower, upper [m] "
                                  "(shape: box may be left out)")
        divisions: tuple[int, int, int] = Field(
            description="voxels along x, y and z, each >= 1 (the voxel size is the box's "
            "extent over them [m])")
        solid_threshold: float = Field(
            0.5, gt=0.0, le=1.0, description="solid fraction [1] in (0, 1] from which a "
            "voxel belongs to a material; below it the voxel is void")
        per_material: bool = Field(True, description="also each material's solid fraction "
                                   "per voxel")
        volume: SolidVolumeRule = "mass"
        name: str = Field("voxel_phase_map", pattern=_NAME,
                          description="output group (several maps need several names)")

        @field_validator("divisions")
        @classmethod
        def _divisions(cls, value: tuple[int, int, int]) -> tuple[int, int, int]:
            for axis, n in zip("xyz", value, strict=True):
                if n < 1:
                    raise ValueError(f"divisions along {axis} is {n}; each must be >= 1")
            total = value[0] * value[1] * value[2]
            if total > MAX_VOXELS:
                raise ValueError(f"divisions {list(value)} make {total} voxels; at most "
                                 f"{MAX_VOXELS} are allowed (coarser divisions, or several "
                                 f"maps of smaller boxes)")
            return value

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.lower, self.upper = config.region.bounds()
        self.size = (self.upper - self.lower) / np.asarray(config.divisions)

    def centres(self) -> list[np.ndarray]:
        """Voxel centre coordinates along x, y, z [m]."""
        return [self.lower[k] + (np.arange(n) + 0.5) * self.size[k]
                for k, n in enumerate(self.config.divisions)]

    def fractions(self, view: ParticleView) -> np.ndarray:
        """Solid fraction per voxel and material, (n_x, n_y, n_z, materials)."""
        mat = np.asarray(view.material, dtype=np.int64)
        v = voxel_volumes(view.position, view.radius, sphere_weights(view, self.config.volume),
                          mat, len(view.material_names), self.lower, self.upper,
                          self.config.divisions)
        return v / float(np.prod(self.size))

    def declare(self, view: ParticleView) -> OutputDeclaration:
        grid = ("voxel_x", "voxel_y", "voxel_z")
        tg = ("time",) + grid
        names = list(view.material_names)
        xc, yc, zc = self.centres()
        variables = [
            OutputVariable("x_center", ("voxel_x",), "m", "x of the voxel centre"),
            OutputVariable("y_center", ("voxel_y",), "m", "y of the voxel centre"),
            OutputVariable("z_center", ("voxel_z",), "m", "z of the voxel centre"),
            OutputVariable("solid_fraction", tg, "1", "solid volume in the voxel over its "
                           "volume"),
            OutputVariable("phase", tg, "1", "material with the most solid in the voxel "
                           "(index), -1 where the voxel is void", "i4",
                           attrs={"void_value": VOID, "material_names": " ".join(names),
                                  "solid_threshold": self.config.solid_threshold})]
        dims = [OutputDimension(d, n) for d, n in zip(grid, self.config.divisions,
                                                      strict=True)]
        static: dict[str, Any] = {"x_center": xc, "y_center": yc, "z_center": zc}
        if self.config.per_material:
            dims.append(OutputDimension("material", len(names)))
            variables += [
                OutputVariable("material_name", ("material",), "1", "material name", "str"),
                OutputVariable("solid_fraction_by_material", tg + ("material",), "1",
                               "solid volume of the material in the voxel over its volume")]
            static["material_name"] = names
        return OutputDeclaration(variables=variables, dimensions=dims, static=static)

    def compute(self, view: ParticleView) -> dict[str, Any]:
        by = self.fractions(view)
        out: dict[str, Any] = {"solid_fraction": by.sum(axis=-1),
                               "phase": phases(by, self.config.solid_threshold)}
        if self.config.per_material:
            out["solid_fraction_by_material"] = by
        return out
