"""The contact laws' ledger kernels (the run's energy ledger summed in the law's own pass,
granflow.engine.contact_energy_kernels) against the plain-Python oracles of
``reference.py``: on the random contacts of the kernel-vs-reference test they give the
plain kernels' forces, history and normal forces exactly (the same arithmetic), and
powers and sampled sums that the oracle computes from the law's spring-dashpot form
(fe = a_n R^b_n d^q, kt = a_t R^b_t d^(q-1)) with numpy vector algebra; 1e-10 relative
to the sum of the terms' magnitudes allows for the ulp-level differences of two orders of
evaluation summed over ~200 contacts (a power is a sum of terms of either sign)."""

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


def _close_sums(got: np.ndarray, want: np.ndarray, scale: np.ndarray) -> None:
    assert np.all(np.abs(got - want) <= 1e-10 * scale + 1e-300), (got, want)


@pytest.mark.parametrize("law_cls,config,contact", LAWS, ids=["hertz", "linear"])
def test_ledger_kernels_match_reference(law_cls, config, contact):
    s = _random_setup(3)
    law = gt.make_law(law_cls, config, s["mats"])
    form = law.spring_dashpot_form()
    params = cek.ledger_parameters(form, law.pair_parameters())
    assert params is not None and params.shape[2] == 8
    pair, _, wall = law.ledger_kernels
    rng = np.random.default_rng(4)
    n = len(s["radius"])
    m = len(s["col"])
    dvel = rng.normal(0.0, 0.05, (n, 3))  # the half kick of the step
    domega = rng.normal(0.0, 50.0, (n, 3))
    prev = np.hstack([dvel, domega])

    def pair_args():
        return [s["row_start"], s["col"], s["pos"], s["vel"], s["omega"], prev,
                s["radius"], s["mass"], s["material"], params, s["dt"], s["hist"].copy(),
                np.full(m, -1.0), np.full(m, -1.0), np.zeros((n, 3)), np.zeros((n, 3)),
                np.full(cek.LEDGER_STATS, 7.0)]

    got, want = pair_args(), pair_args()
    pair(*got)
    ref.ledger_pair(contact, form, *want)
    plain, plain_wall = _plain_runs(law, s, s["dt"])
    for a, b in zip(got[11:16], plain[10:15], strict=True):
        np.testing.assert_array_equal(a, b)  # the same forces, history, fn, kn
    np.testing.assert_array_equal(got[16][:4], plain[15])
    stats, oracle = got[16], want[16]
    assert stats[0] > 150 and 20 < stats[cek.STAT_AT_LIMIT] < stats[cek.STAT_LOADED] - 20
    assert stats[cek.STAT_WALL_INPUT] == 0.0
    # the scale of each sum: the same terms' magnitudes (a loose bound: every contact's
    # forces times its speed)
    speed = np.abs(s["vel"]).max() + np.abs(dvel).max() + 1e-3 * np.abs(s["omega"]).max()
    force_scale = np.abs(got[14]).sum() + 1.0
    scale = np.full(7, force_scale * speed)
    scale[4:] = stats[0]
    _close_sums(stats[4:11], oracle[4:11], scale)
    assert abs(stats[cek.STAT_NORMAL_DAMPING]) > 1e-6 * scale[0]  # nonzero, exercised

    nw = s["n_wc"]

    def wall_args():
        return [nw, s["wc_particle"], s["wc_material"], s["wc_wall"], s["wc_normal"],
                s["wc_overlap"], s["wc_point"], s["wc_wall_vel"], s["pos"], s["vel"],
                s["omega"], prev, s["radius"], s["mass"], s["material"],
                params, s["dt"], s["wc_hist"].copy(), np.full(nw, -1.0), np.full(nw, -1.0),
                np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((3, 3)),
                np.full(cek.LEDGER_STATS, 7.0)]

    got, want = wall_args(), wall_args()
    wall(*got)
    ref.ledger_wall(contact, form, *want)
    for a, b in zip(got[17:23], plain_wall[16:22], strict=True):
        np.testing.assert_array_equal(a, b)
    stats, oracle = got[23], want[23]
    force_scale = np.abs(got[20]).sum() + 1.0
    scale = np.full(7, force_scale * (speed + np.abs(s["wc_wall_vel"]).max()))
    scale[4:] = stats[0]
    _close_sums(stats[4:11], oracle[4:11], scale)
    assert stats[cek.STAT_WALL_INPUT] != 0.0


def test_ledger_parameters_refuse_what_the_kernels_cannot_take():
    mats = _random_setup(1)["mats"]
    law = gt.make_law(HertzMindlin, {}, mats)
    form = law.spring_dashpot_form()
    params = law.pair_parameters()
    extra = cek.ledger_parameters(form, params)[:, :, 5:]
    np.testing.assert_allclose(extra[:, :, 0], 1 / 1.5)
    # kt / kn of Hertz-Mindlin: 8 G* / (2 E*)
    np.testing.assert_allclose(extra[:, :, 1], 4 * params[:, :, 1] / params[:, :, 0])
    tilted = form.copy()
    tilted[:, :, 4] = 0.0  # kt no longer a fixed multiple of the tangent kn
    assert cek.ledger_parameters(tilted, params) is None
    assert cek.ledger_parameters(form, np.zeros(params.shape[:2] + (7,))) is None
