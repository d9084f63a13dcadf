"""Restart files: everything the time loop needs to continue bit for bit.

A checkpoint is written beside the output (atomically: a temporary file renamed over the
old one) after a frame once ``output.checkpoint_interval`` seconds have passed, and when a
run is interrupted (Ctrl-C, SIGTERM), so a resumed run continues from where it stopped and
gives the same result as an uninterrupted one. It records how many frames and stream
records the output had, and the resumed run cuts the file back to them.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from granflow.engine.forces import wall_candidates


def _state_fields(st: Any) -> list[str]:
    """The particle fields a checkpoint keeps: the kernel's and the registered ones that
    asked for it."""
    return [name for name, f in st.fields.items() if f.checkpoint]


def study_hash(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def save_checkpoint(sim: Any, path: Path) -> None:
    st = sim.state
    nl = sim.neighbours
    data: dict[str, Any] = {
        "study_hash": np.array(study_hash(sim.loaded.text)),
        "scalars": np.array([sim.time, sim.step_count, sim.output.frames_written,
                             sim.energy_reference, sim.energy_injected, st.n, st.next_id,
                             nl.builds, float(nl.needs_build), sim.dt]),
        "last_stats": sim.last_stats,
        "nl_row_start": nl.row_start,
        "nl_col": nl.col,
        "pair_fn": sim.pair_fn,
        "pair_kn": sim.pair_kn,
        "wall_force": sim.wall_force,
        "wall_motion": np.array([w.motion for w in sim.walls]).reshape(len(sim.walls), 9),
    }
    for f in _state_fields(st):
        data[f"state_{f}"] = getattr(st, f)[: st.n]
    data["output"] = np.array(json.dumps(sim.output.resume_state()))
    data["energy_by_source"] = np.array(json.dumps(sim.energy_by_source))
    data["dissipated_by_source"] = np.array(json.dumps(sim.dissipated_by_source))
    for name, hist in nl.history.items():
        data[f"nl_hist_{name}"] = hist
    data["operations"] = np.array(json.dumps(
        [op.state_dict() for op in sim.operations], default=_jsonable))
    data["removed"] = np.array(sim.removed, dtype=np.float64).reshape(-1, 5)
    data["accuracy"] = sim.accuracy.state_vector()
    for prefix, obj in _stateful(sim):
        for key, value in obj.state_arrays().items():
            data[f"{prefix}_{key}"] = value
    if sim.periodic is not None:
        p = sim.periodic
        data.update(pbc_origin=p.origin, pbc_shift=p.shift, pbc_old_sorted=p._old_sorted,
                    pbc_old_order=p._old_order)
    for tag, wh in (("wall", sim.wall_history), ("wall_rolling", sim.wall_rolling_history)):
        data[f"{tag}_keys"] = wh._old_keys
        data[f"{tag}_hist"] = wh._old_hist
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _stateful(sim: Any):
    """Extensions (rigid bodies), bonds, operations, analyses (one that compares a state with
    the one it saw before: entering, leaving) and the gas solver that keep arrays of their
    own."""
    gas = [sim.fluid_solver] if getattr(sim, "fluid_solver", None) is not None else []
    for prefix, objects in (("ext", sim.extensions), ("bond", sim.bonds),
                            ("op", sim.operations), ("an", sim.analyses), ("gas", gas)):
        for i, obj in enumerate(objects):
            if hasattr(obj, "state_arrays"):
                yield f"{prefix}{i}", obj


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot store {type(value).__name__} in a checkpoint")


def load_checkpoint(sim: Any, path: Path) -> None:
    with np.load(path) as z:
        if str(z["study_hash"]) != study_hash(sim.loaded.text):
            raise ValueError(f"checkpoint {str(path)!r} belongs to a different study text "
                             "(the study or its --set overrides changed); run without "
                             "--resume to start afresh")
        s = z["scalars"]
        if float(s[9]) != sim.dt:
            raise ValueError(f"checkpoint {str(path)!r} was written with dt = {s[9]}")
        st = sim.state
        n = int(s[5])
        if n > st.capacity:
            st._allocate(n)
        for f in _state_fields(st):
            if f"state_{f}" not in z.files:
                raise ValueError(f"checkpoint {str(path)!r} has no particle field {f!r} "
                                 "(written by another version or set of plugins)")
            getattr(st, f)[:n] = z[f"state_{f}"]
        st.n = n
        st.next_id = int(s[6])
        sim.time = float(s[0])
        sim.step_count = int(s[1])
        sim.output_resume = json.loads(str(z["output"]))
        sim.energy_by_source = json.loads(str(z["energy_by_source"]))
        if "dissipated_by_source" not in z.files:
            raise ValueError(f"checkpoint {str(path)!r} holds no booked dissipation (written "
                             "by another version): its energy balance would lose what was "
                             "booked before it; run without --resume to start afresh")
        sim.dissipated_by_source = json.loads(str(z["dissipated_by_source"]))
        sim.energy_reference = float(s[3])
        sim.energy_injected = float(s[4])
        sim.last_stats[:] = z["last_stats"]
        nl = sim.neighbours
        nl.row_start = z["nl_row_start"].copy()
        nl.col = z["nl_col"].copy()
        # a new pair list: whatever is cached for the old one (the thread chunks of
        # granflow.contact.parallel) must be rebuilt, or the kernels run on stale chunk rows
        nl.version += 1
        nl.builds = int(s[7])
        nl.needs_build = bool(s[8])
        for name in nl.history:
            nl.history[name] = z[f"nl_hist_{name}"].copy()
        sim.pair_fn = z["pair_fn"].copy()
        sim.pair_kn = z["pair_kn"].copy()
        sim.wall_force[:] = z["wall_force"]
        for w, motion in zip(sim.walls, z["wall_motion"], strict=True):
            w.motion[:] = motion
        for tag, wh in (("wall", sim.wall_history), ("wall_rolling", sim.wall_rolling_history)):
            wh._old_keys = z[f"{tag}_keys"].copy()
            wh._old_hist = z[f"{tag}_hist"].copy()
        for op, state in zip(sim.operations, json.loads(str(z["operations"])), strict=True):
            op.load_state_dict(state)
        for prefix, obj in _stateful(sim):
            head = f"{prefix}_"
            obj.load_state_arrays({k[len(head):]: z[k].copy() for k in z.files
                                   if k.startswith(head)})
        sim.removed = [(float(t), int(i), int(m), float(mass), int(r))
                       for t, i, m, mass, r in z["removed"]]
        if "accuracy" in z.files:
            sim.accuracy.load_state_vector(z["accuracy"])
        if sim.periodic is not None:
            p = sim.periodic
            p.origin = z["pbc_origin"].copy()
            p.shift = z["pbc_shift"].copy()
            p.n_ghosts = len(p.origin)
            p._old_sorted = z["pbc_old_sorted"].copy()
            p._old_order = z["pbc_old_order"].copy()
            p.fill(st)
    # wall candidates are a filter that is valid whenever it is taken (see
    # granflow.engine.forces.wall_candidates), so recomputing them changes no result
    wall_candidates(sim)


def resume(sim: Any) -> bool:
    """Continue ``sim`` from the checkpoint beside its output, if there is one."""
    path = sim.output.checkpoint_path
    if path is None or not path.is_file():
        return False
    load_checkpoint(sim, path)
    sim.output.open(sim, resume=sim.output_resume)
    return True
