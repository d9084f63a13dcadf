"""The contracts a plugin implements.

A plugin class names its ``kind`` and carries a pydantic ``Config`` model whose ``type``
field is a ``Literal`` tag; that tag is the name a study file selects it by. The kernel
never imports a built-in plugin: it only knows these base classes.

Numba kernels are *attributes* of the plugin class (plain ``@numba.njit(cache=True)``
functions defined at module level of the plugin), so they are compiled once and cached
on disk. Their argument lists are fixed here; the kernel calls them with whole arrays and
indices, never with row views.

Conventions shared by every kernel:

* arrays are C-contiguous float64 (int64 for indices, int32 for materials);
* ``pos, vel, omega, force, torque`` have shape (capacity, 3); only the first ``n`` rows
  are live;
* for a particle pair (i, j) the unit normal ``n`` points from j to i and the overlap is
  ``r_i + r_j - |x_i - x_j|`` (positive when touching);
* for a wall contact the unit normal points from the wall into the particle;
* ``mass`` is the mass a contact should see (for a sub-sphere of a rigid body, the body's);
* ``params`` has shape (n_materials, n_materials, P) from the plugin's ``pair_parameters``;
* kernels *add* to ``force`` and ``torque``; they never zero them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

# ----------------------------------------------------------------------------- output hook
#
# Any object the simulation holds (operations, bonds, walls, the laws, kernel extensions
# such as the rigid bodies) may add variables to the trajectory file without the writer
# knowing about it, by having two methods (the plugin base classes below have them, doing
# nothing; an extension just defines them):
#
# ``output_variables(sim) -> OutputDeclaration | None``
#     Called once when the file is created (and again when a resumed run reopens it):
#     the groups, dimensions and variables to add. The file's layout is fixed then;
#     None or an empty declaration adds nothing and the object is never asked again,
#     so a study without, say, bodies pays nothing per frame.
# ``frame_output(sim) -> dict[str, Any]``
#     Called at every output frame, before the frame is flushed: the values of the
#     declared variables by name (``"bodies/position"``). Every variable along ``time``
#     must be given (a missing one is written as fill); variables without ``time`` (static
#     data, e.g. each particle's body) may be given when they have new rows. A value is
#     an array of the variable's shape without ``time``, or :class:`Rows` for the rows of
#     an unlimited dimension indexed by permanent id (``particle``, a group's ``body``).
#     It must only read the simulation: a run writes the same results with or without
#     output (``tests/kernel/io/test_output_hooks.py`` checks it bit for bit).
#
# Names: ``"name"`` is a variable of the root group, ``"group/name"`` one of a netCDF
# group (read with ``xarray.open_dataset(path, group="group")``). A variable may use the
# root dimensions ``time``, ``particle``, ``spatial`` (3) and ``wall``, and the
# dimensions its group declares. Each group with a variable along ``time`` gets a copy of
# ``time`` so that it reads as a complete dataset. Two objects may declare the same
# variable (same dims, units, dtype): it is one variable, and they must give the same
# values (the radius of every particle, from each shrink operation); a clash (same name,
# different declaration) is an error when the file is created. ``units`` are SI (UDUNITS
# spelling: "m s-1"); "1" for counts and dimensionless numbers.


@dataclass(frozen=True)
class OutputVariable:
    """A variable an object adds to the trajectory file (see the output hook above)."""

    name: str                   # "name" (root) or "group/name"
    dims: tuple[str, ...]       # "time" first for a per-frame variable
    units: str                  # SI, UDUNITS spelling
    long_name: str
    dtype: str = "f8"           # numpy code ("f8", "i8", "i4", "i1") or "str"
    #: written where a row has no value (absent body, particle); floats: NaN, which is also
    #: the _FillValue. Integer variables get no _FillValue (xarray would decode them to
    #: float), so rows never written read as netCDF's default fill.
    missing: float | int | None = None
    attrs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def group(self) -> str:
        return self.name.rpartition("/")[0]

    @property
    def per_frame(self) -> bool:
        return bool(self.dims) and self.dims[0] == "time"

    @property
    def fill(self) -> float | int | str | None:
        """The value absent rows are written with."""
        if self.missing is not None:
            return self.missing
        if self.dtype == "str":
            return ""
        return np.nan if self.dtype.startswith("f") else -1


@dataclass(frozen=True)
class OutputDimension:
    """A dimension of a group (``"bodies/body"``); ``size`` None: unlimited, its index
    being a permanent id of what it counts."""

    name: str
    size: int | None = None


@dataclass
class OutputDeclaration:
    """What :meth:`Plugin.output_variables` returns."""

    variables: list[OutputVariable] = field(default_factory=list)
    dimensions: list[OutputDimension] = field(default_factory=list)
    #: values of static variables written once, when the file is created ("bodies/axis")
    static: dict[str, Any] = field(default_factory=dict)
    #: attributes of groups, by group name
    group_attrs: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(self.variables)


class Rows(NamedTuple):
    """Values for some rows of a variable's unlimited id dimension (the first one after
    ``time``): ``values[k]`` goes to row ``ids[k]``. In a per-frame variable the other rows
    of the frame are written with the variable's ``fill``; in a static one they are kept."""

    ids: np.ndarray
    values: np.ndarray


