"""Contact and rolling laws declare their per-contact history by slot: a name and how it
transforms when a pair is seen from the other particle (negate, keep, reset).

The built-in laws' layouts, the width derived from the slots, the legacy width-only
declaration (all negated), the errors for a malformed declaration, at registration and at
construction, and a run in which a pair swaps sides mid-contact.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pytest

from granflow import testing
from granflow.engine.simulation import Simulation
from granflow.interfaces import ContactLaw, HistorySlot, PluginConfig, RollingLaw, vector_slots
from granflow.io.study import LoadedStudy, build_study_model
from granflow.plugin.registry import PluginError, Registry, load_registry
from granflow_contact_laws import EPSD, ConstantTorque, HertzMindlin, LinearSpringDashpot


def _law(name: str, base: type = ContactLaw, **attrs) -> type:
    """A registrable law class with the given class attributes (kernels irrelevant)."""

    class Config(PluginConfig):
        type: Literal[name] = name  # type: ignore[valid-type]

    methods = {m: (lambda self, *a: 1.0) for m in (
        "pair_parameters", "contact_time", "max_overlap", "critical_time_step")}
    return type(name.title().replace("_", ""), (base,),
                {"Config": Config, **methods, **attrs})


@pytest.mark.parametrize("law_cls,names", [
    (HertzMindlin, ["shear_displacement_x", "shear_displacement_y", "shear_displacement_z"]),
    (LinearSpringDashpot, ["shear_displacement_x", "shear_displacement_y",
                           "shear_displacement_z"]),
    (EPSD, ["spring_torque_x", "spring_torque_y", "spring_torque_z"]),
    (ConstantTorque, []),
])
def test_builtin_laws_declare_vector_histories(law_cls, names):
    """The tangential spring and the EPSD spring torque are vectors of i relative to j:
    negated when the pair swaps sides, as before slots existed."""
    slots = law_cls.check_history()
    assert [s.name for s in slots] == names
    assert all(s.transform == "negate" for s in slots)
    assert law_cls.history_width == len(names)
    assert law_cls.history_swap_multipliers().tolist() == [-1.0] * len(names)


def test_width_follows_from_slots_and_is_inherited():
    law = _law("slotted", history_slots=(HistorySlot("peak", "keep"),
                                         *vector_slots("spring")))
    assert law.history_width == 4
    assert law.history_swap_multipliers().tolist() == [1.0, -1.0, -1.0, -1.0]
    child = type("Child", (law,), {})
    assert child.history_width == 4 and child.check_history() == law.check_history()
    rolling = _law("rolling_slotted", RollingLaw, history_slots=(HistorySlot("a", "reset"),))
    assert rolling.history_width == 1
    assert rolling.history_swap_multipliers().tolist() == [0.0]


def test_a_width_alone_means_all_negated():
    law = _law("width_only", history_width=2)
    assert [(s.name, s.transform) for s in law.check_history()] == [
        ("h0", "negate"), ("h1", "negate")]
    assert law.history_swap_multipliers().tolist() == [-1.0, -1.0]
    registry = Registry()
    registry.add("contact", law)  # accepted: today's convention


def test_unknown_transform_is_refused_where_the_slot_is_made():
    with pytest.raises(ValueError, match=r"history slot 'peak': transform 'flip' is not "
                                         r"one of negate, keep, reset"):
        HistorySlot("peak", "flip")


@pytest.mark.parametrize("attrs,message", [
    (dict(history_slots=(HistorySlot("a", "keep"),), history_width=3),
     r"Bad\.history_width is 3 but history_slots declares 1 slots \(a\)"),
    (dict(history_slots=(("a", "keep"),)),
     r"Bad\.history_slots\[0\] must be a HistorySlot\(name, transform\), got \('a', 'keep'\)"),
    (dict(history_slots="keep"),
     r"Bad\.history_slots must be a tuple of HistorySlot, got 'keep'"),
    (dict(history_width=-2), r"Bad\.history_width must be an integer >= 0, got -2"),
    (dict(history_width=1.5), r"Bad\.history_width must be an integer >= 0, got 1\.5"),
])
@pytest.mark.parametrize("base", [ContactLaw, RollingLaw], ids=["contact", "rolling"])
def test_malformed_history_is_refused_at_registration_and_construction(attrs, message, base):
    law = _law("bad", base, **attrs)
    kind = "contact" if base is ContactLaw else "rolling"
    with pytest.raises(PluginError, match=message):
        Registry().add(kind, law)
    with pytest.raises(ValueError, match=message):
        law(law.Config(), testing.material_table())


def test_a_subclass_that_changes_only_the_width_is_refused():
    class Wider(HertzMindlin):
        history_width: ClassVar[int] = 4

    with pytest.raises(ValueError, match=r"Wider\.history_width is 4 but history_slots "
                                         r"declares 3 slots \(shear_displacement_x"):
        Wider.check_history()


def test_a_forged_transform_is_refused():
    slot = HistorySlot("a", "keep")
    object.__setattr__(slot, "transform", "mirror")  # frozen dataclass, forced
    law = _law("forged", history_slots=(slot,))
    with pytest.raises(PluginError, match=r"Forged\.history_slots\[0\] \('a'\): transform "
                                          r"'mirror' is not one of negate, keep, reset"):
        Registry().add("contact", law)


def test_swap_declared_is_the_neighbour_lists_transform():
    hist = np.array([[1.0, -2.0, np.inf, 4.0]])
    out = testing.swap_declared(hist, np.array([-1.0, 1.0, 0.0, -1.0]))
    assert out.tolist() == [[-1.0, -2.0, 0.0, -4.0]]
    assert not np.signbit(out[0, 2])


# ------------------------------------------------------- through a run: a kept largest overlap

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
EXAMPLE_PLUGIN = ROOT / "tests" / "third_party_plugin"


def _hysteretic_law() -> type:
    """The example plugin's hysteretic law, imported from its source tree (not installed
    here, so not in the registry)."""
    sys.path.insert(0, str(EXAMPLE_PLUGIN))
    try:
        return importlib.import_module("granflow_example_law").HystereticSpring
    finally:
        sys.path.remove(str(EXAMPLE_PLUGIN))


def _collision(law: type, all_negated: bool = False) -> tuple[Any, list]:
    """Sphere 0 hits sphere 1 head on at 2 m/s (a third sphere far off pins the cell grid,
    whose origin is the lowest particle). Placed so that sphere 0 crosses into sphere 1's
    cell during unloading: the rebuild after it finds the pair from sphere 1 (listed (1, 0)
    where it was (0, 1)). Returns the simulation after the collision and the flips seen
    while in contact: (overlap, kept d_max column)."""
    registry = Registry()
    for p in load_registry().all():
        registry.plugins[p.kind][p.name] = p
    registry.add("contact", law)
    r, x0 = 0.005, 0.0013
    data = {
        "name": "swap-while-unloading",
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 1e7,
                                "poissons_ratio": 0.25}},
        "interactions": [{"materials": ["glass", "glass"], "restitution": 0.5,
                          "friction": 0.3}],
        "contact": {"type": "example_hysteretic_spring", "loading_stiffness": 1e4,
                    "unloading_stiffness": 4e4, "tangential_stiffness": 3e3},
        "particles": [{"type": "explicit", "material": "glass", "radius": r,
                       "positions": [[x0, 0.0, 0.0], [x0 + 2 * r + 1e-5, 0.0, 0.0],
                                     [-0.1, 0.0, 0.0]],
                       "velocities": [[2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}],
        "gravity": [0.0, 0.0, 0.0],
        "run": {"dt": 2e-6, "steps": 600, "skin": 2e-4},
        "output": None,
    }
    loaded = LoadedStudy(build_study_model(registry).model_validate(data), "", Path.cwd(),
                         "swap-while-unloading")
    sim = Simulation.from_study(loaded, registry)
    nl = sim.neighbours
    if all_negated:  # what a law declaring only its width would get: all negated
        nl.swap["contact"] = np.full(law.history_width, -1.0)
    flips, before = [], None
    for _ in range(600):
        sim.step()
        pair = [(i, int(nl.col[k]), k) for i in range(2)
                for k in range(nl.row_start[i], nl.row_start[i + 1]) if int(nl.col[k]) < 2]
        if not pair:
            continue
        i, j, k = pair[0]
        overlap = 2 * r - (sim.state.position[1, 0] - sim.state.position[0, 0])
        if before is not None and (i, j) != before and overlap > 0.0:
            flips.append((overlap, float(nl.history["contact"][k, 0])))
        before = (i, j)
    return sim, flips


def test_a_kept_slot_survives_a_swap_during_a_run():
    """End to end: the set-up registers the law's slots with the neighbour list, so a pair
    listed the other way round mid-contact keeps its largest overlap, and the collision
    rebounds with e = sqrt(k1/k2) = 0.5 (measured 0.4999990 at dt = 0.3 % of the
    contact). Negated instead, d_max < 0 puts the unloading contact back on the loading
    branch: e = 0.527 measured, so 1e-4 tells them apart."""
    law = _hysteretic_law()
    sim, flips = _collision(law)
    k1_over_k2 = 0.25
    during_unloading = [(d, kept) for d, kept in flips
                        if kept > 0.0 and (1.0 - k1_over_k2) * kept < d < kept]
    assert during_unloading, f"no swap while unloading: {flips}"
    v = sim.state.velocity[:2, 0]
    assert (v[1] - v[0]) / 2.0 == pytest.approx(0.5, abs=1e-4)
    negated, _ = _collision(law, all_negated=True)
    v = negated.state.velocity[:2, 0]
    assert (v[1] - v[0]) / 2.0 > 0.5 + 1e-2  # the test can fail
