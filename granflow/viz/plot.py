"""The common pictures of a run as PNG files (``granflow plot OUT.nc``), with matplotlib.

* **series** ``NAME``: a variable along time, of the frames (``kinetic_energy``,
  ``wall_force``) or of an analysis or operation record stream (``bed_height/bed_height``);
  a variable with more dimensions than time gets one line per entry (walls by name,
  x / y / z, materials), up to :data:`MAX_LINES`.
* **section** ``QUANTITY``: a vertical section of the bed at one frame, the way the
  cold-model studies show a cut through the burden: the particles the plane ``axis = at``
  cuts, each drawn as the circle the plane cuts from it (radius sqrt(r^2 - d^2) at distance
  d), coloured by a per-particle quantity (``material``, ``layer``, ``speed``, ``body``,
  any per-particle field: :meth:`granflow.viz.trajectory.Trajectory.colour_names`); the
  walls are drawn where the plane cuts them.
* **profile** ``NAME``: a quantity against height at one frame: an analysis variable
  per slab (``void_fraction/void_fraction``, one line per material for a variable by
  material) at the slabs' mid-heights, or a per-particle quantity (``velocity_z``)
  averaged over the particles in each of ``bins`` height bins.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from granflow.viz.trajectory import Frame, Trajectory, VizError, WallSurface

#: most lines one series picture draws (a variable per wall and component: 3 per wall)
MAX_LINES = 12
#: categorical quantities, coloured by a qualitative colour map
CATEGORICAL = ("material", "layer", "body")
#: what `granflow plot OUT.nc` draws when asked for nothing in particular
DEFAULT_SERIES = ("kinetic_energy",)
DEFAULT_SECTIONS = ("material",)


@dataclass
class PlotRequest:
    """What to draw: the pictures by kind, the frame and the section plane."""

    series: list[str] = field(default_factory=list)
    sections: list[str] = field(default_factory=list)
    profiles: list[str] = field(default_factory=list)
    time: float | None = None          # [s]; None: the last frame
    axis: str = "y"                    # the section plane is normal to this axis
    at: float | None = None            # [m] where along it; None: the middle of the bed
    bins: int = 20                     # height bins of a per-particle profile

    def __post_init__(self) -> None:
        if self.axis not in ("x", "y"):
            raise VizError(f"section axis {self.axis!r} is not valid: a vertical section is "
                           f"normal to x or y")
        if self.bins < 1:
            raise VizError(f"bins {self.bins!r} is not valid: give a whole number >= 1")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")  # files only, never a window
    import matplotlib.pyplot as plt

    return plt


def _label(long_name: str, units: str, width: int = 48) -> str:
    """``long name [units]``, wrapped to lines of ``width`` characters."""
    text = f"{long_name} [{units}]" if units and units != "1" else long_name
    return textwrap.fill(text, width)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


# ---------------------------------------------------------------------------- series

def _entry_labels(traj: Trajectory, group: Any, dim: str, size: int) -> list[str]:
    if dim == "spatial":
        return ["x", "y", "z"][:size]
    if dim in ("wall", "walls") and len(traj.wall_names) == size:
        return list(traj.wall_names)
    if dim == "material" and len(traj.material_names) == size:
        return list(traj.material_names)
    for var in group.variables.values():  # a label variable along the dimension
        if var.dimensions == (dim,) and var.dtype is str:
            return [str(v) for v in var[:]]
    return [f"{dim} {k}" for k in range(size)]


def series_figure(traj: Trajectory, name: str) -> Any:
    """A variable along time (see the module notes)."""
    group, var = traj.variable(name)
    dims = var.dimensions
    if dims[:1] != ("time",) or "particle" in dims:
        raise VizError(f"{name!r} is not a series (a variable along time without a particle "
                       f"dimension); series: {', '.join(traj.series_names())}")
    time = np.asarray(group.variables["time"][:], dtype=np.float64)
    values = np.asarray(var[:], dtype=np.float64)
    fill = getattr(var, "_FillValue", None)  # the file is read unmasked
    if fill is not None and np.isfinite(fill):
        values = np.where(values == fill, np.nan, values)
    done = np.isfinite(time)
    time, values = time[done], values[done]
    lines = values.reshape(len(time), -1)
    if lines.shape[1] > MAX_LINES:
        hint = (f"; --profile {name} draws it against height at one time"
                if _slab_heights(group, dims[1]) is not None else "")
        raise VizError(f"{name!r} has {lines.shape[1]} values per record ({', '.join(dims[1:])}"
                       f"): more than the {MAX_LINES} lines one picture draws{hint}")
    labels = [""]
    for dim, size in zip(dims[1:], values.shape[1:], strict=True):
        entries = _entry_labels(traj, group, dim, size)
        labels = [f"{a} {b}".strip() for a in labels for b in entries]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    for k in range(lines.shape[1]):
        ax.plot(time, lines[:, k], label=labels[k] or None, lw=1.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(_label(str(getattr(var, "long_name", name)), str(getattr(var, "units", ""))))
    ax.set_title(name)
    if lines.shape[1] > 1:
        ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


# ---------------------------------------------------------------------------- section

def plane_cut(surface: WallSurface, axis: int, at: float) -> np.ndarray:
    """Segments (s, 2, 3) where the plane ``x[axis] = at`` cuts the wall's triangles."""
    tri = surface.vertices[surface.triangles]  # (t, 3, 3)
    d = tri[:, :, axis] - at
    segments = []
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        # vertex a alone on its side: the cut runs between edges a-b and a-c
        alone = (np.sign(d[:, a]) != np.sign(d[:, b])) & (np.sign(d[:, a]) != np.sign(d[:, c]))
        alone &= (d[:, b] != 0) | (d[:, c] != 0)
        if not alone.any():
            continue
        t_, da, db, dc = tri[alone], d[alone, a], d[alone, b], d[alone, c]
        with np.errstate(invalid="ignore", divide="ignore"):
            sab = (da / (da - db))[:, None]
            sac = (da / (da - dc))[:, None]
        p = t_[:, a] + sab * (t_[:, b] - t_[:, a])
        q = t_[:, a] + sac * (t_[:, c] - t_[:, a])
        segments.append(np.stack([p, q], axis=1))
    if not segments:
        return np.zeros((0, 2, 3))
    out = np.concatenate(segments)
    return out[np.isfinite(out).all(axis=(1, 2))]


