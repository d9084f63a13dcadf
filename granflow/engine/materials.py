"""Materials and the per-material-pair interaction table.

This is data, not a law: contact-law plugins read it to build their pair parameters.
Walls have materials too, so particle-wall pairs live in the same table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MaterialTable:
    """Material properties by index and the symmetric pair tables.

    Pair entries that the study does not define are NaN; :meth:`check_pairs` reports the
    ones a run actually needs.
    """

    names: tuple[str, ...]
    density: np.ndarray          # [kg/m^3]
    youngs_modulus: np.ndarray   # [Pa]
    poissons_ratio: np.ndarray   # [-]
    restitution: np.ndarray      # (n, n) [-]
    friction: np.ndarray         # (n, n) static (sliding) friction coefficient [-]
    rolling_friction: np.ndarray  # (n, n) rolling friction coefficient [-]

    @property
    def count(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        if name not in self.names:
            raise ValueError(f"material {name!r} is not defined (materials: "
                             f"{', '.join(self.names)})")
        return self.names.index(name)

    @property
    def shear_modulus(self) -> np.ndarray:
        return self.youngs_modulus / (2.0 * (1.0 + self.poissons_ratio))

    def effective_youngs_modulus(self, a: int, b: int) -> float:
        """E* = 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b)."""
        E, nu = self.youngs_modulus, self.poissons_ratio
        return 1.0 / ((1.0 - nu[a] ** 2) / E[a] + (1.0 - nu[b] ** 2) / E[b])

    def effective_shear_modulus(self, a: int, b: int) -> float:
        """G* = 1 / ((2 - nu_a)/G_a + (2 - nu_b)/G_b) (Mindlin)."""
        G, nu = self.shear_modulus, self.poissons_ratio
        return 1.0 / ((2.0 - nu[a]) / G[a] + (2.0 - nu[b]) / G[b])

    def missing_pairs(self, pairs: set[tuple[int, int]]) -> list[tuple[str, str]]:
        """Pairs among ``pairs`` with no restitution or friction defined."""
        missing = []
        for a, b in sorted(pairs):
            if not (np.isfinite(self.restitution[a, b]) and np.isfinite(self.friction[a, b])):
                missing.append((self.names[a], self.names[b]))
        return missing
