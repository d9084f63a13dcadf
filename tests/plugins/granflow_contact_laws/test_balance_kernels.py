"""The contact laws' balance kernels (every run's energy balance: the work into the
elastic normal springs summed in the law's own pass, granflow.engine.contact_energy_kernels)
against the plain-Python oracles of ``reference.py``: on the random contacts of the
kernel-vs-reference test they give the plain kernels' forces, history and normal forces
exactly (the same arithmetic), and an elastic work and a wall input that the oracle
computes from the law's spring-dashpot form (fe = a_n R^b_n d^q, trapezoidal from the
overlap before the drift) with numpy vector algebra. 1e-10 of the sum of the terms'
magnitudes allows for the ulp-level differences of two orders of evaluation summed over
~200 contacts; the overlaps before the drift come from centre distances (relative
round-off ulp(r) / overlap, as in the oracle test of the forces, whose contacts overlap by
at least 0.5 % of a radius)."""

from __future__ import annotations

import numpy as np
import pytest
from test_contact_laws import _plain_runs, _random_setup

from granflow import testing as gt
from granflow.engine import contact_energy_kernels as cek
from granflow_contact_laws import HertzMindlin, LinearSpringDashpot
from granflow_contact_laws import reference as ref

LAWS = [(HertzMindlin, {}, ref.hertz_mindlin_contact),
        (LinearSpringDashpot, {"normal_stiffness": 2e3}, ref.linear_contact)]


@pytest.mark.parametrize("law_cls,config,contact", LAWS, ids=["hertz", "linear"])
def test_balance_kernels_match_reference(law_cls, config, contact):
    s = _random_setup(3)
    law = gt.make_law(law_cls, config, s["mats"])
    form = law.spring_dashpot_form()
    params = cek.balance_parameters(form, law.pair_parameters())
    assert params is not None and params.shape[2] == 7
    pair, _, wall = law.balance_kernels
    n = len(s["radius"])
    m = len(s["col"])
    # a step long enough that the drift opens and closes some contacts: the overlap
    # before it ranges over 0 (contacts that start within the step) to twice the overlap
    dt = 2e-4

    def pair_args():
        return [s["row_start"], s["col"], s["pos"], s["vel"], s["omega"], s["radius"],
                s["mass"], s["material"], params, dt, s["hist"].copy(), np.full(m, -1.0),
                np.full(m, -1.0), np.zeros((n, 3)), np.zeros((n, 3)),
                np.full(cek.BALANCE_STATS, 7.0)]

    got, want = pair_args(), pair_args()
    pair(*got)
    ref.balance_pair(contact, form, *want)
    plain, plain_wall = _plain_runs(law, s, dt)
    for a, b in zip(got[10:15], plain[10:15], strict=True):
        np.testing.assert_array_equal(a, b)  # the same forces, history, fn, kn
    np.testing.assert_array_equal(got[15][:4], plain[15])
    work = got[15][cek.STAT_ELASTIC_WORK]
    assert work == pytest.approx(want[15][4], rel=1e-10)
    # exercised: the drift moved the overlaps both ways, some from zero
    d = s["pos"][np.repeat(np.arange(n), np.diff(s["row_start"]))] - s["pos"][s["col"]]
    rsum = s["radius"][np.repeat(np.arange(n), np.diff(s["row_start"]))] + s["radius"][
        s["col"]]
    dv = (s["vel"][np.repeat(np.arange(n), np.diff(s["row_start"]))] - s["vel"][s["col"]])
    now = rsum - np.linalg.norm(d, axis=1)
    before = rsum - np.linalg.norm(d - dv * dt, axis=1)
    touching = now > 0
    assert (before[touching] <= 0).sum() > 5
    assert (before[touching] > now[touching]).sum() > 20
    assert (np.clip(before[touching], 0, None) < now[touching]).sum() > 20
    assert work != 0.0

    nw = s["n_wc"]

    def wall_args():
        return [nw, s["wc_particle"], s["wc_material"], s["wc_wall"], s["wc_normal"],
                s["wc_overlap"], s["wc_point"], s["wc_wall_vel"], s["pos"], s["vel"],
                s["omega"], s["radius"], s["mass"], s["material"], params, dt,
                s["wc_hist"].copy(), np.full(nw, -1.0), np.full(nw, -1.0),
                np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((3, 3)),
                np.full(cek.BALANCE_STATS, 7.0)]

    got, want = wall_args(), wall_args()
    wall(*got)
    ref.balance_wall(contact, form, *want)
    for a, b in zip(got[16:22], plain_wall[16:22], strict=True):
        np.testing.assert_array_equal(a, b)
    stats, oracle = got[22], want[22]
    assert stats[cek.STAT_ELASTIC_WORK] == pytest.approx(oracle[4], rel=1e-10)
    assert stats[cek.STAT_BALANCE_WALL_INPUT] == pytest.approx(oracle[5], rel=1e-10)
    assert stats[cek.STAT_ELASTIC_WORK] != 0.0 and stats[cek.STAT_BALANCE_WALL_INPUT] != 0.0