class PluginConfig(BaseModel):
    """Base of every plugin's config. Subclasses set ``type: Literal["name"]``."""

    model_config = ConfigDict(extra="forbid")


class Plugin(ABC):  # noqa: B024 - kinds below declare the abstract methods
    """Base of every plugin class."""

    kind: ClassVar[str] = ""
    Config: ClassVar[type[PluginConfig]]
    #: one line shown by ``granflow plugins``
    summary: ClassVar[str] = ""

    @classmethod
    def type_name(cls) -> str:
        field = cls.Config.model_fields["type"]
        return field.default

    def output_variables(self, sim: Any) -> OutputDeclaration | None:
        """Variables this plugin adds to the trajectory file (the output hook, see the
        notes above :class:`OutputVariable`); None: nothing."""
        return None

    def frame_output(self, sim: Any) -> dict[str, Any]:
        """Values of the declared variables at this output frame, by name."""
        return {}

    def check_setup(self, sim: Any) -> None:
        """Called once after every plugin of the study is attached: check what the others
        set up (a bond that needs an integrator, an operation that needs a wall) and raise
        ``ValueError`` with the problem. Default: nothing to check."""
        return None


# ----------------------------------------------------------------------------- history
#
# A contact law (and a rolling law) keeps a few floats of history per contact. When a
# neighbour rebuild finds a particle pair again from the other particle -- listed as
# (j, i) where it was (i, j) -- each float is carried over by the transform its slot
# declares: ``negate`` for the component of a vector or an axial vector that belongs to i
# relative to j (a tangential spring, a rolling spring torque: seen from j it points the
# other way), ``keep`` for a quantity of the pair itself (a largest overlap reached, a
# plastic indentation, a damage variable), ``reset`` for one the law would rather start
# afresh (set to zero). Wall contacts never swap sides (the particle is always first), so
# their history is carried unchanged. A pair found in the same order keeps every slot.

#: transform -> multiplier applied to a slot's value when its pair is seen from the other
#: particle
HISTORY_TRANSFORMS: Mapping[str, float] = {"negate": -1.0, "keep": 1.0, "reset": 0.0}


@dataclass(frozen=True)
class HistorySlot:
    """One float of per-contact history: its ``name`` (documentation, messages) and how it
    transforms when the pair is seen from the other particle (``negate``, ``keep`` or
    ``reset``; see the notes above)."""

    name: str
    transform: str = "negate"

    def __post_init__(self) -> None:
        if self.transform not in HISTORY_TRANSFORMS:
            raise ValueError(
                f"history slot {self.name!r}: transform {self.transform!r} is not one of "
                f"{', '.join(HISTORY_TRANSFORMS)}")


def vector_slots(name: str, transform: str = "negate") -> tuple[HistorySlot, ...]:
    """Three slots ``name_x, name_y, name_z`` of one vector (negated by default)."""
    return tuple(HistorySlot(f"{name}_{c}", transform) for c in "xyz")


class _PairLaw:
    """What contact and rolling laws share: the study's config and materials, and the
    per-contact history.

    A law declares ``history_slots`` (a tuple of :class:`HistorySlot`); ``history_width``
    is then the number of slots (set when the class is defined). A law that declares only
    ``history_width`` keeps the convention from before slots: every column is negated
    when the pair is seen from the other particle (right for vectors only).
    """

    #: the slots of the per-contact history, in column order
    history_slots: ClassVar[tuple[HistorySlot, ...]] = ()
    #: floats of per-contact history the kernels keep (``len(history_slots)`` when the
    #: law declares slots)
    history_width: ClassVar[int] = 0

    def __init__(self, config: PluginConfig, materials: Any) -> None:
        self.check_history()
        self.config = config
        self.materials = materials

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = cls.__dict__
        if "history_slots" in own and "history_width" not in own:
            try:
                cls.history_width = len(own["history_slots"])
            except TypeError:
                pass  # not a tuple: check_history says so

    @classmethod
    def check_history(cls) -> tuple[HistorySlot, ...]:
        """The law's history slots, checked: every entry a :class:`HistorySlot` with a
        known transform, as many as ``history_width``. A law that declares only a width
        gets ``history_width`` negated slots ``h0, h1, ...``. Raises ValueError naming the
        law, the attribute and the value."""
        name = cls.__name__
        width = cls.history_width
        if isinstance(width, bool) or not isinstance(width, (int, np.integer)) or width < 0:
            raise ValueError(f"{name}.history_width must be an integer >= 0, got {width!r}")
        slots = cls.history_slots
        if not isinstance(slots, (tuple, list)):
            raise ValueError(f"{name}.history_slots must be a tuple of HistorySlot, got "
                             f"{slots!r}")
        for k, slot in enumerate(slots):
            if not isinstance(slot, HistorySlot):
                raise ValueError(f"{name}.history_slots[{k}] must be a HistorySlot(name, "
                                 f"transform), got {slot!r}")
            if slot.transform not in HISTORY_TRANSFORMS:  # a mutated or forged slot
                raise ValueError(f"{name}.history_slots[{k}] ({slot.name!r}): transform "
                                 f"{slot.transform!r} is not one of "
                                 f"{', '.join(HISTORY_TRANSFORMS)}")
        if slots and len(slots) != width:
            raise ValueError(
                f"{name}.history_width is {width} but history_slots declares {len(slots)} "
                f"slots ({', '.join(s.name for s in slots)}); declare the slots alone and "
                "the width follows from them")
        limit = getattr(getattr(cls, "pair_kernel", None), "max_history_width", None)
        if limit is not None and width > limit:
            raise ValueError(
                f"{name}.history_width is {width} but its pair kernel holds at most {limit} "
                "history columns (the batch scratch of granflow.contact.batch)")
        if not slots:
            return tuple(HistorySlot(f"h{c}", "negate") for c in range(int(width)))
        return tuple(slots)

    @classmethod
    def history_swap_multipliers(cls) -> np.ndarray:
        """Per history column, what a swapped pair's value is multiplied by (-1 negate,
        +1 keep, 0 reset): the array the neighbour list's carry-over kernel takes."""
        return np.array([HISTORY_TRANSFORMS[s.transform] for s in cls.check_history()],
                        dtype=np.float64)


