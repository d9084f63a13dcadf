"""The solid a particle stands for, shared by the analyses that measure solid (and void)
fractions: the ``volume`` config field and the per-particle volumes and sphere weights it
selects.

``mass``: a particle stands for its mass over its material's density (a clump or a
non-spherical grain drawn as a sphere keeps its real solid); ``sphere``: for the sphere
itself. Either way the solid is spread like the sphere's volume, so a volume measure of
the sphere scaled by ``w_i = V_solid,i / ((4/3) pi R_i^3)`` gives the particle's solid.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from granflow.interfaces import ParticleView

#: the ``volume`` field of a solid-fraction analysis (default it to "mass")
SolidVolumeRule = Annotated[Literal["mass", "sphere"], Field(
    description="solid a particle stands for: mass (its mass over its density) or "
    "sphere (the sphere itself)")]


def particle_solid_volume(view: ParticleView, volume: str) -> np.ndarray | None:
    """The solid volume each particle stands for [m^3] (``mass``: its mass over its
    material's density), or None for the sphere itself (``sphere``)."""
    if volume == "sphere":
        return None
    mat = np.asarray(view.material)
    return np.asarray(view.mass, dtype=np.float64) / np.asarray(view.density)[mat]


def weights_of_volumes(radius: np.ndarray, volume: np.ndarray | None) -> np.ndarray:
    """``w_i``: the solid ``volume`` of each sphere over the sphere's own volume; all 1
    when ``volume`` is None (the spheres themselves)."""
    if volume is None:
        return np.ones(len(radius))
    return np.asarray(volume, dtype=np.float64) / (4.0 / 3.0 * np.pi * radius**3)


def sphere_weights(view: ParticleView, volume: str) -> np.ndarray:
    """``w_i`` of the state ``view``: 1 for ``sphere``; the solid a particle stands for
    over its sphere's volume for ``mass`` (``m_i / (rho_i (4/3) pi R_i^3)``)."""
    radius = np.asarray(view.radius, dtype=np.float64)
    return weights_of_volumes(radius, particle_solid_volume(view, volume))
