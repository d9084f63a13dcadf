"""A self-contained HTML page that plays a trajectory in 3-D: ``granflow view OUT.nc``.

The page holds plotly.js itself (the copy the plotly package ships) and the frames as
base64 float32 arrays, so it works offline, from a file, in any browser with WebGL. A
slider and a play button step through the frames; a menu colours the particles by any
per-particle quantity of the file (:meth:`granflow.viz.trajectory.Trajectory.colour_names`:
material, layer, speed, velocity components, body, fields), on one colour scale over all
frames so that colours compare between frames. The walls are drawn as translucent
surfaces (:meth:`granflow.interfaces.Wall.surface_mesh`). Markers are scaled to the
particle diameters at the default zoom (plotly draws markers in screen pixels, so they
do not grow when zooming in).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from granflow.viz.plot import CATEGORICAL
from granflow.viz.trajectory import Trajectory, VizError

#: qualitative colours of categorical quantities (matplotlib's tab10)
QUALITATIVE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
               "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
WALL_COLOUR = "#9aa0a6"


def _b64(values: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f4").tobytes()).decode()


def _quantity_style(traj: Trajectory, name: str, lo: float, hi: float) -> dict[str, Any]:
    units, long_name = traj.describe_quantity(name)
    label = f"{name} [{units}]" if units not in ("", "1") else name
    if name in CATEGORICAL:
        lo_i, hi_i = int(np.floor(lo)), int(np.ceil(hi))
        n = max(hi_i - lo_i + 1, 1)
        scale = []
        for k in range(n):  # a step per category
            c = QUALITATIVE[k % len(QUALITATIVE)]
            scale += [[k / n, c], [(k + 1) / n, c]]
        labels = traj.categories(name)
        ticks = list(range(lo_i, hi_i + 1))
        text = [labels[v] if labels and 0 <= v < len(labels) else str(v) for v in ticks]
        if n > 12:  # too many to name each
            ticks, text = None, None
        return {"label": label, "long_name": long_name, "colorscale": scale,
                "cmin": lo_i - 0.5, "cmax": hi_i + 0.5, "tickvals": ticks, "ticktext": text}
    if not hi > lo:
        lo, hi = lo - 0.5, hi + 0.5
    return {"label": label, "long_name": long_name, "colorscale": "Viridis",
            "cmin": lo, "cmax": hi, "tickvals": None, "ticktext": None}


def viewer_data(traj: Trajectory, every: int = 1, colour: str = "material") -> dict[str, Any]:
    """What the page plays: frames (time, positions, radii, each quantity's values),
    the walls' triangles and each quantity's colour scale."""
    if every < 1:
        raise VizError(f"every {every!r} is not valid: give a whole number of frames >= 1")
    traj.check_quantity(colour)
    if not traj.frames.size:
        raise VizError(f"{traj.path}: the file holds no complete frame")
    names = traj.colour_names()
    chosen = list(traj.frames[::every])
    if chosen[-1] != traj.frames[-1]:
        chosen.append(traj.frames[-1])
    frames, lo, hi = [], dict.fromkeys(names, np.inf), dict.fromkeys(names, -np.inf)
    moving = traj.walls_move()
    for t in chosen:
        f = traj.frame(int(t), names)
        values = {}
        for name in names:
            v = f.values[name].astype(np.float64)
            finite = v[np.isfinite(v)]
            if finite.size:
                lo[name] = min(lo[name], float(finite.min()))
                hi[name] = max(hi[name], float(finite.max()))
            values[name] = _b64(v)
        entry = {"t": f.time, "step": f.step, "n": f.n, "id": _b64(f.ids),
                 "x": _b64(f.position[:, 0]), "y": _b64(f.position[:, 1]),
                 "z": _b64(f.position[:, 2]), "r": _b64(f.radius), "values": values}
        if moving:  # the walls' vertices of this frame (the triangles do not change)
            entry["walls"] = [{"x": _b64(s.vertices[:, 0]), "y": _b64(s.vertices[:, 1]),
                               "z": _b64(s.vertices[:, 2])} for s in traj.walls(int(t))]
        frames.append(entry)
    walls = [{"name": s.name, "x": _b64(s.vertices[:, 0]), "y": _b64(s.vertices[:, 1]),
              "z": _b64(s.vertices[:, 2]), "i": s.triangles[:, 0].tolist(),
              "j": s.triangles[:, 1].tolist(), "k": s.triangles[:, 2].tolist()}
             for s in traj.walls(int(chosen[0]))]
    dlo, dhi = traj.domain()
    quantities = {n: _quantity_style(traj, n, lo[n] if np.isfinite(lo[n]) else 0.0,
                                     hi[n] if np.isfinite(hi[n]) else 1.0) for n in names}
    return {"title": f"{traj.ds.getncattr('study_name')} ({traj.path.name})",
            "frames": frames, "walls": walls, "quantities": quantities, "order": names,
            "colour": colour, "span": float((dhi - dlo).max()), "wall_colour": WALL_COLOUR}


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>granflow: {title}</title>
<style>
  body {{ margin: 0; font: 14px sans-serif; background: #fff; }}
  #bar {{ display: flex; gap: 0.8em; align-items: center; padding: 6px 10px; }}
  #frame {{ flex: 1; }}
  #plot {{ width: 100vw; height: calc(100vh - 44px); }}
</style>
<script>{plotly}</script>
</head>
<body>
<div id="bar">
  <button id="play" type="button">Play</button>
  <input id="frame" type="range" min="0" value="0" step="1">
  <span id="label"></span>
  <label>colour by <select id="colour"></select></label>
</div>
<div id="plot"></div>
<script id="granflow-data" type="application/json">{data}</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("granflow-data").textContent);
function f32(text) {{
  const bin = atob(text), bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Float32Array(bytes.buffer);
}}
for (const f of D.frames) {{
  for (const c of ["id", "x", "y", "z", "r"]) f[c] = f32(f[c]);
  for (const q of D.order) f.values[q] = f32(f.values[q]);
  for (const w of f.walls || []) for (const c of ["x", "y", "z"]) w[c] = f32(w[c]);
}}
for (const w of D.walls) for (const c of ["x", "y", "z"]) w[c] = f32(w[c]);
const plot = document.getElementById("plot");
const slider = document.getElementById("frame");
const menu = document.getElementById("colour");
const label = document.getElementById("label");
slider.max = D.frames.length - 1;
for (const q of D.order) menu.add(new Option(D.quantities[q].label, q));
menu.value = D.colour;
let current = D.frames.length - 1, timer = null;
slider.value = current;
const walls = D.walls.map(w => ({{type: "mesh3d", x: w.x, y: w.y, z: w.z, i: w.i, j: w.j,
  k: w.k, color: D.wall_colour, opacity: 0.18, name: w.name, hoverinfo: "name",
  flatshading: true, showscale: false}}));
function markerSizes(r) {{
  // diameters in screen pixels at the default zoom: the scene spans ~60 % of the width
  const perMetre = 0.6 * Math.min(plot.clientWidth, plot.clientHeight) / D.span;
  return Array.from(r, v => Math.max(2, 2 * v * perMetre));
}}
function draw() {{
  const f = D.frames[current], name = menu.value, q = D.quantities[name];
  const particles = {{type: "scatter3d", mode: "markers", name: "particles",
    x: f.x, y: f.y, z: f.z, customdata: Array.from(f.id), text: Array.from(f.values[name]),
    hovertemplate: "id %{{customdata}}<br>" + name + " %{{text:.4g}}<extra></extra>",
    marker: {{size: markerSizes(f.r), sizemode: "diameter", color: f.values[name],
      colorscale: q.colorscale, cmin: q.cmin, cmax: q.cmax, opacity: 1,
      line: {{width: 0}}, showscale: true,
      colorbar: {{title: {{text: q.label}}, tickvals: q.tickvals, ticktext: q.ticktext}}}}}};
  const layout = {{title: {{text: D.title, font: {{size: 14}}}}, uirevision: "keep",
    height: plot.clientHeight,
    margin: {{l: 0, r: 0, t: 32, b: 0}}, showlegend: false,
    scene: {{aspectmode: "data", camera: {{eye: {{x: 1.9, y: 1.9, z: 1.0}}}},
      xaxis: {{title: {{text: "x [m]"}}}},
      yaxis: {{title: {{text: "y [m]"}}}}, zaxis: {{title: {{text: "z [m]"}}}}}}}};
  // moved walls: this frame's vertices on the same triangles
  const shown = f.walls ? walls.map((w, n) => Object.assign({{}}, w, f.walls[n])) : walls;
  Plotly.react(plot, shown.concat([particles]), layout, {{responsive: true}});
  label.textContent = "t = " + f.t.toPrecision(4) + " s (frame " + (current + 1) + " of " +
    D.frames.length + ", " + f.n + " particles)";
}}
slider.addEventListener("input", () => {{ current = Number(slider.value); draw(); }});
menu.addEventListener("change", draw);
document.getElementById("play").addEventListener("click", ev => {{
  if (timer) {{ clearInterval(timer); timer = null; ev.target.textContent = "Play"; return; }}
  ev.target.textContent = "Pause";
  if (current === D.frames.length - 1) current = 0;
  timer = setInterval(() => {{
    current = (current + 1) % D.frames.length; slider.value = current; draw();
  }}, 150);
}});
draw();
</script>
</body>
</html>
"""


def write_viewer(path: str | Path, output: str | Path | None = None, every: int = 1,
                 colour: str = "material") -> tuple[Path, list[str]]:
    """Write the viewer page of the trajectory ``path`` (default: ``<stem>.html`` beside
    it); the page's path and notes (walls left out or drawn at their start)."""
    from plotly.offline import get_plotlyjs

    path = Path(path)
    target = Path(output) if output is not None else path.with_suffix(".html")
    with Trajectory(path) as traj:
        data = viewer_data(traj, every, colour)
        notes = list(dict.fromkeys(traj.notes))
        moved = traj.moved_walls()
        if moved:
            notes.append(f"walls {', '.join(moved)} are moved during the run; the trajectory "
                         f"records no pose for them, so the page draws them where they start")
    # "</" would end the script element early; JSON allows the escaped form
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(_PAGE.format(title=html.escape(data["title"]), plotly=get_plotlyjs(),
                                   data=text), encoding="utf-8")
    return target, notes