class ContactLaw(_PairLaw, Plugin):
    """Normal + tangential particle contact law (Hertz-Mindlin, linear spring-dashpot...).

    ``pair_kernel(row_start, col, pos, vel, omega, radius, mass, material, params, dt,
    hist, fn_out, kn_out, force, torque, stats)``
        Loops over the neighbour pairs in CSR form: for row ``i`` the partners are
        ``col[row_start[i]:row_start[i+1]]``. ``hist`` (m, history_width) holds the
        per-pair history (tangential spring...) and is reset to zero for pairs not in
        contact. ``fn_out[k]`` receives the normal force magnitude of pair k (>= 0, zero
        when apart) and ``kn_out[k]`` the tangent normal stiffness dFn/d(overlap).
        ``stats`` (4,) receives [touching pairs, max overlap / min(r_i, r_j), i, j] of
        the deepest contact. :mod:`granflow.contact.batch` does all of this but the law's
        own per-contact arithmetic (touching pairs first, then vectorised batches): the
        built-in laws' kernels are a dozen lines on it.

    ``threaded_pair_kernel(row_starts, col, pos, ..., kn_out, force, torque,
    buffer_force, buffer_torque, n, chunk_stats)`` (optional)
        The pair kernel over T chunks of the rows in one ``numba.prange`` loop: chunk 0
        (``row_starts[0]``) adds to ``force``/``torque``, chunk t > 0 clears rows ``:n``
        of ``buffer_force[t-1]``/``buffer_torque[t-1]`` and adds there; ``chunk_stats[t]``
        gets each chunk's stats. Without it, chunks run on Python threads (the kernel
        must then be compiled with ``nogil=True``), which costs more per step.

    ``wall_kernel(n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
    wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material, params, dt, wc_hist,
    wc_fn, wc_kn, force, torque, wall_force, stats)``
        Loops over the first ``n_wc`` particle-wall contacts found by the wall geometry.
        The wall has infinite mass and radius. ``wall_force[wc_wall[k]]`` accumulates the
        force the particle exerts on the wall (minus the force on the particle).
        ``stats`` as above with j = -1 - wall index.

    ``history_slots``: one :class:`HistorySlot` per float of per-contact history, saying
    how it transforms when a rebuild lists the pair as (j, i) instead of (i, j) (see the
    notes above :data:`HISTORY_TRANSFORMS`); ``history_width`` follows from it. A law that
    sets only ``history_width`` has every column negated.
    """

    kind: ClassVar[str] = "contact"

    @abstractmethod
    def pair_parameters(self) -> np.ndarray:
        """Per material pair parameters, shape (n_materials, n_materials, P)."""
        ...

    @abstractmethod
    def contact_time(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                     speed: float) -> float:
        """Duration [s] of a binary collision at normal ``speed`` [m/s]."""
        ...

    @abstractmethod
    def max_overlap(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                    speed: float) -> float:
        """Largest overlap [m] of a binary collision at normal ``speed`` [m/s]."""
        ...

    @abstractmethod
    def critical_time_step(self, mat_i: int, mat_j: int, radius_eff: float,
                           mass_eff: float, overlap: float) -> float:
        """Explicit-integration stability bound 2/omega [s] of a contact at ``overlap``."""
        ...


