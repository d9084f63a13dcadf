"""Built-in insertions: ``explicit``, ``csv``, ``lattice`` and ``random_fill``.

Sizes (``size:``) are described in :mod:`granflow.plugin.distributions`, regions
(``region:``) in :mod:`granflow.geometry.regions`. Every insertion draws its random
numbers from ``ctx.rng`` only, so a seeded study gives the same particles.
"""

from granflow.hooks import hookimpl

from .csv_file import CsvInsertion
from .explicit import ExplicitInsertion
from .lattice import LatticeInsertion
from .random_fill import RandomFillInsertion

__all__ = ["CsvInsertion", "ExplicitInsertion", "LatticeInsertion", "RandomFillInsertion"]


@hookimpl
def granflow_register(registry):
    for cls in (ExplicitInsertion, CsvInsertion, LatticeInsertion, RandomFillInsertion):
        registry.add("insertion", cls)
