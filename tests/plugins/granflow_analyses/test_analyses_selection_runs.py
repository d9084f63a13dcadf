"""Selection by rigid body and by a per-particle field, and tracers by a tag, during a run
and after it (``granflow analyse``).

Zero gravity and one velocity for everything: four free spheres, four rigid two-sphere
bodies and three layers a ``charge_layers`` operation charges (six spheres each, tagged
with their charge number in the field ``layer``) all descend at 1 m/s, so nothing ever
touches and every centre moves exactly at that velocity. The known answers: the body of
each sphere (members of a body have consecutive ids; the free spheres none), the tag of
each charged sphere (its charge's ids, from the operation's record stream), and hence
the counts of each selection in a box and the tracers' mean heights at each frame, from
the written positions (which follow ``z0 - V t`` to 1e-12 m: the rounding of summing
``v dt`` over 500 steps). The records after the fact equal the run's bit for bit (the
file holds the states, the body ids and the tag exactly)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from after_the_fact import (
    assert_analyse_gives_the_run_records,
    assert_analyse_refuses,
    run_study,
)

from granflow.io.study import StudyError

V, DT, STEPS, EVERY = 1.0, 2e-5, 500, 50
BEADS = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
BOX = {"shape": "box", "lower": [-0.05, -0.05, 0.0], "upper": [0.05, 0.05, 0.03]}
BOX_LOWER, BOX_UPPER = np.array(BOX["lower"]), np.array(BOX["upper"])
BINS = [-0.03, 0.0, 0.03]
FREE = [[x, y, 0.015] for x in (-0.02, 0.02) for y in (-0.02, 0.02)]

ANALYSES = [
    {"type": "region_count", "name": "free", "bodies": "free", "regions": {"box": BOX}},
    {"type": "region_count", "name": "members", "bodies": "members",
     "regions": {"box": BOX}},
    {"type": "region_count", "name": "bodies_1_2", "bodies": [1, 2],
     "regions": {"box": BOX}},
    {"type": "region_count", "name": "layers_1_2",
     "field_range": {"name": "layer", "min": 1, "max": 2}, "regions": {"box": BOX}},
    {"type": "tracer_timeline", "tag": {"field": "layer", "values": [0, 1, 2]},
     "section": {"shape": "slab", "point": [0, 0, 0], "normal": [0, 1, 0],
                 "thickness": 0.06}, "bins": BINS},
]
GROUPS = [a.get("name", a["type"]) for a in ANALYSES]


def study() -> dict:
    down = [0.0, 0.0, -V]
    return {
        "name": "selection", "seed": 5,
        "materials": {"bead": dict(BEADS)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": [
            {"type": "explicit", "material": "bead", "radius": 0.002, "positions": FREE,
             "velocities": [down] * len(FREE)},
            {"type": "bodies", "material": "bead", "count": 4, "velocity": down,
             "template": {"kind": "spheres", "centres": [[-0.003, 0, 0], [0.003, 0, 0]],
                          "radii": [0.002, 0.002]},
             "region": {"shape": "box", "lower": [-0.015, -0.015, 0.005],
                        "upper": [0.015, 0.015, 0.045]}}],
        "integration": [{"type": "rigid_bodies"}],
        "operations": [{
            "type": "charge_layers", "name": "charged", "tag_field": "layer",
            "footprint": {"shape": "box", "lower": [-0.03, -0.03], "upper": [0.03, 0.03]},
            "base": 0.0, "velocity": down, "repeat": 3,
            "layers": [{"material": "bead", "size": {"kind": "constant",
                                                     "diameter": 0.003}, "count": 6}],
            "when": {"kind": "every", "interval": 0.003}}],
        "gravity": [0.0, 0.0, 0.0],
        "analyses": copy.deepcopy(ANALYSES),
        "run": {"dt": DT, "steps": STEPS, "impact_speed": 2.0},
        "output": {"path": "out.nc", "every_steps": EVERY},
    }


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    return run_study(study(), tmp_path_factory.mktemp("selection"))


def known_tags(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Body id and charge number of every particle id, from what the insertions made:
    ids 0-3 the free spheres, 4-11 the bodies' members (two each, in body order), then
    the charges in order, as many ids each as the operation recorded."""
    with xr.open_dataset(path) as root:
        n = root.sizes["particle"]
    with xr.open_dataset(path, group="charged") as charged:
        per_charge = charged["count"].values
    body = np.full(n, -1)
    body[4:12] = np.repeat(np.arange(4), 2)
    tag = np.full(n, -1)
    tag[12:] = np.repeat(np.arange(len(per_charge)), per_charge)
    return body, tag