class RollingLaw(_PairLaw, Plugin):
    """Rolling resistance, evaluated after the contact law on the same contacts.

    ``pair_kernel(row_start, col, pos, omega, radius, mass, inertia, material, params,
    dt, fn, kn, hist, torque)`` and ``wall_kernel(n_wc, wc_particle, wc_material,
    wc_normal, wc_overlap, wc_wall_omega, pos, omega, radius, mass, inertia, material,
    params, dt, wc_fn, wc_kn, wc_hist, torque)``: ``fn``/``kn`` are what the contact law
    wrote for each contact; a contact with ``fn == 0`` is apart. History: as for
    :class:`ContactLaw` (``history_slots``, or ``history_width`` alone: all negated).
    """

    kind: ClassVar[str] = "rolling"

    @abstractmethod
    def pair_parameters(self) -> np.ndarray:
        ...


class PlannedParticles(NamedTuple):
    """Particles an operation will insert later (see :meth:`Operation.planned_particles`)."""

    #: material index
    material: int
    #: smallest and largest radius it can insert [m]
    min_radius: float
    max_radius: float
    #: points (k, 3) spanning where particle centres are placed, e.g. the corners of the
    #: inlet's bounding box [m], or None if unknown (placed onto what is already there):
    #: with gravity, the fall from the highest of them sets the impact speed
    top: np.ndarray | None = None
    #: speed given at insertion [m/s]
    speed: float = 0.0


class WallContacts:
    """Growable buffers the wall geometry kernels write particle-wall contacts into."""

    def __init__(self, capacity: int = 1024) -> None:
        self.allocate(capacity)
        self.count = 0

    def allocate(self, capacity: int) -> None:
        self.capacity = capacity
        self.particle = np.zeros(capacity, np.int64)
        self.wall = np.zeros(capacity, np.int64)
        self.material = np.zeros(capacity, np.int32)
        #: global primitive id (wall primitive offset + local face / triangle index)
        self.primitive = np.zeros(capacity, np.int64)
        self.normal = np.zeros((capacity, 3))
        self.overlap = np.zeros(capacity)
        self.point = np.zeros((capacity, 3))
        self.wall_vel = np.zeros((capacity, 3))
        self.wall_omega = np.zeros((capacity, 3))


