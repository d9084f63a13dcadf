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
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict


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


class ContactLaw(Plugin):
    """Normal + tangential particle contact law (Hertz-Mindlin, linear spring-dashpot...).

    ``pair_kernel(row_start, col, pos, vel, omega, radius, mass, material, params, dt,
    hist, fn_out, kn_out, force, torque, stats)``
        Loops over the neighbour pairs in CSR form: for row ``i`` the partners are
        ``col[row_start[i]:row_start[i+1]]``. ``hist`` (m, history_width) holds the
        per-pair history (tangential spring...) and is reset to zero for pairs not in
        contact. ``fn_out[k]`` receives the normal force magnitude of pair k (>= 0, zero
        when apart) and ``kn_out[k]`` the tangent normal stiffness dFn/d(overlap).
        ``stats`` (4,) receives [touching pairs, max overlap / min(r_i, r_j), i, j] of
        the deepest contact.

    ``wall_kernel(n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
    wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material, params, dt, wc_hist,
    wc_fn, wc_kn, force, torque, wall_force, stats)``
        Loops over the first ``n_wc`` particle-wall contacts found by the wall geometry.
        The wall has infinite mass and radius. ``wall_force[wc_wall[k]]`` accumulates the
        force the particle exerts on the wall (minus the force on the particle).
        ``stats`` as above with j = -1 - wall index.
    """

    kind: ClassVar[str] = "contact"
    #: floats of per-contact history the kernels keep
    history_width: ClassVar[int] = 0

    def __init__(self, config: PluginConfig, materials: Any) -> None:
        self.config = config
        self.materials = materials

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


class RollingLaw(Plugin):
    """Rolling resistance, evaluated after the contact law on the same contacts.

    ``pair_kernel(row_start, col, pos, omega, radius, mass, inertia, material, params,
    dt, fn, kn, hist, torque)`` and ``wall_kernel(n_wc, wc_particle, wc_material,
    wc_normal, wc_overlap, wc_wall_omega, pos, omega, radius, mass, inertia, material,
    params, dt, wc_fn, wc_kn, wc_hist, torque)``: ``fn``/``kn`` are what the contact law
    wrote for each contact; a contact with ``fn == 0`` is apart.
    """

    kind: ClassVar[str] = "rolling"
    history_width: ClassVar[int] = 0

    def __init__(self, config: PluginConfig, materials: Any) -> None:
        self.config = config
        self.materials = materials

    @abstractmethod
    def pair_parameters(self) -> np.ndarray:
        ...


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
                 rng: np.random.Generator, study_dir: Path, location: str) -> None:
        self.materials = materials
        self.walls = walls
        self.existing = existing
        self.rng = rng
        self.study_dir = study_dir
        #: where in the study the insertion sits, e.g. "particles[2]", for error messages
        self.location = location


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


class Operation(Plugin):
    """Something that acts on the simulation at fixed points of the step (movers,
    outlets, charging, drag, analyses). See :class:`granflow.simulation.Simulation` for
    the step order. Every method is optional."""

    kind: ClassVar[str] = "operation"

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    def attach(self, sim: Any) -> None:
        """Called once when the simulation starts."""

    def before_step(self, sim: Any) -> None:
        """Insert / remove particles, move boundaries for the coming step."""

    def add_forces(self, sim: Any) -> None:
        """Add forces and torques after the contact forces are computed."""

    def after_step(self, sim: Any) -> None:
        """Analyses on the completed step."""

    def state_dict(self) -> dict[str, Any]:
        """What the operation must keep across a checkpoint and resume (JSON values:
        numbers, strings, lists, dicts; numpy arrays are stored as lists)."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
