"""The interactive viewer: one self-contained HTML page of a result's boxes (plotly, offline).

The page holds plotly's JavaScript and the boxes' bounds on every variable; its script draws
each class as a 3-D mesh of cuboids on the three chosen axes, with a checkbox per class and a
box's intervals, tests, candidates, confirmed classes and witness in its hover text.
"""

from __future__ import annotations

import html
import json
from functools import cache

from solver.export import variable_names
from solver.legend import class_label
from solver.palette import box_category, category_name, category_order

DIGITS = 6  # decimals of the drawn bounds: far below a pixel, and a smaller page

SCRIPT = """
const D = JSON.parse(document.getElementById("singmap-data").textContent);
const CUBE = [[0,1,3],[0,3,2],[4,5,7],[4,7,6],[0,1,5],[0,5,4],[2,3,7],[2,7,6],
              [0,2,6],[0,6,4],[1,3,7],[1,7,5]];
const hidden = new Set();
function axes() { return ["x", "y", "z"].map(a => document.getElementById("axis-" + a).value); }
function mesh(group, chosen) {
  const cols = chosen.map(name => D.variables.indexOf(name));
  const t = {type: "mesh3d", name: group.label + ": " + group.boxes.length, x: [], y: [], z: [],
             i: [], j: [], k: [], text: [], hoverinfo: "text", color: group.colour,
             opacity: group.confirmed ? 1.0 : 0.45, flatshading: true, showlegend: true,
             meta: group.label};
  group.boxes.forEach(b => {
    const base = t.x.length;
    for (let c = 0; c < 8; c++) {
      const corner = [c >> 2 & 1, c >> 1 & 1, c & 1];
      ["x", "y", "z"].forEach((a, d) => t[a].push(corner[d] ? D.hi[b][cols[d]] : D.lo[b][cols[d]]));
      t.text.push(D.text[b]);
    }
    CUBE.forEach(f => { t.i.push(base + f[0]); t.j.push(base + f[1]); t.k.push(base + f[2]); });
  });
  return t;
}
function draw() {
  const chosen = axes();
  const traces = D.groups.filter(g => !hidden.has(g.label)).map(g => mesh(g, chosen));
  const title = name => name + (D.angles.includes(name) ? " (rad)" : "");
  Plotly.react("plot", traces, {
    title: {text: D.title}, margin: {l: 0, r: 0, t: 40, b: 0}, legend: {x: 1, y: 1},
    scene: {xaxis: {title: {text: title(chosen[0])}}, yaxis: {title: {text: title(chosen[1])}},
            zaxis: {title: {text: title(chosen[2])}}, aspectmode: "cube"}
  }, {responsive: true});
}
function controls() {
  ["x", "y", "z"].forEach((a, d) => {
    const select = document.getElementById("axis-" + a);
    D.variables.forEach(name => select.add(new Option(name, name, false, name === D.axes[d])));
    select.addEventListener("change", draw);
  });
  const box = document.getElementById("classes");
  D.groups.forEach(g => {
    const label = document.createElement("label");
    const check = document.createElement("input");
    check.type = "checkbox"; check.checked = true; check.dataset.group = g.label;
    check.addEventListener("change", () => {
      if (check.checked) { hidden.delete(g.label); } else { hidden.add(g.label); }
      draw();
    });
    const swatch = document.createElement("span");
    swatch.className = "swatch"; swatch.style.background = g.colour;
    label.append(check, swatch, " " + g.label + " (" + g.boxes.length + ")");
    box.append(label);
  });
}
controls();
draw();
"""

STYLE = """
body { font: 14px sans-serif; margin: 0; display: flex; height: 100vh; }
#side { width: 19em; padding: 0.8em; overflow-y: auto; border-right: 1px solid #ccc; }
#side label { display: block; margin: 0.2em 0; }
#plot { flex: 1; }
.warning { color: #a00; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; border: 1px solid #555; }
dt { font-weight: bold; } dd { margin: 0 0 0.4em 0.5em; }
"""


@cache
def plotly_js() -> str:
    """plotly's JavaScript bundle, embedded so the page opens with no network."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def hover_text(record: dict, mechanism: dict) -> str:
    """A box's hover text: system, intervals, tests, candidates, confirmed, first witness."""
    angles = {var["name"] for var in mechanism["variables"] if var["kind"] == "angle"}
    lines = [f"<b>{record['source']}</b>"]
    for name, (lo, hi) in record["intervals"].items():
        lines.append(f"{name}: [{lo:.4f}, {hi:.4f}]" + (" rad" if name in angles else ""))
    if "candidates" in record:
        lines.append("tests: " + " ".join(f"{t} {o}" for t, o in record["tests"].items()))
        for key in ("candidates", "confirmed"):
            lines.append(f"{key}: " + (" ".join(map(class_label, record[key])) or "none"))
    for witness in record.get("witnesses", ())[:1]:
        values = ", ".join(f"{k}={v:.4f}" for k, v in witness.get("values", {}).items())
        lines.append(f"witness {class_label(witness['class'])}: {values}")
    return "<br>".join(lines)


def page_data(document: dict, boxes: list[dict]) -> dict:
    """What the page's script draws: variables, bounds, hover texts and the class groups."""
    mechanism = document["mechanism"]
    names = variable_names(mechanism)
    groups: dict[tuple[str, str, bool], list[int]] = {}
    lo, hi, text = [], [], []
    for k, record in enumerate(boxes):
        ranges = {**record["intervals"], **record["cs"]}
        lo.append([round(ranges[n][0], DIGITS) for n in names])
        hi.append([round(ranges[n][1], DIGITS) for n in names])
        text.append(hover_text(record, mechanism))
        groups.setdefault(box_category(record), []).append(k)
    return {
        "title": f"{mechanism['name']}: {len(boxes)} boxes, sigma {document['sigma']}",
        "variables": names,
        "angles": [var["name"] for var in mechanism["variables"] if var["kind"] == "angle"],
        "axes": (names * 3)[:3],
        "lo": lo,
        "hi": hi,
        "text": text,
        "groups": [{"label": category_name(category), "colour": category[1],
                    "confirmed": category[2], "boxes": members}
                   for category, members in
                   sorted(groups.items(), key=lambda item: category_order(item[0]))],
    }


def page(document: dict, boxes: list[dict]) -> str:
    """The HTML page of ``boxes`` of a result ``document`` (its mechanism, sigma, legend)."""
    data = json.dumps(page_data(document, boxes)).replace("</", "<\\/")
    types = "".join(f"<dt>{html.escape(t)}</dt><dd>{html.escape(m)}</dd>"
                    for t, m in document["legend"]["types"].items())
    warnings = "".join(f"<p class='warning'>warning: {html.escape(w['message'])}</p>"
                       for w in document.get("warnings", ()))
    title = html.escape(document["mechanism"]["name"])
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>singmap: {title}</title>
<style>{STYLE}</style><script>{plotly_js()}</script></head>
<body><div id="side"><h3>{title}</h3>{warnings}
<p>axes: <select id="axis-x"></select> <select id="axis-y"></select>
<select id="axis-z"></select></p>
<h4>classes</h4><div id="classes"></div>
<h4>types</h4><dl>{types}</dl></div>
<div id="plot"></div>
<script type="application/json" id="singmap-data">{data}</script>
<script>{SCRIPT}</script></body></html>
"""