def section_cut(frame: Frame, axis: int, at: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the particles the plane ``x[axis] = at`` cuts and the radii of the
    circles it cuts from them."""
    d = frame.position[:, axis] - at
    cut = np.abs(d) < frame.radius
    return np.flatnonzero(cut), np.sqrt(frame.radius[cut] ** 2 - d[cut] ** 2)


def _colours(traj: Trajectory, name: str, values: np.ndarray) -> tuple[Any, Any, Any]:
    """(colour map, norm, legend handles or None) for a quantity's values."""
    plt = _pyplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize
    from matplotlib.patches import Patch

    if name in CATEGORICAL:
        labels = traj.categories(name)
        if labels is None:
            present = np.unique(values[np.isfinite(values)]).astype(np.int64)
            labels = {int(v): f"{name} {v}" for v in present}
        else:
            labels = dict(enumerate(labels))
        lo = int(min(labels, default=0))
        hi = int(max(labels, default=0))
        base = plt.get_cmap("tab20" if hi - lo >= 10 else "tab10")
        colours = [base(k % base.N) for k in range(hi - lo + 1)]
        cmap = ListedColormap(colours)
        norm = BoundaryNorm(np.arange(lo - 0.5, hi + 1.5), cmap.N)
        shown = np.unique(values).astype(np.int64)
        handles = [Patch(color=colours[int(v) - lo], label=labels.get(int(v), str(v)))
                   for v in shown][:20]
        return cmap, norm, handles
    finite = values[np.isfinite(values)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if hi == lo:
        lo, hi = lo - 0.5, hi + 0.5
    return plt.get_cmap("viridis"), Normalize(lo, hi), None


def section_figure(traj: Trajectory, colour_by: str, request: PlotRequest) -> Any:
    """The vertical section (see the module notes)."""
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.ticker import MaxNLocator

    traj.check_quantity(colour_by)
    t = traj.frame_index(request.time)
    frame = traj.frame(t, [colour_by])
    axis = "xyz".index(request.axis)
    other = 1 - axis  # the horizontal axis of the picture: x for a y-normal plane
    lo, hi = traj.domain()
    at = 0.5 * (lo[axis] + hi[axis]) if request.at is None else float(request.at)
    rows, cut_radius = section_cut(frame, axis, at)
    values = frame.values[colour_by][rows].astype(np.float64)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 6.4), layout="constrained")
    cmap, norm, handles = _colours(traj, colour_by, frame.values[colour_by].astype(float))
    if len(rows):
        circles = EllipseCollection(
            2 * cut_radius, 2 * cut_radius, np.zeros(len(rows)), units="xy",
            offsets=np.column_stack([frame.position[rows, other], frame.position[rows, 2]]),
            offset_transform=ax.transData, cmap=cmap, norm=norm, edgecolors="none")
        circles.set_array(values)
        ax.add_collection(circles)
    for surface in traj.walls(t):
        seg = plane_cut(surface, axis, at)
        if len(seg):
            ax.add_collection(LineCollection(seg[:, :, [other, 2]], colors="0.25", lw=1.5))
    ax.set_xlim(lo[other], hi[other])
    ax.set_ylim(lo[2], hi[2])
    ax.set_aspect("equal")
    # a narrow column drawn to scale is a narrow axis: as many ticks as labels like
    # "-0.0025" fit side by side (about 0.75 inch each; the axes are ~5.4 inch tall)
    drawn = min(4.6, 5.4 * (hi[other] - lo[other]) / max(hi[2] - lo[2], 1e-300))
    ax.xaxis.set_major_locator(MaxNLocator(nbins=max(1, int(drawn / 0.75))))
    ax.set_xlabel(f"{'xyz'[other]} [m]")
    ax.set_ylabel("z [m]")
    units, long_name = traj.describe_quantity(colour_by)
    ax.set_title(f"section {request.axis} = {at:.4g} m, t = {frame.time:.4g} s\n"
                 f"{len(rows)} particles cut, coloured by {colour_by}", fontsize="medium")
    if handles is not None:
        ax.legend(handles=handles, fontsize="small", loc="upper right", framealpha=0.8)
    elif len(rows):
        fig.colorbar(circles, ax=ax, shrink=0.8, label=_label(long_name, units))
    return fig


