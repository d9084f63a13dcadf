"""Rigid multi-sphere bodies: the kernel extension that integrates bodies and moves their
member spheres (templates and mass properties: :mod:`granflow.geometry.mass_properties`).

Bodies in the simulation
------------------------
:class:`RigidBodies` is a kernel *extension* (``sim.extensions``): the time loop calls
``drift(sim)`` right after the spheres' kick-drift and ``kick(sim)`` right after their
second kick (see :mod:`granflow.engine.simulation`). Bodies are stored as a structure of arrays
(permanent id, template, centre of mass, orientation quaternion, velocity, world angular
momentum and angular velocity, mass, principal inertia, member index range and
body-frame member offsets).

Each member sphere is a particle of the state with

* ``flags |= BODY_MEMBER`` (the sphere integrator skips it; the body moves it),
* ``body = `` the body's permanent id (the neighbour list skips pairs within one body),
* ``contact_mass = `` the body's mass (what contact damping sees),
* ``mass`` = a share of the body mass: density x the template's ``member_volume``
  (the body volume in proportion to r^3, or a lattice fill's cubes). The shares sum to
  the body mass, so the members' weights sum to the body's weight; their spurious moment
  about the centre of mass is removed in the gather (see :mod:`granflow.engine.rigid_body_kernels`).

The kernel's step energies count each member as a free sphere; ``kick`` replaces the
members' share by the body's exact kinetic (``M V^2/2 + omega.L/2``) and potential
(``-M g.X``) energy, so the energy guard and the output's energies are those of the
bodies. Freezing all members of a body (``state.set_fixed``) freezes the body.

A body whose member is removed (an outlet, say) is removed whole, at the next drift.

Periodic domains: the neighbour build wraps every particle, members included, back into
the period one by one (their ``image`` flags count the wraps), while a body's centre of
mass is never wrapped. The body kernels therefore see the members unwrapped (``position +
image x period``, on a copy of the positions) and the members they place are written
back wrapped by their own image flags, so that a body straddling a periodic face keeps
the lever arms of its members and each member stays where the neighbour list has it.

Bodies are made of member spheres already in the state (:meth:`RigidBodies.add_bodies`,
before the run: the bodies plugin's ``rigid_bodies`` operation does it for its
insertions) or inserted during the run with their members (:meth:`RigidBodies.insert`,
in an operation's ``before_step``: the ``insert_bodies`` operation).

Checkpoints: :meth:`RigidBodies.state_arrays` / :meth:`RigidBodies.load_state_arrays`
give and take everything the bodies need to continue bit for bit (the templates come
from the study again); load them after the particle state.

Output (the output hook of :mod:`granflow.interfaces`): a netCDF group ``bodies`` with
the dimension ``body`` (unlimited; the index is the permanent body id, rows of bodies not
present are NaN) and per body the template index (names in ``template_name``), mass,
principal moments of inertia, first member particle id and member count; per frame the
centre of mass, the orientation quaternion (w, x, y, z; it turns the body frame into the
world frame: member = position + R(q) offset), the velocity and the world angular
velocity. At the root, ``particle_body`` gives each particle's body id (-1: none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from granflow.engine import rigid_body_kernels as bk
from granflow.engine.state import BODY_MEMBER, FIXED
from granflow.geometry.mass_properties import BodyTemplate, quat_to_matrix
from granflow.interfaces import (
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleBatch,
    Rows,
)

# ----------------------------------------------------------------------------- extension


_FLOAT3 = ("position", "velocity", "angular_momentum", "omega", "inertia", "gravity_moment",
           "force", "torque")
_FLOAT1 = ("mass",)
_INT1 = ("ids", "template", "member_start", "member_count", "member_first_id",
         "offset_start")


@dataclass
class NewBodies:
    """Bodies to add whose members are already particles ``member_start[b] ..`` of the
    state (placed by the caller at ``position + R(quaternion) offset``)."""

    template: np.ndarray        # (nb,) int: index into RigidBodies.templates
    scale: np.ndarray           # (nb,) length scale of each body relative to its template
    density: np.ndarray         # (nb,) [kg/m^3]
    position: np.ndarray        # (nb, 3) centre of mass
    quaternion: np.ndarray      # (nb, 4)
    member_start: np.ndarray    # (nb,) int: particle index of the first member
    velocity: np.ndarray | None = None         # (nb, 3)
    angular_velocity: np.ndarray | None = None  # (nb, 3) world


class RigidBodies:
    """The rigid bodies of a simulation: a kernel extension with ``drift`` / ``kick``.

    Create it with :meth:`attach_to` (once per simulation), register templates with
    :meth:`add_template` and make bodies of already inserted member spheres with
    :meth:`add_bodies` (before the run) or insert bodies with :meth:`insert` (during
    the run)."""

    def __init__(self, capacity: int = 64) -> None:
        self.n = 0
        self.next_id = 0
        self.templates: list[BodyTemplate] = []
        self._allocate(max(capacity, 16))
        self.offset = np.zeros((0, 3))
        self._seen = (-1, -1)  # (state.n, state.next_id) the member indices are valid for
        self._stats = np.zeros((0, 5))
        # output: static rows written so far (body ids / particle ids below these marks;
        # templates); output bookkeeping only, not simulation state
        self._out_bodies = 0
        self._out_particles = 0
        self._out_templates = 0

    # -------------------------------------------------------------- storage
    def _allocate(self, capacity: int) -> None:
        n = self.n
        for f in _FLOAT3:
            old = self.__dict__.get(f)
            new = np.zeros((capacity, 3))
            if old is not None:
                new[:n] = old[:n]
            setattr(self, f, new)
        old = self.__dict__.get("quaternion")
        q = np.zeros((capacity, 4))
        q[:, 0] = 1.0
        if old is not None:
            q[:n] = old[:n]
        self.quaternion = q
        for f in _FLOAT1:
            old = self.__dict__.get(f)
            new = np.zeros(capacity)
            if old is not None:
                new[:n] = old[:n]
            setattr(self, f, new)
        for f in _INT1:
            old = self.__dict__.get(f)
            new = np.zeros(capacity, np.int64)
            if old is not None:
                new[:n] = old[:n]
            setattr(self, f, new)
        self.capacity = capacity

    def live(self, name: str) -> np.ndarray:
        return getattr(self, name)[: self.n]

    # -------------------------------------------------------------- setup
    @classmethod
    def attach_to(cls, sim: Any) -> RigidBodies:
        """The simulation's RigidBodies extension, created and appended if missing."""
        for ext in sim.extensions:
            if isinstance(ext, RigidBodies):
                return ext
        ext = cls()
        sim.extensions.append(ext)
        return ext

    def add_template(self, template: BodyTemplate) -> int:
        for k, t in enumerate(self.templates):
            if t is template:
                return k
        self.templates.append(template)
        return len(self.templates) - 1

    def add_bodies(self, sim: Any, new: NewBodies, energy: str = "reference") -> np.ndarray:
        """Turn member spheres already in ``sim.state`` into rigid bodies; returns the
        new body ids.

        Corrects the simulation's energy bookkeeping, where the members were counted as
        free spheres of their own mass: by the difference to the bodies' exact energy,
        in ``sim.energy_reference`` (``energy="reference"``: bodies made before the run,
        after the reference was taken) or ``sim.energy_injected`` (``"injected"``:
        bodies inserted during the run with ``sim.insert``)."""
        if energy not in ("reference", "injected"):
            raise ValueError(f"energy: {energy!r} is not 'reference' or 'injected'")
        st = sim.state
        k = len(new.template)
        if k == 0:
            return np.zeros(0, np.int64)
        if self.n + k > self.capacity:
            self._allocate(max(2 * self.capacity, self.n + k))
        g = np.asarray(sim.gravity, dtype=np.float64)
        before = _member_energy(st, self._member_rows(new), g)
        sl = slice(self.n, self.n + k)
        counts = np.array([self.templates[t].count for t in new.template], np.int64)
        ostart = len(self.offset) + np.concatenate([[0], np.cumsum(counts)[:-1]])
        offsets = [self.templates[t].offsets * s for t, s in zip(new.template, new.scale,
                                                                 strict=True)]
        self.offset = np.ascontiguousarray(np.concatenate([self.offset, *offsets]))
        ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        self.ids[sl] = ids
        self.next_id += k
        self.template[sl] = new.template
        self.member_start[sl] = new.member_start
        self.member_count[sl] = counts
        self.member_first_id[sl] = st.ids[new.member_start]
        self.offset_start[sl] = ostart
        self.position[sl] = new.position
        q = np.asarray(new.quaternion, dtype=np.float64)
        self.quaternion[sl] = q / np.linalg.norm(q, axis=1)[:, None]
        vel = np.zeros((k, 3)) if new.velocity is None else new.velocity
        self.velocity[sl] = vel
        for b in range(k):
            t = self.templates[new.template[b]]
            s, rho = float(new.scale[b]), float(new.density[b])
            bi = self.n + b
            self.mass[bi] = rho * t.volume * s**3
            self.inertia[bi] = rho * t.principal_moments * s**5
            r = t.radii * s
            share = rho * t.member_volume * s**3
            rows = slice(int(new.member_start[b]), int(new.member_start[b]) + t.count)
            st.mass[rows] = share
            st.inv_mass[rows] = 1.0 / share
            st.inertia[rows] = 0.4 * share * r**2
            st.inv_inertia[rows] = 1.0 / st.inertia[rows]
            st.contact_mass[rows] = self.mass[bi]
            st.body[rows] = ids[b]
            st.flags[rows] |= BODY_MEMBER
            self.gravity_moment[bi] = (share[:, None] * t.offsets * s).sum(axis=0) \
                / self.mass[bi]
            w = np.zeros(3) if new.angular_velocity is None else new.angular_velocity[b]
            R = quat_to_matrix(self.quaternion[bi])
            I_world = R @ np.diag(self.inertia[bi]) @ R.T
            self.angular_momentum[bi] = I_world @ w
            self.omega[bi] = w
        self.n += k
        pos, rows, shift = self._unwrapped(sim)
        bk.place_members(self.n, pos, st.velocity, st.angular_velocity,
                         self.position, self.quaternion, self.velocity, self.omega,
                         self.member_start, self.member_count, self.offset_start, self.offset)
        self._wrap_back(sim, pos, rows, shift)
        after = self._body_energy(slice(self.n - k, self.n), g)
        parts = after - before
        delta = float(parts.sum())
        if energy == "reference":
            sim.energy_reference = getattr(sim, "energy_reference", 0.0) + delta
            # the step statistics of the state before the first step (what frame 0
            # reports) counted the members as free spheres of their own mass: make them
            # the bodies' (a spinning clump's energy is all rotational)
            stats = getattr(sim, "last_stats", None)
            if stats is not None:
                stats[:3] += parts
        else:
            sim.energy_injected = getattr(sim, "energy_injected", 0.0) + delta
        sim.neighbours.needs_build = True
        self._seen = (st.n, st.next_id)
        return ids

    def insert(self, sim: Any, batch: ParticleBatch, new: NewBodies) -> np.ndarray:
        """Insert bodies during a run (in an operation's ``before_step``): their member
        spheres ``batch`` go in with ``sim.insert`` and become the bodies ``new``, whose
        ``member_start`` counts from the batch's first sphere; returns the body ids.

        Their energy is put in (``sim.energy_injected``), exact for the bodies (see
        :meth:`add_bodies`, ``energy="injected"``); their weight acts from the first half
        kick on, at the centre of mass. The particles go to the output file with their
        member masses (shares of the body mass)."""
        self._sync(sim)  # particles removed earlier in this step move members' indices
        st = sim.state
        first = st.n
        # the kernel writes a particle's mass to the output when it inserts it, but a
        # member's mass is known only once its body is made: the output gets them after
        with sim.output.holding_new_particles():
            pids = sim.insert(batch)
            placed = replace(new, member_start=np.asarray(new.member_start) + first)
            ids = self.add_bodies(sim, placed, energy="injected")
        rows = slice(first, st.n)
        # F(t) of the first half kick: sim.insert gave each member the weight of a whole
        # sphere; the shares' weights sum to the body's
        st.force[rows] = st.mass[rows, None] * np.asarray(sim.gravity, dtype=np.float64)
        st.torque[rows] = 0.0
        sim.output.particles_added(sim, pids, rows)
        return ids

    def _member_rows(self, new: NewBodies) -> np.ndarray:
        counts = [self.templates[t].count for t in new.template]
        return np.concatenate([np.arange(s, s + c) for s, c in zip(new.member_start, counts,
                                                                   strict=True)])

    def _body_energy(self, sl: slice, g: np.ndarray) -> np.ndarray:
        """(translational, rotational kinetic, gravitational) energy of bodies ``sl``."""
        m = self.mass[sl]
        return np.array([0.5 * float((m[:, None] * self.velocity[sl] ** 2).sum()),
                         0.5 * float((self.omega[sl] * self.angular_momentum[sl]).sum()),
                         -float((m[:, None] * self.position[sl] * g).sum())])

    # -------------------------------------------------------------- bookkeeping
    def _sync(self, sim: Any) -> None:
        """Re-find member indices after particles were removed (stable compaction);
        remove bodies that lost a member."""
        st = sim.state
        if self._seen == (st.n, st.next_id) or self.n == 0:
            return
        if st.n == 0:  # every particle is gone, and every body with them
            self._keep(np.zeros(self.n, bool))
            self._seen = (st.n, st.next_id)
            return
        ids = st.ids[: st.n]
        first = np.searchsorted(ids, self.member_first_id[: self.n])
        last_id = self.member_first_id[: self.n] + self.member_count[: self.n] - 1
        last = np.searchsorted(ids, last_id)
        ok = ((first < st.n) & (last < st.n)
              & (ids[np.minimum(first, st.n - 1)] == self.member_first_id[: self.n])
              & (ids[np.minimum(last, st.n - 1)] == last_id)
              & (last - first + 1 == self.member_count[: self.n]))
        if not ok.all():
            # remove what is left of broken bodies, then keep the whole ones
            doomed = np.zeros(st.n, bool)
            for b in np.flatnonzero(~ok):
                lo = np.searchsorted(ids, self.member_first_id[b])
                hi = np.searchsorted(ids, last_id[b], side="right")
                doomed[lo:hi] = True
            self._keep(ok)
            if doomed.any():
                from granflow.io.output import RemovalReason

                sim.remove(doomed, RemovalReason.REMOVED_BY_PLUGIN)
            ids = st.ids[: st.n]
            first = np.searchsorted(ids, self.member_first_id[: self.n])
        self.member_start[: self.n] = first
        self._seen = (st.n, st.next_id)

    def _keep(self, ok: np.ndarray) -> None:
        k = int(ok.sum())
        rows = np.flatnonzero(ok)
        counts = self.member_count[rows]
        new_off = [self.offset[s: s + c] for s, c in zip(self.offset_start[rows], counts,
                                                          strict=True)]
        for f in (*_FLOAT3, *_FLOAT1, *_INT1, "quaternion"):
            a = getattr(self, f)
            a[:k] = a[rows]
        self.offset = (np.ascontiguousarray(np.concatenate(new_off)) if k
                       else np.zeros((0, 3)))
        self.offset_start[:k] = np.concatenate([[0], np.cumsum(counts)[:-1]]) if k else 0
        self.n = k

    # -------------------------------------------------------------- periodic images
    @staticmethod
    def _unwrapped(sim: Any) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """The positions the body kernels work on: the state's own array without
        periodic boundaries; else a copy with the members unwrapped (``rows``: the member
        rows, ``shift``: what was added to them)."""
        st = sim.state
        pbc = getattr(sim, "periodic", None)
        if pbc is None:
            return st.position, None, None
        rows = np.flatnonzero(st.flags[: st.n] & BODY_MEMBER)
        shift = st.image[rows] * pbc.length3
        pos = st.position.copy()
        pos[rows] += shift
        return pos, rows, shift

    @staticmethod
    def _wrap_back(sim: Any, pos: np.ndarray, rows: np.ndarray | None,
                   shift: np.ndarray | None) -> None:
        """The members the kernels placed in ``pos`` into the state, each wrapped by
        its own image flags (nothing to do without periodic boundaries)."""
        if rows is None:
            return
        sim.state.position[rows] = pos[rows] - shift

    # -------------------------------------------------------------- time loop phases
    def drift(self, sim: Any) -> None:
        """First half kick and drift of the bodies; members placed at t + dt."""
        self._sync(sim)
        if self.n == 0:
            return
        st = sim.state
        pos, rows, shift = self._unwrapped(sim)
        bk.bodies_drift(self.n, sim.dt, sim.gravity, pos, st.velocity,
                        st.angular_velocity, st.force, st.torque, st.flags, self.position,
                        self.quaternion, self.velocity, self.angular_momentum, self.omega,
                        self.mass, self.inertia, self.gravity_moment, self.member_start,
                        self.member_count, self.offset_start, self.offset, self.force,
                        self.torque)
        self._wrap_back(sim, pos, rows, shift)

    def kick(self, sim: Any) -> None:
        """Second half kick from the members' forces at t + dt; members' velocities; the
        bodies' energies and fastest member into the step statistics (the sphere kick
        left the members out)."""
        if self.n == 0:
            return
        st = sim.state
        if self._stats.shape[0] < self.n:
            self._stats = np.zeros((self.capacity, 5))
        stats = self._stats
        pos = self._unwrapped(sim)[0]  # read only: the kick moves no member
        bk.bodies_kick(self.n, sim.dt, sim.gravity, pos, st.velocity,
                       st.angular_velocity, st.force, st.torque, st.flags, self.position,
                       self.quaternion, self.velocity, self.angular_momentum, self.omega,
                       self.mass, self.inertia, self.gravity_moment, self.member_start,
                       self.member_count, self.force, self.torque, stats)
        c = stats[: self.n]
        s = sim.last_stats
        s[0] += float(c[:, 0].sum())
        s[1] += float(c[:, 1].sum())
        s[2] += float(c[:, 2].sum())
        if not math.isfinite(s[0] + s[1] + s[2]):
            s[5] = 1.0  # as the sphere kick flags it: the guard finds which
        b = int(np.argmax(c[:, 3]))
        if c[b, 3] > s[3] ** 2:
            s[3] = float(np.sqrt(c[b, 3]))
            s[4] = float(c[b, 4])

    # -------------------------------------------------------------- diagnostics
    def kinetic_energy(self) -> tuple[float, float]:
        """Translational and rotational kinetic energy of all bodies [J]."""
        n = self.n
        ke_t = 0.5 * float((self.mass[:n, None] * self.velocity[:n] ** 2).sum())
        ke_r = 0.5 * float((self.omega[:n] * self.angular_momentum[:n]).sum())
        return ke_t, ke_r

    def frozen(self, sim: Any) -> np.ndarray:
        return (sim.state.flags[self.member_start[: self.n]] & FIXED) != 0

    # -------------------------------------------------------------- output
    def output_variables(self, sim: Any) -> OutputDeclaration | None:
        """The ``bodies`` group and ``particle_body`` (see the module notes)."""
        if self.next_id == 0 and not self.templates:
            return None
        g = "bodies/"
        body, t_body = ("body",), ("time", "body")

        def var(name: str, dims: tuple[str, ...], units: str, long_name: str,
                dtype: str = "f8", **attrs: Any) -> OutputVariable:
            return OutputVariable(g + name, dims, units, long_name, dtype, attrs=attrs)

        return OutputDeclaration(
            dimensions=[OutputDimension(g + "body"), OutputDimension(g + "template"),
                        OutputDimension(g + "quaternion", 4),
                        OutputDimension(g + "principal_axis", 3)],
            variables=[
                var("quaternion_component", ("quaternion",), "1", "quaternion component",
                    "str"),
                var("template_name", ("template",), "1", "body template name", "str"),
                var("template_member_count", ("template",), "1",
                    "sub-spheres of the template", "i8"),
                var("body_id", body, "1", "permanent body id", "i8", cf_role="trajectory_id"),
                var("template", body, "1", "template index of the body (see template_name)",
                    "i8"),
                var("mass", body, "kg", "body mass"),
                var("principal_inertia", body + ("principal_axis",), "kg m2",
                    "principal moments of inertia (body frame axes)"),
                var("first_particle", body, "1", "permanent id of the first member particle "
                    "(members have consecutive ids)", "i8"),
                var("member_count", body, "1", "number of member particles", "i8"),
                var("body_count", ("time",), "1", "number of bodies present", "i8"),
                var("position", t_body + ("spatial",), "m", "body centre of mass position"),
                var("orientation", t_body + ("quaternion",), "1",
                    "unit quaternion (w, x, y, z) turning the body frame into the world "
                    "frame"),
                var("velocity", t_body + ("spatial",), "m s-1",
                    "body centre of mass velocity"),
                var("angular_velocity", t_body + ("spatial",), "rad s-1",
                    "body angular velocity (world frame)"),
                OutputVariable("particle_body", ("particle",), "1",
                               "rigid body id of the particle (-1: not a body member)", "i8"),
            ],
            static={g + "quaternion_component": ["w", "x", "y", "z"]},
            group_attrs={"bodies": {"description": "rigid multi-sphere bodies; the body "
                                    "index is the permanent body id"}},
        )

    def frame_output(self, sim: Any) -> dict[str, Any]:
        # reads the body arrays only (no _sync: that may remove particles, and output must
        # change no result); a body that lost a member after this step's drift is still
        # here, and goes at the next drift
        n = self.n
        ids = self.ids[:n]
        g = "bodies/"
        out: dict[str, Any] = {
            g + "body_count": n,
            g + "position": Rows(ids, self.position[:n]),
            g + "orientation": Rows(ids, self.quaternion[:n]),
            g + "velocity": Rows(ids, self.velocity[:n]),
            g + "angular_velocity": Rows(ids, self.omega[:n]),
        }
        new = np.flatnonzero(ids >= self._out_bodies)  # static rows once per body
        if len(new):
            nid = ids[new]
            out.update({
                g + "body_id": Rows(nid, nid),
                g + "template": Rows(nid, self.template[new]),
                g + "mass": Rows(nid, self.mass[new]),
                g + "principal_inertia": Rows(nid, self.inertia[new]),
                g + "first_particle": Rows(nid, self.member_first_id[new]),
                g + "member_count": Rows(nid, self.member_count[new]),
            })
        self._out_bodies = self.next_id
        if len(self.templates) != self._out_templates:
            out[g + "template_name"] = [t.name for t in self.templates]
            out[g + "template_member_count"] = [t.count for t in self.templates]
            self._out_templates = len(self.templates)
        st = sim.state
        rows = np.flatnonzero(st.ids[: st.n] >= self._out_particles)
        if len(rows):
            out["particle_body"] = Rows(st.ids[rows], st.body[rows])
        self._out_particles = int(st.next_id)
        return out

    # -------------------------------------------------------------- checkpoints
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit for bit (templates are rebuilt from the
        study, so only their count is stored as a check)."""
        out = {f: getattr(self, f)[: self.n].copy() for f in (*_FLOAT3, *_FLOAT1, *_INT1,
                                                             "quaternion")}
        out["offset"] = self.offset.copy()
        out["scalars"] = np.array([self.n, self.next_id, len(self.templates)], np.int64)
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        n, next_id, n_templates = (int(v) for v in arrays["scalars"])
        if n_templates != len(self.templates):
            raise ValueError(f"checkpoint holds bodies of {n_templates} templates, the "
                             f"study makes {len(self.templates)}")
        if n > self.capacity:
            self._allocate(n)
        for f in (*_FLOAT3, *_FLOAT1, *_INT1, "quaternion"):
            getattr(self, f)[:n] = arrays[f]
        self.offset = np.ascontiguousarray(arrays["offset"], dtype=np.float64)
        self.n = n
        self.next_id = next_id
        self._seen = (-1, -1)


def _member_energy(st: Any, rows: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(translational, rotational kinetic, gravitational) energy the step statistics count
    for particles ``rows`` as free spheres."""
    m = st.mass[rows]
    return np.array([0.5 * float((m[:, None] * st.velocity[rows] ** 2).sum()),
                     0.5 * float((st.inertia[rows, None] * st.angular_velocity[rows] ** 2)
                                 .sum()),
                     -float((m[:, None] * st.position[rows] * g).sum())])
