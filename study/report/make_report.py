#!/usr/bin/python3
"""The Python half of a study's report (study/include/penumbra/study/report.h).

Usage: make_report.py REPORT_DIR

REPORT_DIR holds data.json (the images the C++ side chose and wrote) and
results.json (the study's results with its tables and claims evaluated). This
script draws the plots with matplotlib into REPORT_DIR/plots/ and writes
REPORT_DIR/index.html. The page is self-contained: relative links only, no
network, no external scripts or fonts. Exit status 3 means matplotlib is missing.
"""

import html
import json
import math
import os
import sys

from tiles_report import TilesSection

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover - reported by the C++ side
    sys.stderr.write("make_report.py: matplotlib is not installed for /usr/bin/python3 (python3-matplotlib)\n")
    sys.exit(3)

# Metrics summarised per configuration, in this order.
SUMMARY = [
    ("rmse", "RMSE"),
    ("penumbra_rmse", "penumbra RMSE"),
    ("light_leak", "leak"),
    ("over_darkening", "over-dark"),
    ("artifacts", "artifacts"),
    ("overlap_rmse", "overlap RMSE"),
    ("combined_rmse", "combined RMSE"),
    ("temporal_instability", "temporal instab."),
    ("sample_agreement", "sample agreement"),
    ("shadow_ms", "shadow ms"),
    ("fps", "FPS"),
    ("cpu_use", "CPU use"),
]


def esc(s):
    return html.escape(str(s), quote=True)


def fmt(v, metric=""):
    if v is None:
        return "&ndash;"
    if isinstance(v, str):
        return esc(v)
    if metric in ("artifacts", "artifact_pixels", "pixels") or (float(v).is_integer() and abs(v) >= 100):
        return "%d" % round(v)
    if metric == "sample_agreement":
        return "%.7f" % v
    a = abs(v)
    if a >= 100:
        return "%.0f" % v
    if a >= 10:
        return "%.1f" % v
    if a >= 1:
        return "%.2f" % v
    return "%.4f" % v


def mean(xs):
    xs = [x for x in xs if isinstance(x, (int, float)) and not (isinstance(x, float) and math.isnan(x))]
    return sum(xs) / len(xs) if xs else None


def series_key(row, sweep):
    return (row["algorithm"],) + tuple(row.get(a) for a in sweep)


def series_label(key, sweep):
    parts = [key[0]] + ["%s=%s" % (a, v) for a, v in zip(sweep, key[1:]) if v is not None]
    return " ".join(parts)


def axis_number(value):
    """A sweep value as a number for an x axis: sizes WxH become W*H texels."""
    if value is None:
        return None
    s = str(value)
    if "x" in s:
        try:
            w, h = s.split("x")
            return float(w) * float(h)
        except ValueError:
            return None
    try:
        return float(s)
    except ValueError:
        return None


