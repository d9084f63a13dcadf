"""Outlets: the ``outlet_plane`` wall (a thin plate with openings) and the ``outlet``
operation that opens / closes them on a schedule and removes what falls through::

    walls:
      - type: outlet_plane
        name: floor
        material: steel
        point: [0, 0, 0]
        normal: [0, 0, 1]            # the side the particles are on
        u_axis: [1, 0, 0]            # in-plane axes u and v = normal x u (default:
                                     # x projected on the plane, or y if normal ~ x)
        openings:
          - {name: hole, shape: rectangle, center: [0, 0], size: [0.3, 0.3]}
          - {name: side, shape: circle, center: [0.4, 0], radius: 0.05, open: true}

    operations:
      - type: outlet
        wall: floor
        openings: [hole]             # default: all of the wall's openings
        open: {kind: between, start: 7.5, end: 11.5}   # a trigger: open while it is on
        drop: 0.0                    # [m] removed once the whole sphere is this far below
        name: outflow_floor          # its record stream (default: outflow_<wall>)
        log: true                    # also a CSV copy of the stream, beside the output

Geometry. The wall is an infinitely thin two-sided plate: ``d = (x - point) . normal``
is the centre's height over it and ``(u, v)`` the centre's in-plane coordinates
(relative to ``point``). Opening centres are in those coordinates; a rectangle's
``size`` is its full extent along u and v.

* If the centre's foot ``(u, v)`` is not inside an *open* opening, the contact is with
  the plate at the foot: normal ``sign(d) normal``, overlap ``r - |d|`` (a particle below
  the plate is pushed down, one above pushed up). Closed openings are solid plate.
* If the foot is inside an open opening, the closest points of the plate are on the
  opening's rim: for a rectangle each of its four edges is a primitive and gives a
  contact at its closest point when nearer than r (a sphere in a corner touches two
  edges, one spanning the opening touches opposite edges); for a circle the nearest and
  the farthest rim points in the centre's meridian (a sphere plugging the hole rests on
  both). The contact normal points from the rim point to the centre.

Openings must not overlap (checked). Primitive ids: 0 the plate, then four per opening
(rectangle: edges +u, -u, +v, -v; circle: nearest, farthest rim point).

Outflow. Particles whose centre is more than ``r + drop`` below the plate
(``d < -(r + drop)``) are removed with ``RemovalReason.OUTLET`` and counted as outflow:
in total (``count``, ``mass``), per material (``by_material``) and per opening of the
wall, by the nearest opening centre (``by_opening``).
Closing: when the trigger turns off, the particles that straddle a closing opening
(foot inside it, ``|d| < r``) are removed as outflow too: a gate closing across a flowing
orifice cuts the stream, and a plate appearing through a sphere would otherwise throw it
with an overlap up to its radius.

Recorded: the record stream ``outflow_<wall>`` (or ``name``) of the output, one record
at every output frame after t = 0 (the last state included), with the outflow since the
start of the run:

* ``count`` [-], ``mass`` [kg]: in total;
* ``count_by_material``, ``mass_by_material`` (along ``material``): per material (their
  sum is the total: exactly in count, to round-off in mass);
* ``count_by_opening``, ``mass_by_opening`` (along ``opening``, the wall's openings):
  per opening, by the nearest opening centre (a wall without openings has none);
* ``mass_rate`` [kg/s]: the mass removed since the previous record over the time since it
  (at the first record: since t = 0).

``log: true`` writes the same as CSV beside the output (``OUT_outflow_<wall>.csv``; the
columns ``count_by_material_<material>``, ``mass_by_opening_<opening>`` and so on).

Checkpoints: the openings' open / closed states (a resumed run must know which are
closing), the counters and the boundary ledger in ``state_dict``; the list of removal
events (one per step that removed something) in ``state_arrays``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.interfaces import Operation, OutputDimension, OutputVariable, PluginConfig
from granflow.io.output import RemovalReason
from granflow.io.study import StudyError
from granflow.plugin.fields import Direction, Finite, NonNegative, Positive, Vec3
from granflow.plugin.operation_support import (
    LogSwitch,
    StreamName,
    log_field,
    open_stream,
    plain_name,
    stream_name_field,
    where,
)
from granflow.plugin.schedule import TriggerSpec

from ._common import find_walls, geometry_changed, ledger
from ._walls import BufferWall, emit, move_point, rigid_motion, rotate_frame

CIRCLE, RECTANGLE = 0, 1


@numba.njit(cache=True)
def mark_outflow(n, pos, radius, point, normal, drop, mask):
    """``mask[i]`` = whether the centre of sphere i is more than ``radius[i] + drop``
    below the plate (through ``point``, unit ``normal`` to the particles' side), for the
    first ``n``; returns how many are. One pass, every step: the heights alone, not the
    in-plane coordinates (which only the few removed need)."""
    count = 0
    for i in range(n):
        d = ((pos[i, 0] - point[0]) * normal[0] + (pos[i, 1] - point[1]) * normal[1]
             + (pos[i, 2] - point[2]) * normal[2])
        below = d < -(radius[i] + drop)
        mask[i] = below
        count += below
    return count


@numba.njit(cache=True)
def outlet_plane_kernel(n, pos, radius, point, normal, uax, vax, kinds, geom, is_open, wall,
                        material, prim0, motion, k, out):
    """Contacts of the first ``n`` spheres with a thin plate that has openings.

    ``geom[o] = (cu, cv, a, b)``: centre in (u, v), half extents (rectangle) or radius
    (circle, in a). ``is_open[o]`` != 0 makes opening o a hole.
    """
    pa, wa, ma, pra, nrm, ova, pt, wv, wo = out  # once, outside the loops
    m = kinds.shape[0]
    for i in range(n):
        r = radius[i]
        rx = pos[i, 0] - point[0]
        ry = pos[i, 1] - point[1]
        rz = pos[i, 2] - point[2]
        d = rx * normal[0] + ry * normal[1] + rz * normal[2]
        if d >= r or d <= -r:
            continue
        pu = rx * uax[0] + ry * uax[1] + rz * uax[2]
        pv = rx * vax[0] + ry * vax[1] + rz * vax[2]
        hole = -1
        for o in range(m):
            if is_open[o] == 0:
                continue
            du = pu - geom[o, 0]
            dv = pv - geom[o, 1]
            if kinds[o] == CIRCLE:
                if du * du + dv * dv < geom[o, 2] * geom[o, 2]:
                    hole = o
                    break
            elif abs(du) < geom[o, 2] and abs(dv) < geom[o, 3]:
                hole = o
                break
        # foot of the centre on the plate (3-D)
        fx = pos[i, 0] - d * normal[0]
        fy = pos[i, 1] - d * normal[1]
        fz = pos[i, 2] - d * normal[2]
        if hole < 0:
            s = 1.0 if d >= 0.0 else -1.0
            k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material, prim0,
                     s * normal[0], s * normal[1],
                     s * normal[2], r - abs(d), fx, fy, fz, motion)
            continue
        o = hole
        cu = geom[o, 0]
        cv = geom[o, 1]
        base = prim0 + 1 + 4 * o
        if kinds[o] == CIRCLE:
            R = geom[o, 2]
            du = pu - cu
            dv = pv - cv
            rho = math.sqrt(du * du + dv * dv)
            if rho > 0.0:
                eu = du / rho
                ev = dv / rho
            else:
                eu = 1.0
                ev = 0.0
            for side in range(2):
                # nearest rim point at +R along (eu, ev), farthest at -R
                sgn = 1.0 if side == 0 else -1.0
                k = _rim(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                         base + side, pos, r, pu, pv, cu + sgn * R * eu, cv + sgn * R * ev,
                         fx, fy, fz, uax, vax, motion)
        else:
            a = geom[o, 2]
            b = geom[o, 3]
            cl_v = min(max(pv, cv - b), cv + b)
            cl_u = min(max(pu, cu - a), cu + a)
            for edge in range(4):
                if edge == 0:
                    qu, qv = cu + a, cl_v
                elif edge == 1:
                    qu, qv = cu - a, cl_v
                elif edge == 2:
                    qu, qv = cl_u, cv + b
                else:
                    qu, qv = cl_u, cv - b
                k = _rim(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                         base + edge, pos, r, pu, pv, qu, qv, fx, fy, fz, uax, vax, motion)
    return k


@numba.njit(cache=True, inline="always")
def _rim(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material, prim, pos, r, pu, pv,
         qu, qv, fx, fy, fz, uax, vax, motion):
    """Contact with the rim point (qu, qv) of the plate, if nearer than r."""
    # rim point in 3-D: the foot moved in-plane by (qu - pu, qv - pv)
    px = fx + (qu - pu) * uax[0] + (qv - pv) * vax[0]
    py = fy + (qu - pu) * uax[1] + (qv - pv) * vax[1]
    pz = fz + (qu - pu) * uax[2] + (qv - pv) * vax[2]
    dx = pos[i, 0] - px
    dy = pos[i, 1] - py
    dz = pos[i, 2] - pz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist >= r or dist == 0.0:
        return k
    return emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material, prim, dx / dist,
                dy / dist, dz / dist, r - dist, px, py, pz, motion)


class _Opening(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(description="opening name (unique in the wall)")
    center: tuple[Finite, Finite] = Field(description="(u, v) relative to point [m]")
    open: bool = Field(False, description="open at the start")


class CircleOpening(_Opening):
    shape: Literal["circle"] = "circle"
    radius: Positive = Field(description="radius [m], > 0")

    def half(self) -> tuple[float, float]:
        return self.radius, 0.0


class RectangleOpening(_Opening):
    shape: Literal["rectangle"] = "rectangle"
    size: tuple[Positive, Positive] = Field(description="full extent along u and v [m]")

    def half(self) -> tuple[float, float]:
        return 0.5 * self.size[0], 0.5 * self.size[1]


Opening = Annotated[CircleOpening | RectangleOpening, Field(discriminator="shape")]


def _overlap(a: _Opening, b: _Opening) -> bool:
    """Whether two openings overlap (touching is allowed)."""
    (ax, ay), (bx, by) = a.center, b.center
    if isinstance(a, CircleOpening) and isinstance(b, CircleOpening):
        return math.hypot(ax - bx, ay - by) < a.radius + b.radius
    if isinstance(a, RectangleOpening) and isinstance(b, RectangleOpening):
        (ha, ka), (hb, kb) = a.half(), b.half()
        return abs(ax - bx) < ha + hb and abs(ay - by) < ka + kb
    c, rect = (a, b) if isinstance(a, CircleOpening) else (b, a)
    h, kk = rect.half()
    qx = min(max(c.center[0], rect.center[0] - h), rect.center[0] + h)
    qy = min(max(c.center[1], rect.center[1] - kk), rect.center[1] + kk)
    return math.hypot(c.center[0] - qx, c.center[1] - qy) < c.radius


def default_u_axis(normal: np.ndarray) -> np.ndarray:
    """x projected on the plane (y when the normal is nearly along x), normalised."""
    for helper in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        u = helper - (helper @ normal) * normal
        if np.linalg.norm(u) > 0.5:
            return u / np.linalg.norm(u)
    raise AssertionError("unreachable")


class OutletPlaneWall(BufferWall):
    """A thin plane plate with rectangular / circular openings that open and close."""

    summary = "thin plane plate with rectangular / circular openings (outlets)"

    class Config(PluginConfig):
        type: Literal["outlet_plane"] = "outlet_plane"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        point: Vec3 = Field(description="a point on the plane [m]; origin of (u, v)")
        normal: Direction = Field(description="towards the particle side")
        u_axis: Direction | None = Field(None, description="in-plane u direction")
        openings: list[Opening] = Field(default_factory=list, description="holes in the "
                                        "plate: circles or rectangles, closed or open")

        @model_validator(mode="after")
        def _check(self) -> OutletPlaneWall.Config:
            n = np.asarray(self.normal)
            if self.u_axis is not None and abs(float(np.asarray(self.u_axis) @ n)) > 1e-9:
                raise ValueError(f"u_axis {list(self.u_axis)} is not perpendicular to the "
                                 f"normal {list(self.normal)}")
            names = [o.name for o in self.openings]
            dup = sorted({x for x in names if names.count(x) > 1})
            if dup:
                raise ValueError(f"opening names must be unique; repeated: {dup}")
            for i, a in enumerate(self.openings):
                for b in self.openings[i + 1:]:
                    if _overlap(a, b):
                        raise ValueError(f"openings {a.name!r} and {b.name!r} overlap")
            return self

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        self._point = np.array(config.point, dtype=np.float64)
        self._normal = np.array(config.normal, dtype=np.float64)
        u = (np.array(config.u_axis, dtype=np.float64) if config.u_axis is not None
             else default_u_axis(self._normal))
        self._u = u
        self._v = np.cross(self._normal, u)
        ops = config.openings
        self.opening_names = [o.name for o in ops]
        self._kinds = np.array([CIRCLE if o.shape == "circle" else RECTANGLE for o in ops],
                               dtype=np.int64)
        self._geom = np.zeros((len(ops), 4))
        for k, o in enumerate(ops):
            self._geom[k, :2] = o.center
            self._geom[k, 2:] = o.half()
        self.is_open = np.array([1 if o.open else 0 for o in ops], dtype=np.int8)

    # --- openings
    def opening_index(self, name: str) -> int:
        return self.opening_names.index(name)

    def set_open(self, name: str, state: bool) -> None:
        self.is_open[self.opening_index(name)] = 1 if state else 0

    @property
    def plate_point(self) -> np.ndarray:
        """A point of the plate now [m] (the configured point, moved with the wall)."""
        return self._point

    @property
    def plate_normal(self) -> np.ndarray:
        """The plate's unit normal now, towards the particles' side."""
        return self._normal

    def plane_coordinates(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
        """(d, u, v) of ``points`` (k, 3): height over the plate and in-plane coordinates."""
        rel = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self._point
        return rel @ self._normal, rel @ self._u, rel @ self._v

    def in_opening(self, u: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
        du, dv = u - self._geom[k, 0], v - self._geom[k, 1]
        if self._kinds[k] == CIRCLE:
            return du * du + dv * dv < self._geom[k, 2] ** 2
        return (np.abs(du) < self._geom[k, 2]) & (np.abs(dv) < self._geom[k, 3])

    def nearest_opening(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        if not len(self._kinds):
            return np.full(len(u), -1)
        d2 = (u[:, None] - self._geom[None, :, 0]) ** 2 + (v[:, None] - self._geom[None, :, 1]) ** 2
        return np.argmin(d2, axis=1)

    def opening_area(self, k: int) -> float:
        if self._kinds[k] == CIRCLE:
            return math.pi * self._geom[k, 2] ** 2
        return 4.0 * self._geom[k, 2] * self._geom[k, 3]

    # --- wall interface
    @property
    def n_primitives(self) -> int:
        return 1 + 4 * len(self._kinds)

    def _run(self, n, pos, radius, start, out):
        return outlet_plane_kernel(n, pos, radius, self._point, self._normal, self._u, self._v,
                                   self._kinds, self._geom, self.is_open, self.index,
                                   self.material_index, self.primitive_offset, self.motion,
                                   start, out)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Height over the plane (negative below it), openings ignored."""
        return self.plane_coordinates(points)[0]

    def describe(self) -> str:
        num = self.number_text
        holes = []
        for k, name in enumerate(self.opening_names):
            (cu, cv, hu, hv) = self._geom[k]
            shape = (f"circle of radius {num(hu)} m" if self._kinds[k] == CIRCLE
                     else f"rectangle {num(2 * hu)} x {num(2 * hv)} m")
            state = "open" if self.is_open[k] else "closed"
            holes.append(f"{name!r} {shape} at (u, v) = ({num(cu)}, {num(cv)}), {state}")
        openings = "; openings: " + ", ".join(holes) if holes else "; no openings"
        return (f"{self.describe_head()}: infinite plate through "
                f"{self.vector_text(self._point)} m, normal {self.vector_text(self._normal)}, "
                f"u along {self.vector_text(self._u)}, v along {self.vector_text(self._v)}; "
                f"particles on the side the normal points to{openings}")

    def move(self, displacement, rotation=None, origin=None) -> None:
        rot, o, d = rigid_motion(displacement, rotation, origin)
        self._point = move_point(self._point, rot, o, d)
        if rotation is not None:
            n, u = rotate_frame([self._normal, self._u], rot)
            u = u - (u @ n) * n  # keep the frame orthonormal over many moves
            self._normal, self._u = n, np.ascontiguousarray(u / np.linalg.norm(u))
            self._v = np.ascontiguousarray(np.cross(self._normal, self._u))


class Outlet(Operation):
    summary = "opens / closes an outlet_plane's openings on a schedule; removes outflow"

    class Config(PluginConfig):
        type: Literal["outlet"] = "outlet"
        wall: str = Field(description="an outlet_plane wall")
        openings: list[str] | None = Field(None, description="default: all its openings")
        open: TriggerSpec | None = Field(None, description="open while this is on; "
                                         "default: keep the wall's initial states")
        drop: NonNegative = Field(0.0, description="remove a particle once its surface is "
                                  "this far below the plate [m]")
        name: StreamName | None = stream_name_field("outflow_<wall>", "of the outflow")
        log: LogSwitch = log_field("the outflow stream")

    def attach(self, sim: Any) -> None:
        c = self.config
        (wall,) = find_walls(sim, self, [c.wall], field="wall")
        if not isinstance(wall, OutletPlaneWall):
            raise StudyError(f"{where(sim, self)}.wall: {c.wall!r} is a {wall.config.type!r} "
                             f"wall, not an outlet_plane")
        self.wall = wall
        names = c.openings if c.openings is not None else wall.opening_names
        unknown = [x for x in names if x not in wall.opening_names]
        if unknown:
            raise StudyError(f"{where(sim, self)}.openings: unknown opening(s) {unknown}; "
                             f"{c.wall!r} has {wall.opening_names}")
        self.indices = [wall.opening_index(x) for x in names]
        self.ledger = ledger(sim)
        self.count = 0
        self.mass = 0.0
        self.by_opening = {x: [0, 0.0] for x in wall.opening_names}
        self.by_material: dict[str, list[float]] = {}
        #: (time, mass) of every step that removed something
        self.events: list[tuple[float, float]] = []
        self._last_frame = (0.0, 0.0)
        self._stream = open_stream(sim, self, "outflow_" + plain_name(c.wall),
                                   *self._declaration(sim))

    def _declaration(self, sim: Any) -> tuple[list[OutputVariable], list[OutputDimension],
                                              dict[str, Any], dict[str, list[str]]]:
        """Variables, dimensions, attributes and labels of the outflow stream."""
        t, tm, to = ("time",), ("time", "material"), ("time", "opening")
        variables = [
            OutputVariable("count", t, "1", "particles removed as outflow since the start",
                           "i8"),
            OutputVariable("mass", t, "kg", "mass removed as outflow since the start"),
            OutputVariable("mass_rate", t, "kg s-1",
                           "outflow mass since the previous record over the time since it"),
            OutputVariable("count_by_material", tm, "1", "outflow count per material",
                           "i8"),
            OutputVariable("mass_by_material", tm, "kg", "outflow mass per material")]
        dims = [OutputDimension("material", len(sim.materials.names))]
        openings = self.wall.opening_names
        if openings:
            variables += [
                OutputVariable("count_by_opening", to, "1",
                               "outflow count per opening (nearest opening centre)", "i8"),
                OutputVariable("mass_by_opening", to, "kg",
                               "outflow mass per opening (nearest opening centre)")]
            dims.append(OutputDimension("opening", len(openings)))
        attrs: dict[str, Any] = {"wall": self.wall.name}
        if openings:
            attrs["openings"] = list(openings)
        return variables, dims, attrs, {"opening": list(openings)}

    def state_dict(self) -> dict[str, Any]:
        return {"is_open": [int(self.wall.is_open[k]) for k in self.indices],
                "count": self.count, "mass": self.mass,
                # [name, count, mass] lists: the order survives any JSON reader
                "by_opening": [[k, *v] for k, v in self.by_opening.items()],
                "by_material": [[k, *v] for k, v in self.by_material.items()],
                "last_frame": list(self._last_frame), "ledger": self.ledger.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:  # a checkpoint without operation state
            return
        for k, flag in zip(self.indices, state["is_open"], strict=True):
            self.wall.is_open[k] = flag
        self.count = int(state["count"])
        self.mass = float(state["mass"])
        self.by_opening = {k: [int(c), float(m)] for k, c, m in state["by_opening"]}
        self.by_material = {k: [int(c), float(m)] for k, c, m in state["by_material"]}
        t, m = state["last_frame"]
        self._last_frame = (float(t), float(m))
        self.ledger.load_state_dict(state["ledger"])

    def state_arrays(self) -> dict[str, np.ndarray]:
        # one row per step that removed something: binary, not JSON
        return {"events": np.array(self.events, dtype=np.float64).reshape(-1, 2)}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        if "events" in arrays:
            self.events = [(float(t), float(m)) for t, m in arrays["events"]]

    def before_step(self, sim: Any) -> None:
        c = self.config
        wall = self.wall
        if c.open is not None:
            on = c.open.fires_sim(sim)
            closing = [k for k in self.indices if wall.is_open[k] and not on]
            if closing:
                self._cut(sim, closing)
            changed = False
            for k in self.indices:
                changed |= bool(wall.is_open[k]) != on
                wall.is_open[k] = 1 if on else 0
            if changed:
                geometry_changed(sim)
        st = sim.state
        if st.n == 0:
            return
        mask = np.empty(st.n, dtype=np.bool_)
        if mark_outflow(st.n, st.position, st.radius, wall.plate_point, wall.plate_normal,
                        float(c.drop), mask):
            self._remove(sim, mask)

    def _cut(self, sim: Any, closing: list[int]) -> None:
        st = sim.state
        if st.n == 0:
            return
        d, u, v = self.wall.plane_coordinates(st.position[: st.n])
        straddle = np.abs(d) < st.radius[: st.n]
        mask = np.zeros(st.n, dtype=bool)
        for k in closing:
            mask |= straddle & self.wall.in_opening(u, v, k)
        self._remove(sim, mask)

    def _remove(self, sim: Any, mask: np.ndarray) -> None:
        if not mask.any():
            return
        st = sim.state
        idx = np.flatnonzero(mask)
        _, u, v = self.wall.plane_coordinates(st.position[idx])
        near = self.wall.nearest_opening(u, v)
        mass = st.mass[idx]
        names = sim.materials.names
        for j, m, mat in zip(near, mass, st.material[idx], strict=True):
            if j >= 0:
                rec = self.by_opening[self.wall.opening_names[j]]
                rec[0] += 1
                rec[1] += float(m)
            rec = self.by_material.setdefault(names[int(mat)], [0, 0.0])
            rec[0] += 1
            rec[1] += float(m)
        total = float(mass.sum())
        self.count += len(idx)
        self.mass += total
        self.events.append((float(sim.time), total))
        sim.remove(mask, RemovalReason.OUTLET)

    def mass_rate(self, t0: float, t1: float) -> float:
        """Mean outflow [kg/s] of the removals in [t0, t1)."""
        m = sum(mass for t, mass in self.events if t0 <= t < t1)
        return m / (t1 - t0)

    def after_step(self, sim: Any) -> None:
        if sim.is_frame_step():
            t0, m0 = self._last_frame
            t = float(sim.time)
            rate = (self.mass - m0) / (t - t0) if t > t0 else 0.0
            sim.output.record(sim, self._stream, self.record_values(sim, rate))
            self._last_frame = (t, self.mass)

    def record_values(self, sim: Any, rate: float) -> dict[str, Any]:
        """One record of the outflow stream (totals since the start)."""
        per_material = [self.by_material.get(n, [0, 0.0]) for n in sim.materials.names]
        per_opening = [self.by_opening[n] for n in self.wall.opening_names]
        values = {"count": self.count, "mass": self.mass, "mass_rate": rate,
                  "count_by_material": [int(c) for c, _ in per_material],
                  "mass_by_material": [float(m) for _, m in per_material]}
        if per_opening:
            values["count_by_opening"] = [int(c) for c, _ in per_opening]
            values["mass_by_opening"] = [float(m) for _, m in per_opening]
        return values