def test_balance_parameters_refuse_what_the_kernels_cannot_take():
    mats = _random_setup(1)["mats"]
    law = gt.make_law(HertzMindlin, {}, mats)
    form = law.spring_dashpot_form()
    params = law.pair_parameters()
    extra = cek.balance_parameters(form, params)[:, :, 5:]
    np.testing.assert_allclose(extra[:, :, 0], 1 / 1.5)
    np.testing.assert_array_equal(extra[:, :, 1], 1.0)  # fe ~ d^(3/2): a square root
    linear = gt.make_law(LinearSpringDashpot, {"normal_stiffness": 2e3}, mats)
    extra = cek.balance_parameters(linear.spring_dashpot_form(),
                                   linear.pair_parameters())[:, :, 5:]
    np.testing.assert_array_equal(extra[:, :, 0], 1.0)
    np.testing.assert_array_equal(extra[:, :, 1], 0.0)
    other = form.copy()
    other[:, :, 2] = 2.0  # fe ~ d^2: not a square root
    assert cek.balance_parameters(other, params) is None
    assert cek.balance_parameters(form, np.zeros(params.shape[:2] + (7,))) is None


def test_balance_kernel_takes_a_pair_touching_at_exactly_zero_overlap():
    """Two sub-spheres of seed 000's bonded ore (a lattice-filled body) whose centres lie
    2 r apart to rounding with d^2 < (2 r)^2: the walk takes them as touching, their
    overlap is exactly 0, and the elastic work must be 0, not NaN (0 / 0 in the ratio of
    the overlaps: the whole run's balance read NaN)."""
    r = 0.0025832423870540276
    pos = np.array([[0.014917069708854242, 0.07327576859680257, 0.2704830292132646],
                    [0.01876652357754995, 0.07665693222915305, 0.26981819665904927]])
    d = pos[0] - pos[1]
    d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    assert d2 < (r + r) * (r + r) and (r + r) - np.sqrt(d2) == 0.0
    law = gt.make_law(HertzMindlin, {}, gt.material_table(1))
    params = cek.balance_parameters(law.spring_dashpot_form(), law.pair_parameters())
    stats = np.zeros(cek.BALANCE_STATS)
    law.balance_kernels[0](
        np.array([0, 1, 1]), np.array([1]), pos, np.zeros((2, 3)), np.zeros((2, 3)),
        np.full(2, r), np.full(2, 1e-5), np.zeros(2, np.int32), params, 1e-6,
        np.zeros((1, 3)), np.zeros(1), np.zeros(1), np.zeros((2, 3)), np.zeros((2, 3)),
        stats)
    assert stats[0] == 1  # taken as touching
    assert stats[cek.STAT_ELASTIC_WORK] == 0.0
