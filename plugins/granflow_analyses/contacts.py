"""Contacts and energy: contact counts by material pair and by kind, normal forces and the
compressive force network (``contact_statistics``), kinetic energy by material
(``kinetic_energy``)::

    analyses:
      - type: contact_statistics
        region: {shape: box, lower: [0, 0, 0], upper: [0.1, 0.1, 0.05]}  # contact points
        per_particle: true          # compressive_force of every particle at every frame
        when: {kind: every, interval: 0.001}
      - {type: kinetic_energy, region: {shape: cylinder, center: [0, 0], radius: 0.01,
                                        z_min: 0, z_max: 0.02}}

**Contact statistics** (during a run only: ``needs = {"contacts"}``). The contacts of the
state are the particle pairs that overlap, ``delta_ij = r_i + r_j - |x_i - x_j| > 0``
(as ``coordination`` counts them), and the particle-wall contacts the walls detect (one
per wall primitive touched: a sphere in the corner of a box touches two of its faces),
with the contact law's normal force ``F_n >= 0`` [N] of each from the force pass of that
very state (:class:`granflow.interfaces.ContactList`). With ``region``, only the contacts
whose contact point (mid-overlap on the centre line; on the wall normal) lies in it. Per
record:

* ``pair_count`` (time, material, partner) [1]: particle-particle contacts between
  materials a and b, symmetric (a contact between a and b counts in both entries; one of
  a with a once on the diagonal), so the upper triangle sums to ``particle_contacts``;
* ``wall_count`` (time, material, wall) [1] (a study with walls): contacts of particles
  of material a with wall w; ``wall_contacts`` their sum (the seed of Yang et al. 2008, Figs. 9-10:
  contacts among the injected particles, between injected and packed, with the wall);
* ``particles`` (time, material) [1]: the particles of each material (with ``region``:
  those whose centre lies in it), to normalise the counts by, as the seed's Fig. 9 does;
* ``mean_pair_normal_force`` / ``max_pair_normal_force``, ``mean_wall_normal_force`` /
  ``max_wall_normal_force``, ``mean_normal_force`` / ``max_normal_force`` (all contacts)
  [N]: mean and largest ``F_n`` (NaN where there are no such contacts).

With ``per_particle`` every trajectory frame gets the root variable
``compressive_force`` (time, particle) [N], the force network of Adema et al. 2009: per
particle the sum of the normal-force magnitudes of all its contacts, ``C_i = sum_j
F_n,ij + sum_w F_n,iw`` (every contact, whatever the region; at the frames, whatever the
analysis' ``when``). In a column of spheres resting on a floor it grows down the column
by the weight of each sphere above (statics).

Why only during a run: a trajectory holds neither the walls' geometry at each frame (a
moving wall) nor the contact law's history (the tangential spring; a hysteretic law's
largest overlap), so its wall contacts and forces cannot be recomputed from it, and
``granflow analyse`` refuses the analysis by name; ``coordination`` counts particle
contacts from positions alone, afterwards too.

**Kinetic energy by material** [J] of the particles whose centre lies in ``region``
(default: all): translational ``E_t,m = sum_i 1/2 m_i |v_i|^2`` and rotational ``E_r,m =
sum_i 1/2 I_i |omega_i|^2`` with ``I_i = 2/5 m_i r_i^2`` (a solid sphere), their sum
``kinetic_energy``, the particle count and the mean translational speed ``mean(|v_i|)``
[m/s] per material (the seed of Yang et al. 2008, Figs. 7 and 12: mean velocity and
kinetic energy of the fines). For free spheres it is the run's own ``kinetic_energy``
split by material; a member of a rigid body counts as a sphere moving with its own
velocity, which is not its body's energy (its rotation is the body's). It reads only
velocities, masses and radii, so it also runs on a written trajectory.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.contact.contact_list import live_contacts
from granflow.geometry.regions import Region
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    ContactList,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
    Rows,
)

_NAME = r"^[A-Za-z][A-Za-z0-9_.-]*$"
#: moment of inertia of a solid sphere over m r^2
SPHERE_INERTIA = 0.4


# ----------------------------------------------------------------------------- functions


def compressive_forces(contacts: ContactList, n: int) -> np.ndarray:
    """Per particle (n rows) the sum of the normal-force magnitudes of its contacts [N]."""
    f = np.abs(contacts.pair_normal_force)
    total = np.bincount(contacts.pair_first, weights=f, minlength=n)
    total += np.bincount(contacts.pair_second, weights=f, minlength=n)
    total += np.bincount(contacts.wall_particle, weights=np.abs(contacts.wall_normal_force),
                         minlength=n)
    return total[:n]


def _mean_max(values: np.ndarray) -> tuple[float, float]:
    if len(values) == 0:
        return math.nan, math.nan
    return float(values.mean()), float(values.max())


def contact_statistics(contacts: ContactList, material: np.ndarray, n_materials: int,
                       n_walls: int, region: Any = None,
                       position: np.ndarray | None = None) -> dict[str, Any]:
    """The record of ``contact_statistics`` (see the module docstring) from a contact
    list, the view's materials (rows) and, optionally, the region the contact points
    must lie in (and the particles counted: ``position``, their centres)."""
    material = np.asarray(material, dtype=np.int64)
    pair = np.ones(len(contacts.pair_first), bool)
    wall = np.ones(len(contacts.wall_particle), bool)
    counted = material
    if region is not None:
        pair = region.contains_centre(contacts.pair_point.reshape(-1, 3))
        wall = region.contains_centre(contacts.wall_point.reshape(-1, 3))
        if position is not None:
            counted = material[region.contains_centre(np.asarray(position).reshape(-1, 3))]
    a = material[contacts.pair_first[pair]]
    b = material[contacts.pair_second[pair]]
    counts = np.zeros((n_materials, n_materials), np.int64)
    np.add.at(counts, (a, b), 1)
    np.add.at(counts, (b[a != b], a[a != b]), 1)  # symmetric; same material once
    fp = contacts.pair_normal_force[pair]
    fw = contacts.wall_normal_force[wall]
    mean_p, max_p = _mean_max(fp)
    mean_w, max_w = _mean_max(fw)
    mean_a, max_a = _mean_max(np.concatenate([fp, fw]))
    out: dict[str, Any] = {
        "pair_count": counts, "particles": np.bincount(counted, minlength=n_materials),
        "particle_contacts": int(pair.sum()),
        "wall_contacts": int(wall.sum()), "mean_pair_normal_force": mean_p,
        "max_pair_normal_force": max_p, "mean_wall_normal_force": mean_w,
        "max_wall_normal_force": max_w, "mean_normal_force": mean_a,
        "max_normal_force": max_a}
    if n_walls:
        wall_counts = np.zeros((n_materials, n_walls), np.int64)
        np.add.at(wall_counts, (material[contacts.wall_particle[wall]],
                                contacts.wall_index[wall]), 1)
        out["wall_count"] = wall_counts
    return out


def kinetic_energies(velocity: np.ndarray, angular_velocity: np.ndarray, mass: np.ndarray,
                     radius: np.ndarray, material: np.ndarray,
                     n_materials: int) -> dict[str, np.ndarray]:
    """Per material: translational and rotational kinetic energy [J] (solid spheres),
    particle count and mean translational speed [m/s] (NaN for a material with none)."""
    v2 = (np.asarray(velocity) ** 2).sum(axis=1)
    w2 = (np.asarray(angular_velocity) ** 2).sum(axis=1)
    m = np.asarray(mass, dtype=np.float64)
    inertia = SPHERE_INERTIA * m * np.asarray(radius, dtype=np.float64) ** 2
    mat = np.asarray(material, dtype=np.int64)
    count = np.bincount(mat, minlength=n_materials)
    speed = np.bincount(mat, weights=np.sqrt(v2), minlength=n_materials)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_speed = np.where(count > 0, speed / np.maximum(count, 1), np.nan)
    return {"translational": np.bincount(mat, weights=0.5 * m * v2, minlength=n_materials),
            "rotational": np.bincount(mat, weights=0.5 * inertia * w2,
                                      minlength=n_materials),
            "particles": count, "mean_speed": mean_speed}


# ----------------------------------------------------------------------------- analyses


class ContactStatistics(Analysis):
    summary = ("contacts by material pair and with each wall, mean and largest normal "
               "force; per particle the compressive force (during a run only)")
    needs = frozenset({"contacts"})

    class Config(AnalysisConfig):
        type: Literal["contact_statistics"] = "contact_statistics"
        region: Region | None = Field(None, description="only the contacts whose contact "
                                      "point lies in this region (default: all)")
        per_particle: bool = Field(False, description="also write each particle's "
                                   "compressive force (sum of its contacts' normal forces "
                                   "[N]) at every trajectory frame")
        name: str = Field("contact_statistics", pattern=_NAME,
                          description="output group (several need several names)")

    def output_variables(self, sim: Any) -> OutputDeclaration | None:
        if not self.config.per_particle:
            return None
        return OutputDeclaration(variables=[OutputVariable(
            "compressive_force", ("time", "particle"), "N",
            "sum of the normal-force magnitudes of the particle's contacts")])

    def frame_output(self, sim: Any) -> dict[str, Any]:
        if not self.config.per_particle:
            return {}
        st = sim.state
        force = compressive_forces(live_contacts(sim), st.n)
        return {"compressive_force": Rows(st.live("ids"), force)}

    def declare(self, view: ParticleView) -> OutputDeclaration:
        t = ("time",)
        mp = ("time", "material", "partner")
        names = list(view.material_names)
        variables = [
            OutputVariable("material_name", ("material",), "1", "material name", "str"),
            OutputVariable("pair_count", mp, "1", "particle-particle contacts between the "
                           "two materials", "i8"),
            OutputVariable("particles", ("time", "material"), "1", "particles of the "
                           "material (with a region: their centres in it)", "i8"),
            OutputVariable("particle_contacts", t, "1", "particle-particle contacts", "i8"),
            OutputVariable("wall_contacts", t, "1", "particle-wall contacts", "i8"),
            OutputVariable("mean_pair_normal_force", t, "N",
                           "mean normal force of the particle-particle contacts"),
            OutputVariable("max_pair_normal_force", t, "N",
                           "largest normal force of the particle-particle contacts"),
            OutputVariable("mean_wall_normal_force", t, "N",
                           "mean normal force of the particle-wall contacts"),
            OutputVariable("max_wall_normal_force", t, "N",
                           "largest normal force of the particle-wall contacts"),
            OutputVariable("mean_normal_force", t, "N", "mean normal force of all contacts"),
            OutputVariable("max_normal_force", t, "N",
                           "largest normal force of all contacts")]
        if view.wall_names:
            variables.append(OutputVariable("wall_count", ("time", "material", "wall"), "1",
                                            "contacts of particles of the material with the "
                                            "wall", "i8"))
        return OutputDeclaration(
            variables=variables,
            dimensions=[OutputDimension("material", len(names)),
                        OutputDimension("partner", len(names))],
            static={"material_name": names})

    def compute(self, view: ParticleView) -> dict[str, Any]:
        if view.contacts is None:
            raise RuntimeError("contact_statistics measures the contacts of a running "
                               "simulation: its view must carry them (needs contacts)")
        return contact_statistics(view.contacts, view.material, len(view.material_names),
                                  len(view.wall_names), self.config.region, view.position)


class KineticEnergy(Analysis):
    summary = "kinetic energy (translational, rotational) and mean speed by material"

    class Config(AnalysisConfig):
        type: Literal["kinetic_energy"] = "kinetic_energy"
        region: Region | None = Field(None, description="only the particles whose centre "
                                      "lies in this region (default: all)")
        name: str = Field("kinetic_energies", pattern=_NAME, description="output group (not "
                          "kinetic_energy: the frames' variable has that name)")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        tm = ("time", "material")
        return OutputDeclaration(
            variables=[
                OutputVariable("material_name", ("material",), "1", "material name", "str"),
                OutputVariable("translational", tm, "J",
                               "translational kinetic energy of the material's particles"),
                OutputVariable("rotational", tm, "J", "rotational kinetic energy of the "
                               "material's particles (solid spheres)"),
                OutputVariable("kinetic_energy", ("time",), "J",
                               "translational + rotational kinetic energy of all"),
                OutputVariable("particles", tm, "1", "particles of the material counted",
                               "i8"),
                OutputVariable("mean_speed", tm, "m s-1",
                               "mean translational speed of the material's particles")],
            dimensions=[OutputDimension("material", len(view.material_names))],
            static={"material_name": list(view.material_names)})

    def compute(self, view: ParticleView) -> dict[str, Any]:
        region = self.config.region
        sel = (slice(None) if region is None
               else region.contains_centre(np.asarray(view.position).reshape(-1, 3)))
        e = kinetic_energies(view.velocity[sel], view.angular_velocity[sel],
                             view.mass[sel], view.radius[sel], view.material[sel],
                             len(view.material_names))
        e["kinetic_energy"] = float(e["translational"].sum() + e["rotational"].sum())
        return e