def test_bodies_and_tags_select_what_the_run_made(written):
    body, tag = known_tags(written)
    with xr.open_dataset(written) as root:
        assert root["particle_body"].values.tolist() == body.tolist()
        position, time = root["position"].values, root["time"].values
        tags = root["layer"].values
        inserted = root["inserted_at"].values
    with xr.open_dataset(written, group="charged") as charged:
        assert charged["count"].values.tolist() == [6, 6, 6]
        charge_times = charged["time"].values
    # the written tag: the charge number from the frame each layer is present in
    for k in range(len(time)):
        here = np.isfinite(position[k, :, 0])
        assert tags[k][here].tolist() == tag[here].tolist()
    # every centre descends at V (the free spheres, the bodies and the charged layers)
    first = np.argmax(np.isfinite(position[:, :, 0]), axis=0)   # frame each is first in
    z_first = position[first, np.arange(position.shape[1]), 2]
    assert np.all(time[first] >= inserted)
    for k in range(len(time)):
        here = np.isfinite(position[k, :, 0])
        np.testing.assert_allclose(position[k, here, 2],
                                   (z_first - V * (time[k] - time[first]))[here], atol=1e-12)
    assert np.all(np.diff(charge_times) > 0)
    g = {name: xr.open_dataset(written, group=name).load() for name in GROUPS}
    for k in range(len(time)):
        here = np.isfinite(position[k, :, 0])
        inside = here & np.all((position[k] >= BOX_LOWER) & (position[k] <= BOX_UPPER),
                               axis=1)
        assert int(g["free"]["count"].values[k].sum()) == (inside & (body < 0)).sum()
        assert int(g["members"]["count"].values[k].sum()) == (inside & (body >= 0)).sum()
        assert int(g["bodies_1_2"]["count"].values[k].sum()) == (
            inside & np.isin(body, [1, 2])).sum()
        assert int(g["layers_1_2"]["count"].values[k].sum()) == (
            inside & (tag >= 1) & (tag <= 2)).sum()
        # tracer k: the charge's spheres per lateral bin (x < 0, x >= 0), mean height
        tt = g["tracer_timeline"].isel(time=k)
        for t in range(3):
            for b, (lo, hi) in enumerate(zip(BINS[:-1], BINS[1:], strict=True)):
                mine = here & (tag == t) & (position[k, :, 0] >= lo) & (position[k, :, 0] < hi)
                assert int(tt["count"].values[t, b]) == mine.sum()
                if mine.any():
                    assert tt["height"].values[t, b] == pytest.approx(
                        position[k, mine, 2].mean(), rel=1e-12)
                else:
                    assert np.isnan(tt["height"].values[t, b])
    # the selections saw something: members and free spheres inside, tracers present
    assert g["free"]["count"].values.sum() > 0 and g["members"]["count"].values.sum() > 0
    assert g["layers_1_2"]["count"].values[-1].sum() > 0
    assert g["tracer_timeline"]["count"].values[-1].sum() == 18
    for ds in g.values():
        ds.close()


def test_granflow_analyse_gives_what_the_run_recorded(written, tmp_path):
    assert_analyse_gives_the_run_records(written, ANALYSES, GROUPS, tmp_path)


@pytest.mark.parametrize(("analysis", "message"), [
    ({"type": "region_count", "name": "x", "regions": {"box": BOX},
      "field_range": {"name": "layr", "min": 1}},
     "region_count.field_range.name: no per-particle field named 'layr'; the fields are "
     "['layer']"),
    ({"type": "region_count", "name": "x", "regions": {"box": BOX}, "bodies": "member"},
     "analyses[0].bodies: 'member' is not free (the free spheres), members (the member "
     "spheres of every rigid body) or a list of body ids >= 0"),
])
def test_granflow_analyse_names_bad_selections(written, tmp_path, analysis, message):
    assert_analyse_refuses(written, analysis, message, tmp_path)


def test_a_tag_field_named_like_a_kernel_field_is_refused(tmp_path):
    data = study()
    data["operations"][0]["tag_field"] = "radius"
    with pytest.raises(StudyError, match=r"operations\[0\].tag_field: particle field name "
                       r"'radius' is the kernel's own; choose a new identifier"):
        run_study(data, tmp_path)
