"""Periodic boundaries in one, two or three directions.

At every neighbour build the live particles are wrapped back into the domain (their
integer image flags count the wraps) and every particle within ``2 r_max + skin`` of a
periodic face gets a ghost: a copy one period away, stored after the live particles. The
contact laws then see ordinary particles; each step the ghosts take their originals'
motion, and what the ghosts receive is added back to the originals. A pair across a face
is listed once (see :func:`granflow.contact.neighbours_kernels._search_row`).

A contact keeps its history across wraps and rebuilds: pairs are matched by the
originals of their two particles and the relative image between them, which neither a
wrap nor a new set of ghosts changes.
"""

from __future__ import annotations

import numpy as np

from granflow.contact import periodic_kernels as pk
from granflow.engine.state import ParticleState

AXES = {"x": 0, "y": 1, "z": 2}


class PeriodicDomain:
    def __init__(self, bounds: dict[str, tuple[float, float]]) -> None:
        self.axes = np.array([AXES[a] for a in bounds], np.int64)
        self.lower = np.array([bounds[a][0] for a in bounds], np.float64)
        self.length = np.array([bounds[a][1] - bounds[a][0] for a in bounds], np.float64)
        self.length3 = np.zeros(3)
        self.length3[self.axes] = self.length
        self.n_ghosts = 0
        self.origin = np.zeros(0, np.int64)
        self.shift = np.zeros((0, 3), np.int64)
        self._old_sorted = np.zeros(0, np.int64)
        self._old_order = np.zeros(0, np.int64)

    def check_reach(self, reach: float) -> str | None:
        """A problem text when a period is too short for the ghost layer."""
        short = self.length < 2.0 * reach
        if short.any():
            a = int(np.flatnonzero(short)[0])
            return (f"periodic length {self.length[a]:.4g} m along "
                    f"{'xyz'[self.axes[a]]} is shorter than twice the ghost reach "
                    f"{reach:.4g} m (2 x largest radius + skin); make the period longer")
        return None

    def rebuild(self, state: ParticleState, reach: float) -> None:
        """Wrap live particles and create their ghosts after them."""
        n = state.n
        pk.wrap(n, state.position, state.image, self.axes, self.lower, self.length)
        g = pk.count_ghosts(n, state.position, self.axes, self.lower, self.length, reach)
        if n + g > state.capacity:
            state._allocate(max(2 * state.capacity, n + g))
        self.origin = np.zeros(g, np.int64)
        self.shift = np.zeros((g, 3), np.int64)
        pk.make_ghosts(n, state.position, self.axes, self.lower, self.length, reach,
                       self.origin, self.shift)
        self.n_ghosts = g
        self.fill(state)

    def fill(self, state: ParticleState) -> None:
        """Copy the originals' properties and motion into the ghost slots."""
        n, g = state.n, self.n_ghosts
        if n + g > state.capacity:
            state._allocate(max(2 * state.capacity, n + g))
        ghosts = slice(n, n + g)
        for name in ("radius", "mass", "contact_mass", "inertia", "inv_mass", "inv_inertia",
                     "material", "body", "flags", "ids"):
            a = getattr(state, name)
            a[ghosts] = a[self.origin]
        state.force[ghosts] = 0.0
        state.torque[ghosts] = 0.0
        self.update(state)

    def update(self, state: ParticleState) -> None:
        pk.update_ghosts(state.n, self.n_ghosts, self.origin, self.shift, self.length3,
                         state.position, state.velocity, state.angular_velocity)

    def fold(self, state: ParticleState) -> None:
        pk.fold_ghosts(state.n, self.n_ghosts, self.origin, state.force, state.torque)

    def match(self, row_start, col, state: ParticleState):
        """History sources for a new pair list; remembers its keys for the next build."""
        keys, flipped = pk.pair_keys(row_start, col, state.n, self.origin, self.shift,
                                     state.image, state.ids)
        src, sign = pk.match_keys(keys, flipped, self._old_sorted, self._old_order)
        self._remember(keys)
        return src, sign

    def _remember(self, keys: np.ndarray) -> None:
        order = np.argsort(keys, kind="stable")
        self._old_sorted = keys[order]
        self._old_order = order

    def particles_removed(self, new_index: np.ndarray, n_old: int, n_new: int) -> np.ndarray:
        """Extend a compaction map to the ghosts (they move to after the new live
        particles); returns the map. Pair keys use ids, so they stay valid."""
        keep = new_index[self.origin] >= 0
        ext = np.full(n_old + self.n_ghosts, -1, np.int64)
        ext[:n_old] = new_index
        ext[n_old + np.flatnonzero(keep)] = n_new + np.arange(int(keep.sum()))
        self.origin = new_index[self.origin[keep]]
        self.shift = self.shift[keep]
        self.n_ghosts = len(self.origin)
        return ext

    def remember_list(self, row_start, col, state: ParticleState) -> None:
        """Key a re-indexed pair list (after removals) for the next build's matching."""
        keys, _ = pk.pair_keys(row_start, col, state.n, self.origin, self.shift,
                               state.image, state.ids)
        self._remember(keys)
