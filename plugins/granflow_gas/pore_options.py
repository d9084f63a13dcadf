"""The pore solve's options that a study file's config names: kept apart from the solver
(:mod:`granflow_gas.pore_stokes`, which imports scipy's sparse, linalg and ndimage) so
that loading the plugins for a run that uses no pore flow does not import them."""

from __future__ import annotations

from typing import Literal

#: the convection schemes: first-order upwind, and second-order central and QUICK by
#: deferred correction on the upwind matrix (van Leer: a limited deferred correction)
ConvectionScheme = Literal["upwind", "central", "quick", "van_leer"]
CONVECTION_SCHEMES: tuple[str, ...] = ("upwind", "central", "quick", "van_leer")
#: the velocity under-relaxation of the Picard (Oseen) iteration
PICARD_RELAXATION = 0.7
