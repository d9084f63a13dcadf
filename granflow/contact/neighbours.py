"""Verlet neighbour list over a multi-level hashed cell grid.

Pairs within ``r_i + r_j + skin`` are listed; the list is rebuilt when some particle
has moved more than ``skin / 2`` since the last build (so no pair can have closed the
skin unseen), when particles are inserted or removed, or when asked. Per-pair history
arrays registered with the list are carried over to the new pairs at every rebuild; a
pair the rebuild finds from the other particle (listed as (j, i) where it was (i, j))
has each history column transformed as its law's ``history_slots`` declare (negate,
keep or reset; see :class:`granflow.interfaces.HistorySlot`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba
import numpy as np

from granflow.contact import neighbours_kernels as nk
from granflow.engine.state import ParticleState
from granflow.plugin.contracts import HISTORY_TRANSFORMS, HistorySlot

MAX_LEVELS = 8


class NeighbourList:
    def __init__(self, skin: float) -> None:
        if not skin > 0:
            raise ValueError(f"skin must be > 0, got {skin}")
        self.skin = skin
        self.row_start = np.zeros(1, np.int64)
        self.col = np.zeros(0, np.int64)
        self.builds = 0
        #: wall time [s] spent rebuilding (with the walls' candidates) in this process:
        #: for the closing summary's advice on the skin, never for a result
        self.build_seconds = 0.0
        #: changes whenever the pair list does (builds and re-indexing)
        self.version = 0
        #: name -> (m, width) per-pair arrays carried across rebuilds
        self.history: dict[str, np.ndarray] = {}
        self.widths: dict[str, int] = {}
        #: name -> (width,) multiplier of each column when a pair swaps sides (-1, +1, 0)
        self.swap: dict[str, np.ndarray] = {}
        self.needs_build = True
        #: the grid of the last build: "dense" (one size level, a compact bed) or "hashed"
        self.grid = ""

    @property
    def n_pairs(self) -> int:
        return len(self.col)

    def register_history(self, name: str,
                         layout: int | Sequence[HistorySlot] | Any) -> None:
        """Keep a per-pair history array ``name`` across rebuilds.

        ``layout`` is a law (class or instance: its checked ``history_slots``), a sequence
        of :class:`HistorySlot`, or a width alone, whose columns are then all negated when
        a pair swaps sides (right for vector histories only).
        """
        if hasattr(layout, "history_swap_multipliers"):
            swap = np.ascontiguousarray(layout.history_swap_multipliers(), np.float64)
        elif isinstance(layout, (int, np.integer)) and not isinstance(layout, bool):
            if layout < 0:
                raise ValueError(f"history {name!r}: width must be >= 0, got {layout}")
            swap = np.full(int(layout), HISTORY_TRANSFORMS["negate"])
        else:
            slots = tuple(layout)
            bad = [s for s in slots if not isinstance(s, HistorySlot)]
            if bad:
                raise ValueError(f"history {name!r}: expected a width, a law or HistorySlot "
                                 f"entries, got {bad[0]!r}")
            swap = np.array([HISTORY_TRANSFORMS[s.transform] for s in slots], np.float64)
        width = len(swap)
        self.widths[name] = width
        self.swap[name] = swap
        self.history[name] = np.zeros((self.n_pairs, width))

    def moved_too_far(self, state: ParticleState,
                      max_displacement_sq: float | None = None) -> bool:
        """Has a particle moved more than skin/2 since the last build? The largest squared
        displacement is computed here unless the caller measured it already."""
        d2 = max_displacement_sq
        if d2 is None:
            d2 = nk.max_displacement_sq(state.n, state.position, state.position_at_build)
        return d2 > (0.5 * self.skin) ** 2

    def build(self, state: ParticleState, periodic=None) -> None:
        """Rebuild from the live particles and, with a periodic domain, its ghosts
        (stored after the live particles, see :mod:`granflow.contact.periodic`)."""
        n_real = state.n
        n_ghosts = periodic.n_ghosts if periodic is not None else 0
        origin = periodic.origin[:n_ghosts] if periodic is not None else np.zeros(0, np.int64)
        n = n_real + n_ghosts
        pos = state.position
        if n == 0:
            self._replace(np.zeros(1, np.int64), np.zeros(0, np.int64),
                          np.zeros(0, np.int64), np.zeros(0))
            return
        lo = pos[:n].min(axis=0)
        row_start_col = self._dense_build(state, n, n_real, origin, lo)
        self.grid = "dense"
        if row_start_col is None:
            row_start_col = self._hashed_build(state, n, n_real, origin, lo)
            self.grid = "hashed"
        row_start, col = row_start_col
        if periodic is None:
            src, sign = nk.match_pairs(n, self.row_start, self.col, row_start, col)
        else:
            src, sign = periodic.match(row_start, col, state)
        self._replace(row_start, col, src, sign)
        state.position_at_build[:n_real] = pos[:n_real]
        self.builds += 1
        self.needs_build = False

    def _dense_build(self, state: ParticleState, n: int, n_real: int, origin: np.ndarray,
                     lo: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The list from a dense grid of cells 2 r_max + skin wide, where every radius is
        within a factor 2 of the smallest (one level) and the box around the particles
        holds at most DENSE_CELLS_PER_PARTICLE cells a particle; else None."""
        radius = state.radius[:n]
        r_min, r_max = float(radius.min()), float(radius.max())
        if r_max >= 2.0 * r_min:
            return None
        h = 2.0 * r_max + self.skin
        pos = state.position
        ext = np.floor((pos[:n].max(axis=0) - lo) / h) + 1
        if float(np.prod(ext)) > nk.DENSE_CELLS_PER_PARTICLE * n + 1000:
            return None
        nx, ny, nz = (int(v) for v in ext)
        binned = nk.bin_dense(n, pos, radius, state.body, state.flags, lo, h, nx, ny, nz)
        args = (n, nx, ny, nz, *binned, self.skin, n_real, origin)
        if numba.get_num_threads() > 1:
            return nk.dense_pairs(*args)
        return nk.dense_pairs_one_pass(*args, self.n_pairs + self.n_pairs // 4 + n)

    def _hashed_build(self, state: ParticleState, n: int, n_real: int, origin: np.ndarray,
                      lo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The list from the size levels' hash grids (any size spread, any domain)."""
        pos = state.position
        radius = state.radius[:n]
        r_min = float(radius.min())
        level = np.minimum(np.floor(np.log2(radius / r_min)).astype(np.int64),
                           MAX_LEVELS - 1)
        level = np.maximum(level, 0)
        n_levels = int(level.max()) + 1
        counts = np.bincount(level, minlength=n_levels)
        r_max = np.zeros(n_levels)
        np.maximum.at(r_max, level, radius)
        cell_size = 2.0 * r_max + self.skin
        table_size = np.where(counts > 0,
                              2 ** np.ceil(np.log2(np.maximum(2 * counts, 16))), 0
                              ).astype(np.int64)
        table_offset = np.zeros(n_levels + 1, np.int64)
        table_offset[1:] = np.cumsum(table_size)
        binned = nk.bin_particles(n, pos, radius, state.body, state.flags, level, n_levels,
                                  lo, cell_size, table_size, table_offset)
        args = (n, pos, radius, state.body, state.flags, level, n_levels, lo, cell_size,
                table_size, table_offset, *binned, self.skin, n_real, origin)
        if numba.get_num_threads() > 1:
            return nk.build_pairs(*args)
        # one search, into a buffer sized from the last build's pairs
        return nk.build_pairs_one_pass(*args, self.n_pairs + self.n_pairs // 4 + n)

    def _replace(self, row_start, col, src, sign) -> None:
        for name, old in self.history.items():
            new = np.zeros((len(col), self.widths[name]))
            if len(col) and len(old):
                nk.carry_history(src, sign, self.swap[name], old, new)
            self.history[name] = new
        self.row_start, self.col = row_start, col
        self.version += 1

    def particles_removed(self, new_index: np.ndarray, n_new: int) -> None:
        """Re-index the list (and its history) after a stable compaction."""
        row_start, col, src = nk.reindex_pairs(self.row_start, self.col, new_index, n_new)
        self._replace(row_start, col, src, np.ones(len(col)))
        self.needs_build = True

    def particles_added(self, n_new: int) -> None:
        """New particles get empty rows; the list is rebuilt before the next force."""
        extra = n_new - (len(self.row_start) - 1)
        if extra > 0:
            self.row_start = np.concatenate(
                [self.row_start, np.full(extra, self.row_start[-1], np.int64)])
        self.needs_build = True
