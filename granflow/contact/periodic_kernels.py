"""Numba kernels of periodic boundaries (orchestrated by :mod:`granflow.contact.periodic`)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def wrap(n, pos, image, axes, lower, length):
    """Bring real particles back into [lower, lower + length) along periodic axes,
    counting each wrap in the particle's integer image flags."""
    for i in range(n):
        for a in range(axes.shape[0]):
            ax = axes[a]
            while pos[i, ax] < lower[a]:
                pos[i, ax] += length[a]
                image[i, ax] -= 1
            while pos[i, ax] >= lower[a] + length[a]:
                pos[i, ax] -= length[a]
                image[i, ax] += 1


@numba.njit(cache=True)
def count_ghosts(n, pos, axes, lower, length, reach):
    """Number of images needed: every particle within ``reach`` of a periodic face gets
    one image per combination of the faces it is near (corners in two dimensions)."""
    total = 0
    for i in range(n):
        combos = 1
        for a in range(axes.shape[0]):
            x = pos[i, axes[a]]
            if x - lower[a] < reach or lower[a] + length[a] - x < reach:
                combos *= 2
        total += combos - 1
    return total


@numba.njit(cache=True)
def make_ghosts(n, pos, axes, lower, length, reach, origin, shift):
    """Fill ``origin`` (g,) and ``shift`` (g, 3) integer image shift of each ghost."""
    g = 0
    n_axes = axes.shape[0]
    sides = np.zeros(n_axes, np.int64)
    for i in range(n):
        for a in range(n_axes):
            x = pos[i, axes[a]]
            sides[a] = 0
            if x - lower[a] < reach:
                sides[a] = 1      # near the lower face: an image one period up
            elif lower[a] + length[a] - x < reach:
                sides[a] = -1     # near the upper face: an image one period down
        for mask in range(1, 1 << n_axes):
            ok = True
            for a in range(n_axes):
                if (mask >> a) & 1 and sides[a] == 0:
                    ok = False
            if not ok:
                continue
            origin[g] = i
            for c in range(3):
                shift[g, c] = 0
            for a in range(n_axes):
                if (mask >> a) & 1:
                    shift[g, axes[a]] = sides[a]
            g += 1
    return g


@numba.njit(cache=True, parallel=True)
def update_ghosts(n, n_ghosts, origin, shift, length3, pos, vel, omega):
    """Ghost kinematics from their originals (positions shifted by whole periods)."""
    for k in numba.prange(n_ghosts):
        g = n + k
        o = origin[k]
        for c in range(3):
            pos[g, c] = pos[o, c] + shift[k, c] * length3[c]
            vel[g, c] = vel[o, c]
            omega[g, c] = omega[o, c]


@numba.njit(cache=True)
def fold_ghosts(n, n_ghosts, origin, force, torque):
    """Add what the ghosts received to their originals and clear the ghosts."""
    for k in range(n_ghosts):
        g = n + k
        o = origin[k]
        for c in range(3):
            force[o, c] += force[g, c]
            torque[o, c] += torque[g, c]
            force[g, c] = 0.0
            torque[g, c] = 0.0


@numba.njit(cache=True)
def pair_keys(row_start, col, n_real, origin, shift, image, ids):
    """A key per pair that survives rebuilds, wraps and re-indexing: the ids of both
    originals and the image of the second relative to the first (components -2..2)."""
    m = col.shape[0]
    keys = np.empty(m, np.int64)
    flipped = np.empty(m, np.int64)
    n_rows = row_start.shape[0] - 1
    for a in range(n_rows):
        oa = a if a < n_real else origin[a - n_real]
        for k in range(row_start[a], row_start[a + 1]):
            b = col[k]
            ob = b if b < n_real else origin[b - n_real]
            code = 0
            code_flip = 0
            for c in range(3):
                # the separation is U_b - U_a + k L (U unwrapped positions) with
                # k = (s_b - I_b) - (s_a - I_a): s ghost shift, I image flag
                ia = (shift[a - n_real, c] if a >= n_real else 0) - image[oa, c]
                ib = (shift[b - n_real, c] if b >= n_real else 0) - image[ob, c]
                rel = min(max(ib - ia, -2), 2)
                code = code * 5 + (rel + 2)
                code_flip = code_flip * 5 + (2 - rel)
            keys[k] = (ids[oa] * 2147483648 + ids[ob]) * 125 + code
            flipped[k] = (ids[ob] * 2147483648 + ids[oa]) * 125 + code_flip
    return keys, flipped


@numba.njit(cache=True)
def match_keys(new_keys, new_flipped, old_sorted, old_order):
    """src, sign of each new pair in the old list (binary search on sorted old keys)."""
    m = new_keys.shape[0]
    src = np.full(m, -1, np.int64)
    sign = np.ones(m, np.float64)
    mo = old_sorted.shape[0]
    for k in range(m):
        for attempt in range(2):
            key = new_keys[k] if attempt == 0 else new_flipped[k]
            lo = np.searchsorted(old_sorted, key)
            if lo < mo and old_sorted[lo] == key:
                src[k] = old_order[lo]
                if attempt == 1:
                    sign[k] = -1.0
                break
    return src, sign
