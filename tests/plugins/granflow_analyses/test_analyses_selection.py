"""The shared selection of the flow analyses by rigid body and by a per-particle field's
range, and ``tracer_timeline`` tracers by an integer tag, on hand-made states with a
known answer: ten spheres in a box, four free and six members of three bodies, with a
tag field of known values. Counts are exact integers; heights are means of two floats,
compared to 1e-12 relative (round-off of the mean)."""

from __future__ import annotations

import numpy as np
import pytest
from flow_views import view
from pydantic import ValidationError

from granflow.io.study import StudyError
from granflow_analyses.flow import RegionCount
from granflow_analyses.layers import TracerTimeline
from granflow_analyses.velocity import PercolationVelocity

BOX = {"shape": "box", "lower": [-0.1, -0.1, 0.0], "upper": [0.1, 0.1, 0.1]}
IDS = np.arange(10)
#: ids 0-3 free, 4-5 body 0, 6-8 body 1, 9 body 2 (a one-sphere body)
BODY = np.array([-1, -1, -1, -1, 0, 0, 1, 1, 1, 2])
#: even ids fine, odd ids coarse
MATERIAL = IDS % 2
#: a charge-number tag: 0 0 1 1 2 2 3 3, two particles never charged (-1)
LAYER = np.array([0, 0, 1, 1, 2, 2, 3, 3, -1, -1])


def state(**kw):
    pos = np.column_stack([0.01 * IDS - 0.05, np.zeros(10), 0.005 + 0.005 * IDS])
    fields = {"layer": LAYER.copy(), "temperature": 300.0 + IDS, "fluid_force": np.zeros((10, 3))}
    return view(0.0, IDS, pos, material=MATERIAL, body=BODY, fields=fields, **kw)


def counts(**selection) -> list[int]:
    """Particles per material region_count finds in the box."""
    rc = RegionCount(RegionCount.Config(type="region_count", regions={"box": BOX},
                                        **selection))
    v = state()
    rc.declare(v)
    return rc.compute(v)["count"][0].tolist()


@pytest.mark.parametrize(("selection", "expected"), [
    ({}, [5, 5]),
    ({"bodies": "free"}, [2, 2]),                  # ids 0 1 2 3
    ({"bodies": "members"}, [3, 3]),               # ids 4-9
    ({"bodies": [1]}, [2, 1]),                     # ids 6 7 8
    ({"bodies": [0, 2]}, [1, 2]),                  # ids 4 5 9
    ({"bodies": [7]}, [0, 0]),                     # no such body (yet): none
    ({"bodies": "members", "materials": ["coarse"]}, [0, 3]),   # ids 5 7 9
    ({"field_range": {"name": "layer", "min": 1, "max": 2}}, [2, 2]),  # ids 2-5
    ({"field_range": {"name": "layer", "min": 1}}, [3, 3]),     # ids 2-7
    ({"field_range": {"name": "layer", "max": 0}}, [2, 2]),     # ids 0 1 8 9 (-1 <= 0)
    ({"field_range": {"name": "temperature", "min": 302.5, "max": 305.0}}, [1, 2]),
    ({"field_range": {"name": "layer", "min": 0}, "bodies": "members"}, [2, 2]),  # 4-7
])
def test_selection_by_body_and_field_counts(selection, expected):
    assert counts(**selection) == expected


def test_the_selection_checks_against_the_state():
    with pytest.raises(StudyError, match=r"region_count.field_range.name: no per-particle "
                       r"field named 'layr'; the fields are \['fluid_force', 'layer', "
                       r"'temperature'\]"):
        counts(field_range={"name": "layr", "min": 0})
    with pytest.raises(StudyError, match="'fluid_force' has 3 columns; only a scalar"):
        counts(field_range={"name": "fluid_force", "min": 0})
    rc = RegionCount(RegionCount.Config(type="region_count", regions={"box": BOX},
                                        field_range={"name": "layer"}))
    bare = view(0.0, [0], [[0, 0, 0.01]])
    with pytest.raises(StudyError, match="carries no registered per-particle field"):
        rc.declare(bare)
    rc = RegionCount(RegionCount.Config(type="region_count", regions={"box": BOX},
                                        bodies="free"))
    unknown = view(0.0, [0], [[0, 0, 0.01]])
    unknown.body = None
    with pytest.raises(StudyError, match="bodies: the state analysed carries no body ids"):
        rc.declare(unknown)
    # an analysis with its own attach (the bed's materials) keeps the selection's checks
    pv = PercolationVelocity(PercolationVelocity.Config(
        type="percolation_velocity", bodies="members", field_range={"name": "layer",
                                                                    "max": 2}))
    pv.declare(state())
    assert pv.compute(state())["count"] == 4       # ids 4, 5 (layer 2) and 8, 9 (-1)


