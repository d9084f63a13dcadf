"""Accuracy beside speed: the figures every run reports on how well it was resolved.

A faster setting (a larger dt, a softer or stiffer contact) may cost accuracy; these
figures, printed in the closing summary of ``granflow run`` and written into the
output's global attributes (``accuracy_*``) at the end of a run, interrupted or not, show
it:

* **Overlap** relative to the radius (a pair: to the smaller radius): the largest over
  every step (from the deepest-contact figure the contact kernels return each step) and
  the mean over the touching contacts of the sampled states.
* **Coulomb limit**: the share of loaded contacts (normal force > 0) whose tangential
  force is at the Coulomb limit, ``|Ft| = mu Fn`` (the law truncated the spring; see
  :data:`granflow.engine.contact_energy_kernels.COULOMB_TOLERANCE`), over the sampled
  states and at the last one.
* **Time step** as fractions of the Rayleigh time and of the Hertz contact time the run
  checked at its start (:mod:`granflow.engine.timestep`).
* **Energy balance**: what was put in = what is stored + what was dissipated + residual::

      initial (kinetic, rotational, elastic, bonds at the start)
        + work of gravity (minus the change of gravitational energy, counting what
          inserted particles brought and removed ones took)
        + kinetic energy of particles inserted later - of particles removed (outlets)
        + work of moving walls + of operations + other (bodies, bonds)
      = kinetic + elastic (contacts' springs and bonds) + dissipated + residual

  with the residual relative to the input. **Every run** (unless its study sets
  ``run.energy_balance: false``, or the law has no balance kernels or no spring-dashpot
  form) keeps dissipated apart from residual without splitting it by mechanism, "the
  balance": what the contacts and rolling resistance took from the particles' motion, the
  sum of (F - weight) . v + T . w at the full-step velocities after each kick (summed by
  the closing kick itself, or from the contacts' forces kept after the contact stages
  where a later stage adds forces: drag, bonds, operations; see
  :func:`granflow.engine.forces.forces_after_contacts`), plus the moving walls' input,
  less the work into the normal springs (trapezoidal over each step, summed in the law's
  ``balance_kernels``) and less the tangential springs' energy gained: exact bookkeeping
  of what velocity Verlet does, so the residual is its quadrature error of the elastic
  forces, second order in dt, with no velocity estimated (see
  :mod:`granflow.engine.contact_energy_kernels`). What a later force stage takes from the
  motion and books itself (``sim.book_dissipation``: the joint springs' dashpots, at the
  half-step velocities their force pass sees, so first order in dt) is added to the
  dissipated energy (``dissipated_booked``); the work that gas drag and operations book
  with ``sim.book_energy`` counts as input (``other``, ``operations``), and a later stage
  that books nothing leaves its work in the residual. Measured with
  ``benchmarks/run_accuracy_cost.py``: a few per cent of a step. Dissipation is
  accumulated step by step by mechanism (normal damping, tangential damping and Coulomb
  sliding at particle and at wall contacts, rolling resistance; sliding is the tangential
  work neither stored in the springs nor damped, see :mod:`granflow_analyses.dissipation`)
  when the study sets ``run.energy_ledger: true`` or asks for the analysis
  ``frictional_work`` (``granflow_analyses``). With ``run.energy_ledger`` a contact law
  with ledger kernels (``ledger_kernels``: the built-in ``hertz_mindlin`` and
  ``linear_spring_dashpot``) sums each contact's dissipated power in its own contact pass,
  where the damping and sliding forces are at hand, per thread chunk
  (:mod:`granflow.engine.contact_energy_kernels`, the fused ledger), with the full-step
  velocities extrapolated from the step before (the half-step velocities plus each
  particle's half kick of the step, kept by the step's kick-drift pass as it kicks, in
  single precision: :data:`_PREVIOUS_DTYPE`), so the balance stays second order in dt
  while the velocities are smooth from step to step: about +4 % of a step on P1 early in
  its settling and +16 % on a dense bed of its size (the parts of
  ``benchmarks/run_accuracy_cost.py``; the kick-drift pass's keeping, the wall kernel and,
  most of it on the dense bed, the pair kernel's gather of each partner's row, not the
  powers' arithmetic), not free, hence not on by default (the balance above is). A
  velocity that flips every step (the spin jitter of ``constant_torque`` rolling at rest)
  defeats the extrapolation. ``frictional_work`` alone (or a law with the spring-dashpot
  form but no ledger kernels) gets one more pass over the contacts per step with the exact
  full-step velocities (+40 to +160 %). Without the balance or a ledger the summary gives
  "dissipated + residual" as one figure.

Sampled states are every step's (the ledger kernels sum the overlaps, loaded contacts
and contacts at the Coulomb limit in the same pass), or without the ledger the output
frames (the state after the frame's step). Elastic energy and dissipation need the contact law's
spring-dashpot form (``spring_dashpot_form()``, the built-in ``hertz_mindlin`` and
``linear_spring_dashpot`` give it; see :mod:`granflow.engine.contact_energy_kernels`);
another law gets the overlap, time step and energy-input figures only.

Everything accumulated is in :meth:`RunAccuracy.state_vector`, kept in restart files, so
a resumed run reports what an uninterrupted one would.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from granflow.engine import contact_energy_kernels as cek
from granflow.engine import forces

#: dissipation by mechanism, the order of RunAccuracy.dissipated [J]
MECHANISMS = ("normal_damping", "tangential_damping", "sliding", "wall_normal_damping",
              "wall_tangential_damping", "wall_sliding", "rolling")

#: the scalars of the state vector kept in restart files, in order
_SCALARS = ("started", "ledger_from_step", "initial_potential", "initial_elastic",
            "inserted_kinetic", "inserted_potential", "removed_kinetic", "removed_potential",
            "wall_input", "max_overlap", "overlap_sum", "touching_sampled", "loaded_sampled",
            "at_limit_sampled", "samples", "pair_tangential_elastic",
            "wall_tangential_elastic", "pair_tangential_work", "wall_tangential_work",
            "contact_absorbed", "elastic_work")

#: the per-particle field holding each particle's half kick of the step, v(t+dt/2) - v(t)
#: and w likewise (the fused ledger's estimate of the full step adds it to the half-step
#: velocities once more), written by the step's kick-drift pass as it kicks (with rigid
#: bodies, whose drift moves their members after that pass, it keeps v(t) and
#: :meth:`RunAccuracy.fused_inputs` takes the difference)
_PREVIOUS = "ledger_half_kicks"
#: ... held in single precision: the kick-drift pass writes the rows of every particle each
#: step and the pair kernel reads each partner's at random, and at 24 B a row instead of
#: 48 both cost less. The rounding moves a kick by at most 2^-24 of itself (with rigid
#: bodies, 2^-24 of the speeds), far below the extrapolation's O(dt^2) error
_PREVIOUS_DTYPE = np.float32
#: the ghosts' originals when a run has none
_NO_GHOSTS = np.zeros(0, dtype=np.int64)


#: the sums the fused ledger adds to every step, held in one array (RunAccuracy._books)
#: so that one compiled call adds a step's (cek.book_fused_step); the same names are
#: attributes of RunAccuracy
_BOOKS = ("pair_tangential_work", "wall_tangential_work", "wall_input", "overlap_sum",
          "touching_sampled", "loaded_sampled", "at_limit_sampled", "samples",
          "contact_absorbed", "elastic_work")


def _book(name: str, doc: str) -> property:
    index = _BOOKS.index(name)

    def get(self: RunAccuracy) -> float:
        return float(self._books[index])

    def put(self: RunAccuracy, value: float) -> None:
        self._books[index] = value

    return property(get, put, doc=doc)


def kinetic_and_potential(sim: Any, which: slice | np.ndarray) -> tuple[float, float]:
    """Kinetic (translational + rotational) and gravitational energy of the particles
    ``which`` [J] (gravitational: -m g . x, zero at the origin)."""
    st = sim.state
    m = st.mass[which]
    kinetic = 0.5 * float((m[:, None] * st.velocity[which] ** 2).sum()
                          + (st.inertia[which, None] * st.angular_velocity[which] ** 2).sum())
    return kinetic, -float((m[:, None] * st.position[which] * sim.gravity).sum())


class RunAccuracy:
    """The accuracy figures of one run (see the module notes). ``sim.accuracy``."""

    wall_input = _book("wall_input", "work of moving walls on the particles, from the "
                       "contacts (ledger only) [J]")
    overlap_sum = _book("overlap_sum", "sum of overlap / radius over the sampled contacts")
    touching_sampled = _book("touching_sampled", "touching contacts, summed over samples")
    loaded_sampled = _book("loaded_sampled", "loaded contacts, summed over samples")
    at_limit_sampled = _book("at_limit_sampled", "contacts at the Coulomb limit, summed "
                             "over samples")
    samples = _book("samples", "sampled states")
    pair_tangential_work = _book(
        "pair_tangential_work", "the work of the tangential forces on the particle "
        "contacts since the start (the fused ledger): what the springs store, the dashpots "
        "damp and the sliders dissipate [J]")
    wall_tangential_work = _book("wall_tangential_work", "the same at wall contacts [J]")
    contact_absorbed = _book(
        "contact_absorbed", "what the contacts (and rolling resistance) took from the "
        "particles' motion since the start, minus the moving walls' input (the balance) [J]")
    elastic_work = _book("elastic_work", "the work into the contacts' elastic normal springs "
                         "since the start, trapezoidal over each step (the balance) [J]")

    def __init__(self) -> None:
        self._books = np.zeros(len(_BOOKS))
        #: accumulate dissipation step by step (run.energy_ledger, or an analysis asked)
        self.ledger = False
        #: ... in the contact law's own pass (its ``ledger_kernels``), not a pass of its own
        self.fused = False
        #: whether a run may use the fused ledger (a benchmark turns it off to compare)
        self.fused_allowed = True
        #: every run's energy balance without the ledger: dissipated apart from the
        #: residual, in total (see the module notes); a benchmark may turn it off
        self.balance = False
        self.balance_allowed = True
        self._balance_params: np.ndarray | None = None
        self._balance_checked = False
        #: what the contacts gave each row in this step's force pass (the balance, when
        #: a later force stage adds to the forces; else None: the forces as they are)
        self._kept_force = np.zeros((0, 3))
        self._kept_torque = np.zeros((0, 3))
        self._kept_rows: int | None = None
        #: the contacts' power the closing kick sums where the forces are as they are
        self._kick_power = np.zeros(1)
        self.started = False
        #: the step from which dissipation was accumulated (0: from the start)
        self.ledger_from_step = 0
        self.initial_potential = 0.0
        self.initial_elastic = 0.0
        self.inserted_kinetic = 0.0
        self.inserted_potential = 0.0
        self.removed_kinetic = 0.0
        self.removed_potential = 0.0
        self.max_overlap = 0.0
        #: the energy in the tangential springs (pairs, walls) [J]: at the last step (the
        #: separate pass), when the ledger started (the fused ledger)
        self.pair_tangential_elastic = 0.0
        self.wall_tangential_elastic = 0.0
        #: dissipated energy by mechanism (MECHANISMS) [J]
        self.dissipated = np.zeros(len(MECHANISMS))
        #: the terms of the pair and wall contacts at the last evaluation
        self.pair_terms = cek.empty_terms()
        self.wall_terms = cek.empty_terms()
        self._form: np.ndarray | None = None
        self._has_form = False
        #: the half-step velocities the force pass saw, and the rolling torques it added
        #: (rows of the particles and periodic ghosts), kept for after the kick
        self._vel_half = np.zeros((0, 3))
        self._omega_half = np.zeros((0, 3))
        self._rolling_torque: np.ndarray | None = None
        #: the law's parameters with the fused ledger's columns
        self._ledger_params: np.ndarray | None = None

    # ------------------------------------------------------------------ setup
    def enable_ledger(self, sim: Any, who: str) -> None:
        """Accumulate dissipation by mechanism every step (``who`` asks; the error names
        it). Call before the run starts (an analysis' ``attach``)."""
        if not self.form_of(sim)[0]:
            raise ValueError(
                f"{who}: the contact law {sim.contact_law.type_name()!r} does not give its "
                "spring-dashpot form (spring_dashpot_form()), so its dissipation cannot be "
                "split by mechanism; hertz_mindlin and linear_spring_dashpot give it")
        self.ledger = True

    def form_of(self, sim: Any) -> tuple[bool, np.ndarray]:
        """(whether the law gives it, the law's spring-dashpot form per material pair)."""
        if self._form is None:
            law = sim.contact_law
            form = law.spring_dashpot_form() if hasattr(law, "spring_dashpot_form") else None
            self._has_form = form is not None
            n = sim.materials.count
            self._form = (np.ascontiguousarray(form, dtype=np.float64) if form is not None
                          else np.zeros((n, n, cek.N_FORM)))
        return self._has_form, self._form

    def start(self, sim: Any) -> None:
        """The reference state (after the first force pass, before the first step)."""
        self.evaluate(sim)
        self.initial_potential = float(sim.last_stats[2])
        self.initial_elastic = self.elastic_energy
        self.pair_tangential_elastic = float(self.pair_terms[cek.ELASTIC_TANGENTIAL])
        self.wall_tangential_elastic = float(self.wall_terms[cek.ELASTIC_TANGENTIAL])
        self.ledger_from_step = sim.step_count
        self._start_fused(sim)
        if not self.ledger:
            self._start_balance(sim)
        self.started = True
        self._note_deepest(sim)
        self._sample()

    def _start_fused(self, sim: Any) -> None:
        """Sum the dissipation in the contact law's pass when the law has ledger kernels
        and its form fits them (see :mod:`granflow.engine.contact_energy_kernels`)."""
        has_form, form = self.form_of(sim)
        kernels = getattr(type(sim.contact_law), "ledger_kernels", None)
        run = getattr(getattr(sim, "study", None), "run", None)
        wanted = run is not None and run.energy_ledger
        if not (self.fused_allowed and wanted and has_form and kernels is not None):
            return
        params = np.ascontiguousarray(sim.contact_law.pair_parameters(), dtype=np.float64)
        self._ledger_params = cek.ledger_parameters(form, params)
        if self._ledger_params is None:
            return
        self.fused = self.ledger = True
        # written by every step's kick-drift before it is read: nothing to keep in restarts
        sim.register_field(_PREVIOUS, 6, dtype=_PREVIOUS_DTYPE, checkpoint=False)
        for stats in ("pair_stats", "wall_stats"):
            if getattr(sim, stats).shape[0] < cek.LEDGER_STATS:
                setattr(sim, stats, np.zeros(cek.LEDGER_STATS))

    def _start_balance(self, sim: Any) -> None:
        """Draw up every run's balance when the law has balance kernels and a form they
        take, unless the study turned it off (``run.energy_balance: false``)."""
        if self._balance_parameters(sim) is not None:
            self.balance = True

    def _balance_parameters(self, sim: Any) -> np.ndarray | None:
        """The law's parameters with the balance's columns, if this run can draw up the
        balance (worked out once; the stats arrays made wide enough)."""
        if self._balance_params is None and not self._balance_checked:
            self._balance_checked = True
            has_form, form = self.form_of(sim)
            kernels = getattr(type(sim.contact_law), "balance_kernels", None)
            run = getattr(getattr(sim, "study", None), "run", None)
            wanted = run is None or getattr(run, "energy_balance", True)
            if self.balance_allowed and wanted and has_form and kernels is not None:
                params = np.ascontiguousarray(sim.contact_law.pair_parameters(),
                                              dtype=np.float64)
                self._balance_params = cek.balance_parameters(form, params)
            if self._balance_params is not None:
                for stats in ("pair_stats", "wall_stats"):
                    if getattr(sim, stats).shape[0] < cek.BALANCE_STATS:
                        setattr(sim, stats, np.zeros(cek.BALANCE_STATS))
        return self._balance_params

    def balance_inputs(self, sim: Any) -> np.ndarray | None:
        """For the contacts stage: the parameters with the balance's columns for the
        law's balance kernels; None when other kernels run. The force pass before the
        start runs them too where the run will draw up the balance (what it sums is not
        booked), so that a run compiles one set of kernels, not the plain ones as well."""
        if self.started:
            return self._balance_params if self.balance else None
        run = getattr(getattr(sim, "study", None), "run", None)
        if self.ledger or (run is not None and run.energy_ledger):
            return None
        return self._balance_parameters(sim)

    def kick_power(self, sim: Any) -> np.ndarray | None:
        """For the step's closing kick: the array that receives the contacts' power at
        the full-step velocities (the balance, when no later force stage added to the
        forces and no extension moves particles after the kick), else None."""
        if self.balance and self._kept_rows is None and not sim.extensions and self.started:
            return self._kick_power
        return None

    @property
    def keeps_rolling_torque(self) -> bool:
        """Whether the rolling stage keeps what it added for :meth:`after_kick`."""
        return self.ledger or (self.balance and self.started)

    def velocities_to_keep(self, st: Any) -> np.ndarray | None:
        """For the step's kick-drift pass: the array that receives each particle's half
        kick (the fused ledger; see :data:`_PREVIOUS`), else None."""
        return getattr(st, _PREVIOUS) if self.fused else None

    def fused_inputs(self, sim: Any, rows: int) -> tuple[np.ndarray, np.ndarray] | None:
        """For the contacts stage: (half kicks of the step (rows, 6), parameters with the
        ledger's columns) of the ``rows`` rows (particles and ghosts) for the law's
        ledger kernels; None when the plain kernels run."""
        if not (self.fused and self.started):
            return None
        st = sim.state
        prev = getattr(st, _PREVIOUS)
        if sim.extensions:  # the kick-drift pass kept v(t); the bodies' drift is done
            n = st.n
            for first, now in ((0, st.velocity), (3, st.angular_velocity)):
                kept = prev[:n, first:first + 3]
                np.subtract(now[:n], kept, out=kept, casting="same_kind")
        pbc = sim.periodic
        if pbc is not None and pbc.n_ghosts:  # a ghost moves as its original
            prev[st.n:rows] = prev[pbc.origin]
        return prev, self._ledger_params

    # ------------------------------------------------------------------ during the run
    def evaluate(self, sim: Any, vel_half: np.ndarray | None = None,
                 omega_half: np.ndarray | None = None) -> None:
        """The terms of every touching contact now (pairs and walls); the power terms
        need the half-step velocities of the force pass (see the kernels' notes)."""
        st = sim.state
        nl = sim.neighbours
        has_form, form = self.form_of(sim)
        vel, omega = self._full_step_velocities(sim)
        vel_half = vel if vel_half is None else vel_half
        omega_half = omega if omega_half is None else omega_half
        hist = nl.history.get("contact")
        if hist is None or hist.shape[1] < 3 or not has_form:
            hist = np.zeros((len(nl.col), 3))
        cek.pair_contact_terms(nl.row_start, nl.col, st.position, vel_half, omega_half, vel,
                               omega, st.radius, st.contact_mass, st.material, has_form,
                               form, hist, sim.pair_fn, self.pair_terms)
        wc = sim.wall_contacts
        wc_hist = sim.wall_history.hist
        if wc_hist.shape[0] < wc.count or wc_hist.shape[1] < 3:
            wc_hist = np.zeros((wc.count, 3))
        cek.wall_contact_terms(wc.count, wc.particle, wc.material, wc.normal, wc.overlap,
                               wc.wall_vel, vel_half, omega_half, vel, omega, st.radius,
                               st.contact_mass, st.material, has_form, form, wc_hist,
                               sim.wc_fn, self.wall_terms)

    @staticmethod
    def _full_step_velocities(sim: Any) -> tuple[np.ndarray, np.ndarray]:
        """Velocities now of the particles and of their periodic ghosts (a ghost's are
        its original's; the state refreshes them only at the next force pass)."""
        st = sim.state
        pbc = sim.periodic
        if pbc is None or not pbc.n_ghosts:
            return st.velocity, st.angular_velocity
        n, rows = st.n, st.n + pbc.n_ghosts
        vel = st.velocity[:rows].copy()
        omega = st.angular_velocity[:rows].copy()
        vel[n:] = vel[pbc.origin]
        omega[n:] = omega[pbc.origin]
        return vel, omega

    def force_stage(self, sim: Any) -> None:
        """In the force pass, after the contacts and rolling: keep what they gave each
        row (the balance), or the half-step velocities the law saw (separate ledger
        pass), for :meth:`after_kick`."""
        st = sim.state
        rows = st.n + (sim.periodic.n_ghosts if sim.periodic is not None else 0)
        if self.balance and self.started:
            if not forces.forces_after_contacts(sim):
                self._kept_rows = None  # the forces after the kick are these
                return
            if self._kept_force.shape[0] < rows:
                size = max(rows, 2 * self._kept_force.shape[0])
                self._kept_force, self._kept_torque = np.zeros((size, 3)), np.zeros((size, 3))
            cek.keep_contact_forces(st.n, rows, st.force, st.torque, st.mass, sim.gravity,
                                    st.flags, self._kept_force, self._kept_torque)
            self._kept_rows = rows
            return
        if not self.ledger or self.fused:
            return
        self._vel_half = st.velocity[:rows].copy()
        self._omega_half = st.angular_velocity[:rows].copy()

    def keep_rolling_torque(self, torque: np.ndarray) -> None:
        """The torques the rolling stage of this force pass added (rows of the particles
        and ghosts), for :meth:`after_kick`."""
        self._rolling_torque = torque

    def after_kick(self, sim: Any) -> None:
        """After the kick of a step (full-step velocities): add the step's dissipation
        by mechanism and the moving walls' work (a ledger), or what the contacts took,
        what went into the normal springs and the walls' input (the balance)."""
        if not (self.ledger or self.balance) or sim.step_count + 1 <= self.ledger_from_step:
            return
        dt = sim.dt
        if self.balance:  # what the contacts took at the full-step velocities, what went
            # into the normal springs and what the moving walls put in
            st = sim.state
            if self._kept_rows is None and not sim.extensions:  # summed by the kick
                power = float(self._kick_power[0])
            elif self._kept_rows is None:  # a rigid body's members: kicked by its body
                power = cek.contact_force_power(st.n, st.force, st.torque, st.mass,
                                                sim.gravity, st.flags, st.velocity,
                                                st.angular_velocity)
            else:
                pbc = sim.periodic
                origin = pbc.origin if pbc is not None and pbc.n_ghosts else _NO_GHOSTS
                power = cek.kept_force_power(st.n, self._kept_rows, self._kept_force,
                                             self._kept_torque, st.mass, st.flags,
                                             st.velocity, st.angular_velocity, origin)
            self.contact_absorbed -= power * dt
            self.elastic_work += (sim.pair_stats[cek.STAT_ELASTIC_WORK]
                                  + sim.wall_stats[cek.STAT_ELASTIC_WORK])
            self.wall_input += sim.wall_stats[cek.STAT_BALANCE_WALL_INPUT] * dt
        elif self.fused:  # the powers the law's kernels summed in this step's pass, and
            # the state it saw, sampled every step: one compiled call (Python arithmetic on
            # the sixteen numbers measured 2.5 us a step, 0.5 % of P1's)
            cek.book_fused_step(sim.pair_stats, sim.wall_stats, dt, self.dissipated,
                                self._books)
        else:  # the separate pass: every contact's terms, the springs' energy each step
            self.evaluate(sim, self._vel_half, self._omega_half)
            p, w = self.pair_terms, self.wall_terms
            for offset, terms, attribute in ((0, p, "pair_tangential_elastic"),
                                             (3, w, "wall_tangential_elastic")):
                normal = terms[cek.POWER_NORMAL_DAMPING] * dt
                damping = terms[cek.POWER_TANGENTIAL_DAMPING] * dt
                # sliding: the tangential work neither stored in the springs nor damped
                stored = float(terms[cek.ELASTIC_TANGENTIAL])
                sliding = (terms[cek.POWER_TANGENTIAL] * dt
                           - (stored - getattr(self, attribute)) - damping)
                setattr(self, attribute, stored)
                self.dissipated[offset:offset + 3] += (normal, damping, sliding)
            self.wall_input += w[cek.POWER_WALL_INPUT] * dt
        if self._rolling_torque is not None:
            _, omega = self._full_step_velocities(sim)
            power = cek.torque_power(self._rolling_torque, omega)
            self.dissipated[6] -= power * dt
            self._rolling_torque = None
        if not (self.fused or self.balance):
            self._sample()

    def after_step(self, sim: Any) -> None:
        """After each step: the deepest contact; unless a separate ledger pass samples
        every step, the frames' sample."""
        self._note_deepest(sim)
        if not self.samples_every_step and sim.is_frame_step():
            self.evaluate(sim)
            self._sample()

    def _note_deepest(self, sim: Any) -> None:
        deepest = max(float(sim.pair_stats[1]), float(sim.wall_stats[1]))
        if deepest > self.max_overlap:
            self.max_overlap = deepest

    def _sample(self) -> None:
        p, w = self.pair_terms, self.wall_terms
        self.overlap_sum += p[cek.OVERLAP_SUM] + w[cek.OVERLAP_SUM]
        self.touching_sampled += p[cek.TOUCHING] + w[cek.TOUCHING]
        self.loaded_sampled += p[cek.LOADED] + w[cek.LOADED]
        self.at_limit_sampled += p[cek.AT_LIMIT] + w[cek.AT_LIMIT]
        self.samples += 1

    @property
    def samples_every_step(self) -> bool:
        """With the ledger, every step's contacts are sampled (by the law's ledger
        kernels, or by the separate pass); without it, the output frames'."""
        return self.ledger

    def particles_inserted(self, sim: Any, rows: slice) -> None:
        # (the fused ledger's half kicks: written by the coming kick-drift)
        kinetic, potential = kinetic_and_potential(sim, rows)
        self.inserted_kinetic += kinetic
        self.inserted_potential += potential

    def particles_removed(self, sim: Any, rows: np.ndarray) -> None:
        kinetic, potential = kinetic_and_potential(sim, rows)
        self.removed_kinetic += kinetic
        self.removed_potential += potential

    # ------------------------------------------------------------------ figures
    @property
    def elastic_energy(self) -> float:
        """Energy stored in the contacts' springs at the last evaluation [J]."""
        p, w = self.pair_terms, self.wall_terms
        return float(p[cek.ELASTIC_NORMAL] + p[cek.ELASTIC_TANGENTIAL]
                     + w[cek.ELASTIC_NORMAL] + w[cek.ELASTIC_TANGENTIAL])

    def coulomb_share_now(self) -> float:
        loaded = self.pair_terms[cek.LOADED] + self.wall_terms[cek.LOADED]
        at_limit = self.pair_terms[cek.AT_LIMIT] + self.wall_terms[cek.AT_LIMIT]
        return float(at_limit / loaded) if loaded else math.nan

    def energy_balance(self, sim: Any) -> dict[str, float]:
        """The energy balance now (see the module notes) [J]; the elastic energy from a
        fresh evaluation of the contacts."""
        self.evaluate(sim)
        s = sim.last_stats
        kinetic = float(s[0] + s[1])
        potential = float(s[2])
        bonds = sim.bond_energy()
        books = sim.energy_by_source
        operations = sum(v for k, v in books.items() if k.startswith("operations["))
        walls_booked = sum(v for k, v in books.items() if k.startswith("walls["))
        inserted = self.inserted_kinetic + self.inserted_potential
        removed = self.removed_kinetic + self.removed_potential
        walls = self.wall_input if self.ledger or self.balance else walls_booked
        other = sim.energy_injected - inserted + removed - walls_booked - operations
        # energy_reference: kinetic + gravitational + bonds at the start
        initial = sim.energy_reference - self.initial_potential + self.initial_elastic
        gravity = (self.initial_potential - potential + self.inserted_potential
                   - self.removed_potential)
        put_in = (initial + gravity + self.inserted_kinetic - self.removed_kinetic + walls
                  + operations + other)
        elastic = self.elastic_energy + bonds
        out = {"initial": initial, "gravity": gravity, "insertion": self.inserted_kinetic,
               "removal": -self.removed_kinetic, "walls": walls, "operations": operations,
               "other": other, "input": put_in, "kinetic": kinetic, "elastic": elastic}
        lost = put_in - kinetic - elastic
        # what later force stages took and booked (bonds' dashpots)
        booked = float(sum(sim.dissipated_by_source.values()))
        if self.ledger:
            by_mechanism = self.dissipated_by_mechanism()
            dissipated = float(by_mechanism.sum()) + booked
            out.update({f"dissipated_{m}": float(v)
                        for m, v in zip(MECHANISMS, by_mechanism, strict=True)})
            out["dissipated_booked"] = booked
            out["dissipated"] = dissipated
            out["residual"] = lost - dissipated
            out["residual_relative"] = (out["residual"] / abs(put_in) if put_in
                                        else math.nan)
        elif self.balance:
            # what the contacts took, less what their springs hold now: the normal ones
            # as the work that went into them, the tangential ones from the state
            stored = float(self.pair_terms[cek.ELASTIC_TANGENTIAL]
                           + self.wall_terms[cek.ELASTIC_TANGENTIAL]
                           - self.pair_tangential_elastic - self.wall_tangential_elastic)
            dissipated = self.contact_absorbed + self.wall_input - self.elastic_work - stored
            dissipated += booked
            out["dissipated"] = dissipated
            out["dissipated_rolling"] = float(self.dissipated[6])
            out["dissipated_booked"] = booked
            out["residual"] = lost - dissipated
            out["residual_relative"] = (out["residual"] / abs(put_in) if put_in
                                        else math.nan)
        else:
            out["dissipated_and_residual"] = lost
        return out

    def dissipated_by_mechanism(self) -> np.ndarray:
        """Dissipation by mechanism (MECHANISMS) up to the last evaluation [J]. Sliding
        is the tangential work neither stored in the springs (their energy now minus at
        the start) nor damped: the separate pass adds it step by step, the fused ledger
        from its sums of the tangential work at the balance."""
        out = self.dissipated.copy()
        if not self.fused:
            return out
        for offset, terms, work, start in (
                (0, self.pair_terms, self.pair_tangential_work, self.pair_tangential_elastic),
                (3, self.wall_terms, self.wall_tangential_work, self.wall_tangential_elastic)):
            stored = float(terms[cek.ELASTIC_TANGENTIAL]) - start
            out[offset + 2] = work - stored - out[offset + 1]
        return out

    def figures(self, sim: Any) -> dict[str, float | str]:
        """Every figure, by attribute name (without the ``accuracy_`` prefix)."""
        has_form, _ = self.form_of(sim)
        balance = self.energy_balance(sim)
        rep = sim.dt_report
        out: dict[str, float | str] = {
            "max_overlap_fraction": self.max_overlap,
            "mean_overlap_fraction": (self.overlap_sum / self.touching_sampled
                                      if self.touching_sampled else math.nan),
            "sampled_states": self.samples,
            "sampling": "every step" if self.samples_every_step else "output frames",
            "dt_rayleigh_fraction": sim.dt / rep.rayleigh_time,
            "dt_contact_time_fraction": sim.dt / rep.contact_time,
        }
        if has_form:
            out["coulomb_share"] = (self.at_limit_sampled / self.loaded_sampled
                                    if self.loaded_sampled else math.nan)
            out["coulomb_share_last"] = self.coulomb_share_now()
            out.update({f"energy_{k}": v for k, v in balance.items()})
        else:
            out.update({f"energy_{k}": v for k, v in balance.items()
                        if k not in ("elastic", "dissipated_and_residual")})
        return out

    def attributes(self, sim: Any) -> dict[str, float | str]:
        """The figures as global attributes of the output (``accuracy_*``; a figure not
        known, e.g. a share without loaded contacts, is left out)."""
        return {f"accuracy_{k}": v for k, v in self.figures(sim).items()
                if isinstance(v, str) or math.isfinite(v)}

    def summary_lines(self, sim: Any) -> list[str]:
        """The closing summary's accuracy lines."""
        f = self.figures(sim)
        has_form, _ = self.form_of(sim)
        lines = [f"overlap / radius: largest {f['max_overlap_fraction']:.3g} (any step), "
                 f"mean {_mean_overlap(f['mean_overlap_fraction'])} (contacts at "
                 f"{f['sampling']}); "
                 f"dt = {f['dt_rayleigh_fraction']:.3g} Rayleigh time, "
                 f"{f['dt_contact_time_fraction']:.3g} contact time"]
        if has_form:
            lines.append(f"contacts at the Coulomb limit: {_percent(f['coulomb_share'])} of "
                         f"the loaded contacts ({f['sampling']}), "
                         f"{_percent(f['coulomb_share_last'])} at the end")
        e = {k[len("energy_"):]: v for k, v in f.items() if k.startswith("energy_")}
        parts = [f"{name} {e[name]:.4g}" for name in
                 ("initial", "gravity", "insertion", "removal", "walls", "operations",
                  "other") if e[name] != 0.0]
        lines.append(f"energy put in {e['input']:.4g} J ({', '.join(parts) or 'none'})")
        stored = f"kinetic {e['kinetic']:.4g} J"
        if "elastic" in e:
            stored += f" + elastic {e['elastic']:.4g} J"
        if "dissipated" in e and "dissipated_sliding" not in e:  # the balance
            within = [f"{name} {e[key]:.3g} J" for name, key in
                      (("rolling resistance", "dissipated_rolling"),
                       ("booked by bonds", "dissipated_booked")) if e[key]]
            rolling = f" ({', '.join(within)})" if within else ""
            lines.append(f"  = {stored} + dissipated {e['dissipated']:.4g} J{rolling} + "
                         f"residual {e['residual']:.3g} J "
                         f"({_signed_relative(e['residual_relative'])} of the input; "
                         "dissipation by mechanism: set run.energy_ledger: true)")
        elif "dissipated" in e:
            # rounding-level figures (a head-on impact's tangential terms) left out
            tiny = 1e-12 * abs(e["input"])
            split = ", ".join([f"{m.replace('_', ' ')} {e['dissipated_' + m]:.3g}"
                               for m in MECHANISMS if abs(e["dissipated_" + m]) > tiny]
                              + ([f"booked by bonds {e['dissipated_booked']:.3g}"]
                                 if e["dissipated_booked"] else []))
            lines.append(f"  = {stored} + dissipated {e['dissipated']:.4g} J "
                         f"({split or 'none'}) + residual {e['residual']:.3g} J "
                         f"({_signed_relative(e['residual_relative'])} of the input)")
        elif "dissipated_and_residual" in e:
            lines.append(f"  = {stored} + dissipated and residual "
                         f"{e['dissipated_and_residual']:.4g} J (dissipation by mechanism "
                         "and the residual: set run.energy_ledger: true, or add the "
                         "analysis frictional_work)")
        else:
            lines.append(f"  = {stored} + the rest {e['input'] - e['kinetic']:.4g} J (the "
                         "contact law gives no spring-dashpot form: elastic and dissipated "
                         "energy unknown)")
        return lines

    # ------------------------------------------------------------------ restart files
    def state_vector(self) -> np.ndarray:
        scalars = [float(getattr(self, name)) for name in _SCALARS]
        return np.concatenate([scalars, self.dissipated])

    def load_state_vector(self, values: np.ndarray) -> None:
        if len(values) != len(_SCALARS) + len(MECHANISMS):
            raise ValueError(f"the restart file's accuracy figures hold {len(values)} "
                             f"numbers, this version keeps {len(_SCALARS) + len(MECHANISMS)}"
                             " (written by another version); run without --resume to "
                             "start afresh")
        for name, value in zip(_SCALARS, values[: len(_SCALARS)], strict=True):
            setattr(self, name, float(value))
        self.started = bool(self.started)
        self.ledger_from_step = int(self.ledger_from_step)
        self.dissipated[:] = values[len(_SCALARS):]


def _percent(share: float) -> str:
    return "n/a (no loaded contacts)" if not math.isfinite(share) else f"{100 * share:.3g} %"


def _mean_overlap(fraction: float) -> str:
    return "n/a (no contacts)" if not math.isfinite(fraction) else f"{fraction:.3g}"


def _signed_relative(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:+.2e}"
