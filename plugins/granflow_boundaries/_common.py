"""Pieces the boundary operations share: wall lookup and ownership, the per-simulation
ledger of what was charged and consumed, wall poses for checkpoints. Field types are
:mod:`granflow.plugin.fields`, regions :mod:`granflow.geometry.regions`; section names,
random generators, record streams and the live batch :mod:`granflow.plugin.operation_support`.

The ledger
----------
The kernel logs every removal (``sim.removed``: time, id, material, mass, reason) but
neither insertions during a run nor the mass a particle loses when it shrinks keeping
its density. :class:`Ledger` keeps those for the operations of this package:

* ``charged``: the particles present when the first boundary operation attached, plus
  every insertion made through :meth:`Ledger.insert` (the charging operations use it).
  Insertions by other plugins are picked up by :meth:`Ledger.sync` from the permanent
  ids (``state.next_id``), at the mass they have when the ledger first sees them
  (present) or were removed with (``sim.removed``);
* ``consumed``: mass lost by :meth:`Ledger.set_radius` (shrinking at constant density);
* ``removed``: read from ``sim.removed``.

so that ``charged = present + removed + consumed`` (mass) and ``charged = present +
removed`` (count) hold to round-off at any time; :mod:`.balance` checks it at frames.
One ledger per simulation, a shared resource of it (``sim.resource("mass_ledger")``).

Checkpoints
-----------
Every operation of this package saves what it keeps between steps in ``state_dict``
(JSON: floats round-trip exactly through their repr) or, for arrays that grow with the
run, ``state_arrays``; a run resumed from a checkpoint continues bit for bit. Shared
here: the ledger (each operation that holds it saves a copy; the copies are equal, so
loading them in turn is harmless), :class:`WallPoses` (the geometry of the walls an
operation moves) and, in :mod:`granflow.plugin.operation_support`, ``rng_state`` /
``set_rng_state``.

Record streams
--------------
What an operation logs (an outlet's outflow, the mass balance, a servo's series, the
layers or bodies charged) is a record stream of the run's output (:func:`open_stream`,
:mod:`granflow.io.streams`): a netCDF group, and with ``log: true`` a CSV copy beside the
output named after it (``OUT_<stream>.csv``). The recorder cuts both back to the
checkpoint on resume, so the operations keep no log state of their own.
"""

from __future__ import annotations

import hashlib
from typing import Any, Literal

import numpy as np

from granflow.interfaces import ParticleBatch
from granflow.io.output import RemovalReason
from granflow.io.study import StudyError
from granflow.plugin.operation_support import where

REASONS = {"outlet": RemovalReason.OUTLET, "removed_by_plugin": RemovalReason.REMOVED_BY_PLUGIN,
           "left_domain": RemovalReason.LEFT_DOMAIN}
ReasonName = Literal["outlet", "removed_by_plugin", "left_domain"]


# ----------------------------------------------------------------------------- lookups

def find_walls(sim: Any, op: Any, names: list[str], field: str = "walls") -> list[Any]:
    by_name = {w.name: w for w in sim.walls}
    missing = [n for n in names if n not in by_name]
    if missing:
        valid = ", ".join(by_name) or "none defined"
        raise StudyError(f"{where(sim, op)}.{field}: unknown wall(s) "
                         f"{', '.join(map(repr, missing))}; walls: {valid}")
    return [by_name[n] for n in names]


def material_indices(sim: Any, op: Any, names: list[str] | None,
                     field: str = "materials") -> np.ndarray | None:
    """Indices of the named materials (None: all materials)."""
    if names is None:
        return None
    known = tuple(sim.materials.names)
    missing = [n for n in names if n not in known]
    if missing:
        raise StudyError(f"{where(sim, op)}.{field}: unknown material(s) "
                         f"{', '.join(map(repr, missing))}; materials: {', '.join(known)}")
    return np.array([known.index(n) for n in names], dtype=np.int32)


def material_mask(material: np.ndarray, indices: np.ndarray | None) -> np.ndarray:
    if indices is None:
        return np.ones(len(material), dtype=bool)
    return np.isin(material, indices)


def claim_walls(sim: Any, op: Any, walls: list[Any]) -> None:
    """Record that ``op`` moves ``walls``; two operations may not move one wall (each
    sets ``wall.motion``, so the second would overwrite the first). The owners are a
    shared resource of the simulation (``"wall_owners"``), seen by every plugin."""
    owners = sim.resource("wall_owners", dict)
    for w in walls:
        other = owners.get(w.name)
        if other is not None and other is not op:
            raise StudyError(
                f"{where(sim, op)}.walls: wall {w.name!r} is already moved by "
                f"{where(sim, other)}; one operation per wall (combine motions in one "
                f"move_walls with a `sum` velocity)")
        owners[w.name] = op


def geometry_changed(sim: Any) -> None:
    """A wall's contact geometry changed without a motion the kernel can see (an opening
    opened or closed, a moved wall came to rest): ask for a neighbour rebuild, which also
    recomputes the kernel's per-wall contact candidates (the kernel checks a wall whose
    ``motion`` is all zero only against the particles near it at the last build)."""
    sim.radii_changed()