class Wall(Plugin):
    """A named wall with a material, made of one or more geometric primitives.

    Subclasses implement :meth:`detect`, which calls the plugin's own numba kernel to
    append every particle-wall contact (overlap > 0) to ``contacts`` starting at
    ``contacts.count``. A kernel that would overflow the buffers keeps counting without
    writing and :meth:`detect` returns the count it needed; the kernel then grows the
    buffers and asks again.

    ``motion`` (9,) holds the wall's rigid motion: linear velocity, angular velocity and
    the origin of rotation; movers (later plugins) update it and call :meth:`move`.
    """

    kind: ClassVar[str] = "wall"

    def __init__(self, config: PluginConfig, study_dir: Path) -> None:
        self.config = config
        self.name: str = config.name
        self.material_name: str = config.material
        self.motion = np.zeros(9)
        self.index = -1            # set by the kernel: position in the wall list
        self.material_index = -1   # set by the kernel
        self.primitive_offset = 0  # set by the kernel: first global primitive id

    @property
    def n_primitives(self) -> int:
        return 1

    @abstractmethod
    def detect(self, n: int, pos: np.ndarray, radius: np.ndarray,
               contacts: WallContacts) -> int:
        """Append contacts of the first ``n`` particles; return the new total count."""
        ...

    def signed_distance(self, points: np.ndarray) -> np.ndarray | None:
        """Distance of ``points`` (k, 3) to the wall surface, positive on the side the
        particles belong to (inside a container). Used to check inserted particles; a
        wall that cannot tell returns None and is not checked."""
        return None

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Axis-aligned bounds of a finite wall, or None for an infinite one."""
        return None

    def surface_mesh(self, domain: tuple[np.ndarray, np.ndarray] | None = None
                     ) -> tuple[np.ndarray, np.ndarray] | None:
        """The wall's surface where it is now, as triangles for pictures and export
        (``granflow export vtk``, ``granflow view``): vertices (v, 3) [m] and triangles
        (t, 3) of vertex indices, each wound counter-clockwise seen from the side the
        particles belong on (two-sided walls: as given). Curved surfaces are faceted.
        An unbounded wall (a plane, an infinite cylinder) draws the part of itself
        inside ``domain`` (lower, upper corners of a box, e.g. around the particles),
        and returns None without one. Default: None (a wall type that cannot draw
        itself is left out of pictures)."""
        return None

    def describe(self) -> str:
        """One line for ``granflow validate``: what the wall is, how far it extends and
        which side the particles belong on, e.g. ``wall 'hopper' (cone, material steel):
        axis z from 0 to 0.3 m, radius 0.05 m at z = 0 -> 0.2 m at z = 0.3; particles
        inside``. This default gives the bounds only; wall plugins say more."""
        b = self.bounds()
        if b is None:
            return (f"{self.describe_head()}: unbounded; this wall type does not say which "
                    f"side the particles belong on")
        return f"{self.describe_head()}: bounds {self.bounds_text(*b)}"

    def describe_head(self) -> str:
        """``wall 'name' (type, material m)``: how :meth:`describe` lines start."""
        return f"wall {self.name!r} ({self.type_name()}, material {self.material_name})"

    @staticmethod
    def number_text(x: float) -> str:
        """A coordinate or length for :meth:`describe` (6 significant digits)."""
        return f"{float(x):.6g}"

    @staticmethod
    def vector_text(v: Any) -> str:
        """``(x, y, z)``; components that are round-off next to the largest show as 0."""
        d = np.asarray(v, dtype=np.float64).ravel()
        d = np.where(np.abs(d) <= 1e-12 * np.abs(d).max(initial=0.0), 0.0, d)
        return "(" + ", ".join(f"{c:.6g}" for c in d) + ")"

    @staticmethod
    def axis_name(direction: Any) -> str | None:
        """"x", "-y", ... for a coordinate direction, None for any other."""
        d = np.asarray(direction, dtype=np.float64).ravel()
        k = int(np.argmax(np.abs(d)))
        if abs(abs(d[k]) - 1.0) > 1e-12:
            return None
        return ("-" if d[k] < 0 else "") + "xyz"[k]

    @classmethod
    def bounds_text(cls, lower: Any, upper: Any) -> str:
        """``x from 0 to 0.2, y from 0 to 0.2, z from 0 to 0.5 m``."""
        return ", ".join(f"{c} from {cls.number_text(lo)} to {cls.number_text(hi)}"
                         for c, lo, hi in zip("xyz", np.ravel(lower), np.ravel(upper),
                                              strict=True)) + " m"

    def torque_reference(self) -> np.ndarray:
        """Point [m] the torque on the wall is reported about (``wall_torque``): the
        centre of the wall's bounds when it is finite, else the origin of its rotation
        (``motion[6:9]``, the coordinate origin when it does not rotate). The output
        writes it beside the torque each frame (``wall_torque_point``), so the torque
        about any other point p is ``wall_torque + (point - p) x wall_force``."""
        b = self.bounds()
        if b is not None:
            return 0.5 * (np.asarray(b[0], dtype=np.float64) + np.asarray(b[1], dtype=np.float64))
        return self.motion[6:9].copy()

    @abstractmethod
    def move(self, displacement: np.ndarray, rotation: np.ndarray | None = None,
             origin: np.ndarray | None = None) -> None:
        """Apply a rigid displacement (3,) and optional rotation matrix about origin."""
        ...


class ParticleBatch:
    """Particles an insertion produces: arrays of equal length k."""

    def __init__(self, position: np.ndarray, radius: np.ndarray, material: np.ndarray,
                 velocity: np.ndarray | None = None,
                 angular_velocity: np.ndarray | None = None) -> None:
        k = len(radius)
        self.position = np.ascontiguousarray(position, dtype=np.float64).reshape(k, 3)
        self.radius = np.ascontiguousarray(radius, dtype=np.float64).reshape(k)
        self.material = np.ascontiguousarray(material, dtype=np.int32).reshape(k)
        self.velocity = (np.zeros((k, 3)) if velocity is None
                         else np.ascontiguousarray(velocity, dtype=np.float64).reshape(k, 3))
        self.angular_velocity = (
            np.zeros((k, 3)) if angular_velocity is None
            else np.ascontiguousarray(angular_velocity, dtype=np.float64).reshape(k, 3))

    def __len__(self) -> int:
        return len(self.radius)


class InsertionContext:
    """What an insertion may look at: materials, walls, what is already inserted."""

    def __init__(self, materials: Any, walls: list[Wall], existing: ParticleBatch,
                 rng: np.random.Generator, study_dir: Path, location: str,
                 resources: dict[str, Any] | None = None) -> None:
        self.materials = materials
        self.walls = walls
        self.existing = existing
        self.rng = rng
        self.study_dir = study_dir
        #: where in the study the insertion sits, e.g. "particles[2]", for error messages
        self.location = location
        #: the simulation's shared resources (``sim.resources``): what an insertion leaves
        #: for the plugins attached later (the layout of the bodies it placed)
        self.resources: dict[str, Any] = {} if resources is None else resources


class Insertion(Plugin):
    """Creates particles before the run starts (explicit lists, CSV, lattice, fills)."""

    kind: ClassVar[str] = "insertion"

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    @abstractmethod
    def generate(self, ctx: InsertionContext) -> ParticleBatch:
        ...


class Bond(Plugin):
    """Forces between particles joined at creation (joint springs of softening bodies,
    bonded packings). Evaluated after contacts and rolling resistance, before the
    operations' ``add_forces``."""

    kind: ClassVar[str] = "bond"

    def __init__(self, config: PluginConfig, materials: Any) -> None:
        self.config = config
        self.materials = materials

    def attach(self, sim: Any) -> None:
        """Called once when the simulation starts (create the bonds)."""

    def add_forces(self, sim: Any) -> None:
        """Add bond forces and torques to ``sim.state.force`` / ``torque``."""

    def potential_energy(self) -> float:
        """Elastic energy the bonds hold at the last :meth:`add_forces` [J]. The stability
        guard counts it with the kinetic and gravitational energy; a bond whose energy
        changes by other means than the motion of its particles (a stiffness schedule)
        adds that change to ``sim.energy_injected``."""
        return 0.0


