"""A trajectory (or a study's start) as a ParaView time series: ``granflow export vtk``.

Written with meshio (the VTK XML files: ``.vtu``, zlib-compressed binary):

* ``<stem>_particles_<k>.vtu``, one per exported frame: a vertex cell per particle and,
  as point data, ``id``, ``radius`` [m], ``material`` (index; the names are in the
  ``.pvd``'s comment and in ``granflow info``), ``layer``, ``body`` (when the run has
  rigid bodies) and every per-particle variable of the file (``velocity``,
  ``angular_velocity``, registered fields, ``radius_per_frame``, ...), vectors as
  3-component arrays. In ParaView: *Glyph* (sphere, scale array ``radius``, scale factor
  2) or *Point Gaussian* (radius array ``radius``).
* ``<stem>_walls.vtu``: every wall's triangles (see
  :meth:`granflow.interfaces.Wall.surface_mesh`; planes as a patch over the particles),
  cell data ``wall`` (index in the study's ``walls``) and ``material``; when the run moved
  a wall (its pose is in the file), one ``<stem>_walls_<k>.vtu`` per frame instead.
* ``<stem>.pvd``: the collection ParaView opens; each frame's time step holds the
  particle file (part 0) and the walls (part 1). The ``.pvd`` is a ten-line index of
  file names and times, written with the standard library's XML writer.

Given a study file instead of an output, the study is built as ``granflow validate``
builds it (particles inserted, walls made, every check run) and its state at t = 0 is
written the same way, as a single time step: the geometry can be looked at before a run.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granflow.viz.trajectory import Frame, Trajectory, VizError, WallSurface

STUDY_SUFFIXES = (".yaml", ".yml")


@dataclass
class ExportResult:
    pvd: Path
    particle_files: list[Path]
    wall_file: Path | None   # the walls of the first frame (of every frame: static)
    frames: int
    notes: list[str] = field(default_factory=list)


def _meshio() -> Any:
    import meshio

    return meshio


def particle_arrays(traj: Trajectory, frame: Frame) -> dict[str, np.ndarray]:
    """The point data of one frame's particles: id, radius, material, layer, body and
    every per-particle variable of the file (vectors (n, 3))."""
    data: dict[str, np.ndarray] = {
        "id": frame.ids.astype(np.int64),
        "radius": frame.radius.astype(np.float64),
        "material": frame.material.astype(np.int32),
        "layer": traj.quantity(frame, "layer").astype(np.int32),
    }
    if "particle_body" in traj.variables:
        data["body"] = traj.quantity(frame, "body").astype(np.int64)
    for name in traj.variables:
        if name in ("position", "material", "radius", "particle_body"):
            continue
        values = np.asarray(traj.read_rows(name, frame.index, frame.ids))
        data[name] = values.astype(np.float64 if values.dtype.kind == "f" else np.int64)
    return data


def write_particles(path: Path, traj: Trajectory, frame: Frame) -> None:
    meshio = _meshio()
    n = frame.n
    mesh = meshio.Mesh(np.ascontiguousarray(frame.position, dtype=np.float64),
                       [("vertex", np.arange(n, dtype=np.int64).reshape(n, 1))],
                       point_data=particle_arrays(traj, frame))
    # a frame without particles (all gone through an outlet): an empty grid, written
    # uncompressed because meshio's compressed writer leaves no block for empty arrays
    mesh.write(path, file_format="vtu", **({} if n else {"compression": None}))


def write_walls(path: Path, surfaces: list[WallSurface], material_names: list[str]) -> None:
    """Every wall's triangles in one file, with the wall and material index per cell."""
    meshio = _meshio()
    points, triangles, wall, material = [], [], [], []
    offset = 0
    for s in surfaces:
        points.append(s.vertices)
        triangles.append(s.triangles + offset)
        offset += len(s.vertices)
        wall.append(np.full(len(s.triangles), s.index, dtype=np.int32))
        m = material_names.index(s.material) if s.material in material_names else -1
        material.append(np.full(len(s.triangles), m, dtype=np.int32))
    mesh = meshio.Mesh(np.concatenate(points), [("triangle", np.concatenate(triangles))],
                       cell_data={"wall": [np.concatenate(wall)],
                                  "material": [np.concatenate(material)]})
    mesh.write(path, file_format="vtu")


