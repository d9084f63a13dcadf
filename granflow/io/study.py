"""The study file: YAML validated by pydantic.

The study model is assembled from the plugin registry (each plugin adds its ``Config``
to a discriminated union on ``type``), so it must be built after plugins load:
:func:`study_model` does that once per process.

Errors are reported as ``path: message`` lines, e.g.
``interactions[0].restitution: 1.7 is not in (0, 1]``.
"""

from __future__ import annotations

import copy
import difflib
import re
from functools import lru_cache
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, field_validator
from pydantic import model_validator as _model_validator

from granflow.plugin.fields import NonNegative, Positive, PositiveInt
from granflow.plugin.kinds import KINDS
from granflow.plugin.registry import Registry, load_registry
from granflow.sweep.spec import SweepSection


class StudyError(Exception):
    """A user error in a study: one or more ``path: message`` lines."""

    def __init__(self, problems: list[str] | str, source: str = "") -> None:
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        if len(self.problems) == 1:
            super().__init__(head + self.problems[0])
        else:
            lines = "\n  ".join(self.problems)
            super().__init__(f"{head}{len(self.problems)} problems\n  {lines}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Material(_Strict):
    """Bulk properties of a material [SI]."""

    density: Positive = Field(description="density of the solid [kg/m^3], > 0")
    youngs_modulus: Positive = Field(description="Young's modulus [Pa], > 0")
    poissons_ratio: float = Field(description="Poisson's ratio [-], in (-1, 0.5)")

    @field_validator("poissons_ratio")
    @classmethod
    def _nu(cls, v: float) -> float:
        if not (-1.0 < v < 0.5):
            raise ValueError(f"{v!r} is not in (-1, 0.5)")
        return v


class _PairProperties(_Strict):
    restitution: float | None = Field(
        None, description="coefficient of normal restitution [-], in (0, 1]")
    friction: NonNegative | None = Field(
        None, description="sliding (Coulomb) friction coefficient [-], >= 0")
    rolling_friction: NonNegative | None = Field(
        None, description="rolling friction coefficient [-], >= 0 (used with `rolling:`)")

    @field_validator("restitution")
    @classmethod
    def _e(cls, v: float | None) -> float | None:
        if v is not None and not (0.0 < v <= 1.0):
            raise ValueError(f"{v!r} is not in (0, 1]")
        return v


class Interaction(_PairProperties):
    """Properties of one material pair; unset values fall back to interaction_defaults."""

    materials: tuple[str, str] = Field(description="the two material names")


class InteractionDefaults(_PairProperties):
    """Values for every material pair the study does not list."""

    rolling_friction: NonNegative | None = Field(
        0.0, description="rolling friction coefficient [-], >= 0 (used with `rolling:`)")


class Run(_Strict):
    """Time stepping. Give ``dt`` [s] or ``dt_rayleigh_fraction``; ``duration`` [s] or
    ``steps``."""

    dt: Positive | None = Field(None, description="time step [s], > 0")
    dt_rayleigh_fraction: Positive | None = Field(
        None, description="time step as a fraction of the smallest Rayleigh time [-], > 0")
    duration: Positive | None = Field(None, description="simulated time [s], > 0")
    steps: PositiveInt | None = Field(None, description="number of steps, > 0")
    skin: Positive | None = Field(
        None, description="neighbour skin [m], > 0; default 0.2 x the smallest diameter")
    impact_speed: Positive | None = Field(
        None, description="highest expected impact speed [m/s], > 0, for the time-step "
        "check; default: from initial speeds and the fall height")
    energy_ledger: bool = Field(
        False, description="split the energy balance's dissipation by mechanism every "
        "step, in the contact law's own pass (laws with ledger kernels: hertz_mindlin, "
        "linear_spring_dashpot), the full-step velocities extrapolated from the step "
        "before; about +4 % of a step on P1 early in its settling and +16 % on a dense bed "
        "of its size (the parts of benchmarks/run_accuracy_cost.py, loaded machine), "
        "hence off by default (every run keeps the total dissipated apart from the "
        "residual: energy_balance). Without it the analysis frictional_work takes a "
        "separate pass with the exact velocities (+40 to +160 %)")

    energy_balance: bool = Field(
        True, description="split the energy balance's dissipated energy from its residual "
        "every step (what the contacts took at the full-step velocities, less what went "
        "into their springs), for laws with balance kernels (hertz_mindlin, "
        "linear_spring_dashpot); false: report the two as one figure. With "
        "energy_ledger the ledger gives the split by mechanism instead")

    @_model_validator(mode="after")
    def _one_of(self) -> Run:
        if (self.dt is None) == (self.dt_rayleigh_fraction is None):
            raise ValueError("give exactly one of dt, dt_rayleigh_fraction")
        if (self.duration is None) == (self.steps is None):
            raise ValueError("give exactly one of duration, steps")
        return self


class Guard(_Strict):
    """Stability guard: the run stops with a diagnosis when one of these trips."""

    max_overlap_fraction: Positive = Field(
        0.2, description="largest overlap allowed, as a fraction of the smaller radius [-], "
        "> 0")
    energy_factor: Positive = Field(
        10.0, description="kinetic energy allowed, as a multiple of the energy available "
        "(initial kinetic + gravitational energy released + energy put in) [-], > 0")


class Output(_Strict):
    """Trajectory output. ``every`` [s] or ``every_steps``; default 100 frames a run."""

    path: str = Field(description="netCDF file, relative to the working directory")
    every: Positive | None = Field(None, description="interval between frames [s], > 0")
    every_steps: PositiveInt | None = Field(
        None, description="interval between frames [steps], > 0")
    checkpoint: bool = Field(
        True, description="keep a restart file beside the output (for --resume)")
    checkpoint_interval: float = Field(
        60.0, ge=0.0, description="least wall-clock time between restart files [s]; "
        "a restart file is written with a frame; 0 writes one with every frame")


def _union(configs: list[type[BaseModel]]) -> Any:
    if len(configs) == 1:
        return configs[0]
    # sorted by tag: plugins load in no fixed order (pluggy keeps them in a set), and the
    # union's order shows in the JSON Schema and in the list of valid tags of an error
    configs = sorted(configs, key=lambda c: str(c.model_fields["type"].default))
    return Annotated[Union[tuple(configs)], Field(discriminator="type")]  # noqa: UP007


#: what each plugin section of a study holds (for the field reference)
_SECTIONS = {
    "contact": "the contact law of particle-particle and particle-wall contacts",
    "rolling": "the rolling-resistance law (default: none)",
    "walls": "the walls, each with a name and a material",
    "particles": "the insertions that make the particles present at the start",
    "bonds": "bonds between particles (e.g. the joint springs of softening bodies)",
    "integration": "integrators of extra degrees of freedom",
    "operations": "what acts during the run: insertion, removal, wall motion, checks",
    "analyses": "measurements made during the run or on a written trajectory",
    "drag": "the fluid-particle drag law (with `gas:`; default: none)",
    "gas": "the gas through the particles: its solver and properties (with `drag:`; "
           "default: none)",
}


def build_study_model(registry: Registry) -> type[BaseModel]:
    """The Study model for the plugins in ``registry``."""
    fields: dict[str, Any] = {
        "name": (str, Field(description="study name")),
        "description": (str, Field("", description="free text about the study")),
        "seed": (int, Field(0, description="seed of every random choice")),
        "materials": (dict[str, Material], Field(description="materials by name")),
        "interaction_defaults": (InteractionDefaults | None, Field(
            None, description="pair properties of every material pair `interactions` "
            "does not list")),
        "interactions": (list[Interaction], Field(
            [], description="pair properties per material pair")),
        "gravity": (tuple[float, float, float], Field(
            (0.0, 0.0, -9.81), description="gravitational acceleration [m/s^2]")),
        "periodic": (dict[Literal["x", "y", "z"], tuple[float, float]] | None, Field(
            None, description="periodic directions and their bounds [m], "
            "e.g. {y: [0.0, 0.06]}")),
        "run": (Run, Field(description="time step and duration")),
        "guard": (Guard, Field(Guard(), description="stability guard: when a run stops "
                               "with a diagnosis")),
        "output": (Output | None, Field(None, description="trajectory output (netCDF); "
                                        "default: none")),
        "accept_unusual": (list[str], Field(
            [], description="dotted paths of values meant as given although they are "
            "outside what granular materials have (e.g. [materials.glass.density, "
            "particles[0].radius]): no unit-mistake warning for them or below them")),
        "sweep": (SweepSection | None, Field(
            None, description="a parameter sweep of this study (`granflow sweep FILE`; "
            "`granflow run` ignores it)")),
    }
    # one section per plugin kind (granflow.plugin.kinds), in the table's order
    for kind in KINDS:
        configs = registry.configs(kind.name)
        if not configs:
            continue
        union = _union(configs)
        about = _SECTIONS.get(kind.section, f"{kind.name} plugins") + ", chosen by `type:`"
        if kind.many:
            fields[kind.section] = (list[union], Field([], description=about))
        elif kind.required:
            fields[kind.section] = (union, Field(description=about))
        else:
            fields[kind.section] = (union | None, Field(None, description=about))
    return create_model("Study", __config__=ConfigDict(extra="forbid"), **fields)


@lru_cache(maxsize=1)
def study_model() -> type[BaseModel]:
    return build_study_model(load_registry())


def _loc(parts: tuple[Any, ...]) -> str:
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


def _literal_tag(model: type[BaseModel]) -> str | None:
    """The ``type:`` a plugin config model is chosen by (its Literal), if it has one."""
    field = model.model_fields.get("type")
    if field is None or get_origin(field.annotation) is not Literal:
        return None
    return str(get_args(field.annotation)[0])


def _fields_at(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str] | None:
    """The field names of the model that holds the last element of an error location
    (pydantic's own ``loc``: list indices, dict keys and the ``type:`` tags of plugin
    unions included); None where the walk cannot tell."""
    tp: Any = model
    for part in loc[:-1]:
        while get_origin(tp) is Annotated:
            tp = get_args(tp)[0]
        if get_origin(tp) in (Union, UnionType):
            members = [m for m in get_args(tp) if m is not type(None)]
            tagged = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)
                      and _literal_tag(m) == part]
            if tagged:  # the tag of a plugin union: the model it chose
                tp = tagged[0]
                continue
            if len(members) != 1:
                return None
            tp = members[0]
            while get_origin(tp) is Annotated:
                tp = get_args(tp)[0]
        origin = get_origin(tp)
        if origin in (list, tuple) and isinstance(part, int):
            tp = get_args(tp)[0]
        elif origin is dict:
            tp = get_args(tp)[1]
        elif isinstance(tp, type) and issubclass(tp, BaseModel) and part in tp.model_fields:
            tp = tp.model_fields[part].annotation
        else:
            return None
    while get_origin(tp) is Annotated:
        tp = get_args(tp)[0]
    if get_origin(tp) in (Union, UnionType):
        members = [m for m in get_args(tp) if m is not type(None)]
        tp = members[0] if len(members) == 1 else None
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return None


