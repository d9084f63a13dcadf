"""Schedules (granflow.plugin.schedule): triggers fire in the right steps, values have exact
derivatives and integrals, configs give clear errors.

Integrals are checked against scipy's adaptive quadrature (``quad``, epsabs 1e-13 on
O(1) integrands: a tolerance of 1e-11 covers its error); derivatives against central
differences with h = 1e-6 (truncation ~h^2 f''' ~ 1e-10 for these O(1)-O(100) functions,
rounding ~1e-16 / h ~ 1e-10 times the value: tolerance 1e-6 relative).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.integrate import quad

from granflow.plugin.schedule import TIME_TOLERANCE, as_trigger, as_value


def steps_fired(spec, dt=0.01, n=400):
    """Start times (rounded) of the steps in which the trigger fires; time is summed like
    sim.time (a running sum of dt) to include its rounding."""
    trig = as_trigger(spec)
    out, t = [], 0.0
    for k in range(n):
        if trig.fires(k, t, dt):
            out.append(round(t, 9))
        t += dt
    return out


# ----------------------------------------------------------------------------- triggers

def test_every_steps_with_offset():
    assert steps_fired({"kind": "every_steps", "steps": 100}) == [0.0, 1.0, 2.0, 3.0]
    assert steps_fired({"kind": "every_steps", "steps": 100, "offset": 50}) == [
        0.5, 1.5, 2.5, 3.5]


def test_every_interval_fires_once_per_event_despite_rounding():
    # 0.1 s is not a multiple of dt in binary; each event still falls in exactly one step
    got = steps_fired({"kind": "every", "interval": 0.1, "start": 0.05}, dt=0.01, n=1000)
    assert got == [round(0.05 + 0.1 * k, 9) for k in range(100)]
    got = steps_fired({"kind": "every", "interval": 0.25, "start": 0.0, "end": 1.0})
    assert got == [0.0, 0.25, 0.5, 0.75]


def test_every_counts_several_events_in_one_step():
    trig = as_trigger({"kind": "every", "interval": 0.003})
    total = sum(trig.count(k, 0.01 * k, 0.01) for k in range(100))
    # events at 0, 0.003, ... below 1.0: 334 of them, each counted once
    assert total == 334


def test_event_on_a_step_boundary_goes_to_the_step_it_starts():
    # the event at t = 0.3 belongs to the step [0.3, 0.31), not to [0.29, 0.3)
    assert steps_fired({"kind": "at", "time": 0.3}) == [0.3]
    assert steps_fired({"kind": "at", "time": [0.305, 1.0, 7.0]}) == [0.3, 1.0]


def test_windows_split_the_steps_exactly():
    after = steps_fired({"kind": "after", "time": 1.0})
    before = steps_fired({"kind": "before", "time": 1.0})
    assert after[0] == 1.0 and before[-1] == 0.99
    assert len(after) + len(before) == 400
    between = steps_fired({"kind": "between", "start": 0.5, "end": 0.6})
    assert between == [round(0.5 + 0.01 * k, 9) for k in range(10)]


def test_combinations():
    spec = {"kind": "all", "of": [{"kind": "every_steps", "steps": 10},
                                  {"kind": "between", "start": 1.0, "end": 1.5}]}
    assert steps_fired(spec) == [1.0, 1.1, 1.2, 1.3, 1.4]
    spec = {"kind": "any", "of": [{"kind": "at", "time": 0.2}, {"kind": "at", "time": 3.0}]}
    assert steps_fired(spec) == [0.2, 3.0]
    spec = {"kind": "not", "of": {"kind": "before", "time": 3.9}}
    assert steps_fired(spec) == [3.9, 3.91, 3.92, 3.93, 3.94, 3.95, 3.96, 3.97, 3.98, 3.99]
    assert steps_fired({"kind": "always"}, n=3) == [0.0, 0.01, 0.02]
    assert steps_fired({"kind": "never"}) == []


def test_last_time():
    assert as_trigger({"kind": "at", "time": [1.0, 4.0]}).last_time() == 4.0
    assert as_trigger({"kind": "after", "time": 1.0}).last_time() is None
    spec = {"kind": "all", "of": [{"kind": "always"}, {"kind": "before", "time": 2.0}]}
    assert as_trigger(spec).last_time() == 2.0


def test_tolerance_is_a_small_fraction_of_dt():
    # documented: far above the rounding of a summed time, far below dt
    assert 1e-9 < TIME_TOLERANCE < 1e-3


@pytest.mark.parametrize("spec,text", [
    ({"kind": "every_steps", "steps": 0}, "steps 0 is not > 0"),
    ({"kind": "every", "interval": -1.0}, "interval -1.0 is not a positive"),
    ({"kind": "every", "interval": 1.0, "start": 2.0, "end": 1.0}, "end 1.0 is not after"),
    ({"kind": "between", "start": 2.0, "end": 1.0}, "end 1.0 is not after start 2.0"),
    ({"kind": "at", "time": float("nan")}, "not a finite number"),
    ({"kind": "sometimes"}, "does not match any of the expected tags"),
])
def test_trigger_errors(spec, text):
    with pytest.raises(ValidationError, match=text):
        as_trigger(spec)


# ----------------------------------------------------------------------------- values

VALUES = [
    3.5,
    {"kind": "constant", "value": -2.0},
    {"kind": "ramp", "start": 0.5, "end": 2.0, "from": 1.0, "to": -3.0},
    {"kind": "table", "times": [0.0, 0.7, 1.1, 3.0], "values": [0.0, 2.0, 2.0, -1.0]},
    {"kind": "table", "times": [0.2, 0.7, 1.1], "values": [1.0, 2.0, -4.0],
     "interpolation": "previous"},
    {"kind": "sine", "amplitude": 0.3, "frequency": 2.5, "phase": 0.4, "offset": 0.1},
    {"kind": "sum", "of": [1.0, {"kind": "sine", "amplitude": 2.0, "frequency": 0.5},
                           {"kind": "ramp", "start": 0.0, "end": 1.0, "from": 0, "to": 1}]},
]


@pytest.mark.parametrize("spec", VALUES)
def test_integral_is_exact(spec):
    v = as_value(spec)
    breaks = [0.2, 0.5, 0.7, 1.0, 1.1, 2.0]
    for t0, t1 in [(-1.0, 0.3), (0.0, 3.5), (0.6, 0.65), (2.5, 4.0), (1.2, -0.4)]:
        pts = [b for b in breaks if min(t0, t1) < b < max(t0, t1)]
        ref = quad(lambda t: v.at(t), t0, t1, points=pts or None, epsabs=1e-13,
                   epsrel=1e-13, limit=200)[0]
        assert abs(v.integral(t0, t1) - ref) < 1e-11, (t0, t1)
        # additive over a split
        tm = 0.5 * (t0 + t1)
        assert abs(v.integral(t0, tm) + v.integral(tm, t1) - v.integral(t0, t1)) < 1e-14


@pytest.mark.parametrize("spec", VALUES)
def test_derivative_matches_differences(spec):
    v = as_value(spec)
    h = 1e-6
    for t in [-0.5, 0.33, 0.9, 1.7, 2.6, 5.0]:  # away from kinks
        fd = (v.at(t + h) - v.at(t - h)) / (2 * h)
        assert abs(v.derivative(t) - fd) <= 1e-6 * max(1.0, abs(fd)), t


def test_values_at_known_points_and_arrays():
    ramp = as_value({"kind": "ramp", "start": 1.0, "end": 3.0, "from": 0.0, "to": 4.0})
    assert ramp.at(0.0) == 0.0 and ramp.at(2.0) == 2.0 and ramp.at(9.0) == 4.0
    table = as_value({"kind": "table", "times": [0.0, 1.0], "values": [5.0, 7.0],
                      "interpolation": "previous"})
    assert list(table.at(np.array([-1.0, 0.0, 0.99, 1.0, 2.0]))) == [5, 5, 5, 7, 7]
    sine = as_value({"kind": "sine", "amplitude": 2.0, "frequency": 1.0, "phase": 0.5})
    assert sine.at(0.25) == pytest.approx(2.0 * math.sin(math.pi / 2 + 0.5), abs=1e-15)
    assert sine(0.25) == sine.at(0.25)


def test_sine_integral_over_short_spans_has_no_cancellation():
    # over one time step of 1e-7 s the integral is ~ A w cos(.) dt^2/2 + offset dt; the
    # product form keeps ~15 digits where cos(a) - cos(b) would keep ~5
    s = as_value({"kind": "sine", "amplitude": 0.01, "frequency": 20.0})
    t = 0.123
    dt = (t + 1e-7) - t  # the span the integral actually covers
    w = 2 * math.pi * 20
    exact = 0.01 / w * (math.cos(w * t) - math.cos(w * (t + dt)))
    series = 0.01 * (math.sin(w * t) * dt + w * math.cos(w * t) * dt**2 / 2
                     - w**2 * math.sin(w * t) * dt**3 / 6)
    got = s.integral(t, t + 1e-7)
    assert abs(got - series) < 1e-13 * abs(series)
    assert abs(exact - series) > 100 * abs(got - series)


@pytest.mark.parametrize("spec,text", [
    ({"kind": "ramp", "start": 1.0, "end": 1.0, "from": 0, "to": 1}, "end 1.0 is not after"),
    ({"kind": "table", "times": [0, 1], "values": [1]}, "times has 2 entries but values"),
    ({"kind": "table", "times": [0, 1, 1], "values": [1, 2, 3]}, "not strictly increasing"),
    ({"kind": "sine", "amplitude": 1, "frequency": 0}, "frequency 0.0 is not > 0"),
    ({"kind": "constant", "value": float("inf")}, "not a finite number"),
    ({"kind": "constant", "value": 1, "extra": 2}, "Extra inputs"),
])
def test_value_errors(spec, text):
    with pytest.raises(ValidationError, match=text):
        as_value(spec)
