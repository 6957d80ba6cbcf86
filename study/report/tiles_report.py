"""The tile-size section of a study's report, for studies with settings
raster_stats (the built-in `tiles` study): time against the tile per stage, pass
and scene; for each scene and pass the fastest tile and why, in numbers (overlap,
tile buffer against the cache sizes of machine.json, load imbalance); the tiled-GPU
memory model (raster/tiled_gpu.h, docs/tiled-gpu.md) per payload layout; and
llvmpipe's light pass beside ours when the study directory holds llvmpipe.json
(bench_llvmpipe's JSON output from the same session, scripts/tiles-study.sh).
"""

import html
import json
import os

STAGES = [("ms_setup", "setup"), ("ms_binning", "binning"), ("ms_raster", "raster"), ("ms_resolve", "resolve")]
LAYOUTS = [("depth", "depth D32"), ("vsm", "VSM RG32F"), ("vsm_rgba", "VSM RGBA32F"), ("esm", "ESM R32F"),
           ("csm", "CSM 2M=16")]
# bench_llvmpipe's scene indices (bench/bench_scenes.h kCases) -> the tiles study's labels.
LLVMPIPE_SCENES = {0: "bunny", 1: "dragon", 2: "sponza"}


def esc(s):
    return html.escape(str(s), quote=True)


def num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def median(xs):
    xs = sorted(x for x in xs if num(x))
    if not xs:
        return None
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def kib(b):
    if b < 1024:
        return "%d B" % b
    return "%.0f KiB" % (b / 1024.0) if b < 1 << 20 else "%.1f MiB" % (b / 1048576.0)


def cache_sizes(machine):
    """{"L1d": bytes, "L2": bytes, "L3": bytes} from machine.json's sysfs caches."""
    out = {}
    for c in (machine or {}).get("caches", []):
        s = str(c.get("size", "")).strip()
        mult = 1
        if s.endswith("K"):
            mult, s = 1024, s[:-1]
        elif s.endswith("M"):
            mult, s = 1 << 20, s[:-1]
        try:
            b = int(s) * mult
        except ValueError:
            continue
        if c.get("type") == "Instruction":
            continue
        name = "L%s%s" % (c.get("level"), "d" if c.get("type") == "Data" else "")
        out[name] = b
    return out


def tile_key(row):
    w, h = row.get("light.tile_w") or 0, row.get("light.tile_h") or 0
    return (w * h, -w)


def tile_name(row):
    w, h = row.get("light.tile_w"), row.get("light.tile_h")
    return str(w) if w == h else "%dx%d" % (w, h)