def _unknown_field(model: type[BaseModel] | None, loc: tuple[Any, ...]) -> str:
    """"unknown field", with the nearest valid name or the valid names where the model
    tells them."""
    fields = _fields_at(model, loc) if model is not None else None
    if not fields:
        return "unknown field"
    near = difflib.get_close_matches(str(loc[-1]), fields, n=1, cutoff=0.6)
    if near:
        return f"unknown field (did you mean {near[0]!r}?)"
    return f"unknown field; valid here: {', '.join(fields)}"


def format_validation_error(err: ValidationError, data: Any = None,
                            model: type[BaseModel] | None = None) -> list[str]:
    """One ``path: message`` line per pydantic error (``model``, the one validated, lets
    an unknown field's line name the nearest valid one)."""
    lines = []
    for e in err.errors():
        loc = _drop_tags(list(e["loc"]), data)
        ctx = e.get("ctx") or {}
        msg = e["msg"]
        kind = e["type"]
        tag = str(ctx.get("discriminator", "type")).strip("'")
        if kind == "union_tag_invalid":
            msg = f"{ctx.get('tag')!r} is not a valid {tag}; valid: {ctx.get('expected_tags')}"
            loc = loc + [tag]
        elif kind == "union_tag_not_found":
            msg = f"missing {tag}"
        elif kind == "extra_forbidden":
            msg = _unknown_field(model, tuple(e["loc"]))
        elif kind == "missing":
            msg = "required field missing"
        elif kind in ("value_error", "assertion_error"):
            msg = msg.removeprefix("Value error, ").removeprefix("Assertion failed, ")
        else:
            msg = f"{msg} (got {e.get('input')!r})"
        lines.append(f"{_loc(tuple(loc))}: {msg}")
    return lines


