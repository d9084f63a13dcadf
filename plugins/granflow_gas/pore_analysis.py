"""The ``pore_flow`` analysis: steady gas flow on voxels through the pores of a frozen
bed, its effective and ineffective voids, and the MDCT estimate beside the solved
pressure drop (Natsui et al., Chem. Eng. J. 2019)::

    analyses:
      - type: pore_flow
        region: {lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.3]}   # the bed [m]
        voxel_size: 0.001          # cube side [m]; divides every side of the region
        axis: z                    # flow along +z: inlet at the region's low face
        superficial_velocity: 0.1  # at the inlet [m/s]
        gas: {density: 1.204, viscosity: 1.81e-5}
        navier_stokes: false       # true: with the convective term (Picard iteration)
        convection: quick          # or central, van_leer, upwind (Navier-Stokes only)
        buffer: [2, 2]             # gas layers added before the inlet and after the outlet
        solid: cell_centre         # or sphere_centre, bodies_closed (see below)

On every state its ``when`` selects (default: the output frames) the region is cut into
voxels; a voxel is solid when its centre lies inside a sphere (``cell_centre``) or, with
``sphere_centre``, when it holds a sphere's centre (Natsui et al.'s rule for bodies filled
with sub-spheres on a lattice of the voxel size). Neither rule closes such a body at
every voxel size: touching sub-spheres on a cubic lattice of spacing ``a`` leave half the
voxels among them gas under ``cell_centre`` at ``h = a/4`` (connected through the body),
and ``sphere_centre`` marks one voxel in eight per sub-sphere at ``h = a/2``.
``bodies_closed`` is ``cell_centre`` with the voxels of each lattice-filled body (the
spheres sharing a body id, the view's ``body``, whose sub-spheres touch rather than
overlap) closed with a ball just larger than the lattice interstice, each body alone,
so that a body is solid through its interior without growing past its sub-spheres' hull
and the gaps between particles stay as ``cell_centre`` gives them
(:mod:`granflow_gas.pore_bodies`); free spheres and clumps of overlapping spheres are
``cell_centre``. It needs body ids: the sub-spheres of softening bodies (``rigid:
false``, the ADEM ores of ``studies/bodies/layered_bed.yaml`` and of seed 000) are free
spheres (body id -1) and stay ``cell_centre`` under it unless ``body_field`` names the
per-particle field that numbers them (``joint_springs``' ``body_field``): then each
softening body is closed too. ``buffer`` gas layers
are added before
and after the region along the flow axis (the paper's buffer zone below the bed). The
steady flow is solved on the voxels (:mod:`granflow_gas.pore_stokes`: no-slip on the
solids and the side walls, the superficial velocity at the inlet, ``p = 0`` at the outlet);
the voids are classified and the MDCT estimate made (:mod:`granflow_gas.pore_voids`). The
same bed (the same voxels) is not solved twice: the last record stands (``recomputed`` 0).
A bed with no gas path from inlet to outlet is clogged: its record has an infinite
``pressure_drop``, no flow, and NaN for the solve's residual and mass error.

The record (group ``name``, default ``pore_flow``): ``pressure_drop`` [Pa] (solved,
inlet minus outlet), ``mdct_pressure_drop`` [Pa] (Eq. 38 summed over the layers, with the
voids of ``mdct_voids``), ``superficial_velocity`` [m/s] (the solved outflow over the
cross-section), void fractions of the region [1]: ``void_fraction`` (gas voxels),
``effective_void_fraction`` and ``ineffective_void_fraction`` (connected components:
gas that links inlet and outlet, and the rest), ``sweep_effective_void_fraction`` and
``sweep_ineffective_void_fraction`` (Eqs. 27-28); the solve's ``residual``,
``mass_error``, ``linear_iterations``, ``picard_iterations``, ``unknowns``, ``converged``
(1 when the Navier-Stokes Picard iteration brought the relative residual of the full
nonlinear equations below ``picard_tolerance`` within ``max_picard`` linear solves,
always for Stokes; 0: the record is the last iterate, not the steady solution —
raise ``max_picard`` or lower the Reynolds number) and ``picard_change`` (its last
relative velocity change); and per layer
of the solved domain (dimension ``layer``, ``layer_center`` [m]) ``layer_pressure`` [Pa],
``layer_void_fraction``, ``layer_effective_void_fraction`` (of ``mdct_voids``),
``layer_hydraulic_diameter`` [m] and ``layer_mdct_pressure_drop`` [Pa].

It reads positions and radii only, so it runs on a written trajectory too
(``granflow analyse``).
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
from granflow.io.study import StudyError
from granflow.plugin.fields import Positive, PositiveInt

from .pore_kernels import voxelise_centres_inside, voxelise_sphere_centres
from .pore_options import PICARD_RELAXATION, ConvectionScheme
from .porous_grid import AXES, FlowAxis, GasProperties, InletVelocity, grid_shape


def voxelise(position: np.ndarray, radius: np.ndarray, lower: np.ndarray, h: float,
             shape: tuple[int, int, int], rule: str = "cell_centre",
             body: np.ndarray | None = None) -> np.ndarray:
    """Solid mask of the voxel grid (x, y, z order); ``body`` (the body id per sphere,
    -1 free) is read by ``bodies_closed`` only."""
    position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
    lower = np.asarray(lower, dtype=np.float64)
    dims = np.asarray(shape, dtype=np.int64)
    if rule == "sphere_centre":
        return voxelise_sphere_centres(position, lower, float(h), dims)
    radius = np.ascontiguousarray(radius, dtype=np.float64).reshape(-1)
    solid = voxelise_centres_inside(position, radius, lower, float(h), dims)
    if rule == "bodies_closed":
        if body is None:
            raise StudyError("analyses: pore_flow: solid: bodies_closed needs the body id "
                             "of each sphere, and the state analysed carries none; use "
                             "cell_centre or sphere_centre")
        body = np.asarray(body, dtype=np.int64).reshape(-1)
        from .pore_bodies import close_bodies  # scipy.ndimage and .spatial: when used
        return close_bodies(solid, position, radius, body, lower, float(h))
    return solid


class PoreFlow(Analysis):
    summary = ("steady gas flow on voxels through the pores of the bed; effective voids "
               "and the MDCT pressure-drop estimate")

    class Config(AnalysisConfig):
        type: Literal["pore_flow"] = "pore_flow"
        region: BoxRegion = Field(description="the bed, a box: lower, upper [m] (shape: "
                                  "box may be left out)")
        voxel_size: Positive = Field(description="voxel side [m], > 0; it divides every "
                                     "side of the region")
        axis: FlowAxis = "z"
        superficial_velocity: InletVelocity
        gas: GasProperties
        navier_stokes: bool = Field(False, description="with the convective term (Picard "
                                    "iteration); false: Stokes flow")
        buffer: tuple[int, int] = Field((2, 2), description="gas layers added before the "
                                        "inlet and after the outlet [voxels], each >= 0")
        solid: Literal["cell_centre", "sphere_centre", "bodies_closed"] = Field(
            "cell_centre", description="a voxel is solid when its centre lies in a sphere "
            "(cell_centre), when it holds a sphere's centre (sphere_centre), or as "
            "cell_centre with each lattice-filled body's own voxels closed "
            "(bodies_closed)")
        body_field: str | None = Field(
            None, description="with bodies_closed: an integer per-particle field grouping "
            "the spheres of softening bodies (joint_springs' body_field), closed like rigid "
            "bodies; default: rigid bodies only")
        mdct_voids: Literal["sweep", "connected"] = Field(
            "sweep", description="effective voids of the MDCT estimate: Natsui's upward "
            "sweep (Eqs. 27-28) or connected components")
        convection: ConvectionScheme = Field(
            "quick", description="convection scheme of the Navier-Stokes solve: quick "
            "(second order, QUICK by deferred correction), central (second order, by "
            "deferred correction), van_leer (bounded; first order at velocity maxima) or "
            "upwind (first order: its numerical viscosity |u| h / 2 adds an inertia-like "
            "pressure drop)")
        relaxation: float = Field(PICARD_RELAXATION, gt=0.0, le=1.0, description="velocity "
                                  "under-relaxation of the Picard iteration, in (0, 1]")
        picard_tolerance: Positive = Field(1e-6, description="relative residual of the "
                                           "full Navier-Stokes equations the Picard "
                                           "iteration stops at [1]")
        max_picard: PositiveInt = Field(60, description="linear solves at most (the Stokes "
                                        "start included); a solve that has not met "
                                        "picard_tolerance by then is recorded with "
                                        "converged = 0")

        @field_validator("buffer")
        @classmethod
        def _buffer(cls, value: tuple[int, int]) -> tuple[int, int]:
            for v in value:
                if v < 0:
                    raise ValueError(f"{list(value)} is not two voxel counts >= 0")
            return value

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        lo, hi = config.region.bounds()
        self.lower = lo
        self.h = float(config.voxel_size)
        self.shape = grid_shape(lo, hi, self.h, "analyses: pore_flow")
        self.axis = AXES[config.axis]
        self.order = [a for a in range(3) if a != self.axis] + [self.axis]
        self._last_solid: np.ndarray | None = None
        self._last_record: dict[str, Any] | None = None

    @property
    def n_layers(self) -> int:
        return self.shape[self.axis] + sum(self.config.buffer)

    def declare(self, view: ParticleView) -> OutputDeclaration:
        before = self.config.buffer[0]
        centers = self.lower[self.axis] + self.h * (np.arange(self.n_layers) - before + 0.5)
        t, tl = ("time",), ("time", "layer")
        scalars = [
            ("pressure_drop", "Pa", "solved inlet minus outlet pressure", "f8"),
            ("mdct_pressure_drop", "Pa", "multi-diameter circular tube estimate of the "
             "pressure drop (Natsui et al. Eq. 38 summed over the layers)", "f8"),
            ("superficial_velocity", "m s-1", "solved outflow over the cross-section",
             "f8"),
            ("void_fraction", "1", "gas voxels of the region over its voxels", "f8"),
            ("effective_void_fraction", "1", "gas voxels linking inlet and outlet "
             "(connected components) over the region's voxels", "f8"),
            ("ineffective_void_fraction", "1", "gas voxels not linking inlet and outlet "
             "over the region's voxels", "f8"),
            ("sweep_effective_void_fraction", "1", "effective gas voxels by the upward "
             "sweep (Natsui et al. Eqs. 27-28) over the region's voxels", "f8"),
            ("sweep_ineffective_void_fraction", "1", "gas voxels the upward sweep does not "
             "reach over the region's voxels", "f8"),
            ("residual", "1", "relative residual of the discrete flow equations", "f8"),
            ("mass_error", "1", "largest net outflow of a voxel over the inlet flow", "f8"),
            ("linear_iterations", "1", "linear solver iterations (0: direct)", "i8"),
            ("picard_iterations", "1", "Picard iterations (1: Stokes)", "i8"),
            ("unknowns", "1", "unknowns of the discrete flow equations", "i8"),
            ("converged", "1", "1: the Picard iteration met picard_tolerance (Stokes: "
             "always); 0: stopped at max_picard, or no gas path", "i1"),
            ("picard_change", "1", "last Picard step's largest velocity change over the "
             "largest velocity (0: Stokes)", "f8"),
            ("recomputed", "1", "1: solved on this state; 0: the same voxels as the last "
             "record", "i1"),
        ]
        layers = [
            ("layer_pressure", "Pa", "mean pressure of the layer's flowing gas voxels"),
            ("layer_void_fraction", "1", "gas voxels of the layer over its voxels"),
            ("layer_effective_void_fraction", "1", "effective gas voxels of the layer "
             "(the MDCT's) over its voxels"),
            ("layer_hydraulic_diameter", "m", "MDCT hydraulic diameter 4 A / L"),
            ("layer_mdct_pressure_drop", "Pa", "MDCT pressure drop of the layer (Eq. 38)"),
        ]
        variables = [OutputVariable("layer_center", ("layer",), "m",
                                    f"{self.config.axis} of the layer's centre")]
        variables += [OutputVariable(n, t, u, ln, dt) for n, u, ln, dt in scalars]
        variables += [OutputVariable(n, tl, u, ln) for n, u, ln in layers]
        return OutputDeclaration(variables=variables,
                                 dimensions=[OutputDimension("layer", self.n_layers)],
                                 static={"layer_center": centers})

    def fluid(self, view: ParticleView) -> np.ndarray:
        """Gas voxels of the region, flow axis last."""
        solid = voxelise(view.position, view.radius, self.lower, self.h, self.shape,
                         self.config.solid, self._body_ids(view))
        return ~np.transpose(solid, self.order)

    def _body_ids(self, view: ParticleView) -> np.ndarray | None:
        """The body id per sphere for ``bodies_closed``: the rigid bodies' ids, and with
        ``body_field`` the softening bodies of that field numbered after them."""
        name = self.config.body_field
        if name is None or self.config.solid != "bodies_closed":
            return view.body
        if name not in view.fields:
            raise StudyError(f"analyses: pore_flow.body_field: no per-particle field "
                             f"{name!r} in the state analysed; it has "
                             f"{sorted(view.fields) or 'none'} (joint_springs' body_field "
                             f"registers one)")
        soft = np.asarray(view.fields[name], dtype=np.int64).reshape(-1)
        body = (np.full(view.n, -1, np.int64) if view.body is None
                else np.asarray(view.body, dtype=np.int64).copy())
        first = int(body.max()) + 1 if body.size and body.max() >= 0 else 0
        body[soft >= 0] = first + soft[soft >= 0]
        return body

    def compute(self, view: ParticleView) -> dict[str, Any]:
        # the solver's modules import scipy's sparse, linalg and ndimage: not at start-up
        from .pore_stokes import ClosedBedError, MacSystem
        from .pore_voids import connected_effective, mdct, sweep_effective

        cfg = self.config
        bed = self.fluid(view)
        if self._last_solid is not None and np.array_equal(bed, self._last_solid):
            return dict(self._last_record, recomputed=0)
        before, after = cfg.buffer
        fluid = np.concatenate([np.ones(bed.shape[:2] + (before,), bool), bed,
                                np.ones(bed.shape[:2] + (after,), bool)], axis=2)
        try:
            system = MacSystem(fluid, self.h, cfg.gas.viscosity,
                               inlet_velocity=cfg.superficial_velocity)
        except ClosedBedError:
            system = None       # a clogged bed: no flow, an infinite pressure drop
        busy = view.busy
        flow = "Navier-Stokes" if cfg.navier_stokes else "Stokes"
        if busy is not None and system is not None:
            busy(f"{self.group}: {flow} on {fluid.size:,} voxels ({system.n_unknowns:,} "
                 f"unknowns)")

        def progress(solves: int, residual: float, gmres: int) -> None:
            busy(f"{self.group}: {flow} on {fluid.size:,} voxels, linear solve "
                 f"{solves}, residual {residual:.1e} (to {cfg.picard_tolerance:g})")

        res = None if system is None else system.solve(
            density=cfg.gas.density if cfg.navier_stokes else None,
            picard_tolerance=cfg.picard_tolerance, max_picard=cfg.max_picard,
            convection=cfg.convection, relaxation=cfg.relaxation,
            progress=None if busy is None else progress)
        if res is not None and not res.converged:
            why = ("a linear solve failed" if res.linear_solve_failed
                   else f"raise max_picard (now {cfg.max_picard}) or picard_tolerance")
            self.notes.append(
                f"{self.group}: at t = {view.time:.6g} s the {flow} solve stopped at the "
                f"residual {res.residual:.2g}, above its tolerance {cfg.picard_tolerance:g}"
                f", after {res.picard_iterations} linear solves (the record says "
                f"converged 0): {why}")
        connected = connected_effective(fluid)
        swept = sweep_effective(fluid)
        chosen = swept if cfg.mdct_voids == "sweep" else connected
        est = mdct(fluid, chosen, self.h, cfg.superficial_velocity, cfg.gas.viscosity)
        region = slice(before, before + bed.shape[2])
        n_bed = bed.size
        n_layer = fluid.shape[0] * fluid.shape[1]
        solved = {
            "pressure_drop": np.inf, "superficial_velocity": 0.0, "residual": np.nan,
            "mass_error": np.nan, "linear_iterations": 0, "picard_iterations": 0,
            "unknowns": 0, "layer_pressure": np.full(fluid.shape[2], np.nan),
            "converged": 0, "picard_change": np.nan,
        } if res is None else {
            "pressure_drop": res.pressure_drop,
            "superficial_velocity": res.superficial_velocity,
            "residual": res.residual, "mass_error": res.mass_error,
            "linear_iterations": res.iterations, "picard_iterations": res.picard_iterations,
            "unknowns": res.unknowns, "layer_pressure": res.layer_pressure(),
            "converged": int(res.converged), "picard_change": res.picard_change,
        }
        record = {
            **solved,
            "mdct_pressure_drop": float(est["pressure_drop"].sum()),
            "void_fraction": float(bed.sum()) / n_bed,
            "effective_void_fraction": float(connected[:, :, region].sum()) / n_bed,
            "ineffective_void_fraction": float((bed & ~connected[:, :, region]).sum())
            / n_bed,
            "sweep_effective_void_fraction": float(swept[:, :, region].sum()) / n_bed,
            "sweep_ineffective_void_fraction": float((bed & ~swept[:, :, region]).sum())
            / n_bed,
            "recomputed": 1,
            "layer_void_fraction": fluid.sum(axis=(0, 1)) / n_layer,
            "layer_effective_void_fraction": chosen.sum(axis=(0, 1)) / n_layer,
            "layer_hydraulic_diameter": est["hydraulic_diameter"],
            "layer_mdct_pressure_drop": est["pressure_drop"],
        }
        self._last_solid = bed
        self._last_record = record
        return record
