"""Schedules: *when* something happens (triggers) and *how much* (time-dependent values).

A kernel utility every plugin may use in its ``Config``. Both are pydantic models chosen
by a ``kind:`` tag (the plugin tag is ``type``, so the two never clash).

Triggers
--------
A trigger answers, for the step about to be taken, "does it fire in this step?". A step
covers the half-open time interval ``[t, t + dt)`` where ``t`` is ``sim.time`` when the
operation's ``before_step`` runs; ``step`` is ``sim.step_count`` (the index of that step,
0 for the first). Two families:

* events fire in exactly one step per event: ``every_steps``, ``every``, ``at``;
* windows are on in every step of a time window: ``always``, ``never``, ``after``,
  ``before``, ``between``;

and they combine with ``all`` (and), ``any`` (or) and ``not``::

    when: {kind: every_steps, steps: 100}                # steps 0, 100, 200 ...
    when: {kind: every_steps, steps: 100, offset: 50}    # steps 50, 150 ...
    when: {kind: every, interval: 2.0, start: 0.5}       # t = 0.5, 2.5, 4.5 ... s
    when: {kind: every, interval: 2.0, start: 0.5, end: 9.0}
    when: {kind: at, time: 1.5}                          # once; or time: [1.5, 3.0]
    when: {kind: after, time: 1.0}                       # every step with t >= 1 s
    when: {kind: before, time: 1.0}                      # every step with t < 1 s
    when: {kind: between, start: 1.0, end: 2.0}          # 1 <= t < 2
    when: {kind: all, of: [{kind: every_steps, steps: 10}, {kind: after, time: 1.0}]}
    when: {kind: any, of: [{kind: at, time: 1.0}, {kind: at, time: 5.0}]}
    when: {kind: not, of: {kind: between, start: 1.0, end: 2.0}}

Event ``e`` fires in the step with ``t - eps <= e < t + dt - eps``; the steps tile the
time axis, so every event fires exactly once (if ``interval < dt`` several events fall in
one step: :meth:`Trigger.count` says how many, :meth:`Trigger.fires` just that one did).
``eps = TIME_TOLERANCE * dt`` absorbs the rounding of ``sim.time``, which is a running
sum of ``dt`` (after 10^6 steps its error is ~1e-12 s, far below ``1e-6 dt``). Windows
compare the step's start ``t`` the same way: ``after`` is on when ``t >= time - eps``,
``before`` when ``t < time - eps``, so ``after`` and ``before`` of the same time split
the steps exactly in two.

A trigger keeps no memory (it is a function of ``step``, ``time`` and ``dt`` only), so a
run resumed from a checkpoint fires exactly where the uninterrupted run did; memory such
as "a layer is due but waits" belongs to the operation and its ``state_dict``.

Values
------
A value is a number as a function of time with its exact derivative and exact integral
(movers integrate velocities with :meth:`Value.integral`, so a prescribed position is
exact, not accumulated). A bare number stands for ``{kind: constant, value: number}``::

    velocity: 0.06                                               # constant
    velocity: {kind: constant, value: 0.06}
    velocity: {kind: ramp, start: 0.0, end: 2.0, from: 0.0, to: 0.06}
    velocity: {kind: table, times: [0, 1, 3], values: [0, 0.06, 0.06]}
    velocity: {kind: table, times: [0, 1, 3], values: [0, 0.06, 0], interpolation: previous}
    velocity: {kind: sine, amplitude: 0.01, frequency: 20, phase: 0.0, offset: 0.0}
    velocity: {kind: sum, of: [0.05, {kind: sine, amplitude: 0.01, frequency: 2}]}

* ``ramp``: ``from`` until ``start``, linear to ``to`` at ``end``, ``to`` after.
* ``table``: ``times`` strictly increasing; ``linear`` interpolation (default) or
  ``previous`` (piecewise constant: the value of the last time <= t); the first / last
  value is held before / after the table.
* ``sine``: ``offset + amplitude sin(2 pi frequency t + phase)``, ``phase`` in radians,
  ``frequency`` in Hz.
* ``sum``: the sum of the values in ``of``.

Every value is evaluated with :meth:`Value.at` (also on numpy arrays of times),
:meth:`Value.derivative` and :meth:`Value.integral` (from ``t0`` to ``t1``; exact for
every kind: piecewise-polynomial pieces are integrated in closed form, the sine by its
antiderivative).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "TIME_TOLERANCE",
    "Trigger",
    "TriggerSpec",
    "Value",
    "ValueSpec",
    "as_trigger",
    "as_value",
]

#: events and windows are compared with a tolerance of this fraction of dt
TIME_TOLERANCE = 1e-6


def _finite(name: str, v: float) -> float:
    if not math.isfinite(v):
        raise ValueError(f"{name} is not a finite number: got {v!r}")
    return v


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True, frozen=True)


# ============================================================================ triggers

class Trigger(_Model):
    """Base of every trigger: :meth:`count` events in the step ``[time, time + dt)``."""

    @abstractmethod
    def count(self, step: int, time: float, dt: float) -> int:
        """How many events fall in the step (windows: 1 when on, 0 when off)."""

    def fires(self, step: int, time: float, dt: float) -> bool:
        """Whether the trigger fires in the step that starts at ``time``."""
        return self.count(step, time, dt) > 0

    def fires_sim(self, sim: Any) -> bool:
        """:meth:`fires` for the step ``sim`` is about to take (call in ``before_step``)."""
        return self.fires(int(sim.step_count), float(sim.time), float(sim.dt))

    def last_time(self) -> float | None:
        """The last time the trigger can fire (None: never stops)."""
        return None


def _events_in(times: np.ndarray, time: float, dt: float) -> int:
    eps = TIME_TOLERANCE * dt
    return int(np.count_nonzero((times >= time - eps) & (times < time + dt - eps)))


class Always(Trigger):
    """On in every step."""

    kind: Literal["always"] = "always"

    def count(self, step: int, time: float, dt: float) -> int:
        return 1


class Never(Trigger):
    """Never on."""

    kind: Literal["never"] = "never"

    def count(self, step: int, time: float, dt: float) -> int:
        return 0

    def last_time(self) -> float | None:
        return -math.inf


class EverySteps(Trigger):
    """Steps ``offset, offset + steps, offset + 2 steps ...``."""

    kind: Literal["every_steps"] = "every_steps"
    steps: int = Field(description="period [steps], > 0")
    offset: int = Field(0, description="first step that fires, >= 0")

    @field_validator("steps")
    @classmethod
    def _steps(cls, v: int) -> int:
        if v <= 0:
            raise ValueError(f"steps {v} is not > 0")
        return v

    @field_validator("offset")
    @classmethod
    def _offset(cls, v: int) -> int:
        if v < 0:
            raise ValueError(f"offset {v} is not >= 0")
        return v

    def count(self, step: int, time: float, dt: float) -> int:
        return int(step >= self.offset and (step - self.offset) % self.steps == 0)


class Every(Trigger):
    """Events at ``start + k interval`` (k = 0, 1, ...), before ``end`` if given."""

    kind: Literal["every"] = "every"
    interval: float = Field(description="time between events [s], > 0")
    start: float = Field(0.0, description="time of the first event [s]")
    end: float | None = Field(None, description="no event at or after this time [s]")

    @field_validator("interval")
    @classmethod
    def _interval(cls, v: float) -> float:
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"interval {v!r} is not a positive finite number")
        return v

    @field_validator("start")
    @classmethod
    def _start(cls, v: float) -> float:
        return _finite("start", v)

    @model_validator(mode="after")
    def _order(self) -> Every:
        if self.end is not None and not self.end > self.start:
            raise ValueError(f"end {self.end} is not after start {self.start}")
        return self

    def count(self, step: int, time: float, dt: float) -> int:
        eps = TIME_TOLERANCE * dt
        lo, hi = time - eps, time + dt - eps
        if self.end is not None:
            hi = min(hi, self.end - eps)
        if hi <= lo:
            return 0
        # first k with start + k interval >= lo, checked one either side for rounding
        k0 = max(math.ceil((lo - self.start) / self.interval) - 1, 0)
        n = 0
        k = k0
        while True:
            e = self.start + k * self.interval
            if e >= hi:
                break
            if e >= lo:
                n += 1
            k += 1
        return n

    def last_time(self) -> float | None:
        return self.end


class At(Trigger):
    """Once at each of the given times."""

    kind: Literal["at"] = "at"
    time: float | list[float] = Field(description="time(s) of the event(s) [s]")

    @field_validator("time")
    @classmethod
    def _time(cls, v: float | list[float]) -> float | list[float]:
        for x in (v if isinstance(v, list) else [v]):
            _finite("time", x)
        return v

    def _times(self) -> np.ndarray:
        return np.atleast_1d(np.asarray(self.time, dtype=np.float64))

    def count(self, step: int, time: float, dt: float) -> int:
        return _events_in(self._times(), time, dt)

    def last_time(self) -> float | None:
        return float(self._times().max())


class _OneTime(Trigger):
    """A trigger about one finite ``time`` (each subclass declares the field)."""

    @field_validator("time", check_fields=False)
    @classmethod
    def _time(cls, v: float) -> float:
        return _finite("time", v)


class After(_OneTime):
    """On in every step that starts at or after ``time``."""

    kind: Literal["after"] = "after"
    time: float = Field(description="on in every step with t >= time [s]")

    def count(self, step: int, time: float, dt: float) -> int:
        return int(time >= self.time - TIME_TOLERANCE * dt)


class Before(_OneTime):
    """On in every step that starts before ``time``."""

    kind: Literal["before"] = "before"
    time: float = Field(description="on in every step with t < time [s]")

    def count(self, step: int, time: float, dt: float) -> int:
        return int(time < self.time - TIME_TOLERANCE * dt)

    def last_time(self) -> float | None:
        return self.time


class Between(Trigger):
    """On in every step that starts in ``[start, end)``."""

    kind: Literal["between"] = "between"
    start: float = Field(description="window start [s] (on from it)")
    end: float = Field(description="window end [s] (off from it), > start")

    @model_validator(mode="after")
    def _order(self) -> Between:
        _finite("start", self.start)
        _finite("end", self.end)
        if not self.end > self.start:
            raise ValueError(f"end {self.end} is not after start {self.start}")
        return self

    def count(self, step: int, time: float, dt: float) -> int:
        eps = TIME_TOLERANCE * dt
        return int(self.start - eps <= time < self.end - eps)

    def last_time(self) -> float | None:
        return self.end


class AllOf(Trigger):
    """On when every trigger in ``of`` is; counts the smallest event count."""

    kind: Literal["all"] = "all"
    of: list[TriggerSpec] = Field(min_length=1, description="fires when all of these do")

    def count(self, step: int, time: float, dt: float) -> int:
        return min(t.count(step, time, dt) for t in self.of)

    def last_time(self) -> float | None:
        ends = [t.last_time() for t in self.of]
        known = [e for e in ends if e is not None]
        return min(known) if known else None


class AnyOf(Trigger):
    """On when some trigger in ``of`` is; counts the largest event count."""

    kind: Literal["any"] = "any"
    of: list[TriggerSpec] = Field(min_length=1, description="fires when any of these does")

    def count(self, step: int, time: float, dt: float) -> int:
        return max(t.count(step, time, dt) for t in self.of)

    def last_time(self) -> float | None:
        ends = [t.last_time() for t in self.of]
        return None if any(e is None for e in ends) else max(ends)


class NotOf(Trigger):
    """On when the trigger ``of`` is off."""

    kind: Literal["not"] = "not"
    of: TriggerSpec = Field(description="fires when this does not")

    def count(self, step: int, time: float, dt: float) -> int:
        return int(self.of.count(step, time, dt) == 0)


TriggerSpec = Annotated[
    Union[Always, Never, EverySteps, Every, At, After, Before, Between,  # noqa: UP007
          AllOf, AnyOf, NotOf],
    Field(discriminator="kind")]

for _cls in (AllOf, AnyOf, NotOf):
    _cls.model_rebuild()


# ============================================================================ values

class Value(_Model):
    """Base of every time-dependent value."""

    @abstractmethod
    def at(self, t: float | np.ndarray) -> float | np.ndarray:
        """The value at time(s) ``t``."""

    @abstractmethod
    def derivative(self, t: float | np.ndarray) -> float | np.ndarray:
        """d value / dt at ``t`` (the right-hand derivative at a kink or jump)."""

    @abstractmethod
    def integral(self, t0: float, t1: float) -> float:
        """Exact integral of the value from ``t0`` to ``t1``."""

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        return self.at(t)


def _out(t: Any, v: np.ndarray) -> float | np.ndarray:
    return float(v) if np.ndim(t) == 0 else v


class Constant(Value):
    kind: Literal["constant"] = "constant"
    value: float = Field(description="the value at every time (in the field's unit)")

    @field_validator("value")
    @classmethod
    def _v(cls, v: float) -> float:
        return _finite("value", v)

    def at(self, t):
        return _out(t, np.full(np.shape(t), self.value))

    def derivative(self, t):
        return _out(t, np.zeros(np.shape(t)))

    def integral(self, t0: float, t1: float) -> float:
        return self.value * (t1 - t0)


class _PiecewiseLinear(Value):
    """Shared by ramp and table: knots (times, values), held constant outside."""

    def _knots(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """(times, values, step): step = piecewise constant (value of the last knot)."""

    def at(self, t):
        times, values, step = self._knots()
        tt = np.asarray(t, dtype=np.float64)
        if step:
            k = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, len(times) - 1)
            return _out(t, values[k])
        return _out(t, np.interp(tt, times, values))

    def derivative(self, t):
        times, values, step = self._knots()
        tt = np.asarray(t, dtype=np.float64)
        if step or len(times) < 2:
            return _out(t, np.zeros(tt.shape))
        slopes = np.diff(values) / np.diff(times)
        k = np.searchsorted(times, tt, side="right") - 1
        inside = (k >= 0) & (k < len(slopes))
        d = np.where(inside, slopes[np.clip(k, 0, len(slopes) - 1)], 0.0)
        return _out(t, d)

    def _antiderivative(self, t: float) -> float:
        """F(t) = integral from times[0] to t (negative for t < times[0])."""
        times, values, step = self._knots()
        if t <= times[0]:
            return values[0] * (t - times[0])
        if step:
            seg = values[:-1] * np.diff(times)
        else:
            seg = 0.5 * (values[:-1] + values[1:]) * np.diff(times)
        k = int(np.searchsorted(times, t, side="right") - 1)
        if k >= len(times) - 1:
            return float(seg.sum()) + values[-1] * (t - times[-1])
        full = float(seg[:k].sum())
        tau = t - times[k]
        if step:
            return full + values[k] * tau
        slope = (values[k + 1] - values[k]) / (times[k + 1] - times[k])
        return full + values[k] * tau + 0.5 * slope * tau * tau

    def integral(self, t0: float, t1: float) -> float:
        return self._antiderivative(t1) - self._antiderivative(t0)


class Ramp(_PiecewiseLinear):
    kind: Literal["ramp"] = "ramp"
    start: float = Field(description="time the ramp starts [s]")
    end: float = Field(description="time the ramp ends [s], > start")
    from_: float = Field(alias="from", description="value until start")
    to: float = Field(description="value from end on")

    @model_validator(mode="after")
    def _order(self) -> Ramp:
        for name in ("start", "end", "from_", "to"):
            _finite(name.rstrip("_"), getattr(self, name))
        if not self.end > self.start:
            raise ValueError(f"end {self.end} is not after start {self.start}")
        return self

    def _knots(self):
        return (np.array([self.start, self.end]), np.array([self.from_, self.to]), False)


class Table(_PiecewiseLinear):
    kind: Literal["table"] = "table"
    times: list[float] = Field(min_length=1, description="strictly increasing times [s]")
    values: list[float] = Field(min_length=1, description="value at each time")
    interpolation: Literal["linear", "previous"] = Field(
        "linear", description="linear between times, or previous: the value of the last "
        "time <= t")

    @model_validator(mode="after")
    def _check(self) -> Table:
        if len(self.times) != len(self.values):
            raise ValueError(f"times has {len(self.times)} entries but values has "
                             f"{len(self.values)}")
        for name in ("times", "values"):
            for x in getattr(self, name):
                _finite(name, x)
        if any(b <= a for a, b in zip(self.times[:-1], self.times[1:], strict=True)):
            raise ValueError(f"times are not strictly increasing: {self.times}")
        return self

    def _knots(self):
        return (np.asarray(self.times, dtype=np.float64),
                np.asarray(self.values, dtype=np.float64), self.interpolation == "previous")


class Sine(Value):
    kind: Literal["sine"] = "sine"
    amplitude: float = Field(description="amplitude (in the field's unit)")
    frequency: float = Field(description="frequency [Hz], > 0")
    phase: float = Field(0.0, description="phase [rad]")
    offset: float = Field(0.0, description="value the sine oscillates about (in the "
                          "field's unit)")

    @model_validator(mode="after")
    def _check(self) -> Sine:
        for name in ("amplitude", "frequency", "phase", "offset"):
            _finite(name, getattr(self, name))
        if not self.frequency > 0:
            raise ValueError(f"frequency {self.frequency} is not > 0")
        return self

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    def at(self, t):
        tt = np.asarray(t, dtype=np.float64)
        return _out(t, self.offset + self.amplitude * np.sin(self.omega * tt + self.phase))

    def derivative(self, t):
        tt = np.asarray(t, dtype=np.float64)
        w = self.omega
        return _out(t, self.amplitude * w * np.cos(w * tt + self.phase))

    def integral(self, t0: float, t1: float) -> float:
        w = self.omega
        # cos a - cos b = 2 sin((a+b)/2) sin((b-a)/2), with (b-a)/2 = w (t1-t0)/2 formed
        # from the time difference: no cancellation over short spans (one time step)
        mid = w * 0.5 * (t0 + t1) + self.phase
        return (self.offset * (t1 - t0)
                + self.amplitude / w * 2.0 * math.sin(mid) * math.sin(0.5 * w * (t1 - t0)))


class Sum(Value):
    kind: Literal["sum"] = "sum"
    of: list[ValueSpec] = Field(min_length=1, description="the values added up")

    def at(self, t):
        return _out(t, sum(np.asarray(v.at(t)) for v in self.of))

    def derivative(self, t):
        return _out(t, sum(np.asarray(v.derivative(t)) for v in self.of))

    def integral(self, t0: float, t1: float) -> float:
        return float(sum(v.integral(t0, t1) for v in self.of))


def _number_is_constant(v: Any) -> Any:
    if isinstance(v, bool):
        return v
    if isinstance(v, (int, float)):
        return {"kind": "constant", "value": float(v)}
    return v


ValueSpec = Annotated[
    Union[Constant, Ramp, Table, Sine, Sum],  # noqa: UP007
    Field(discriminator="kind"), BeforeValidator(_number_is_constant)]

Sum.model_rebuild()


# ============================================================================ helpers

class _Holder(BaseModel):
    trigger: TriggerSpec | None = None
    value: ValueSpec | None = None


def as_trigger(spec: Any) -> Trigger:
    """A trigger from a dict (or a trigger), e.g. ``as_trigger({"kind": "at", "time": 1})``."""
    if isinstance(spec, Trigger):
        return spec
    return _Holder.model_validate({"trigger": spec}).trigger


def as_value(spec: Any) -> Value:
    """A value from a number, a dict or a value."""
    if isinstance(spec, Value):
        return spec
    return _Holder.model_validate({"value": spec}).value
