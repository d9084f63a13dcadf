"""The stability guard: checks after every step, and the diagnosis it stops a run with.

Three checks, in this order (the first that trips stops the run with an
:class:`InstabilityError` whose message is the diagnosis):

1. **Non-finite values.** The kick sums the step's energies; a NaN or Inf anywhere shows
   in those sums. The particle named is one whose *position* went bad first: a NaN spreads
   through the contacts within one step, so those are the ones it started from.
2. **Overlap.** The deepest particle-particle and particle-wall contact of the step, as a
   fraction of the smaller radius, against ``guard.max_overlap_fraction``.
3. **Energy.** Kinetic energy above ``guard.energy_factor`` times the energy available
   (the reference mechanical energy, minus the gravitational and bond energy now, plus what
   operations, moving walls and insertions put in: ``sim.energy_injected``).

What the advice says depends on what tripped, so that it never contradicts itself:

* an overlap in a contact whose time step resolves it (dt below a tenth of the contact's
  own stability bound at that overlap) is not a time-step problem: the contact is too soft
  for its load or the impact too hard, and the advice is a stiffer material, a gentler start,
  or a larger ``guard.max_overlap_fraction`` if the overlap is acceptable;
* an overlap in a contact the time step does not resolve: a dt that would, unless the
  contact is loaded rather than struck (its approach speed carries less than
  ``QUASI_STATIC_FRACTION`` of the elastic energy the overlap holds, from the contact
  law's spring-dashpot form): a smaller dt does not lower the overlap a load holds (a
  servo lid pressing pellets of seed 004's soft materials stopped at 20 % with dt = 2e-5
  s and again with the 1.1e-5 s the advice then asked for), so the advice is the load's;
* a wall contact deeper than the particle's radius (its centre behind the wall's surface):
  the particle came through the wall, which only a step that moves it a good part of its
  radius (more than ``guard.max_overlap_fraction``) does, then the advice is a dt; or it
  reached the back of a one-sided wall (an infinite plane; the open cylinders, cones and
  boxes are touched from their outside) past where it was meant to end, then the advice
  is the geometry's;
* non-finite values and energy growth: a smaller time step (or a softer contact, which
  raises the stable time step), and for energy, the operations that put energy in.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: dt below this fraction of a contact's stability bound resolves the contact
RESOLVED_FRACTION = 0.1
#: never advise a time step above this fraction of the Rayleigh time
ADVISED_RAYLEIGH_FRACTION = 0.1
#: a contact whose approach carries less kinetic energy (1/2 m* vn^2) than this fraction
#: of the elastic energy its overlap holds is loaded, not struck
QUASI_STATIC_FRACTION = 0.1


class InstabilityError(RuntimeError):
    """The run went unstable; the message is the diagnosis."""


def check(sim: Any) -> None:
    """Stop the run (raise :class:`InstabilityError`) if the step just taken went unstable."""
    s = sim.last_stats
    st = sim.state
    guard = sim.study.guard
    if s[5] > 0:  # the kick's sums are not finite
        n = st.n
        pos_ok = np.isfinite(st.position[:n]).all(axis=1)
        finite = (pos_ok & np.isfinite(st.velocity[:n]).all(axis=1)
                  & np.isfinite(st.angular_velocity[:n]).all(axis=1))
        n_bad = int(np.count_nonzero(~finite))
        if n_bad == 0:  # every value finite, their sum is not
            raise InstabilityError(
                f"unstable {where(sim)}: the kinetic or potential energy overflows "
                f"({s[0]:.4g} + {s[1]:.4g} J kinetic). {dt_advice(sim)}")
        bad = int(np.flatnonzero(~pos_ok)[0] if (~pos_ok).any()
                  else np.flatnonzero(~finite)[0])
        raise InstabilityError(
            f"unstable {where(sim)}: {n_bad} particle(s) have a non-finite position or "
            f"velocity, first particle {int(st.ids[bad])}. {dt_advice(sim)}")
    for stats in (sim.pair_stats, sim.wall_stats):
        if stats[1] > guard.max_overlap_fraction:
            i, j = int(stats[2]), int(stats[3])
            other = (f"particle {int(st.ids[j])}" if j >= 0
                     else f"wall {sim.walls[-1 - j].name!r}")
            raise InstabilityError(
                f"unstable {where(sim)}: contact between particle {int(st.ids[i])} and "
                f"{other} overlaps by {100 * stats[1]:.3g} % of the smaller radius "
                f"(guard.max_overlap_fraction = {guard.max_overlap_fraction}). "
                f"{overlap_advice(sim, i, j, float(stats[1]))}")
    ke = s[0] + s[1]
    # the bonds' elastic energy is potential energy: a spring that lets go turns it
    # into kinetic energy
    available = sim.energy_reference - s[2] - sim.bond_energy() + sim.energy_injected
    if ke > guard.energy_factor * max(available, 0.0) + 1e-300 and ke > 1e-12:
        k = int(np.argmax((st.velocity[: st.n] ** 2).sum(axis=1)))
        raise InstabilityError(
            f"unstable {where(sim)}: kinetic energy {ke:.4g} J exceeds "
            f"{guard.energy_factor} x the energy available ({available:.4g} J); fastest "
            f"particle {int(st.ids[k])} at {s[3]:.4g} m/s. {energy_sources(sim)}"
            f"{dt_advice(sim)}")


def where(sim: Any) -> str:
    return f"at step {sim.step_count} (t = {sim.time:.6g} s)"


def _contact(sim: Any, i: int, j: int, ratio: float,
             mass: np.ndarray) -> tuple[float, float, int, float]:
    """(R*, m*, material of the other side, overlap [m]) of the contact between particle
    ``i`` and particle ``j`` (``j < 0``: wall ``-1 - j``) at the overlap ``ratio`` x the
    smaller radius, m* from ``mass``."""
    st = sim.state
    ri = float(st.radius[i])
    if j < 0:
        return ri, float(mass[i]), sim.walls[-1 - j].material_index, ratio * ri
    rj = float(st.radius[j])
    return (ri * rj / (ri + rj), float(mass[i] * mass[j] / (mass[i] + mass[j])),
            int(st.material[j]), ratio * min(ri, rj))


def contact_bound(sim: Any, i: int, j: int, ratio: float) -> float:
    """Stability bound [s] of the contact between particle ``i`` and particle ``j``
    (``j < 0``: wall ``-1 - j``) at the overlap ``ratio`` x the smaller radius."""
    r_eff, m_eff, mj, overlap = _contact(sim, i, j, ratio, sim.state.mass)
    return float(sim.contact_law.critical_time_step(int(sim.state.material[i]), mj, r_eff,
                                                    m_eff, overlap))


def contact_loading(sim: Any, i: int, j: int, ratio: float) -> tuple[float, float] | None:
    """(elastic force [N], approach kinetic energy / elastic energy) of the contact
    between particle ``i`` and particle ``j`` (``j < 0``: wall ``-1 - j``) at the overlap
    ``ratio`` x the smaller radius, from the contact law's spring-dashpot form (None for
    a law without one, or a wall contact no longer listed)."""
    accuracy = getattr(sim, "accuracy", None)
    if accuracy is None:
        return None
    has_form, form = accuracy.form_of(sim)
    if not has_form:
        return None
    st = sim.state
    if j >= 0:
        normal = st.position[i] - st.position[j]
        normal = normal / np.linalg.norm(normal)
        vn = float((st.velocity[i] - st.velocity[j]) @ normal)
    else:
        wc = sim.wall_contacts
        ks = np.flatnonzero(wc.particle[:wc.count] == i)
        if not len(ks):
            return None
        k = int(ks[np.argmax(wc.overlap[ks])])
        vn = float((st.velocity[i] - wc.wall_vel[k]) @ wc.normal[k])
    r_eff, m_eff, mj, overlap = _contact(sim, i, j, ratio,
                                         getattr(st, "contact_mass", st.mass))
    a_n, b_n, q = (float(x) for x in form[int(st.material[i]), mj, :3])
    force = a_n * r_eff ** b_n * overlap ** q
    elastic = force * overlap / (q + 1.0)
    return force, 0.5 * m_eff * vn * vn / elastic


def overlap_advice(sim: Any, i: int, j: int, ratio: float) -> str:
    if j < 0 and ratio > 1.0:
        return behind_wall_advice(sim, i, j)
    crit = contact_bound(sim, i, j, ratio)
    if sim.dt < RESOLVED_FRACTION * crit:
        return (f"The time step is not the cause: dt = {sim.dt:.4g} s resolves this "
                f"contact (its stability bound at that overlap is {crit:.3g} s). The "
                f"contact is too soft for its load or the impact too hard: raise the "
                f"Young's modulus, start gentler (lower insertion speeds or heights, "
                f"run.impact_speed), or raise guard.max_overlap_fraction if an overlap "
                f"that deep is acceptable.")
    loading = contact_loading(sim, i, j, ratio)
    if loading is not None and loading[1] < QUASI_STATIC_FRACTION:
        force, kinetic = loading
        return (f"The time step is not the cause: the contact is loaded, not struck (its "
                f"approach carries {kinetic:.2g} of the elastic energy the overlap holds; "
                f"the overlap takes an elastic force of {force:.3g} N, and a smaller dt "
                f"does not lower the overlap a load holds). The contact is too soft for "
                f"its load: raise the Young's modulus, lower the load (the pressure or "
                f"weight on it), or raise guard.max_overlap_fraction if an overlap that "
                f"deep is acceptable.")
    return (f"The time step does not resolve this contact: at that overlap its stability "
            f"bound is {crit:.3g} s, and a dt below {RESOLVED_FRACTION * crit:.3g} s would "
            f"resolve it (now {sim.dt:.4g} s).")


def behind_wall_advice(sim: Any, i: int, j: int) -> str:
    """The advice when the centre of particle ``i`` lies behind the surface of wall
    ``-1 - j`` (an overlap above its radius): the time step is the cause only if a step
    moves the particle a good part of its radius."""
    st = sim.state
    limit = sim.study.guard.max_overlap_fraction
    travel = float(np.linalg.norm(st.velocity[i])) * sim.dt / float(st.radius[i])
    head = (f"Its centre lies behind the surface of {sim.walls[-1 - j].describe_head()} "
            f"(the overlap exceeds its radius): it came through the wall or reached the "
            f"wall's back round an edge or an open end. ")
    if travel > limit:
        crit = contact_bound(sim, i, j, limit)
        return (head + f"It moves {travel:.2g} radii a step, enough to pass through: a dt "
                f"below {RESOLVED_FRACTION * crit:.3g} s would resolve its contacts (now "
                f"{sim.dt:.4g} s).")
    return (head + f"It moves {travel:.2g} radii a step, too little to pass through in a "
            f"step: the time step is not the cause. The wall takes particles on one "
            f"side only (a plane is infinite; a closed box, cylinder or cone has no way "
            f"round): a particle that leaves the scene past where a plane was meant to "
            f"end meets it from behind. Give the walls the extent the particles need, "
            f"remove what leaves (an outlet or remove_zone operation), or use a mesh "
            f"wall, which ends at its edges and is two-sided.")


def dt_advice(sim: Any) -> str:
    rep = sim.dt_report
    frac = sim.dt / rep.rayleigh_time
    suggest = min(ADVISED_RAYLEIGH_FRACTION, 0.5 * frac)  # never the dt that just failed
    return (f"dt = {sim.dt:.4g} s is {100 * frac:.3g} % of the Rayleigh time; try "
            f"dt <= {suggest * rep.rayleigh_time:.3g} s ({100 * suggest:.3g} %), or a "
            f"softer contact (a smaller Young's modulus raises the stable time step).")


def energy_sources(sim: Any) -> str:
    """Which operations put energy in, for the energy diagnosis ('' when none did)."""
    books = getattr(sim, "energy_by_source", None)
    if not books:
        return ""
    parts = [f"{name} {value:.4g} J" for name, value in books.items() if value != 0.0]
    return f"Energy put in so far: {', '.join(parts)}. " if parts else ""
