"""Helpers shared by the benchmark scripts: memory, child processes, tables."""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
#: the peer benchmark folder beside the repository (``../shared/peers`` from its root)
DEFAULT_PEERS = REPO.parent / "shared" / "peers"


# ----------------------------------------------------------------------------- memory

def _status_kb(field: str) -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return float("nan")


def rss_mb() -> float:
    """Resident set size of this process now [MB] (Linux; NaN elsewhere)."""
    return _status_kb("VmRSS") / 1024.0


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far [MB]."""
    hwm = _status_kb("VmHWM")
    if hwm == hwm:
        return hwm / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def array_bytes(root: Any, max_depth: int = 5) -> int:
    """Bytes of the distinct numpy buffers reachable from ``root`` through attributes,
    lists, tuples and dicts (each buffer counted once, by its base array)."""
    seen_obj: set[int] = set()
    seen_buf: set[int] = set()
    total = 0
    stack = [(root, 0)]
    while stack:
        obj, depth = stack.pop()
        if isinstance(obj, np.ndarray):
            base = obj
            while isinstance(base.base, np.ndarray):
                base = base.base
            if id(base) not in seen_buf:
                seen_buf.add(id(base))
                total += base.nbytes
            continue
        if id(obj) in seen_obj or depth > max_depth:
            continue
        seen_obj.add(id(obj))
        if isinstance(obj, dict):
            stack.extend((v, depth + 1) for v in obj.values())
        elif isinstance(obj, (list, tuple)):
            stack.extend((v, depth + 1) for v in obj)
        elif hasattr(obj, "__dict__") and not isinstance(obj, type):
            mod = type(obj).__module__ or ""
            if mod.startswith("granflow") or obj is root:
                stack.extend((v, depth + 1) for v in vars(obj).values())
    return total


# ----------------------------------------------------------------------------- processes

#: a small process that starts the command and reports its peak RSS. A child forked
#: straight from this (large) Python process would report the parent's RSS as its own peak
#: (Linux keeps the high-water mark of the memory it had before exec), so the command is
#: started from a fresh, small interpreter instead.
_LAUNCHER = """
import json, os, sys
pid = os.fork()
if pid == 0:
    os.execvp(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as f:
    json.dump({"status": os.waitstatus_to_exitcode(status), "maxrss_kb": usage.ru_maxrss,
               "cpu_seconds": usage.ru_utime + usage.ru_stime}, f)
sys.exit(0)
"""


def run_measured(cmd: list[str], cwd: Path, log: Path,
                 env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``cmd`` with stdout and stderr to ``log``; wall seconds, exit status, CPU
    seconds (user + system) of the command and its waited-for descendants, and their peak
    RSS [MB] (the largest one; for ``mpirun`` the largest rank)."""
    usage_file = Path(str(log) + ".rusage.json")
    t0 = time.perf_counter()
    with open(log, "w") as out:
        subprocess.run([sys.executable, "-c", _LAUNCHER, str(usage_file), *cmd], cwd=cwd,
                       stdout=out, stderr=subprocess.STDOUT, env=env, check=False)
    wall = time.perf_counter() - t0
    try:
        usage = json.loads(usage_file.read_text())
    except (OSError, ValueError):
        usage = {"status": -1, "maxrss_kb": float("nan"), "cpu_seconds": float("nan")}
    return {"returncode": usage["status"], "wall_seconds": wall,
            "cpu_seconds": usage["cpu_seconds"],
            "peak_rss_mb": usage["maxrss_kb"] / 1024.0, "log": str(log)}


LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
MEMORY_RE = re.compile(r"Memory usage per processor = ([0-9.eE+-]+) Mbytes")


def parse_liggghts(text: str) -> dict[str, Any]:
    """The "Loop time" lines (seconds, processes, steps, atoms) and memory lines."""
    loops = [{"seconds": float(m[0]), "procs": int(m[1]), "steps": int(m[2]),
              "atoms": int(m[3])} for m in LOOP_RE.findall(text)]
    memory = [float(m) for m in MEMORY_RE.findall(text)]
    return {"loops": loops, "memory_mb_per_proc": memory}


def read_lammps_dump(path: Path) -> dict[str, np.ndarray]:
    """Columns of a single-frame LAMMPS/LIGGGHTS custom dump, sorted by id."""
    with open(path) as f:
        lines = f.readlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    names = lines[head].split()[2:]
    data = np.loadtxt(lines[head + 1:], ndmin=2)
    cols = {name: data[:, k] for k, name in enumerate(names)}
    if "id" in cols:
        order = np.argsort(cols["id"])
        cols = {k: v[order] for k, v in cols.items()}
    return cols


# ----------------------------------------------------------------------------- tables

def table(rows: list[list[str]]) -> str:
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    try:
        if v != v:  # NaN
            return "-"
    except TypeError:
        return str(v)
    return format(v, spec)


def whole_number(text: str, minimum: int) -> int:
    """``text`` as a whole number >= ``minimum``, else argparse's error naming the value."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{value} is not a whole number >= {minimum}")
    return value


def at_least_one(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    return whole_number(text, 1)


def at_least_zero(text: str) -> int:
    """An argparse type: a whole number >= 0."""
    return whole_number(text, 0)
