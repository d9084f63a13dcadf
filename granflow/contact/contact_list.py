"""The contacts of the running simulation as an analysis sees them (``needs =
{"contacts"}``, :class:`granflow.interfaces.ContactList`).

Nothing is computed for it in the force pass: the pair list (CSR ``row_start`` / ``col``
of the neighbour list), the contact law's normal force per listed pair (``sim.pair_fn``)
and per wall contact (``sim.wc_fn``) are what that pass leaves behind for the state the
analyses measure (the output runs after the step, on the positions the forces were
computed at). This module picks the touching pairs out of the listed ones, maps periodic
ghosts to their originals and puts the contact points beside them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from granflow.plugin.contracts import ContactList


def live_contacts(sim: Any) -> ContactList:
    """The contacts of the state of ``sim`` now (rows: live particle rows)."""
    st = sim.state
    nl = sim.neighbours
    n = st.n
    pbc = sim.periodic
    n_rows = len(nl.row_start) - 1
    first = np.repeat(np.arange(n_rows, dtype=np.int64), np.diff(nl.row_start))
    second = np.asarray(nl.col, dtype=np.int64)
    # the forces belong to the pair list of the last force pass; particles removed since
    # (by an operation after the step) re-index the list, whose pairs those forces and
    # the wall contacts then no longer match. Particles inserted since only add rows
    # without pairs: they are in no contact until the next force pass.
    if getattr(sim, "pair_fn_version", None) != nl.version:
        raise RuntimeError(
            f"contacts at step {sim.step_count}: particles were removed after the force "
            "pass of this step, so its contact forces no longer match the particles; an "
            "operation that removes particles should do it in before_step")
    delta = st.position[first] - st.position[second]
    dist = np.sqrt((delta * delta).sum(axis=1))
    overlap = st.radius[first] + st.radius[second] - dist
    touching = overlap > 0.0
    first, second = first[touching], second[touching]
    delta, dist, overlap = delta[touching], dist[touching], overlap[touching]
    force = sim.pair_fn[touching]
    # a pair across a periodic face may be listed from the ghost: put the original first
    # so that the contact point is next to a live particle
    ghost_first = first >= n
    if ghost_first.any():
        first[ghost_first], second[ghost_first] = second[ghost_first], first[ghost_first]
        delta[ghost_first] *= -1.0
    normal = delta / np.where(dist > 0.0, dist, 1.0)[:, None]   # from second to first
    point = st.position[first] - (st.radius[first] - 0.5 * overlap)[:, None] * normal
    if pbc is not None and pbc.n_ghosts:
        origin = pbc.origin[: pbc.n_ghosts]
        first = np.where(first >= n, origin[np.maximum(first - n, 0)], first)
        second = np.where(second >= n, origin[np.maximum(second - n, 0)], second)

    wc = sim.wall_contacts
    k = wc.count
    particle = wc.particle[:k].copy()
    w_overlap = wc.overlap[:k].copy()
    w_point = (st.position[particle]
               - (st.radius[particle] - 0.5 * w_overlap)[:, None] * wc.normal[:k])
    return ContactList(
        pair_first=first, pair_second=second, pair_overlap=overlap, pair_point=point,
        pair_normal_force=np.asarray(force, dtype=np.float64),
        wall_particle=particle, wall_index=wc.wall[:k].copy(), wall_overlap=w_overlap,
        wall_point=w_point, wall_normal_force=sim.wc_fn[:k].copy())