class Report:
    def __init__(self, root):
        self.root = root
        self.plots = os.path.join(root, "plots")
        os.makedirs(self.plots, exist_ok=True)
        with open(os.path.join(root, "data.json")) as f:
            self.data = json.load(f)
        with open(os.path.join(root, "results.json")) as f:
            self.results = json.load(f)
        self.rows = self.results["rows"]
        self.sweep = self.results["sweep"]
        self.nplots = 0

    def machine(self):
        path = os.path.join(self.root, "..", "machine.json")
        if not os.path.exists(path):
            return None
        with open(path) as f:
            return json.load(f)

    # ---- plots ------------------------------------------------------------------
    def save(self, fig, name):
        path = os.path.join(self.plots, name)
        fig.savefig(path, dpi=90, bbox_inches="tight")
        plt.close(fig)
        self.nplots += 1
        return "plots/" + name

    def scene_rows(self, scene):
        return [r for r in self.rows if r["scene"] == scene]

    def per_series(self, rows, metric):
        out = {}
        for r in rows:
            out.setdefault(series_key(r, self.sweep), []).append(r.get(metric))
        return {k: mean(v) for k, v in out.items()}

    def pareto(self, scene, index):
        rows = self.scene_rows(scene)
        err = self.per_series(rows, "penumbra_rmse")
        ms = self.per_series(rows, "shadow_ms")
        pts = [(ms[k], err[k], k) for k in err if err[k] is not None and ms.get(k) is not None]
        if not pts:
            return None
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for x, y, k in pts:
            ax.scatter([x], [y], s=28)
            ax.annotate(series_label(k, self.sweep), (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        # Pareto front: no other point is both faster and more accurate.
        front = sorted(p for p in pts if not any(q[0] <= p[0] and q[1] <= p[1] and q[:2] != p[:2] for q in pts))
        if front:
            ax.step([p[0] for p in front], [p[1] for p in front], where="post", color="black", lw=1.2,
                    label="Pareto front")
            ax.legend(fontsize=8)
        ax.set_xscale("log")
        ax.set_xlabel("shadow pass, ms (median, per light)")
        ax.set_ylabel("penumbra RMSE")
        ax.set_title("%s: error against time" % scene)
        ax.grid(True, alpha=0.3)
        return self.save(fig, "pareto_%d.png" % index)

    def sweep_plots(self, scene, index):
        out = []
        rows = self.scene_rows(scene)
        for a_i, axis in enumerate(self.sweep):
            with_axis = [r for r in rows if r.get(axis) is not None]
            if not with_axis:
                continue
            fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
            other = [a for a in self.sweep if a != axis]
            lines = {}
            for r in with_axis:
                key = (r["algorithm"],) + tuple(r.get(a) for a in other)
                lines.setdefault(key, {}).setdefault(r[axis], []).append(r)
            numeric = all(axis_number(v) is not None for l in lines.values() for v in l)
            for key, pts in lines.items():
                xs = sorted(pts, key=lambda v: axis_number(v) if numeric else str(v))
                label = " ".join([key[0]] + ["%s=%s" % (a, v) for a, v in zip(other, key[1:]) if v is not None])
                for ax, metric in zip(axes, ("penumbra_rmse", "shadow_ms")):
                    ys = [mean([r.get(metric) for r in pts[x]]) for x in xs]
                    xv = [axis_number(x) for x in xs] if numeric else list(range(len(xs)))
                    ax.plot(xv, ys, marker="o", label=label)
                    if not numeric:
                        ax.set_xticks(range(len(xs)), [str(x) for x in xs], rotation=30)
            for ax, metric in zip(axes, ("penumbra RMSE", "shadow pass, ms")):
                ax.set_xlabel(axis + (" (texels)" if axis in ("map_size", "resolution") else ""))
                ax.set_ylabel(metric)
                ax.grid(True, alpha=0.3)
                if numeric and axis in ("map_size", "resolution", "truth_samples", "tile_size"):
                    ax.set_xscale("log")
            axes[1].set_yscale("log")
            axes[0].legend(fontsize=7)
            fig.suptitle("%s: against %s" % (scene, axis))
            out.append((axis, self.save(fig, "sweep_%d_%d.png" % (index, a_i))))
        return out

    def footprint_plot(self, scene_data, index):
        """The texel-footprint histogram of each configuration's grid row (light 0)."""
        rows = [g for g in scene_data["grid"] if g.get("footprint_histogram")]
        if not rows:
            return None
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        for g in rows:
            h = g["footprint_histogram"]
            counts, edges = h["counts"], h["edges_px"]
            total = float(sum(counts)) or 1.0
            centres = [(edges[b] * edges[b + 1]) ** 0.5 for b in range(len(counts))]
            label = " ".join([g["label"]] + ["%s=%s" % (k, v) for k, v in sorted(g["sweep"].items())])
            ax.plot(centres, [c / total for c in counts], marker=".", label=label)
        ax.axvline(1.0, color="#888", linewidth=0.8)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("texel footprint (pixels per texel side; > 1 undersampled)")
        ax.set_ylabel("fraction of the pixels a map decides")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title("%s: texel footprints, light 0" % scene_data["label"])
        fig.tight_layout()
        return self.save(fig, "footprint_%d.png" % index)

    def temporal_plot(self, scene, index):
        rows = self.scene_rows(scene)
        frames = sorted({r["frame"] for r in rows})
        if len(frames) < 2:
            return None
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        series = {}
        for r in rows:
            series.setdefault(series_key(r, self.sweep), {}).setdefault(r["frame"], []).append(r)
        for key, byframe in series.items():
            fs = sorted(byframe)
            for ax, metric in zip(axes, ("rmse", "temporal_instability")):
                ys = [mean([r.get(metric) for r in byframe[f]]) for f in fs]
                ax.plot(fs, [y if y is not None else float("nan") for y in ys], label=series_label(key, self.sweep))
        axes[0].set_ylabel("RMSE")
        axes[1].set_ylabel("temporal instability")
        for ax in axes:
            ax.set_xlabel("frame")
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.suptitle("%s: error and temporal instability per frame" % scene)
        return self.save(fig, "temporal_%d.png" % index)

    def custom_plot(self, spec, index):
        """One line per configuration; for several scenes (x not 'triangles'), one
        panel per scene so that lines of different scenes never share axes."""
        x, y = spec["x"], spec["y"]
        only = set(spec.get("scenes") or [])
        rows = [r for r in self.rows if not only or r["scene"] in only]
        per_scene = x != "triangles"
        scenes = sorted({r["scene"] for r in rows}) if per_scene else [None]
        ncols = min(2, len(scenes))
        nrows = (len(scenes) + ncols - 1) // ncols
        fig, axes = plt.subplots(nrows, ncols, figsize=(6.4 if ncols == 1 else 11, 4.2 if nrows == 1 else 3.4 * nrows),
                                 squeeze=False)
        other = [a for a in self.sweep if a != x]
        for si, scene in enumerate(scenes):
            ax = axes[si // ncols][si % ncols]
            lines = {}
            for r in rows:
                if scene is not None and r["scene"] != scene:
                    continue
                if x == "frame":
                    xv = r["frame"]
                elif x == "triangles":
                    xv = r.get("triangles")
                else:
                    xv = axis_number(r.get(x))
                if xv is None:
                    continue
                key = (r["algorithm"],) + tuple(r.get(a) for a in other)
                lines.setdefault(key, {}).setdefault(xv, []).append(r.get(y))
            for key, pts in sorted(lines.items(), key=lambda kv: str(kv[0])):
                xs = sorted(pts)
                ys = [mean(pts[v]) for v in xs]
                if all(v is None for v in ys):
                    continue
                ax.plot(xs, [v if v is not None else float("nan") for v in ys], marker="o",
                        label=" ".join(str(k) for k in key if k is not None))
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            if spec.get("log_x"):
                ax.set_xscale("log")
            if spec.get("log_y"):
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
            if scene is not None:
                ax.set_title(scene, fontsize=9)
            if si == 0:
                ax.legend(fontsize=7)
        for si in range(len(scenes), nrows * ncols):
            axes[si // ncols][si % ncols].set_visible(False)
        fig.suptitle(spec["title"])
        fig.tight_layout(rect=(0, 0, 1, 0.95))
        return self.save(fig, "custom_%d.png" % index)

    # ---- HTML -------------------------------------------------------------------
    def summary_table(self, scene):
        rows = self.scene_rows(scene)
        series = {}
        for r in rows:
            series.setdefault(series_key(r, self.sweep), []).append(r)
        present = [(m, t) for m, t in SUMMARY if any(r.get(m) is not None for r in rows)]
        out = ['<table class="data"><tr><th>configuration</th>']
        out += ["<th>%s</th>" % esc(t) for _, t in present]
        out.append("</tr>")
        for key, rs in series.items():
            out.append("<tr><td>%s</td>" % esc(series_label(key, self.sweep)))
            out += ["<td>%s</td>" % fmt(mean([r.get(m) for r in rs]), m) for m, _ in present]
            out.append("</tr>")
        out.append("</table>")
        return "\n".join(out)

    def grid_html(self, s):
        out = ['<table class="grid"><tr><th></th><th>image</th><th>visibility (light 0)</th>'
               '<th>V &minus; V<sub>ref</sub></th><th colspan="3">crop: the penumbra region of largest error '
               '(x %d, y %d, %d px)</th></tr>' % (s["crop"]["x"], s["crop"]["y"], s["crop"]["size"])]
        t = s["truth"]
        out.append('<tr><td class="label">%s</td><td></td><td><img src="%s" alt="truth visibility"></td><td></td>'
                   '<td></td><td><img class="crop" src="%s" alt="truth crop"></td><td></td></tr>'
                   % (esc(t["label"]), esc(t["visibility"]), esc(t["visibility_crop"])))
        for g in s["grid"]:
            cells = ['<td class="label">%s</td>' % esc(g["label"])]
            for k in ("image", "visibility", "error"):
                cells.append('<td>%s</td>' % ('<img src="%s" alt="%s %s">' % (esc(g[k]), esc(g["label"]), k)
                                                if g.get(k) else "&ndash;"))
            for k in ("image_crop", "visibility_crop", "error_crop"):
                cells.append('<td>%s</td>' % ('<img class="crop" src="%s" alt="%s %s">' % (esc(g[k]), esc(g["label"]), k)
                                                if g.get(k) else "&ndash;"))
            out.append("<tr>%s</tr>" % "".join(cells))
        out.append("</table>")
        out.append('<p class="legend"><img src="images/legend.png" alt="error legend"> error scale: &minus;%.1f '
                   '(blue, too dark) to +%.1f (red, too bright); dark grey: no surface.</p>'
                   % (self.data["error_scale"], self.data["error_scale"]))
        return "\n".join(out)

    def aov_html(self, s):
        a = s.get("aovs")
        if not a:
            return "<p>No configuration on this scene exposes AOVs.</p>"
        g = s["grid"][a["row"]]
        out = ["<p>Why the worst configuration fails: <b>%s</b> (penumbra RMSE %s) with its intermediate "
               "buffers (light 0), each mapped from its 1st to 99th percentile onto the inferno colour map; "
               "grey where it does not apply.</p>" % (esc(a["label"]), fmt(a["penumbra_rmse"]))]
        out.append('<table class="grid"><tr><th>error</th>')
        out += ["<th>%s<br><small>%s [%s .. %s]</small></th>" % (esc(v["name"]), esc(v["unit"]), fmt(v["range"][0]),
                                                                  fmt(v["range"][1])) for v in a["list"]]
        out.append("</tr><tr><td>%s</td>" % ('<img src="%s" alt="error">' % esc(g["error"]) if g.get("error") else ""))
        out += ['<td><img src="%s" alt="%s" title="%s"></td>' % (esc(v["image"]), esc(v["name"]), esc(v["description"]))
                for v in a["list"]]
        out.append("</tr><tr><td>%s</td>" % ('<img class="crop" src="%s" alt="error crop">' % esc(g["error_crop"])
                                             if g.get("error_crop") else ""))
        out += ['<td><img class="crop" src="%s" alt="%s crop"></td>' % (esc(v["crop"]), esc(v["name"])) for v in a["list"]]
        out.append("</tr></table>")
        out.append("<ul>" + "".join("<li><b>%s</b>: %s</li>" % (esc(v["name"]), esc(v["description"]))
                                    for v in a["list"]) + "</ul>")
        return "\n".join(out)

    def tables_html(self):
        out = []
        for t in self.results["tables"]:
            out.append('<h3 id="%s">%s</h3>' % (esc(t["id"]), esc(t["title"])))
            out.append('<table class="data"><tr><th rowspan="2">row</th>')
            for m in t["metrics"]:
                out.append('<th colspan="%d">%s</th>' % (len(t["scenes"]), esc(m)))
            has_paper = any(r["paper"] for r in t["rows"])
            if has_paper:
                out.append('<th colspan="%d">%s</th>' % (len(t["scenes"]), esc(t["paper_label"] or "paper")))
            out.append("</tr><tr>")
            blocks = len(t["metrics"]) + (1 if has_paper else 0)
            out += ["<th>%s</th>" % esc(s) for _ in range(blocks) for s in t["scenes"]]
            out.append("</tr>")
            for r in t["rows"]:
                out.append('<tr><td title="%s">%s</td>' % (esc(r["cells"]), esc(r["label"])))
                for m in t["metrics"]:
                    out += ["<td>%s</td>" % fmt(v, m) for v in r["ours"][m]]
                if has_paper:
                    vals = r["paper"] or [None] * len(t["scenes"])
                    out += ['<td class="paper">%s</td>' % fmt(v) for v in vals]
                out.append("</tr>")
            out.append("</table>")
        return "\n".join(out)

    def claims_html(self):
        out = ['<table class="data"><tr><th>claim</th><th>verdict</th><th>the numbers</th></tr>']
        for c in self.results["claims"]:
            cls = {"supported": "ok", "contradicted": "bad"}.get(c["status"], "na")
            lines = []
            for d in c["details"]:
                if "other" in d:
                    lines.append("%s: %s %s = %s vs %s = %s%s" % (
                        esc(d["scene"]), esc(c["metric"]), esc(d["subject"]), fmt(d["value"], c["metric"]),
                        esc(d["other"]), fmt(d["other_value"], c["metric"]),
                        "" if d["holds"] is None else (" &#10003;" if d["holds"] else " &#10007;")))
                else:
                    lines.append("%s: %s %s = %s (%s than %s)%s" % (
                        esc(d["scene"]), esc(c["metric"]), esc(d["subject"]), fmt(d["value"], c["metric"]),
                        esc(c["better"]), fmt(d.get("threshold")),
                        "" if d["holds"] is None else (" &#10003;" if d["holds"] else " &#10007;")))
            rule = "%s %s" % (c["metric"], "lower" if c["better"] == "lower" else "higher")
            if c["kind"] == "compare" and c["factor"] != 1:
                rule += " by a factor %s" % fmt(c["factor"])
            out.append('<tr><td>%s<br><small>%s</small></td><td class="%s">%s</td><td><small>%s</small></td></tr>'
                       % (esc(c["text"]), esc(rule), cls, esc(c["status"]), "<br>".join(lines)))
        out.append("</table>")
        return "\n".join(out)

    def write(self):
        r = self.results
        parts = []
        nav = []
        parts.append("<h1>Study %s</h1>" % esc(r["study"]))
        if r.get("description"):
            parts.append("<p>%s</p>" % esc(r["description"]))
        if r.get("notes"):
            parts.append('<p class="notes">%s</p>' % esc(r["notes"]))
        truth = r["truth"]
        parts.append("<p>Ground truth: %s%s. Penumbra %s (%s), scale %s. Results: "
                     '<a href="../results.csv">results.csv</a>, <a href="../results.json">results.json</a>.</p>'
                     % (esc(truth["algorithm"]), " with N = %d light samples" % truth["samples"]
                        if truth["algorithm"] == "reference" else "", esc(r["penumbra_version"]),
                        esc(r["git_revision"]), fmt(r["scale"])))
        if r["claims"]:
            nav.append('<a href="#claims">claims</a>')
            parts.append('<h2 id="claims">Claims</h2>' + self.claims_html())
        if r["tables"]:
            nav.append('<a href="#tables">tables</a>')
            parts.append('<h2 id="tables">Tables</h2>' + self.tables_html())
        if r["plots"]:
            nav.append('<a href="#plots">plots</a>')
            parts.append('<h2 id="plots">Plots</h2>')
            for i, p in enumerate(r["plots"]):
                parts.append('<figure><img class="plot" src="%s" alt="%s"><figcaption>%s</figcaption></figure>'
                             % (esc(self.custom_plot(p, i)), esc(p["title"]), esc(p["title"])))
        tiles = TilesSection(self, self.machine())
        if tiles.present():
            nav.append('<a href="#tiles">tiles</a>')
            parts.append(tiles.html(plt))
        for i, s in enumerate(self.data["scenes"]):
            sid = "scene%d" % i
            nav.append('<a href="#%s">%s</a>' % (sid, esc(s["label"])))
            parts.append('<h2 id="%s">Scene %s</h2>' % (sid, esc(s["label"])))
            parts.append("<p>%d &times; %d pixels, %d triangles, %d frame(s). Images: frame %d, first value of "
                         "every sweep axis.</p>" % (s["resolution"][0], s["resolution"][1], s["triangles"],
                                                    s["frames"], s["grid"][0]["frame"] if s["grid"] else 0))
            parts.append(self.summary_table(s["label"]))
            parts.append(self.grid_html(s))
            parts.append("<h3>Why it fails</h3>" + self.aov_html(s))
            plots = []
            p = self.pareto(s["label"], i)
            if p:
                plots.append((p, "error against time; the line is the Pareto front"))
            for axis, path in self.sweep_plots(s["label"], i):
                plots.append((path, "penumbra RMSE and time against " + axis))
            fpp = self.footprint_plot(s, i)
            if fpp:
                plots.append((fpp, "texel-footprint histogram of each configuration (images' sweep values)"))
            t = self.temporal_plot(s["label"], i)
            if t:
                plots.append((t, "error and temporal instability per frame"))
            for path, cap in plots:
                parts.append('<figure><img class="plot" src="%s" alt="%s"><figcaption>%s</figcaption></figure>'
                             % (esc(path), esc(cap), esc(cap)))
        style = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1800px; }
nav { position: sticky; top: 0; background: #fff; padding: 0.4em 0; border-bottom: 1px solid #ccc; }
nav a { margin-right: 1em; }
table { border-collapse: collapse; margin: 0.6em 0; }
table.data td, table.data th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; font-size: 0.85em; }
table.data td:first-child { text-align: left; }
table.grid td, table.grid th { padding: 2px; vertical-align: top; font-size: 0.85em; }
table.grid img { width: 240px; image-rendering: auto; border: 1px solid #999; }
table.grid img.crop { width: 120px; image-rendering: pixelated; }
td.label { font-weight: bold; max-width: 9em; word-wrap: break-word; }
td.ok { background: #d8f0d8; } td.bad { background: #f6d5d5; } td.na { background: #eee; }
td.paper { background: #f3f0e6; }
img.plot { max-width: 1000px; }
figure { margin: 0.8em 0; } figcaption { font-size: 0.85em; color: #555; }
p.notes { white-space: pre-wrap; background: #f7f7f7; padding: 0.5em; }
"""
        # The browser test reads the title: every image must have loaded.
        check = """
window.addEventListener('load', function () {
  var imgs = document.images, bad = 0;
  for (var i = 0; i < imgs.length; i++) if (!imgs[i].complete || imgs[i].naturalWidth === 0) bad++;
  document.title = (bad ? 'report BROKEN: ' + bad + ' images missing of ' : 'report ready: ') + imgs.length + ' images';
  // Where the plots are, for the browser test's screenshot check.
  var rects = [], plots = document.querySelectorAll('img.plot');
  for (var k = 0; k < plots.length; k++) {
    var r = plots[k].getBoundingClientRect();
    rects.push([Math.round(r.left + window.scrollX), Math.round(r.top + window.scrollY), Math.round(r.width), Math.round(r.height)]);
  }
  document.body.setAttribute('data-plots', JSON.stringify(rects));
  document.body.setAttribute('data-height', String(document.documentElement.scrollHeight));
});
"""
        page = ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
                "<title>study %s</title><style>%s</style><script>%s</script></head><body>"
                "<nav>%s</nav>%s</body></html>\n" % (esc(r["study"]), style, check, " ".join(nav), "\n".join(parts)))
        with open(os.path.join(self.root, "index.html"), "w") as f:
            f.write(page)


def markdown(rep, machine):
    """summary.md: the claims and tables of the report as Markdown (docs/study-*.md)."""
    r = rep.results
    out = ["# Study `%s`" % r["study"], ""]
    if r.get("description"):
        out += [r["description"][0].upper() + r["description"][1:] + ".", ""]
    out += ["Generated by `penumbra study %s` (revision %s, %s%s); this file is its `report/summary.md`. "
            "Ground truth: %s%s." % (r["study"], r["git_revision"], ("scale %s, " % fmt(r["scale"])) if r["scale"] != 1 else "",
                                      "measured on " + machine if machine else "an unknown machine", r["truth"]["algorithm"],
                                      " with N = %d light samples" % r["truth"]["samples"]
                                      if r["truth"]["algorithm"] == "reference" else ""), ""]
    if r.get("notes"):
        out += [r["notes"], ""]
    if r["claims"]:
        out += ["## Claims", "", "| claim | verdict | the numbers |", "|---|---|---|"]
        for c in r["claims"]:
            nums = []
            for d in c["details"]:
                mark = "" if d["holds"] is None else (" ✓" if d["holds"] else " ✗")
                if "other" in d:
                    nums.append("%s: %s %s vs %s %s%s" % (d["scene"], d["subject"], fmt(d["value"], c["metric"]).replace("&ndash;", "–"),
                                                          d["other"], fmt(d["other_value"], c["metric"]).replace("&ndash;", "–"), mark))
                else:
                    nums.append("%s: %s %s (%s than %s)%s" % (d["scene"], d["subject"], fmt(d["value"], c["metric"]).replace("&ndash;", "–"),
                                                               c["better"], fmt(d.get("threshold")), mark))
            rule = c["metric"] + " " + c["better"] + ((" by %sx" % fmt(c["factor"])) if c["kind"] == "compare" and c["factor"] != 1 else "")
            out.append("| %s (%s) | **%s** | %s |" % (c["text"], rule, c["status"], "; ".join(nums)))
        out.append("")
    for t in r["tables"]:
        out += ["## %s" % t["title"], ""]
        has_paper = any(row["paper"] for row in t["rows"])
        head = ["row"] + ["%s %s" % (m, s) for m in t["metrics"] for s in t["scenes"]]
        if has_paper:
            head += ["%s %s" % (t["paper_label"] or "paper", s) for s in t["scenes"]]
        out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for row in t["rows"]:
            cells = [row["label"]] + [fmt(v, m).replace("&ndash;", "–") for m in t["metrics"] for v in row["ours"][m]]
            if has_paper:
                cells += [fmt(v).replace("&ndash;", "–") for v in (row["paper"] or [None] * len(t["scenes"]))]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out) + "\n"


def main():
    if len(sys.argv) != 2:
        sys.stderr.write("usage: make_report.py REPORT_DIR\n")
        return 2
    rep = Report(sys.argv[1])
    rep.write()
    machine = ""
    mpath = os.path.join(sys.argv[1], "..", "machine.json")
    if os.path.exists(mpath):
        with open(mpath) as f:
            m = json.load(f)
        machine = "%s, %s hardware threads" % (m.get("cpu", "?"), m.get("hardware_threads", "?"))
    with open(os.path.join(sys.argv[1], "summary.md"), "w") as f:
        f.write(markdown(rep, machine))
    return 0


if __name__ == "__main__":
    sys.exit(main())