def set_motion(sim: Any, walls: list[Any], velocity: np.ndarray, omega: np.ndarray,
               origin: np.ndarray, was_moving: bool) -> bool:
    """Set ``wall.motion`` of ``walls``; returns whether they move. A wall that stops
    after moving triggers :func:`geometry_changed` (its candidates are stale)."""
    rotating = bool(np.any(omega))
    for w in walls:
        w.motion[0:3] = velocity
        w.motion[3:6] = omega
        w.motion[6:9] = origin if rotating else 0.0
    moving = bool(np.any(velocity)) or rotating
    if was_moving and not moving:
        geometry_changed(sim)
    return moving


def translate_walls(sim: Any, walls: list[Any], shift: np.ndarray, velocity: np.ndarray,
                    was_moving: bool) -> bool:
    """Move ``walls`` by ``shift`` [m] this step, at ``velocity`` [m/s] (their motion for
    the contact kernels, no rotation); returns whether they move (:func:`set_motion`)."""
    if np.any(shift):
        for w in walls:
            w.move(shift)
    return set_motion(sim, walls, velocity, np.zeros(3), np.zeros(3), was_moving)


def up_axis(sim: Any, op: Any) -> None:
    """Operations that talk of heights need gravity along -z."""
    g = np.asarray(sim.gravity, dtype=np.float64)
    if np.linalg.norm(g) > 0 and not (abs(g[0]) + abs(g[1]) <= 1e-12 * abs(g[2]) and g[2] < 0):
        raise StudyError(f"{where(sim, op)}: heights are along z, so gravity must point to "
                         f"-z; got gravity {g.tolist()}")


# ----------------------------------------------------------------------------- record streams

def material_flags(sim: Any) -> dict[str, Any]:
    """CF attributes of a material-index variable (the CSV copy writes the names)."""
    names = ["_".join(n.split()) for n in sim.materials.names]
    return {"flag_values": np.arange(len(names), dtype=np.int32),
            "flag_meanings": " ".join(names)}


# ----------------------------------------------------------------------------- ledger