# ---------------------------------------------------------------------------- profile

def _slab_heights(group: Any, dim: str) -> tuple[np.ndarray, str] | None:
    """Mid-heights of a stream's slabs (``z_lower`` / ``z_upper``) or another length
    coordinate along ``dim``."""
    along = {n: v for n, v in group.variables.items() if v.dimensions == (dim,)
             and getattr(v, "units", "") == "m"}
    if "z_lower" in along and "z_upper" in along:
        return 0.5 * (np.asarray(along["z_lower"][:]) + np.asarray(along["z_upper"][:])), "z"
    if along:
        name, var = next(iter(along.items()))
        return np.asarray(var[:], dtype=np.float64), name
    return None


def profile_figure(traj: Trajectory, name: str, request: PlotRequest) -> Any:
    """A quantity against height at one frame (see the module notes)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4.8, 5.6), layout="constrained")
    if name in traj.colour_names():
        t = traj.frame_index(request.time)
        frame = traj.frame(t, [name])
        z, v = frame.position[:, 2], frame.values[name].astype(np.float64)
        if frame.n == 0:
            raise VizError(f"frame at t = {frame.time:.6g} s holds no particle")
        edges = np.linspace(z.min(), z.max() + 1e-12 * max(1.0, abs(z.max())),
                            request.bins + 1)
        which = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, request.bins - 1)
        count = np.bincount(which, minlength=request.bins)
        total = np.bincount(which, weights=v, minlength=request.bins)
        keep = count > 0
        mid = 0.5 * (edges[:-1] + edges[1:])
        ax.plot(total[keep] / count[keep], mid[keep], "o-", ms=3)
        units, long_name = traj.describe_quantity(name)
        ax.set_xlabel(_label(f"mean {long_name}", units))
        ax.set_ylabel("z [m]")
        ax.set_title(f"{name}, t = {frame.time:.4g} s ({request.bins} height bins)",
                     fontsize="medium")
    else:
        group, var = traj.variable(name)
        dims = var.dimensions
        if dims[:1] != ("time",) or len(dims) < 2:
            raise VizError(f"{name!r} has no values along a height per record; a profile "
                           f"needs a variable like void_fraction/void_fraction or a "
                           f"per-particle quantity: {', '.join(traj.colour_names())}")
        heights = _slab_heights(group, dims[1])
        if heights is None:
            raise VizError(f"{name!r}: its group has no length coordinate along "
                           f"{dims[1]!r} (z_lower / z_upper) to plot it against")
        z, zname = heights
        gtime = np.asarray(group.variables["time"][:], dtype=np.float64)
        done = np.flatnonzero(np.isfinite(gtime))
        if not done.size:
            raise VizError(f"{name!r}: the group holds no complete record")
        want = traj.times[traj.frame_index(request.time)]
        record = int(done[np.argmin(np.abs(gtime[done] - want))])
        values = np.asarray(var[record], dtype=np.float64)
        lines = values.reshape(len(z), -1)
        labels = (_entry_labels(traj, group, dims[2], lines.shape[1]) if len(dims) > 2
                  else [None])
        if lines.shape[1] > MAX_LINES:
            raise VizError(f"{name!r} has {lines.shape[1]} values per slab: more than the "
                           f"{MAX_LINES} lines one picture draws")
        shown = range(lines.shape[1])
        if len(dims) > 2 and dims[2] == "material":  # not the walls' materials
            shown = [k for k in shown if k in traj.particle_materials()]
        for k in shown:
            ax.plot(lines[:, k], z, "o-", ms=3, label=labels[k] if k < len(labels) else None)
        if len(shown) > 1:
            ax.legend(fontsize="small")
        ax.set_xlabel(_label(str(getattr(var, "long_name", name)),
                             str(getattr(var, "units", ""))))
        ax.set_ylabel(f"{zname} [m]")
        ax.set_title(f"{name}, t = {gtime[record]:.4g} s", fontsize="medium")
    ax.grid(alpha=0.3)
    return fig


# ---------------------------------------------------------------------------- files

def with_defaults(traj: Trajectory, request: PlotRequest) -> PlotRequest:
    """``request`` with what ``granflow plot OUT.nc`` draws when it names no picture:
    the kinetic energy, a section by material, and a profile of the first per-slab
    analysis variable (else the mean vertical velocity against height)."""
    if request.series or request.sections or request.profiles:
        return request
    profile = None
    for name in traj.series_names():
        group, var = traj.variable(name)
        if len(var.dimensions) >= 2 and _slab_heights(group, var.dimensions[1]) is not None:
            profile = name
            break
    return replace(request, series=list(DEFAULT_SERIES), sections=list(DEFAULT_SECTIONS),
                   profiles=[profile or "velocity_z"])


def make_plots(path: str | Path, request: PlotRequest | None = None,
               out_dir: str | Path | None = None, dpi: int = 120) -> tuple[list[Path], list[str]]:
    """Write the pictures ``request`` asks for (see :func:`with_defaults`) as
    ``<stem>_<kind>_<name>.png`` in ``out_dir`` (default: beside the output); the paths
    written and notes (walls left out)."""
    path = Path(path)
    out = Path(out_dir) if out_dir is not None else path.parent
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    plt = _pyplot()
    with Trajectory(path) as traj:
        request = with_defaults(traj, request or PlotRequest())
        jobs = ([("series", n, lambda n=n: series_figure(traj, n)) for n in request.series]
                + [("section", n, lambda n=n: section_figure(traj, n, request))
                   for n in request.sections]
                + [("profile", n, lambda n=n: profile_figure(traj, n, request))
                   for n in request.profiles])
        for kind, name, draw in jobs:
            fig = draw()
            target = out / f"{path.stem}_{kind}_{_safe(name)}.png"
            fig.savefig(target, dpi=dpi)
            plt.close(fig)
            written.append(target)
        notes = list(dict.fromkeys(traj.notes))
        moved = traj.moved_walls() if request.sections else []
        if moved:
            notes.append(f"walls {', '.join(moved)} are moved during the run; the trajectory "
                         f"records no pose for them, so sections draw them where they start")
    return written, notes