@pytest.mark.parametrize(("bodies", "message"), [
    ("member", "'member' is not free (the free spheres), members"),
    ([], "[] is not free"),
    ([-1], "entry 0 (-1) is not a body id (an integer >= 0)"),
    ([1, True], "entry 1 (True) is not a body id"),
    ([2, 2], "[2, 2] names a body twice"),
    (3, "3 is not free"),
])
def test_bad_bodies_are_named(bodies, message):
    with pytest.raises(ValidationError) as err:
        RegionCount.Config(type="region_count", regions={"box": BOX}, bodies=bodies)
    assert message in str(err.value)


def test_bad_field_range_is_named():
    with pytest.raises(ValidationError, match="max = 1.0 is < min = 2.0"):
        RegionCount.Config(type="region_count", regions={"box": BOX},
                           field_range={"name": "layer", "min": 2, "max": 1})
    with pytest.raises(ValidationError, match="extra"):
        RegionCount.Config(type="region_count", regions={"box": BOX},
                           field_range={"name": "layer", "low": 2})


SECTION = {"shape": "slab", "point": [0, 0, 0], "normal": [0, 1, 0], "thickness": 0.02}


def timeline(**kw) -> TracerTimeline:
    return TracerTimeline(TracerTimeline.Config(
        type="tracer_timeline", section=SECTION, bins=[-0.1, 0.0, 0.1], **kw))


def test_tracer_timeline_by_tag_gives_the_tagged_heights():
    """Tracer k: layer == values[k]. Ids 0-4 lie at x < 0 (bin 0), 5-9 at x >= 0 (bin 1);
    z = 0.005 (1 + id). Layer 0 = ids 0, 1 -> bin 0 at mean z 0.0075; layer 3 = ids 6, 7
    -> bin 1 at 0.0375; layer 2 = ids 4 (bin 0, z 0.025) and 5 (bin 1, z 0.03); layer 5
    has no particle (NaN, count 0); the untagged ids 8, 9 belong to no tracer. One
    particle (id 1) moved out of the section drops out of its bin."""
    tt = timeline(tag={"field": "layer", "values": [0, 3, 2, 5]})
    decl = tt.declare(state())
    assert decl.static["tracer_name"] == ["layer = 0", "layer = 3", "layer = 2",
                                          "layer = 5"]
    rec = tt.compute(state())
    assert rec["count"].tolist() == [[2, 0], [0, 2], [1, 1], [0, 0]]
    np.testing.assert_allclose(rec["height"][:3], [[0.0075, np.nan], [np.nan, 0.0375],
                                                   [0.025, 0.03]], rtol=1e-12)
    assert np.isnan(rec["height"][3]).all()
    moved = state()
    moved.position[1, 1] = 0.05                   # out of the 20 mm slab
    rec = tt.compute(moved)
    assert rec["count"][0].tolist() == [1, 0]
    assert rec["height"][0, 0] == pytest.approx(0.005, rel=1e-12)
    # the tag is read at every record (a field follows its particles), not remembered
    retagged = state()
    retagged.fields["layer"][:] = 0
    assert timeline(tag={"field": "layer", "values": [0]}).compute(retagged)[
        "count"].tolist() == [[5, 5]]
    # with the selection: only the bodies' member spheres
    members = timeline(tag={"field": "layer", "values": [0, 3, 2]}, bodies="members")
    assert members.compute(state())["count"].tolist() == [[0, 0], [0, 2], [1, 1]]


def test_tracer_timeline_tag_errors_name_the_problem():
    with pytest.raises(StudyError, match=r"tracer_timeline.tag.field: no per-particle "
                       r"field named 'layers'; the fields are \['fluid_force', 'layer', "
                       r"'temperature'\]"):
        timeline(tag={"field": "layers", "values": [0]}).declare(state())
    with pytest.raises(StudyError, match="'temperature' holds float64 values; a tag is an "
                       "integer field"):
        timeline(tag={"field": "temperature", "values": [300]}).declare(state())
    with pytest.raises(ValidationError, match="repeat a value"):
        timeline(tag={"field": "layer", "values": [1, 1]})
    with pytest.raises(ValidationError, match=r"not both \(layers, tag\)"):
        timeline(tag={"field": "layer", "values": [1]}, layers=[0.0, 0.1])
    with pytest.raises(ValidationError, match="values"):
        timeline(tag={"field": "layer", "values": []})