def _drop_tags(loc: list[Any], data: Any) -> list[Any]:
    """Remove the discriminator tags pydantic puts into error locations
    (``walls.0.plane.normal`` -> ``walls[0].normal``): a location element that is not a
    key of the input mapping but is the value of one of its fields is a tag."""
    out: list[Any] = []
    node = data
    for p in loc:
        if isinstance(node, dict) and isinstance(p, str) and p not in node \
                and p in {str(v) for v in node.values() if isinstance(v, str)}:
            continue
        out.append(p)
        if isinstance(node, dict):
            node = node.get(p)
        elif isinstance(node, list) and isinstance(p, int) and p < len(node):
            node = node[p]
        else:
            node = None
    return out


def parse_override(item: str) -> tuple[list[Any], Any]:
    """``a.b[0].c=value`` (or ``a.b.0.c=value``) -> (path, YAML-parsed value)."""
    if "=" not in item:
        raise StudyError(f"--set {item!r}: expected dotted.path=value")
    key, raw = item.split("=", 1)
    path: list[Any] = []
    for part in key.replace("[", ".").replace("]", "").split("."):
        if part == "":
            continue
        path.append(int(part) if part.isdigit() else part)
    if not path:
        raise StudyError(f"--set {item!r}: empty path")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise StudyError(f"--set {item!r}: value is not valid YAML ({exc})") from None
    return path, value


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    data = copy.deepcopy(data)
    for item in overrides:
        path, value = parse_override(item)
        node: Any = data
        for depth, p in enumerate(path[:-1]):
            where = _loc(tuple(path[: depth + 1]))
            if isinstance(p, int):
                if not isinstance(node, list) or p >= len(node):
                    raise StudyError(f"--set {item!r}: {where} does not exist")
                node = node[p]
            else:
                if not isinstance(node, dict):
                    raise StudyError(f"--set {item!r}: {where} is not a mapping")
                node = node.setdefault(p, {})
        last = path[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise StudyError(f"--set {item!r}: {_loc(tuple(path))} does not exist")
        elif not isinstance(node, dict):
            raise StudyError(f"--set {item!r}: {_loc(tuple(path[:-1]))} is not a mapping")
        node[last] = value
    return data


class LoadedStudy:
    """A validated study with the text it came from and where it lives."""

    def __init__(self, model: BaseModel, text: str, directory: Path, source: str) -> None:
        self.model = model
        self.text = text
        self.directory = directory
        self.source = source
        #: the ``--set`` overrides applied to the file's text (``dotted.path=value`` each)
        self.overrides: list[str] = []
        #: ``warning: ...`` lines about the study found at load time (values that look
        #: like unit mistakes); the command line prints them
        self.warnings: list[str] = []


class _DuplicateKey(yaml.YAMLError):
    """A key given twice in one mapping (raised while the YAML is constructed)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping: plain YAML keeps the
    last one silently, so ``run:`` written twice would run the second one only. Keys a
    merge (``<<: *anchor``) brings in may be overridden, as YAML intends: only the
    mapping's own keys are compared."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line
                try:
                    seen = key in first
                except TypeError:
                    continue  # unhashable: the base constructor says so
                if seen:
                    raise _DuplicateKey(f"line {line + 1}: key {key!r} appears again "
                                        f"(first at line {first[key] + 1})")
                first[key] = line
        return super().construct_mapping(node, deep=deep)


def parse_yaml(text: str, source: str) -> dict:
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader
    except _DuplicateKey as exc:
        raise StudyError(str(exc), source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown line"
        problem = getattr(exc, "problem", None) or str(exc)
        raise StudyError(f"malformed YAML at {where}: {problem}", source) from None
    if not isinstance(data, dict):
        raise StudyError("a study file must be a YAML mapping (name: ..., run: ...)", source)
    return data


def validate_data(data: dict, source: str = "") -> BaseModel:
    from granflow.io.plausibility import check_accept_paths, output_every_problem

    try:
        model = study_model().model_validate(data)
    except ValidationError as exc:
        raise StudyError(format_validation_error(exc, data, study_model()), source) from None
    # checks across sections (the models see one section each)
    problems = check_accept_paths(data)
    out = getattr(model, "output", None)
    if out is not None and out.every is not None and out.every_steps is not None:
        problems.append(f"output: give one of every ({out.every!r} s) and every_steps "
                        f"({out.every_steps!r}), not both")
    elif out is not None:
        problem = output_every_problem(out.every, model.run.dt)
        if problem:
            problems.append(problem)
    if problems:
        raise StudyError(problems, source)
    return model


#: the line a loaded study's text ends with when it ran with ``--set`` overrides
OVERRIDES_LINE = "# overrides: "
#: a space that starts the next override (``dotted.path[0].name=``) on that line
_NEXT_OVERRIDE = re.compile(r" +(?=[A-Za-z_][\w.\[\]]*=)")


def recorded_study(text: str, overrides: str | None = None) -> dict[str, Any]:
    """The study an output's ``study`` attribute holds, with the ``--set`` overrides it
    records applied: those of its ``study_overrides`` attribute (one a line) where the
    file has one, else those of the text's :data:`OVERRIDES_LINE`, which joins them with
    spaces; a value may hold spaces itself (a flow list or mapping, ``[left, right]``),
    so that line is split only before each next ``path=``."""
    data = parse_yaml(text, "the study text of the file") if text.strip() else {}
    if overrides is not None:
        items = [line for line in overrides.splitlines() if line.strip()]
    else:
        items = [item for line in text.splitlines() if line.startswith(OVERRIDES_LINE)
                 for item in _NEXT_OVERRIDE.split(line[len(OVERRIDES_LINE):])
                 if item.strip()]
    return apply_overrides(data, items) if items else data


def load_study(path: str | Path, overrides: list[str] | None = None) -> LoadedStudy:
    path = Path(path)
    if not path.is_file():
        raise StudyError(f"study file {str(path)!r} not found")
    text = path.read_text()
    data = parse_yaml(text, str(path))
    if overrides:
        data = apply_overrides(data, overrides)
        text = text + "\n" + OVERRIDES_LINE + " ".join(overrides) + "\n"
    model = validate_data(data, str(path))
    loaded = LoadedStudy(model, text, path.resolve().parent, str(path))
    loaded.overrides = list(overrides or [])
    from granflow.io.plausibility import unusual_material_values

    loaded.warnings = unusual_material_values(model)
    return loaded