class Operation(Plugin):
    """Something that acts on the simulation at fixed points of the step (movers,
    outlets, charging, drag, analyses). See :class:`granflow.engine.simulation.Simulation` for
    the step order. Every method is optional."""

    kind: ClassVar[str] = "operation"

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    def attach(self, sim: Any) -> None:
        """Called once when the simulation starts."""

    def before_step(self, sim: Any) -> None:
        """Insert / remove particles, move boundaries for the coming step."""

    def add_forces(self, sim: Any) -> None:
        """Add forces and torques after the contact forces are computed. The kernel books
        the work of what you add (F . v dt) as energy this operation put in, for the
        stability guard: do not book it yourself. Energy you put in by other means
        (moving particles by hand, changing a stiffness) goes to
        ``sim.book_energy(joules, source)``."""

    def after_step(self, sim: Any) -> None:
        """Analyses on the completed step."""

    def planned_particles(self, materials: Any) -> list[PlannedParticles]:
        """The particles this operation will insert during the run (charging, feeds),
        asked before the run starts: the time step, the default skin and the impact speed
        must allow for them, and a study may start empty when some operation plans
        particles. ``materials`` is the study's :class:`granflow.engine.materials.MaterialTable`.
        """
        return []

    def state_dict(self) -> dict[str, Any]:
        """What the operation must keep across a checkpoint and resume (JSON values:
        numbers, strings, lists, dicts; numpy arrays are stored as lists)."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""


class Integrator(Plugin):
    """An integration method beside the spheres' velocity Verlet: it owns some particles
    (``flags`` BODY_MEMBER, so the sphere integrator skips them) and moves them itself.
    Rigid multi-sphere bodies are one. The time loop calls ``drift(sim)`` right after the
    spheres' kick-drift (before the forces) and ``kick(sim)`` right after their second
    kick; see :mod:`granflow.engine.simulation` for the step order."""

    kind: ClassVar[str] = "integration"

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    def attach(self, sim: Any) -> None:
        """Called once when the simulation starts, after the bonds' ``attach``."""


# ----------------------------------------------------------------------------- gas


class DragLaw(Plugin):
    """A fluid-particle drag law (kind ``drag``, study section ``drag: {type: ...}``).

    Every law returns one dimensionless number in one normalisation, so that laws of the
    same name can be compared and the Model A / Model B terms are applied in one place
    (:mod:`granflow.engine.drag`), never inside a law:

    ``F = F_d / (3 pi mu d eps |u - v|)``, as a function of ``Re = rho eps |u - v| d / mu``
    (the superficial particle Reynolds number) and the void fraction ``eps``,

    where ``u`` is the interstitial gas velocity, ``v`` the particle's, ``d`` its
    diameter and ``F_d`` the drag force on the particle *without* the part of the fluid
    force carried by the mean pressure gradient (``-V_p grad p``): the drag of Model A
    (the "Set I" of Zhou et al. 2010, J. Fluid Mech. 661, 482). The interphase momentum
    coefficient is then ``beta = 18 mu eps (1 - eps) F / d^2``. An isolated sphere in
    Stokes flow has ``F = 1``. A law published in another normalisation (the total force
    of Hill, Koch and Ladd, ``F_total = F_d / eps``) converts in its own code and says so.

    ``kernel(n, re, eps, out)`` is a numba function that writes ``F`` for ``n`` points.
    """

    kind: ClassVar[str] = "drag"
    kernel: ClassVar[Any]

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    def coefficient(self, re: Any, eps: Any) -> np.ndarray:
        """``F(Re, eps)`` for arrays (or scalars) ``re`` >= 0 and ``eps`` in (0, 1]."""
        re_a, eps_a = np.broadcast_arrays(np.asarray(re, np.float64),
                                          np.asarray(eps, np.float64))
        re_c = np.ascontiguousarray(re_a.ravel())
        eps_c = np.ascontiguousarray(eps_a.ravel())
        out = np.empty(re_c.shape[0])
        type(self).kernel(re_c.shape[0], re_c, eps_c, out)
        return out.reshape(re_a.shape)


@dataclass
class GasAtParticles:
    """What a fluid solver gives the drag stage for the ``n`` live particles: the void
    fraction [1] and the interstitial gas velocity [m/s] at each, the gas pressure
    gradient there [Pa/m] (Model A applies ``-V_p grad p``), the gas density [kg/m^3] and
    viscosity [Pa s], and the model (``"A"``: ``-eps grad p`` in the gas, the particle
    feels ``F_d - V_p grad p``; ``"B"``: ``-grad p`` in the gas, the particle feels
    ``F_d / eps`` and the buoyancy ``-rho_g V_p g``)."""

    void_fraction: np.ndarray
    velocity: np.ndarray
    pressure_gradient: np.ndarray
    density: float
    viscosity: float
    model: str
    #: the drag coefficient ``K`` [kg/s] of each particle (drag = ``K (u - v)``) when the
    #: solver treated the drag implicitly with it (from
    #: :func:`granflow.engine.drag.drag_coefficients`); None: the drag stage evaluates it
    drag_coefficient: np.ndarray | None = None


