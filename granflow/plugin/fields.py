"""Field types for plugin and study configs: one set of checked numbers and vectors.

Use the annotated types in a pydantic model::

    from granflow.plugin.fields import Direction, NonNegative, Positive, PositiveInt, Vec3

    class Config(PluginConfig):
        radius: Positive = Field(description="sphere radius [m], > 0")
        normal: Direction = Field(description="unit normal (normalised on input)")

A failing value raises ``ValueError("<value> is not <what is valid>")``; pydantic adds
the field's location, which the kernel reports as ``particles[1].size.mean: -0.1 is not
> 0``. Where a validator wants the field's name in the message itself (the wall plugins
check in ``field_validator``\\ s and name the field), call the check functions with
``name``: ``positive(v, "radius")`` -> ``radius is not a positive finite number: got
-1.0; give a value > 0``.

What each type accepts:

* ``Finite``: a float that is neither NaN nor infinite;
* ``Positive``: finite and > 0 (a length, a time, a modulus);
* ``NonNegative``: finite and >= 0 (a gap, a jitter, a friction coefficient);
* ``PositiveInt``: an integer > 0 (a count, a number of steps);
* ``Vec2``, ``Vec3``: two or three ``Finite`` components (a point, a velocity);
* ``Direction``: three finite components, not all zero, **returned normalised** to unit
  length (every plugin that took a direction normalised it: a normal, an axis, a
  direction of motion).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated

from pydantic import AfterValidator

__all__ = [
    "Direction", "Finite", "NonNegative", "Positive", "PositiveInt", "Vec2", "Vec3",
    "finite", "finite_vector", "non_negative", "positive", "positive_int", "unit_vector",
]


def finite(value: float, name: str | None = None) -> float:
    """``value`` if it is a finite number, else a ValueError naming it."""
    if not math.isfinite(value):
        raise ValueError(f"{name} is not a finite number: got {value!r}" if name
                         else f"{value!r} is not a finite number")
    return value


def positive(value: float, name: str | None = None) -> float:
    """``value`` if it is finite and > 0, else a ValueError naming it."""
    if name:
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} is not a positive finite number: got {value!r}; "
                             f"give a value > 0")
        return value
    if not value > 0.0:  # also catches NaN
        raise ValueError(f"{value!r} is not > 0")
    return finite(value)


def non_negative(value: float, name: str | None = None) -> float:
    """``value`` if it is finite and >= 0, else a ValueError naming it."""
    if name:
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} is not a finite number >= 0: got {value!r}")
        return value
    if not value >= 0.0:  # also catches NaN
        raise ValueError(f"{value!r} is not >= 0")
    return finite(value)


def positive_int(value: int, name: str | None = None) -> int:
    """``value`` if it is > 0, else a ValueError naming it."""
    if not value > 0:
        raise ValueError(f"{name} is not > 0: got {value!r}" if name
                         else f"{value!r} is not > 0")
    return value


def finite_vector(value: Sequence[float], name: str | None = None) -> tuple[float, ...]:
    """``value`` as a tuple if every component is finite, else a ValueError naming it."""
    if not all(math.isfinite(c) for c in value):
        raise ValueError(f"{name} is not a finite vector: got {list(value)!r}" if name
                         else f"{list(value)!r} is not a finite vector")
    return tuple(value)


def unit_vector(value: Sequence[float], name: str | None = None) -> tuple[float, float, float]:
    """``value`` normalised to unit length; a ValueError naming it when a component is
    not finite or the vector is zero."""
    finite_vector(value, name)
    length = math.sqrt(sum(c * c for c in value))
    if not length > 0.0:
        raise ValueError(
            f"{name} is not a valid direction: got {list(value)!r}; give a non-zero vector"
            if name else f"{list(value)!r} is not a valid direction; give a non-zero vector")
    return (value[0] / length, value[1] / length, value[2] / length)


def _unit(value: tuple[float, float, float]) -> tuple[float, float, float]:
    return unit_vector(value)


Finite = Annotated[float, AfterValidator(finite)]
Positive = Annotated[float, AfterValidator(positive)]
NonNegative = Annotated[float, AfterValidator(non_negative)]
PositiveInt = Annotated[int, AfterValidator(positive_int)]
Vec2 = tuple[Finite, Finite]
Vec3 = tuple[Finite, Finite, Finite]
Direction = Annotated[tuple[float, float, float], AfterValidator(_unit)]
