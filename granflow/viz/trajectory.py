"""Reading a granflow trajectory for pictures: frames, per-particle variables, walls.

A *per-particle variable* is any numeric variable of the root group along ``particle``:
static (``radius``, ``material``, ``particle_body``, ...) or per frame (``position``,
``velocity``, a registered field, ``radius_per_frame``), a scalar or a vector along
``spatial``. Beside those the reader derives:

* ``speed`` [m s-1], ``velocity_x`` / ``_y`` / ``_z`` (and likewise for every vector);
* ``layer``: the particle's insertion batch, the rank of its ``inserted_at`` among the
  distinct insertion times (0: the particles present at the start; every layer a
  ``charge_layers`` operation charges, every firing of a ``feed``, is one batch), so a
  section coloured by it shows the charged layers as timelines;
* ``body``: the rigid body of the particle (``particle_body``, -1 for a free sphere).

The walls are rebuilt from the study text the file holds (its ``study`` attribute,
with the ``--set`` overrides it records) at their configured place; a wall an operation
moves (``move_walls``, ``vibrate_walls``, ``servo``) has its rigid pose recorded at every
frame (group ``wall_motion``, written by the built-in walls), and is drawn where that
puts it (see :meth:`Trajectory.walls`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np

from granflow.io.study import StudyError
from granflow.io.study import recorded_study as study_data

#: the group the wall plugins record the poses of moved walls in (granflow_walls)
POSE_GROUP = "wall_motion"
#: per-frame variables of the writer that are not per-particle data to show
_NOT_SHOWN = frozenset({"particle_id", "removal_reason"})
#: derived names and what they are (units, long name)
_DERIVED = {
    "layer": ("1", "insertion batch (0: present at the start; one per charged layer)"),
    "body": ("1", "rigid body id (-1: a free sphere)"),
}


class VizError(ValueError):
    """A request the file cannot answer (an unknown variable, a time outside the run);
    the message names the value and what is valid."""


@dataclass
class ParticleVariable:
    """A per-particle variable of the file: its netCDF name, units, long name, whether
    it has a value per frame and whether it is a vector (along ``spatial``)."""

    name: str
    units: str
    long_name: str
    per_frame: bool
    vector: bool


@dataclass
class WallSurface:
    """A wall as triangles (see :meth:`granflow.interfaces.Wall.surface_mesh`)."""

    name: str
    index: int
    material: str
    wall_type: str
    vertices: np.ndarray   # (v, 3) [m]
    triangles: np.ndarray  # (t, 3) vertex indices


@dataclass
class Frame:
    """The particles present in one frame: rows in id order."""

    index: int
    time: float
    step: int
    ids: np.ndarray
    position: np.ndarray                 # (n, 3) [m]
    radius: np.ndarray                   # (n,) [m], this frame's if radii change
    material: np.ndarray                 # (n,) material index
    values: dict[str, np.ndarray] = field(default_factory=dict)  # by variable name

    @property
    def n(self) -> int:
        return len(self.ids)


def build_walls(walls_data: list[dict[str, Any]], study_dir: Path,
                registry: Any = None) -> tuple[list[Any], list[str]]:
    """Wall plugin objects from a study's ``walls:`` entries, at their configured place;
    and a note for each that could not be built (its STL file not found, ...)."""
    from granflow.plugin.registry import load_registry

    registry = registry or load_registry()
    walls, notes = [], []
    for i, entry in enumerate(walls_data):
        name = entry.get("name", f"walls[{i}]") if isinstance(entry, dict) else f"walls[{i}]"
        try:
            cls = registry.get("wall", entry["type"])
            wall = cls(cls.Config.model_validate(entry), study_dir)
        except Exception as exc:  # any failure only leaves the wall out of the picture
            notes.append(f"wall {name!r} is left out of the picture: {exc}")
            continue
        wall.index = i
        walls.append(wall)
    return walls, notes


def surfaces_of(walls: list[Any], domain: tuple[np.ndarray, np.ndarray] | None
                ) -> list[WallSurface]:
    """The walls' surfaces now; unbounded ones cut at ``domain`` (see
    :meth:`granflow.interfaces.Wall.surface_mesh`), those that cannot draw themselves
    left out."""
    out = []
    for wall in walls:
        mesh = wall.surface_mesh(domain)
        if mesh is None or len(mesh[1]) == 0:
            continue
        vertices, triangles = mesh
        out.append(WallSurface(wall.name, wall.index, wall.material_name, wall.type_name(),
                               np.asarray(vertices, dtype=np.float64),
                               np.asarray(triangles, dtype=np.int64)))
    return out


#: the built-in operations that move walls (their ``walls`` list names them)
WALL_MOVING_OPERATIONS = ("move_walls", "vibrate_walls", "servo_wall", "free_wall")


class Trajectory:
    """A granflow output opened for reading frames (use as a context manager)."""

    def __init__(self, path: str | os.PathLike[str],
                 study_dir: str | os.PathLike[str] | None = None) -> None:
        self.path = Path(path)
        #: where the study's relative paths (STL files of mesh walls) start: as given, else
        #: the study's folder the output records (where it still is), else beside the output
        self.study_dir = Path(study_dir) if study_dir is not None else None
        if not self.path.is_file():
            raise VizError(f"{self.path}: no such file")
        try:
            self.ds = netCDF4.Dataset(self.path, "r")
        except OSError as exc:
            raise VizError(f"{self.path}: cannot be read as a netCDF file ({exc})") from None
        ds = self.ds
        if getattr(ds, "source", None) != "granflow" or "particle" not in ds.dimensions:
            self.ds.close()
            raise VizError(f"{self.path}: not a granflow trajectory file (no "
                           f"source='granflow'); give a granflow output (.nc)")
        ds.set_auto_mask(False)  # fill values read as NaN / -1, no masked arrays
        if self.study_dir is None:
            recorded = Path(str(getattr(ds, "study_directory", "")))
            self.study_dir = (recorded if str(recorded) not in ("", ".") and recorded.is_dir()
                              else self.path.resolve().parent)
        times = np.asarray(ds["time"][:], dtype=np.float64)
        #: indices of the frames written completely (a crash may leave one without time)
        self.frames = np.flatnonzero(np.isfinite(times))
        self.times = times
        self.steps = np.asarray(ds["step"][:])
        self.material_names = [str(m) for m in
                               np.atleast_1d(ds["material"].material_names)]
        self.wall_names = ([str(w) for w in ds["wall_name"][:]]
                           if len(ds.dimensions["wall"]) else [])
        self.variables = self._particle_variables()
        self._inserted = np.asarray(ds["inserted_at"][:], dtype=np.float64)
        self._domain: tuple[np.ndarray, np.ndarray] | None = None
        #: why a wall is not drawn (found when the walls are built)
        self.notes: list[str] = []
        self._wall_objects: list[Any] | None = None  # built when first asked for

    def __enter__(self) -> Trajectory:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        if self.ds.isopen():
            self.ds.close()

    # ------------------------------------------------------------------ variables
    def _particle_variables(self) -> dict[str, ParticleVariable]:
        out = {}
        for name, var in self.ds.variables.items():
            dims = var.dimensions
            if name in _NOT_SHOWN or not _numeric(var):
                continue
            per_frame = dims[:2] == ("time", "particle")
            rest = dims[2:] if per_frame else dims[1:]
            if not (per_frame or dims[:1] == ("particle",)) or rest not in ((), ("spatial",)):
                continue
            out[name] = ParticleVariable(name, str(getattr(var, "units", "1")),
                                         str(getattr(var, "long_name", name)), per_frame,
                                         rest == ("spatial",))
        return out

    def colour_names(self) -> list[str]:
        """Every per-particle quantity a picture can be coloured by (scalars: vectors
        give their magnitude and components)."""
        names = ["material", "layer"]
        if "particle_body" in self.variables:
            names.append("body")
        for name, var in self.variables.items():
            if name in ("material", "position", "particle_body"):
                continue
            if var.vector:
                names += [_magnitude_name(name)] + [f"{name}_{c}" for c in "xyz"]
            else:
                names.append(name)
        names += [f"position_{c}" for c in "xyz"]
        return names

    def describe_quantity(self, name: str) -> tuple[str, str]:
        """(units, long name) of a quantity :meth:`colour_names` lists."""
        if name in _DERIVED:
            return _DERIVED[name]
        if name == "material":
            return "1", "material"
        base, component = _split(name, self.variables)
        var = self.variables[base]
        if component is None:
            return var.units, var.long_name
        if component == "magnitude":
            return var.units, f"magnitude of {var.long_name}"
        return var.units, f"{var.long_name}, {component} component"

    def check_quantity(self, name: str) -> None:
        """VizError naming ``name`` and the valid ones when it is not a quantity."""
        if name not in self.colour_names():
            raise VizError(f"{name!r} is not a per-particle quantity of {self.path}; "
                           f"valid: {', '.join(self.colour_names())}")

    # ------------------------------------------------------------------ frames
    def frame_index(self, time: float | None) -> int:
        """The complete frame nearest to ``time`` [s] (None: the last one)."""
        if not self.frames.size:
            raise VizError(f"{self.path}: the file holds no complete frame")
        if time is None:
            return int(self.frames[-1])
        t = self.times[self.frames]
        lo, hi = float(t.min()), float(t.max())
        span = max(hi - lo, 1e-300)
        if not (lo - 1e-9 * span <= time <= hi + 1e-9 * span) and not np.isclose(time, hi):
            raise VizError(f"time {time!r} s is outside the frames of {self.path}: they run "
                           f"from t = {lo:.6g} to {hi:.6g} s")
        return int(self.frames[int(np.argmin(np.abs(t - time)))])

    def frame(self, t: int, quantities: list[str] | tuple[str, ...] = ()) -> Frame:
        """Frame ``t`` (a file index) with the values of ``quantities`` (see
        :meth:`colour_names`) for its particles."""
        ds = self.ds
        position = np.asarray(ds["position"][t], dtype=np.float64)
        ids = np.flatnonzero(np.isfinite(position[:, 0]))
        radius = (self.read_rows("radius_per_frame", t, ids) if "radius_per_frame" in self.variables
                  else self.read_rows("radius", t, ids))
        frame = Frame(index=int(t), time=float(self.times[t]), step=int(self.steps[t]),
                      ids=ids, position=position[ids], radius=radius,
                      material=self.read_rows("material", t, ids).astype(np.int64))
        for name in quantities:
            frame.values[name] = self.quantity(frame, name)
        return frame

    def read_rows(self, name: str, t: int, ids: np.ndarray) -> np.ndarray:
        """Rows ``ids`` of the per-particle variable ``name`` at frame ``t`` (its one
        value for a static variable)."""
        var = self.ds[name]
        values = var[t] if self.variables[name].per_frame else var[:]
        values = np.asarray(values)
        return values[ids] if len(values) else values

    def quantity(self, frame: Frame, name: str) -> np.ndarray:
        """Values (n,) of quantity ``name`` for the particles of ``frame``."""
        self.check_quantity(name)
        ids, t = frame.ids, frame.index
        if name == "material":
            return frame.material
        if name == "layer":
            batches = np.unique(self._inserted[np.isfinite(self._inserted)])
            return np.searchsorted(batches, self._inserted[ids]).astype(np.int64)
        if name == "body":
            return self.read_rows("particle_body", t, ids).astype(np.int64)
        base, component = _split(name, self.variables)
        values = np.asarray(self.read_rows(base, t, ids), dtype=np.float64)
        if component is None:
            return values
        if component == "magnitude":
            return np.linalg.norm(values, axis=1)
        return values[:, "xyz".index(component)]

    def particle_materials(self) -> set[int]:
        """Indices of the materials some particle of the file has (not only a wall's)."""
        material = np.asarray(self.ds["material"][:])
        return {int(m) for m in np.unique(material) if m >= 0}

    def categories(self, name: str) -> list[str] | None:
        """Labels of a categorical quantity's values (material names), or None."""
        return self.material_names if name == "material" else None

    # ------------------------------------------------------------------ space
    def domain(self) -> tuple[np.ndarray, np.ndarray]:
        """A box around every particle of every frame (and every finite wall), padded by
        the largest radius: where an unbounded wall (a plane) is drawn."""
        if self._domain is not None:
            return self._domain
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        pos = self.ds["position"]
        for t in self.frames:
            p = np.asarray(pos[t], dtype=np.float64)
            p = p[np.isfinite(p[:, 0])]
            if len(p):
                lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
        radius = np.asarray(self.ds["radius"][:], dtype=np.float64)
        pad = float(np.nanmax(radius)) if np.isfinite(radius).any() else 0.0
        for wall in self._walls():
            b = wall.bounds()
            if b is not None:
                lo, hi = np.minimum(lo, b[0]), np.maximum(hi, b[1])
        if not np.isfinite(lo).all():
            lo, hi = np.full(3, -0.5), np.full(3, 0.5)
        span = float((hi - lo).max())
        pad = max(pad, 0.05 * span, 1e-3)
        self._domain = (lo - pad, hi + pad)
        return self._domain

    def _walls(self) -> list[Any]:
        if self._wall_objects is None:
            try:
                data = study_data(str(getattr(self.ds, "study", "")),
                                  getattr(self.ds, "study_overrides", None))
            except StudyError as exc:
                self.notes.append(f"the walls are left out: the study text of the file "
                                  f"cannot be read ({exc})")
                data = {}
            walls_data = data.get("walls") or []
            self._wall_objects, notes = build_walls(walls_data, self.study_dir)
            self.notes += notes
        return self._wall_objects

    def wall_pose(self, k: int, t: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(R, translation) of wall ``k`` at frame ``t`` as the run recorded it (a point
        x0 of the configured wall is at R x0 + translation), or None when the file holds
        no pose for it (nothing moved it)."""
        group = self.ds.groups.get(POSE_GROUP)
        if group is None or f"translation_{k}" not in group.variables:
            return None
        rotation = np.asarray(group.variables[f"rotation_{k}"][t], dtype=np.float64)
        translation = np.asarray(group.variables[f"translation_{k}"][t], dtype=np.float64)
        if not (np.isfinite(rotation).all() and np.isfinite(translation).all()):
            return None
        return rotation, translation

    def walls_move(self) -> bool:
        """Whether the file records a pose for some wall (then each frame has its own
        wall geometry)."""
        group = self.ds.groups.get(POSE_GROUP)
        return group is not None and any(n.startswith("translation_") for n in group.variables)

    def walls(self, t: int | None = None) -> list[WallSurface]:
        """The wall surfaces at frame ``t`` (None: the start), unbounded walls cut at
        :meth:`domain`: the study's walls at their configured place, each moved wall
        put where the run recorded it at that frame (see :meth:`wall_pose`)."""
        surfaces = surfaces_of(self._walls(), self.domain())
        if t is None:
            return surfaces
        for s in surfaces:
            pose = self.wall_pose(s.index, t)
            if pose is not None:
                rotation, translation = pose
                s.vertices = s.vertices @ rotation.T + translation
        return surfaces

    def moved_walls(self) -> list[str]:
        """Walls an operation of the study moves that the file records no pose for (a
        wall type that does not record one, a file from before poses were recorded):
        they are drawn at their start place."""
        try:
            data = study_data(str(getattr(self.ds, "study", "")),
                              getattr(self.ds, "study_overrides", None))
        except StudyError:
            return []
        names = [str(w.get("name")) for w in data.get("walls") or [] if isinstance(w, dict)]
        moved = []
        for op in data.get("operations") or []:
            if isinstance(op, dict) and op.get("type") in WALL_MOVING_OPERATIONS:
                moved += [str(w) for w in op.get("walls") or []]
        first = int(self.frames[0]) if self.frames.size else 0
        return [w for w in dict.fromkeys(moved)
                if w not in names or self.wall_pose(names.index(w), first) is None]

    # ------------------------------------------------------------------ series
    def series_names(self) -> list[str]:
        """Variables along ``time`` with a value per frame or record and no particle
        dimension: the root's (``kinetic_energy``) and the groups' (``bed_height/
        bed_height``)."""
        names = []
        for path, group in self._groups():
            for name, var in group.variables.items():
                dims = var.dimensions
                if (dims[:1] == ("time",) and "particle" not in dims and name != "time"
                        and _numeric(var)):
                    names.append(f"{path}{name}")
        return names

    def _groups(self) -> list[tuple[str, Any]]:
        out = [("", self.ds)]

        def walk(g: Any) -> None:
            for sub in g.groups.values():
                out.append((sub.path.lstrip("/") + "/", sub))
                walk(sub)

        walk(self.ds)
        return out

    def variable(self, name: str) -> tuple[Any, Any]:
        """(group, netCDF variable) of ``group/name`` or a root ``name``."""
        group_path, _, local = name.rpartition("/")
        group = self.ds
        for part in [p for p in group_path.split("/") if p]:
            if part not in group.groups:
                groups = ", ".join(p.rstrip("/") for p, _ in self._groups()[1:])
                raise VizError(f"{self.path} has no group {group_path!r}; groups: "
                               f"{groups or 'none'}")
            group = group.groups[part]
        if local not in group.variables:
            raise VizError(f"{name!r} is not a variable of {self.path}; series: "
                           f"{', '.join(self.series_names())}")
        return group, group.variables[local]


def _numeric(var: Any) -> bool:
    """Whether a netCDF variable holds numbers (string variables have dtype ``str``)."""
    return getattr(var.dtype, "kind", "O") in "iuf"


def _magnitude_name(vector: str) -> str:
    return "speed" if vector == "velocity" else f"{vector}_magnitude"


def _split(name: str, variables: dict[str, ParticleVariable]) -> tuple[str, str | None]:
    """(variable, component) of a quantity name: ``velocity_z`` -> (velocity, z),
    ``speed`` -> (velocity, magnitude), ``radius`` -> (radius, None)."""
    if name in variables:
        return name, None
    if name == "speed":
        return "velocity", "magnitude"
    base, _, tail = name.rpartition("_")
    if tail in ("x", "y", "z") and base in variables and variables[base].vector:
        return base, tail
    if tail == "magnitude" and base in variables and variables[base].vector:
        return base, "magnitude"
    raise KeyError(name)