class FluidSolver(Plugin):
    """The gas (kind ``fluid_solver``, study section ``gas: {type: ...}``): what the gas is
    at each particle, and what it does with the force the particles feel. The force stage
    ``drag`` (:mod:`granflow.engine.drag`) calls :meth:`gas_at_particles`, computes the
    forces with the study's drag law and hands them back to :meth:`take_particle_forces`
    (two-way coupling: the gas gets their reaction)."""

    kind: ClassVar[str] = "fluid_solver"
    #: force passes from one evaluation of the drag to the next (held in between)
    coupling_interval: int = 1
    #: the gas's dynamic viscosity [Pa s] (the relaxation-time check uses it)
    viscosity: float = 0.0

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    def attach(self, sim: Any) -> None:
        """Called once when the simulation starts (register fields, build the grid)."""

    @abstractmethod
    def gas_at_particles(self, sim: Any) -> GasAtParticles:
        """The gas at the live particles for this force pass."""

    def take_particle_forces(self, sim: Any, force: np.ndarray) -> None:
        """The force each live particle (n, 3) [N] exchanges with the gas at this coupling
        step (the drag in Model A; drag and buoyancy in Model B); a two-way coupled
        solver deposits minus it in the gas. Default: one-way, nothing."""


# ----------------------------------------------------------------------------- analyses


class AnalysisConfig(PluginConfig):
    """Settings every analysis has, beside its own."""

    when: Any = Field(
        None, description="when to measure: a trigger (see granflow.plugin.schedule, e.g. "
        "{kind: every, interval: 0.01}), evaluated on the state after each step; default: "
        "at the output frames")
    name: str | None = Field(
        None, description="the output group its variables go to (default: the type "
        "name); two analyses of one type need two names")
    csv: bool | str = Field(
        False, description="also write the records to a CSV file: true for one beside "
        "the output named after it (OUT_<name>.csv), or a path")


@dataclass
class ContactList:
    """The contacts of one state, for an analysis that declares ``needs = {"contacts"}``
    (``view.contacts``; None otherwise). Particles are rows of the view. A particle pair
    is in the list when it overlaps (``r_i + r_j - |x_i - x_j| > 0``, as
    ``coordination`` counts them), once, its two rows in no particular order; across a
    periodic face the contact point is next to ``first``. A particle-wall contact is one
    per wall primitive touched (a sphere in the corner of a box touches two faces of one
    wall). Normal forces [N] are the contact law's, from the force pass of this very
    state, >= 0 (the law clamps them at zero); particles an operation inserts after that
    pass are in no contact yet."""

    pair_first: np.ndarray          # (k,) row of the view
    pair_second: np.ndarray         # (k,) row of the view
    pair_overlap: np.ndarray        # (k,) [m]
    pair_point: np.ndarray          # (k, 3) contact point: mid-overlap on the centre line [m]
    pair_normal_force: np.ndarray   # (k,) [N]
    wall_particle: np.ndarray       # (kw,) row of the view
    wall_index: np.ndarray          # (kw,) index of the wall (view.wall_names)
    wall_overlap: np.ndarray        # (kw,) [m]
    wall_point: np.ndarray          # (kw, 3) contact point: mid-overlap [m]
    wall_normal_force: np.ndarray   # (kw,) [N]


@dataclass
class ParticleView:
    """What an analysis sees of one state: the live particles (rows in id order), walls
    and time. Built from the running simulation or from a frame of a written trajectory
    (``granflow analyse``), so an analysis that reads only this runs in both places.
    Arrays are read-only views; do not keep them past :meth:`Analysis.compute`."""

    time: float
    step: int
    ids: np.ndarray                 # (n,) permanent ids
    position: np.ndarray            # (n, 3) [m]
    velocity: np.ndarray            # (n, 3) [m/s]
    angular_velocity: np.ndarray    # (n, 3) [rad/s]
    radius: np.ndarray              # (n,) [m]
    mass: np.ndarray                # (n,) [kg]
    material: np.ndarray            # (n,) material index
    material_names: tuple[str, ...]
    density: np.ndarray             # (n_materials,) [kg/m^3]
    wall_names: tuple[str, ...] = ()
    wall_force: np.ndarray | None = None   # (n_walls, 3) [N]
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    #: (n,) [s] time each particle was inserted (0 for the initial ones); None where the
    #: maker of the view does not know it
    inserted_at: np.ndarray | None = None
    #: the running simulation (None after the fact); an analysis that needs it declares
    #: ``needs = {"simulation"}`` and then cannot run on a written trajectory
    sim: Any = None
    #: the contacts and their normal forces (``needs = {"contacts"}``, during a run only)
    contacts: ContactList | None = None
    #: (n,) permanent id of the rigid body each particle is a member sphere of, -1 for a
    #: free sphere (the state's ``body``; after the fact the file's ``particle_body``, all
    #: -1 when the run had no bodies); None where the maker of the view does not know it
    body: np.ndarray | None = None
    #: the registered per-particle fields (``sim.register_field``) of the live particles
    #: by name, (n,) or (n, width): during a run every registered field, after the fact
    #: those written to the trajectory (registered with ``units``)
    fields: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: for a computation of minutes (a pore-flow solve): ``busy(text)`` says what it is
    #: doing now, one short line; the CLI shows it beside its progress (``granflow run``)
    #: or as a line (``granflow analyse``). None: nobody listens
    busy: Callable[[str], None] | None = None

    @property
    def n(self) -> int:
        return len(self.ids)