def write_pvd(path: Path, steps: list[tuple[float, list[Path]]], comment: str) -> None:
    """The ParaView collection: per time step, its files as parts 0, 1, ..."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    root.append(ET.Comment(f" {comment} "))
    collection = ET.SubElement(root, "Collection")
    for time, files in steps:
        for part, f in enumerate(files):
            ET.SubElement(collection, "DataSet", timestep=repr(float(time)), group="",
                          part=str(part), file=f.name)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def export_trajectory(path: str | Path, out_dir: str | Path | None = None, every: int = 1,
                      stem: str | None = None,
                      study_dir: str | Path | None = None) -> ExportResult:
    """Every ``every``-th frame of the output ``path`` (and its last) as a ParaView time
    series in ``out_dir`` (default: ``<stem>_vtk`` beside the output); ``study_dir``:
    where the study's relative paths (STL files) start (default: the output's folder)."""
    path = Path(path)
    if every < 1:
        raise VizError(f"every {every!r} is not valid: give a whole number of frames >= 1")
    stem = stem or path.stem
    out = Path(out_dir) if out_dir is not None else path.with_name(f"{stem}_vtk")
    out.mkdir(parents=True, exist_ok=True)
    with Trajectory(path, study_dir) as traj:
        if not traj.frames.size:
            raise VizError(f"{path}: the file holds no complete frame")
        chosen = list(traj.frames[::every])
        if chosen[-1] != traj.frames[-1]:
            chosen.append(traj.frames[-1])
        moving = traj.walls_move()  # then each frame has its own walls file
        surfaces = traj.walls(int(chosen[0]))
        wall_file = out / f"{stem}_walls.vtu" if surfaces else None
        if wall_file is not None and not moving:
            write_walls(wall_file, surfaces, traj.material_names)
        files, steps = [], []
        for k, t in enumerate(chosen):
            frame = traj.frame(int(t))
            target = out / f"{stem}_particles_{k:05d}.vtu"
            write_particles(target, traj, frame)
            files.append(target)
            walls_now = wall_file
            if wall_file is not None and moving:
                walls_now = out / f"{stem}_walls_{k:05d}.vtu"
                write_walls(walls_now, traj.walls(int(t)), traj.material_names)
            steps.append((frame.time, [target] + ([walls_now] if walls_now else [])))
        materials = ", ".join(f"{i}={m}" for i, m in enumerate(traj.material_names))
        pvd = out / f"{stem}.pvd"
        write_pvd(pvd, steps, f"granflow {stem}: material {materials}")
        notes = list(dict.fromkeys(traj.notes))
        moved = traj.moved_walls()
        if moved:
            notes.append(f"walls {', '.join(moved)} are moved during the run; the trajectory "
                         f"records no pose for them, so they are written where they start")
    return ExportResult(pvd, files, wall_file, len(chosen), notes)


def export_study(study: str | Path, out_dir: str | Path | None = None,
                 overrides: list[str] | None = None) -> ExportResult:
    """The walls and the initial particles of a study, built as ``granflow validate``
    builds it, as a one-step ParaView series (default folder: ``<stem>_vtk`` beside
    the study). Raises :class:`granflow.io.study.StudyError` for a study in error."""
    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    study = Path(study)
    loaded = load_study(study, overrides or [])
    out = Path(out_dir) if out_dir is not None else study.with_name(f"{study.stem}_vtk")
    with tempfile.TemporaryDirectory() as tmp:
        start = Path(tmp) / f"{study.stem}.nc"
        sim = Simulation.from_study(loaded, output_path=start)
        try:
            sim.output.open(sim)  # writes frame 0: the state before the first step
        finally:
            sim.close()
        # the study's own directory holds the STL files its mesh walls name
        return export_trajectory(start, out, stem=study.stem, study_dir=loaded.directory)
