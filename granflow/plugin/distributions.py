"""Particle size distributions, chosen by ``kind`` (the plugin tag is ``type``, so the two
never clash): a field type any plugin's ``Config`` may use (``size: SizeDistribution``).

Sizes are SI metres. ``constant`` takes ``radius`` or ``diameter``; the other kinds say
which one their numbers are with ``of: radius`` or ``of: diameter`` (required, so that a
diameter is never read as a radius). ``sample`` always returns radii. Every sample is
drawn from the generator it is given, so a seeded generator gives the same sizes::

    size: {kind: constant, diameter: 0.004}
    size: {kind: uniform, of: radius, min: 0.0015, max: 0.0025}
    size: {kind: normal, of: diameter, mean: 0.004, std: 0.0002, cap: 0.25}
    size: {kind: discrete, of: diameter, values: [0.003, 0.005], mass_fractions: [0.4, 0.6]}
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from granflow.plugin.fields import NonNegative, Positive

Measure = Literal["radius", "diameter"]
_OF = "whether the sizes given are radii or diameters [m]"

#: how far fractions may sum away from 1 (they are then normalised exactly)
FRACTION_SUM_TOLERANCE = 1e-6


class _Size(BaseModel):
    model_config = ConfigDict(extra="forbid")

    def _to_radius(self, values: np.ndarray | float) -> np.ndarray | float:
        return values / 2.0 if getattr(self, "of", "radius") == "diameter" else values

    @abstractmethod
    def max_radius(self) -> float:
        """Largest radius the distribution can produce [m]."""
        ...

    @abstractmethod
    def min_radius(self) -> float:
        """Smallest radius the distribution can produce [m] (sets the time step of
        particles inserted later)."""
        ...

    @abstractmethod
    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` radii [m]."""
        ...


class ConstantSize(_Size):
    """Every particle the same size: ``radius`` or ``diameter`` (exactly one)."""

    kind: Literal["constant"] = Field("constant", description="every particle the same size")
    radius: Positive | None = Field(None, description="radius [m], > 0 (or give diameter)")
    diameter: Positive | None = Field(None, description="diameter [m], > 0 (or give radius)")

    @model_validator(mode="after")
    def _one_size(self) -> ConstantSize:
        if (self.radius is None) == (self.diameter is None):
            raise ValueError("give exactly one of radius or diameter")
        return self

    def max_radius(self) -> float:
        return self.radius if self.radius is not None else self.diameter / 2.0

    def min_radius(self) -> float:
        return self.max_radius()

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.full(n, self.max_radius())


class UniformSize(_Size):
    """Sizes uniform in [min, max] (of radius or diameter, which is the same shape)."""

    kind: Literal["uniform"] = Field("uniform", description="sizes uniform in [min, max]")
    of: Measure = Field(description=_OF)
    min: Positive = Field(description="smallest size [m], > 0")
    max: Positive = Field(description="largest size [m], >= min")

    @model_validator(mode="after")
    def _ordered(self) -> UniformSize:
        if self.max < self.min:
            raise ValueError(f"max {self.max} is less than min {self.min}")
        return self

    def max_radius(self) -> float:
        return self._to_radius(self.max)

    def min_radius(self) -> float:
        return self._to_radius(self.min)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self._to_radius(rng.uniform(self.min, self.max, n))


class NormalSize(_Size):
    """Normal sizes truncated to ``mean * (1 +- cap)``.

    Truncation is what rejecting samples outside the caps would give; it is drawn by
    inverting the normal CDF between the caps, so it needs no retry loop however narrow
    the caps are. ``cap`` defaults to 0.25 (e.g. std = 5 % of the mean capped at +-25 %).
    """

    kind: Literal["normal"] = Field("normal", description="truncated normal sizes")
    of: Measure = Field(description=_OF)
    mean: Positive = Field(description="mean size [m], > 0")
    std: NonNegative = Field(description="standard deviation [m], >= 0 (0: all the mean)")
    cap: float = Field(0.25, description="truncation at mean x (1 +- cap) [-], in (0, 1)")

    @field_validator("cap")
    @classmethod
    def _cap_range(cls, value: float) -> float:
        if not 0.0 < value < 1.0:
            raise ValueError(f"{value} is not in (0, 1) (a fraction of the mean)")
        return value

    def max_radius(self) -> float:
        return self._to_radius(self.mean * (1.0 + self.cap))

    def min_radius(self) -> float:
        return self._to_radius(self.mean * (1.0 - self.cap) if self.std > 0 else self.mean)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.std == 0.0:
            return np.full(n, self._to_radius(self.mean))
        from scipy.special import ndtr, ndtri  # here: 0.15 s of every start otherwise

        a = ndtr(-self.cap * self.mean / self.std)
        b = ndtr(self.cap * self.mean / self.std)
        values = self.mean + self.std * ndtri(rng.uniform(a, b, n))
        # the inverse CDF can round a hair past a cap
        lo, hi = self.mean * (1.0 - self.cap), self.mean * (1.0 + self.cap)
        return self._to_radius(np.clip(values, lo, hi))


class DiscreteSize(_Size):
    """Size classes ``values`` with ``number_fractions`` or ``mass_fractions`` (one).

    Fractions must be >= 0 and sum to 1 within 1e-6. Mass fractions become number
    fractions by dividing by r^3: the particles share one material, so one density.
    """

    kind: Literal["discrete"] = Field("discrete", description="a few size classes")
    of: Measure = Field(description=_OF)
    values: list[Positive] = Field(min_length=1, description="the class sizes [m], each > 0")
    number_fractions: list[NonNegative] | None = Field(
        None, description="fraction of the particles in each class [-], >= 0, summing to 1")
    mass_fractions: list[NonNegative] | None = Field(
        None, description="fraction of the mass in each class [-], >= 0, summing to 1")

    @model_validator(mode="after")
    def _fractions(self) -> DiscreteSize:
        given = [(name, f) for name, f in (("number_fractions", self.number_fractions),
                                           ("mass_fractions", self.mass_fractions))
                 if f is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of number_fractions or mass_fractions")
        name, fractions = given[0]
        if len(fractions) != len(self.values):
            raise ValueError(f"{name} has {len(fractions)} entries but values has "
                             f"{len(self.values)}")
        total = sum(fractions)
        if abs(total - 1.0) > FRACTION_SUM_TOLERANCE:
            raise ValueError(f"{name} sum to {total:.9g}, not 1 (within "
                             f"{FRACTION_SUM_TOLERANCE:g})")
        return self

    def probabilities(self) -> np.ndarray:
        """Number fraction of each class, normalised to sum to 1."""
        if self.number_fractions is not None:
            p = np.asarray(self.number_fractions, dtype=np.float64)
        else:
            p = np.asarray(self.mass_fractions, dtype=np.float64) / np.asarray(self.values) ** 3
        return p / p.sum()

    def max_radius(self) -> float:
        p = self.probabilities()
        return self._to_radius(max(v for v, pi in zip(self.values, p, strict=True) if pi > 0))

    def min_radius(self) -> float:
        p = self.probabilities()
        return self._to_radius(min(v for v, pi in zip(self.values, p, strict=True) if pi > 0))

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        classes = rng.choice(len(self.values), size=n, p=self.probabilities())
        return self._to_radius(np.asarray(self.values)[classes])


SizeDistribution = Annotated[ConstantSize | UniformSize | NormalSize | DiscreteSize,
                             Field(discriminator="kind")]
