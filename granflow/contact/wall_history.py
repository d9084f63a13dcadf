"""Carrying particle-wall contact history from one step to the next.

Wall contacts are found afresh every step. Each is keyed by (particle id, global
primitive id); the history of a key that was in contact the step before is copied over,
a new key starts from zero.

A wall contact never swaps sides (the particle is always its first member and the normal
always points from the wall into the particle), so the laws' ``history_slots``
transforms (negate / keep / reset, for particle pairs found from the other particle)
never apply here: every column is copied unchanged.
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
    """hist[k] = old history of keys[k], or zero.

    Contacts are usually found in the same order every step (walls in turn, particles in
    index order), so the keys come sorted: then one merge walk over both lists does it;
    otherwise each key is looked up by binary search.
    """
    m = old_keys_sorted.shape[0]
    w = hist.shape[1]
    ordered = True
    for k in range(1, n_wc):
        if keys[k] < keys[k - 1]:
            ordered = False
            break
    lo = 0
    for k in range(n_wc):
        key = keys[k]
        if ordered:
            while lo < m and old_keys_sorted[lo] < key:
                lo += 1
        else:
            lo = np.searchsorted(old_keys_sorted, key)
        if lo < m and old_keys_sorted[lo] == key:
            for c in range(w):
                hist[k, c] = old_hist_sorted[lo, c]
        else:
            for c in range(w):
                hist[k, c] = 0.0


@numba.njit(cache=True)
def keep_touching(n_wc, keys, hist, fn, old_keys, old_hist):
    """Copy the touching contacts' keys and history; returns (count, keys sorted?)."""
    count = 0
    ordered = True
    w = hist.shape[1]
    for k in range(n_wc):
        if fn[k] > 0.0:
            if count and keys[k] < old_keys[count - 1]:
                ordered = False
            old_keys[count] = keys[k]
            for c in range(w):
                old_hist[count, c] = hist[k, c]
            count += 1
    return count, ordered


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
        keys = np.empty(n_wc, np.int64)
        hist = np.empty((n_wc, self.width))
        count, ordered = keep_touching(n_wc, self.keys, self.hist, fn, keys, hist)
        keys = keys[:count]
        hist = hist[:count]
        if not ordered:
            order = np.argsort(keys, kind="stable")
            keys = keys[order]
            hist = hist[order]
        self._old_keys = keys
        self._old_hist = hist

    def reset(self) -> None:
        self._old_keys = np.zeros(0, np.int64)
        self._old_hist = np.zeros((0, self.width))
