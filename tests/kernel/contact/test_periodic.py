"""Periodic boundaries: ghosts, pair listing across faces, history across wraps."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from granflow.engine.simulation import Simulation
from granflow.io.study import StudyError, load_study


def study(positions, velocities, periodic=None, radius=0.005, steps=2000, walls=None):
    data = {
        "name": "periodic-check",
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 1e7,
                                "poissons_ratio": 0.25}},
        "interactions": [{"materials": ["glass", "glass"], "restitution": 0.6,
                          "friction": 0.5}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": radius,
                       "positions": positions, "velocities": velocities}],
        "walls": walls or [],
        "gravity": [0.0, 0.0, 0.0],
        "run": {"dt": 2e-6, "steps": steps, "skin": 0.001},
    }
    if periodic:
        data["periodic"] = periodic
    return data


def build(write_study, data):
    return Simulation.from_study(load_study(write_study(data)))


def minimum_image_pairs(pos, radius, skin, lengths):
    out = set()
    for i, j in itertools.combinations(range(len(pos)), 2):
        d = pos[i] - pos[j]
        for a, L in lengths.items():
            d[a] -= L * np.round(d[a] / L)
        if np.linalg.norm(d) < radius[i] + radius[j] + skin:
            out.add((i, j))
    return out


@pytest.mark.parametrize("axes", [{"x": (0.0, 0.06)}, {"x": (0.0, 0.06), "y": (-0.03, 0.03)}])
def test_pairs_across_faces_match_minimum_image(write_study, axes):
    """Exactly the minimum-image pairs are listed, each once (exact set equality)."""
    rng = np.random.default_rng(4)
    n = 150
    pos = rng.random((n, 3)) * 0.06
    pos[:, 1] -= 0.03 if "y" in axes else 0.0
    keep = [0]
    for k in range(1, n):  # explicit insertion refuses overlaps: drop them here
        d = np.linalg.norm(pos[keep] - pos[k], axis=1)
        if d.min() > 0.0101:
            keep.append(k)
    pos = pos[keep]
    sim = build(write_study, study(pos.tolist(), [[0.0, 0.0, 0.0]] * len(pos),
                                   periodic={a: list(b) for a, b in axes.items()}))
    st, nl = sim.state, sim.neighbours
    found = []
    for i in range(len(nl.row_start) - 1):
        for j in nl.col[nl.row_start[i]:nl.row_start[i + 1]]:
            a = int(st.ids[i])
            b = int(st.ids[j])
            found.append((min(a, b), max(a, b)))
    assert len(found) == len(set(found)), "a pair is listed twice"
    lengths = {"xyz".index(a): b[1] - b[0] for a, b in axes.items()}
    expected = minimum_image_pairs(st.position[: st.n], st.radius[: st.n], 0.001, lengths)
    assert set(found) == expected


def test_contact_and_history_survive_a_wrap(write_study):
    """Two spheres collide obliquely (sliding, so the tangential spring and spin matter)
    while the first crosses the periodic face x = 0.06 and the second sits one period
    on; their relative motion must equal that of the same pair far from any face.
    Tolerance 1e-12 m on relative positions (overlaps are ~1e-5 m): both runs do the same
    arithmetic except for whole periods added to positions, which changes round-off only."""
    v = [[1.0, 0.3, 0.0], [0.4, -0.3, 0.0]]
    near_face = [[0.0590, 0.0, 0.0], [0.0695, 0.0, 0.0]]
    far = [[0.1590, 0.0, 0.0], [0.1695, 0.0, 0.0]]
    periodic = build(write_study, study(near_face, v, periodic={"x": [0.0, 0.06]}))
    reference = build(write_study, study(far, v))
    contact_while_crossing = False
    for _ in range(1500):
        before = periodic.state.image[:2, 0].copy()
        periodic.step()
        reference.step()
        wrapped = (periodic.state.image[:2, 0] != before).any()
        contact_while_crossing |= bool(wrapped and periodic.contact_count == 1)
        assert periodic.contact_count == reference.contact_count
    assert contact_while_crossing, "the pair did not wrap while in contact"
    st_p, st_r = periodic.state, reference.state
    unwrapped = st_p.position[:2] + st_p.image[:2] * np.array([0.06, 0.0, 0.0])
    rel_p = unwrapped[1] - unwrapped[0]
    rel_r = st_r.position[1] - st_r.position[0]
    np.testing.assert_allclose(rel_p, rel_r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(st_p.velocity[:2], st_r.velocity[:2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(st_p.angular_velocity[:2], st_r.angular_velocity[:2],
                               rtol=0, atol=1e-6)
    assert np.abs(st_r.angular_velocity[:2]).max() > 1.0  # the contact did spin them


def test_short_period_is_refused(write_study):
    with pytest.raises(StudyError, match="periodic: periodic length"):
        build(write_study, study([[0.01, 0, 0]], [[0, 0, 0]], periodic={"x": [0.0, 0.015]}))
    with pytest.raises(StudyError, match="needs upper > lower"):
        build(write_study, study([[0.01, 0, 0]], [[0, 0, 0]], periodic={"x": [0.1, 0.0]}))


def test_frames_hold_positions_inside_the_period_and_image_counts(write_study, tmp_path):
    """Positions are wrapped only at neighbour rebuilds, so between rebuilds a particle
    may be up to half a skin outside the period. Frames write positions inside it and the
    image count per particle and axis, so that position + image * period is the path
    (here a particle crossing the x faces three times at 1 m/s: a straight line)."""
    data = study([[0.05, 0.05, 0.05], [0.05, 0.02, 0.05]],
                 [[1.0, 0.0, 0.0], [-0.7, 0.0, 0.0]],
                 periodic={"x": [0.0, 0.1]}, steps=150_000)
    data["output"] = {"path": str(tmp_path / "out.nc"), "every_steps": 1237,
                      "checkpoint": False}
    sim = build(write_study, data)
    sim.run()
    import xarray as xr

    with xr.open_dataset(tmp_path / "out.nc") as ds:
        x = ds["position"].values[:, :, 0]
        image = ds["image"].values[:, :, 0]
        t = ds["time"].values
        assert ds["image"].attrs["period"].tolist() == [0.1, 0.0, 0.0]
    assert ((x >= 0.0) & (x < 0.1)).all()
    unwrapped = x + image * 0.1
    np.testing.assert_allclose(unwrapped[:, 0], 0.05 + 1.0 * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(unwrapped[:, 1], 0.05 - 0.7 * t, rtol=0, atol=1e-12)
    assert image[-1, 0] == 3 and image[-1, 1] == -2