class Analysis(Plugin):
    """A measurement on its own schedule, written to its own group of the output.

    The config derives from :class:`AnalysisConfig` (``when``, ``name``, ``csv``). The
    kernel calls :meth:`declare` once when the output is opened and :meth:`compute` on
    every state its ``when`` selects; each record goes to the group ``name`` with the
    group's own ``time`` and ``step`` coordinates (``xarray.open_dataset(path,
    group=name)``), flushed with it; a resumed run keeps the records up to its checkpoint.
    :meth:`compute` sees a :class:`ParticleView`, so the same analysis runs after the fact
    on a written trajectory (``granflow analyse OUT.nc ANALYSES.yaml``).

    ``needs``: what the kernel must compute on the steps the analysis runs:
    ``"wall_torque"`` (each wall's torque, see ``sim.wall_torque``), ``"contacts"`` (the
    contacts with the contact law's normal forces in ``view.contacts``, a
    :class:`ContactList`), ``"simulation"`` (the live simulation in ``view.sim``). With
    ``"contacts"`` or ``"simulation"`` the analysis runs only during a run: a written
    trajectory holds neither the walls' geometry at each frame nor the contact law's
    history, so neither its wall contacts nor its forces can be had from it.
    """

    kind: ClassVar[str] = "analysis"
    needs: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, config: AnalysisConfig) -> None:
        self.config = config
        #: what a user must be told about the records (a solve that stopped before its
        #: tolerance): ``compute`` appends a line, ``granflow run`` and ``granflow
        #: analyse`` print each once at their end
        self.notes: list[str] = []

    @property
    def group(self) -> str:
        return self.config.name or self.type_name()

    def attach(self, sim: Any) -> None:
        """Called once when a simulation starts (not for a written trajectory)."""

    @abstractmethod
    def declare(self, view: ParticleView) -> OutputDeclaration:
        """The variables of one record (names relative to the analysis' group, e.g.
        ``"solid_fraction"``; dimensions: ``"time"`` first for a value per record, then
        the root ``particle`` / ``spatial`` / ``wall`` or dimensions the declaration adds
        as ``"<name>"``; static variables without ``time``). ``view`` is the first state."""

    @abstractmethod
    def compute(self, view: ParticleView) -> dict[str, Any]:
        """The values of one record, by variable name."""


# ----------------------------------------------------------------------------- surface


@runtime_checkable
class SimulationSurface(Protocol):
    """What a plugin may use of the simulation it is attached to (``sim``). Everything
    else on :class:`granflow.engine.simulation.Simulation` is the kernel's own and may
    change between versions.

    Read: ``time`` [s], ``step_count``, ``dt`` [s], ``total_steps``, ``gravity`` (3,)
    [m/s^2], ``materials`` (:class:`granflow.engine.materials.MaterialTable`), ``study``
    (the validated study model), ``loaded`` (its text and directory), ``walls``,
    ``wall_force`` (n_walls, 3) [N], ``removed`` (time, id, material, mass, reason of every
    removed particle), ``messages`` (append lines shown before the run), ``operations``,
    ``bonds``, ``integrators``. Read and write: ``state`` (the particle arrays, live rows
    ``[:state.n]``; positions and velocities may be changed between steps). Act:
    :meth:`insert`, :meth:`remove`, :meth:`radii_changed`, :meth:`walls_changed`,
    :meth:`book_energy` (energy an operation puts in or takes out, for the guard),
    :meth:`register_field` (per-particle fields), :meth:`resource` (state shared between
    plugins: the mass ledger, the body layouts), :meth:`is_frame_step`.
    """

    time: float
    step_count: int
    dt: float
    total_steps: int
    gravity: np.ndarray
    materials: Any
    study: Any
    state: Any
    walls: list[Wall]
    wall_force: np.ndarray
    messages: list[str]

    def insert(self, batch: ParticleBatch) -> np.ndarray: ...

    def remove(self, mask: np.ndarray, reason: int) -> int: ...

    def radii_changed(self) -> None: ...

    def walls_changed(self) -> None: ...

    def book_energy(self, joules: float, source: str) -> None: ...

    def register_field(self, name: str, width: int = 0, dtype: Any = np.float64,
                       default: float | int = 0, checkpoint: bool = True,
                       units: str | None = None, long_name: str = "") -> np.ndarray: ...

    def resource(self, name: str, factory: Any = None) -> Any: ...

    def is_frame_step(self, step: int | None = None) -> bool: ...