class Ledger:
    """What the boundary operations charged and consumed in one simulation."""

    def __init__(self, sim: Any) -> None:
        self.rebase(sim)

    def rebase(self, sim: Any) -> None:
        """Start the books afresh from the particles present now (and forget earlier
        removals): used when a run is resumed from a checkpoint written without the
        ledger (by a version that kept no operation state)."""
        st = sim.state
        self.charged_count = int(st.n)
        self.charged_mass = float(st.mass[: st.n].sum())
        #: ids below this are accounted for in charged_*
        self.known_next_id = int(st.next_id)
        self.consumed_mass = 0.0
        self.consumed_count = 0  # radius changes made (not particles lost)
        self._seen_removed = 0
        self.removed_count = 0
        self.removed_mass = 0.0
        self.removed_by_reason: dict[int, list[float]] = {}
        self.removed_by_material: dict[int, list[float]] = {}
        self._seen_removed = len(sim.removed)

    # --- checkpoints
    def state_dict(self) -> dict[str, Any]:
        return {"charged_count": self.charged_count, "charged_mass": self.charged_mass,
                "known_next_id": self.known_next_id, "consumed_mass": self.consumed_mass,
                "consumed_count": self.consumed_count, "seen_removed": self._seen_removed,
                "removed_count": self.removed_count, "removed_mass": self.removed_mass,
                # JSON keys are strings: as lists of [key, count, mass]
                "by_reason": [[k, *v] for k, v in self.removed_by_reason.items()],
                "by_material": [[k, *v] for k, v in self.removed_by_material.items()]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.charged_count = int(state["charged_count"])
        self.charged_mass = float(state["charged_mass"])
        self.known_next_id = int(state["known_next_id"])
        self.consumed_mass = float(state["consumed_mass"])
        self.consumed_count = int(state["consumed_count"])
        self._seen_removed = int(state["seen_removed"])
        self.removed_count = int(state["removed_count"])
        self.removed_mass = float(state["removed_mass"])
        # insertion order kept: later sums over these dicts add in the same order
        self.removed_by_reason = {int(k): [int(c), float(m)] for k, c, m in state["by_reason"]}
        self.removed_by_material = {int(k): [int(c), float(m)]
                                    for k, c, m in state["by_material"]}

    # --- insertions
    def insert(self, sim: Any, batch: ParticleBatch) -> np.ndarray:
        """``sim.insert(batch)`` and record the charged count and mass."""
        self.sync(sim)
        st = sim.state
        first = st.n
        ids = sim.insert(batch)
        # velocity Verlet needs F(t) of a new particle for the first half kick; the
        # kernel leaves it 0, so the step would miss half a kick of weight and the energy
        # guard would see kinetic energy that no potential energy paid for. The new
        # particles overlap nothing (they were placed clear), so F(t) is their weight.
        new = slice(first, st.n)
        st.force[new] = st.mass[new, None] * np.asarray(sim.gravity)[None, :]
        st.torque[new] = 0.0
        self.charged_count += len(ids)
        self.charged_mass += float(st.mass[first: st.n].sum())
        self.known_next_id = int(st.next_id)
        return ids

    def sync(self, sim: Any) -> None:
        """Count insertions made by others (ids the ledger has not seen)."""
        st = sim.state
        if st.next_id == self.known_next_id:
            return
        lo, hi = self.known_next_id, int(st.next_id)
        ids = st.ids[: st.n]
        new = (ids >= lo) & (ids < hi)
        self.charged_count += int(new.sum())
        self.charged_mass += float(st.mass[: st.n][new].sum())
        present = set(ids[new].tolist())
        for _, pid, _, mass, _ in sim.removed[self._seen_removed:]:
            if lo <= pid < hi and pid not in present:
                self.charged_count += 1
                self.charged_mass += mass
        self.known_next_id = hi

    # --- radius changes
    def set_radius(self, sim: Any, index: np.ndarray, radius: np.ndarray, keep: str) -> None:
        """``state.set_radius`` and record the mass it takes away (keep="density")."""
        st = sim.state
        before = float(st.mass[index].sum())
        st.set_radius(index, radius, sim.materials.density, keep=keep)
        self.consumed_mass += before - float(st.mass[index].sum())
        self.consumed_count += len(index)
        sim.radii_changed()

    # --- removals
    def read_removed(self, sim: Any) -> None:
        self.sync(sim)
        for _, _, mat, mass, reason in sim.removed[self._seen_removed:]:
            self.removed_count += 1
            self.removed_mass += mass
            r = self.removed_by_reason.setdefault(int(reason), [0, 0.0])
            r[0] += 1
            r[1] += mass
            m = self.removed_by_material.setdefault(int(mat), [0, 0.0])
            m[0] += 1
            m[1] += mass
        self._seen_removed = len(sim.removed)

    def balance(self, sim: Any) -> dict[str, float]:
        """Charged, present, removed, consumed (count and mass) and the residuals."""
        self.read_removed(sim)
        st = sim.state
        present_mass = float(st.mass[: st.n].sum())
        return {
            "charged_count": self.charged_count, "present_count": int(st.n),
            "removed_count": self.removed_count,
            "count_residual": self.charged_count - int(st.n) - self.removed_count,
            "charged_mass": self.charged_mass, "present_mass": present_mass,
            "removed_mass": self.removed_mass, "consumed_mass": self.consumed_mass,
            "mass_residual": self.charged_mass - present_mass - self.removed_mass
            - self.consumed_mass,
        }


def ledger(sim: Any) -> Ledger:
    """The simulation's mass ledger, a shared resource (``"mass_ledger"``) every operation
    that charges or removes particles books into (created on first use: call it in
    ``attach``)."""
    led = sim.resource("mass_ledger")
    if led is None:
        led = sim.resource("mass_ledger", lambda: Ledger(sim))
        # removals logged before the ledger existed: those particles were charged too
        led._seen_removed = 0
        for _, _, _, mass, _ in sim.removed:
            led.charged_count += 1
            led.charged_mass += mass
    return led


# ----------------------------------------------------------------------------- checkpoints

class WallPoses:
    """The geometry of the walls an operation moves, for checkpoints.

    A wall's place lives in its numpy array attributes (points, normals, frames, the
    rotation and translation of a mesh: true of every built-in wall), which ``move``
    rewrites; the kernel checkpoints only ``wall.motion``. Putting a wall back at its
    displacement from the configured place in one move would round differently from the
    run of per-step moves, so the arrays themselves are saved: those that differ (bit for
    bit) from what the wall had when the operation attached, which a freshly built wall
    has again on resume. A mesh's triangles never move and are not saved.
    """

    def __init__(self, walls: list[Any]) -> None:
        self.walls = walls
        # digests, not copies: a mesh wall's triangles may be large
        self._initial = [{k: self._digest(v) for k, v in self._arrays(w).items()}
                         for w in walls]

    @staticmethod
    def _arrays(wall: Any) -> dict[str, np.ndarray]:
        return {k: v for k, v in vars(wall).items()
                if isinstance(v, np.ndarray) and k != "motion"}  # motion: the kernel's

    @staticmethod
    def _digest(v: np.ndarray) -> tuple[str, tuple[int, ...], bytes]:
        data = np.ascontiguousarray(v).reshape(-1).view(np.uint8)
        return v.dtype.str, v.shape, hashlib.blake2b(data).digest()

    def state_dict(self) -> list[dict[str, Any]]:
        out = []
        for wall, initial in zip(self.walls, self._initial, strict=True):
            changed = {}
            for k, v in self._arrays(wall).items():
                if initial.get(k) != self._digest(v):  # bit for bit: -0.0 is not 0.0
                    changed[k] = {"dtype": v.dtype.str, "shape": list(v.shape),
                                  "data": v.ravel().tolist()}
            out.append(changed)
        return out

    def load_state_dict(self, state: list[dict[str, Any]]) -> None:
        for wall, changed in zip(self.walls, state, strict=True):
            for k, a in changed.items():
                value = np.array(a["data"], dtype=np.dtype(a["dtype"])).reshape(a["shape"])
                setattr(wall, k, np.ascontiguousarray(value))
