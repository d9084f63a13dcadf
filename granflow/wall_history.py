"""Carrying particle-wall contact history from one step to the next.

Wall contacts are found afresh every step. Each is keyed by (particle id, global
primitive id); the history of a key that was in contact the step before is copied over,
a new key starts from zero.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def contact_keys(n_wc, wc_particle, wc_primitive, ids, n_primitives, keys):
    for k in range(n_wc):
        keys[k] = ids[wc_particle[k]] * n_primitives + wc_primitive[k]


@numba.njit(cache=True)
def carry(n_wc, keys, old_keys_sorted, old_hist_sorted, hist):
    """hist[k] = old history of keys[k] (binary search), or zero."""
    m = old_keys_sorted.shape[0]
    w = hist.shape[1]
    for k in range(n_wc):
        key = keys[k]
        lo = 0
        hi = m
        while lo < hi:
            mid = (lo + hi) // 2
            if old_keys_sorted[mid] < key:
                lo = mid + 1
            else:
                hi = mid
        if lo < m and old_keys_sorted[lo] == key:
            for c in range(w):
                hist[k, c] = old_hist_sorted[lo, c]
        else:
            for c in range(w):
                hist[k, c] = 0.0


class WallHistory:
    """History arrays of the current wall contacts, and of the last step (sorted)."""

    def __init__(self, width: int) -> None:
        self.width = width
        self.keys = np.zeros(0, np.int64)
        self.hist = np.zeros((0, width))
        self._old_keys = np.zeros(0, np.int64)
        self._old_hist = np.zeros((0, width))

    def begin(self, contacts, ids: np.ndarray, n_primitives: int) -> np.ndarray:
        """Prepare the history of this step's contacts (call after detection)."""
        n_wc = contacts.count
        if self.keys.shape[0] < n_wc:
            self.keys = np.zeros(contacts.capacity, np.int64)
            self.hist = np.zeros((contacts.capacity, self.width))
        contact_keys(n_wc, contacts.particle, contacts.primitive, ids, n_primitives,
                     self.keys)
        if self.width:
            carry(n_wc, self.keys, self._old_keys, self._old_hist, self.hist)
        return self.hist

    def end(self, n_wc: int, fn: np.ndarray) -> None:
        """Keep the history of the contacts still touching, sorted for the next step."""
        if not self.width:
            return
        touching = np.flatnonzero(fn[:n_wc] > 0.0)
        keys = self.keys[touching]
        order = np.argsort(keys, kind="stable")
        self._old_keys = keys[order]
        self._old_hist = self.hist[touching][order]

    def reset(self) -> None:
        self._old_keys = np.zeros(0, np.int64)
        self._old_hist = np.zeros((0, self.width))