class TilesSection:
    def __init__(self, report, machine):
        self.rep = report
        self.rows = [r for r in report.rows if num(r.get("light.ms_raster"))]
        self.machine = machine
        self.caches = cache_sizes(machine)
        self.maps = sorted({r.get("map_size") for r in self.rows if r.get("map_size") is not None},
                           key=lambda v: float(str(v).split("x")[0]))
        self.scenes = []
        for r in self.rows:
            if r["scene"] not in self.scenes:
                self.scenes.append(r["scene"])
        self.tiles = sorted({tile_name(r): tile_key(r) for r in self.rows}.items(), key=lambda kv: kv[1])
        self.tiles = [t for t, _ in self.tiles]
        self.llvmpipe = None
        path = os.path.join(report.root, "..", "llvmpipe.json")
        if os.path.exists(path):
            with open(path) as f:
                self.llvmpipe = json.load(f)

    def present(self):
        return bool(self.rows)

    # (label, column prefix, map size of the rows to use)
    def passes(self):
        out = []
        if self.maps:
            out.append(("view 1280x720" if True else "view", "view", self.maps[0]))
        for m in self.maps:
            out.append(("light %s\u00b2" % m, "light", m))
        return out

    def select(self, scene, mapsize, threads):
        return [r for r in self.rows if r["scene"] == scene and r.get("map_size") == mapsize
                and str(r.get("threads")) == str(threads)]

    def by_tile(self, rows, prefix):
        """tile -> {column: median over rows (frames, lights)}."""
        acc = {}
        for r in rows:
            d = acc.setdefault(tile_name(r), {})
            for k, v in r.items():
                if k.startswith(prefix + ".") or k.startswith("gpu."):
                    d.setdefault(k, []).append(v)
        out = {}
        for t, d in acc.items():
            out[t] = {k: median(v) for k, v in d.items()}
            out[t]["total"] = sum(out[t].get(prefix + "." + s) or 0.0 for s, _ in STAGES)
        return out

    def threads(self):
        return sorted({int(r["threads"]) for r in self.rows if num(r.get("threads"))})

    # ---- plots -----------------------------------------------------------------
    def time_plot(self, plt, scene, index):
        passes = self.passes()
        fig, axes = plt.subplots(1, len(passes), figsize=(4.2 * len(passes), 3.6), squeeze=False)
        threads = self.threads()
        for pi, (label, prefix, m) in enumerate(passes):
            ax = axes[0][pi]
            for ti, th in enumerate(threads):
                data = self.by_tile(self.select(scene, m, th), prefix)
                xs = [i for i, t in enumerate(self.tiles) if t in data]
                style = "-" if th == max(threads) else ":"
                for si, (col, name) in enumerate(STAGES):
                    ys = [data[self.tiles[i]].get(prefix + "." + col) for i in xs]
                    ax.plot(xs, [y if y is not None else float("nan") for y in ys], style, marker="o", markersize=3,
                            color="C%d" % si, label="%s, %d thr" % (name, th))
                ax.plot(xs, [data[self.tiles[i]]["total"] for i in xs], style, marker="s", markersize=3, color="k",
                        label="sum, %d thr" % th)
            ax.set_xticks(range(len(self.tiles)))
            ax.set_xticklabels(self.tiles, rotation=45, fontsize=7)
            ax.set_yscale("log")
            ax.set_xlabel("tile (pixels)")
            ax.set_ylabel("ms (median)")
            ax.set_title("%s: %s" % (scene, label), fontsize=9)
            ax.grid(True, alpha=0.3)
            if pi == 0:
                ax.legend(fontsize=6, ncol=2)
        fig.tight_layout()
        return self.rep.save(fig, "tiles_time_%d.png" % index)

    def gmem_plot(self, plt):
        m = self.maps[0] if self.maps else None
        scenes = self.scenes
        ncols = min(2, len(scenes))
        nrows = (len(scenes) + ncols - 1) // ncols
        fig, axes = plt.subplots(nrows, ncols, figsize=(11, 3.6 * nrows), squeeze=False)
        th = max(self.threads()) if self.threads() else 1
        for si, scene in enumerate(scenes):
            ax = axes[si // ncols][si % ncols]
            data = self.by_tile(self.select(scene, m, th), "light")
            xs = [i for i, t in enumerate(self.tiles) if t in data]
            for li, (lay, name) in enumerate(LAYOUTS):
                tiled = [(data[self.tiles[i]].get("gpu.%s.tiled" % lay) or float("nan")) / 1e6 for i in xs]
                imm = [(data[self.tiles[i]].get("gpu.%s.immediate" % lay) or float("nan")) / 1e6 for i in xs]
                ax.plot(xs, tiled, "-", marker="o", markersize=3, color="C%d" % li, label="%s tiled" % name)
                ax.plot(xs, imm, "--", color="C%d" % li, label="%s immediate" % name)
            ax.set_xticks(range(len(self.tiles)))
            ax.set_xticklabels(self.tiles, rotation=45, fontsize=7)
            ax.set_yscale("log")
            ax.set_ylabel("external MB per pass")
            ax.set_title("%s: light %s\u00b2, tiled GPU model (1 MiB GMEM)" % (scene, m), fontsize=9)
            ax.grid(True, alpha=0.3)
            if si == 0:
                ax.legend(fontsize=6, ncol=2)
        for si in range(len(scenes), nrows * ncols):
            axes[si // ncols][si % ncols].axis("off")
        fig.tight_layout()
        return self.rep.save(fig, "tiles_gmem.png")

    # ---- text ------------------------------------------------------------------
    def cache_fit(self, b):
        for name in ("L1d", "L2", "L3"):
            if name in self.caches and b <= self.caches[name]:
                return name
        return "none"

    def why(self, scene, label, prefix, m, th):
        data = self.by_tile(self.select(scene, m, th), prefix)
        if not data:
            return None
        order = [t for t in self.tiles if t in data]
        best = min(order, key=lambda t: data[t]["total"])
        b, small, big = data[best], data[order[0]], data[order[-1]]
        c = lambda t, k: data[t].get(prefix + "." + k)
        parts = ["<b>%s, %d thread(s): fastest tile %s</b>, %.1f ms (setup %.1f + binning %.1f + raster %.1f + "
                 "resolve %.1f)." % (esc(label), th, esc(best), b["total"], c(best, "ms_setup") or 0,
                                     c(best, "ms_binning") or 0, c(best, "ms_raster") or 0, c(best, "ms_resolve") or 0)]
        if order[0] != best:
            parts.append("Smaller tiles pay overlap: at %s the %d binned triangles make %d bin entries (overlap %.2f "
                         "against %.2f at %s), binning %.1f ms and raster %.1f ms, %.1f ms in all (%.1f&times;)."
                         % (esc(order[0]), c(order[0], "triangles_binned") or 0, c(order[0], "bin_entries") or 0,
                            c(order[0], "overlap_factor") or 0, c(best, "overlap_factor") or 0, esc(best),
                            c(order[0], "ms_binning") or 0, c(order[0], "ms_raster") or 0, small["total"],
                            small["total"] / b["total"] if b["total"] else 0))
        if order[-1] == best:
            parts.append("%s is the largest tile measured (the rasterizer's limit is 256 pixels a side): its tile "
                         "buffer is %s (fits %s), the busiest tile tests %.2f&times; the mean tile's fragments."
                         % (esc(best), kib(c(best, "tile_buffer_bytes") or 0),
                            self.cache_fit(c(best, "tile_buffer_bytes") or 0), c(best, "tile_imbalance") or 0))
        if order[-1] != best:
            tb = c(order[-1], "tile_buffer_bytes") or 0
            parts.append("Larger tiles lose: at %s the tile buffer is %s (fits %s; at %s it is %s, fits %s), the "
                         "busiest tile tests %.2f&times; the mean tile's fragments (%.2f at %s) and the busiest "
                         "thread is busy %s of the tile stage's wall time; %.1f ms in all (%.1f&times;)."
                         % (esc(order[-1]), kib(tb), self.cache_fit(tb), esc(best),
                            kib(c(best, "tile_buffer_bytes") or 0), self.cache_fit(c(best, "tile_buffer_bytes") or 0),
                            c(order[-1], "tile_imbalance") or 0, c(best, "tile_imbalance") or 0, esc(best),
                            ("%.0f%%" % (100 * c(order[-1], "busy_max"))) if num(c(order[-1], "busy_max")) else "n/a",
                            big["total"], big["total"] / b["total"] if b["total"] else 0))
        return " ".join(parts)

    def table(self, scene, prefix, m):
        threads = self.threads()
        th = max(threads) if threads else 1
        data = self.by_tile(self.select(scene, m, th), prefix)
        data1 = self.by_tile(self.select(scene, m, min(threads)), prefix) if threads else {}
        head = (["tile", "ms %d thr" % th] + [n for _, n in STAGES] + ["ms %d thr" % min(threads) if threads else "",
                "2 thr speed-up", "overlap", "bin entries", "mean tris/tile", "max tris/tile", "tile buffer",
                "fits", "imbalance", "busy max", "busy mean"])
        out = ['<table class="data"><tr>' + "".join("<th>%s</th>" % esc(h) for h in head) + "</tr>"]
        best = min((t for t in self.tiles if t in data), key=lambda t: data[t]["total"], default=None)
        for t in self.tiles:
            if t not in data:
                continue
            d = data[t]
            g = lambda k: d.get(prefix + "." + k)
            t1 = data1.get(t, {}).get("total")
            cells = [t + (" *" if t == best else ""), "%.2f" % d["total"]] + \
                    ["%.2f" % (g(s) or 0) for s, _ in STAGES] + \
                    ["%.2f" % t1 if t1 else "&ndash;", "%.2f" % (t1 / d["total"]) if t1 and d["total"] else "&ndash;",
                     "%.2f" % (g("overlap_factor") or 0), "%d" % (g("bin_entries") or 0),
                     "%.1f" % (g("mean_tris_per_tile") or 0), "%d" % (g("max_tris_per_tile") or 0),
                     kib(g("tile_buffer_bytes") or 0), self.cache_fit(g("tile_buffer_bytes") or 0),
                     "%.2f" % (g("tile_imbalance") or 0),
                     "%.2f" % g("busy_max") if num(g("busy_max")) else "&ndash;",
                     "%.2f" % g("busy_mean") if num(g("busy_mean")) else "&ndash;"]
            out.append("<tr>" + "".join("<td>%s</td>" % c for c in cells) + "</tr>")
        out.append("</table>")
        return "\n".join(out)

    def gmem_table(self):
        th = max(self.threads()) if self.threads() else 1
        out = ['<table class="data"><tr><th>scene</th><th>map</th><th>tile</th>' +
               "".join("<th>%s tiled write MB</th>" % esc(n) for _, n in LAYOUTS) +
               "<th>VSM RGBA / depth (tiled write)</th><th>VSM RG / depth</th><th>ESM / depth</th>"
               "<th>depth tiled / immediate (total)</th></tr>"]
        for scene in self.scenes:
            for m in self.maps:
                data = self.by_tile(self.select(scene, m, th), "light")
                for t in ("32", "64"):
                    if t not in data:
                        continue
                    d = data[t]
                    w = {lay: d.get("gpu.%s.tiled_write" % lay) or 0 for lay, _ in LAYOUTS}
                    dep = w["depth"] or 1
                    out.append("<tr><td>%s</td><td>%s\u00b2</td><td>%s</td>%s<td>%.2f</td><td>%.2f</td><td>%.2f</td>"
                               "<td>%.3f</td></tr>" % (esc(scene), esc(m), t,
                                                      "".join("<td>%.2f</td>" % (w[lay] / 1e6) for lay, _ in LAYOUTS),
                                                      w["vsm_rgba"] / dep, w["vsm"] / dep, w["esm"] / dep,
                                                      (d.get("gpu.depth.tiled") or 0) / (d.get("gpu.depth.immediate") or 1)))
        out.append("</table>")
        if self.rows:
            r = self.rows[0]
            out.append("<p>Largest power-of-two square tile whose attachments fit 1 MiB of GMEM (Adreno 630): " +
                       ", ".join("%s %d" % (esc(n), r.get("gpu.%s.max_square_tile" % lay) or 0) for lay, n in LAYOUTS) +
                       ".</p>")
        return "\n".join(out)

    def llvmpipe_html(self):
        if not self.llvmpipe:
            return ("<p>llvmpipe: no <code>llvmpipe.json</code> in the study directory (run the study with "
                    "<code>scripts/tiles-study.sh</code>, which runs <code>bench_llvmpipe</code> in the same session; "
                    "it needs the peer build, README <code>--with-peer</code>).</p>")
        ctx = self.llvmpipe.get("context", {})
        ll = {}
        for b in self.llvmpipe.get("benchmarks", []):
            name = b.get("name", "")
            if not name.startswith("BM_LlvmpipeLightDepth/scene:"):
                continue
            if b.get("aggregate_name") not in (None, "median"):
                continue
            try:
                idx = int(name.split("scene:")[1].split("/")[0])
            except ValueError:
                continue
            ll.setdefault(idx, []).append(b.get("real_time"))
        m = "2048" if "2048" in [str(x) for x in self.maps] else (self.maps[0] if self.maps else None)
        out = ["<p>llvmpipe (Mesa, fixed 64&times;64 tiles, %s threads) drawing the same light's 2048&sup2; depth "
               "map, from <code>bench_llvmpipe</code> in the same session (median of its repetitions), beside "
               "Penumbra's light pass (<code>light.ms</code>, median of 3, 2 threads).</p>" % esc(ctx.get("lp_num_threads", "?")),
               '<table class="data"><tr><th>scene</th><th>llvmpipe ms</th><th>Penumbra tile 32 ms</th>'
               "<th>Penumbra tile 64 ms</th>"
               "<th>Penumbra fastest tile</th><th>ms</th><th>llvmpipe / Penumbra (fastest)</th></tr>"]
        for idx, label in LLVMPIPE_SCENES.items():
            if idx not in ll or label not in self.scenes:
                continue
            lms = median(ll[idx])
            acc = {}
            for r in self.select(label, m, 2):
                acc.setdefault(tile_name(r), []).append(r.get("light.ms"))
            ms = {t: median(v) for t, v in acc.items()}
            if not ms:
                continue
            best = min(ms, key=lambda t: ms[t])
            out.append("<tr><td>%s</td><td>%.1f</td><td>%s</td><td>%s</td><td>%s</td><td>%.1f</td><td>%.2f</td></tr>"
                       % (esc(label), lms, "%.1f" % ms["32"] if "32" in ms else "&ndash;",
                          "%.1f" % ms["64"] if "64" in ms else "&ndash;", esc(best), ms[best],
                          lms / ms[best] if ms[best] else 0))
        out.append("</table>")
        return "\n".join(out)

    def html(self, plt):
        parts = ['<h2 id="tiles">Tile sizes</h2>']
        cache = ", ".join("%s %s" % (k, kib(v)) for k, v in sorted(self.caches.items())) or "unknown"
        source = (self.machine or {}).get("caches_source", "sysfs")
        parts.append("<p>Stage times are medians of the repetitions; counters are exact. Caches (machine.json, "
                     "from %s): %s. <i>fits</i> is the smallest cache holding one tile's buffers (the view pass's depth + "
                     "primitive id, 8 B per pixel; a shadow map's depth alone, 4 B). <i>imbalance</i> is the busiest tile's fragments over the mean tile's; "
                     "<i>busy</i> is a thread's time in tile tasks over the tile stage's wall time (a timing). "
                     "* marks the fastest tile.</p>" % (esc(source), esc(cache)))
        parts.append(self.llvmpipe_html())
        for i, scene in enumerate(self.scenes):
            parts.append("<h3>%s</h3>" % esc(scene))
            path = self.time_plot(plt, scene, i)
            parts.append('<figure><img class="plot" src="%s" alt="time against tile"><figcaption>%s: per-stage time '
                         "against the tile (solid: %d threads, dotted: %d)</figcaption></figure>"
                         % (esc(path), esc(scene), max(self.threads()), min(self.threads())))
            for label, prefix, m in self.passes():
                for th in reversed(self.threads()):
                    w = self.why(scene, label, prefix, m, th)
                    if w:
                        parts.append("<p>%s</p>" % w)
                parts.append("<p>%s, all tiles:</p>" % esc(label) + self.table(scene, prefix, m))
        parts.append('<h3 id="gmem">Tiled-GPU memory model</h3>')
        parts.append("<p>External bytes per light pass of a tiled GPU (binning: 4 B list entries and 48 B triangles; "
                     "tile stores of the attachments that survive; no loads: the pass clears) against an "
                     "immediate-mode GPU (depth read per test, depth and colour written per winning fragment, one "
                     "clear), from the pass's exact counters (docs/tiled-gpu.md).</p>")
        path = self.gmem_plot(plt)
        parts.append('<figure><img class="plot" src="%s" alt="memory model"><figcaption>tiled (solid) and immediate '
                     "(dashed) external bytes against the tile, per payload layout</figcaption></figure>" % esc(path))
        parts.append(self.gmem_table())
        return "\n".join(parts)
