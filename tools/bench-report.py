#!/usr/bin/env python3
"""The tables of docs/BENCHMARKS.md from the JSON that tools/bench-table.sh writes to out/bench/.

Usage: tools/bench-report.py [out/bench]   (prints markdown)
"""
import json
import sys
from pathlib import Path

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "out/bench")


def load(relative):
    path = OUT / relative
    return json.loads(path.read_text())["runs"] if path.exists() else []


def ms(run, *passes):
    timings = {t["pass"]: t["ms"] or 0.0 for t in run["passes"]}
    return sum(timings.get(p, 0.0) for p in passes)


# The grid gatherers' passes: the density LGV's inject and resolve, the propagated one's inject, geometry, propagate.
LGV = ("lgv inject", "lgv resolve", "lgv geometry", "lgv propagate")


def gather_ms(run):
    return ms(run, "splat") if run["settings"]["gather"] == "splat" else ms(run, *LGV)


def layer(run, name, key="rel_mse"):
    for layer_name, metrics in run["error"]["layers"]:
        if layer_name == name:
            return metrics[key]
    return None


def f(value, digits=4):
    return "-" if value is None else f"{value:.{digits}f}"


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def sweep(runs):
    """Speed against error: one row per photon count, tracer and gatherer."""
    rows = []
    for r in runs:
        s = r["settings"]
        rows.append([s["photons"], s["tracer"], s["gather"], f"{r['frame_ms']:.0f}",
                     f"{r['memory_bytes'] / 2**20:.0f} / {r.get('memory_estimate_bytes', 0) / 2**20:.0f}",
                     f(r["error"]["total"]["rel_mse"]),
                     f(r["error"]["total"]["smape"]), f(r["error"]["flip"], 3), f(layer(r, "indirect")),
                     r["equal_time"]["spp"], f(r["equal_time"]["total"]["rel_mse"]),
                     f(r["equal_time"]["flip"], 3)])
    return table(["photons", "tracer", "gather", "frame ms", "MiB allocated / estimated", "relMSE", "SMAPE", "FLIP",
                  "indirect relMSE", "PT spp (equal time)", "PT relMSE", "PT FLIP"], rows)


def by_photons(named_runs):
    """The gatherers' cost against photons (fan): the density LGV, the propagated one and splatting."""
    rows = []
    for name, runs in named_runs:
        fan = [r for r in runs if r["settings"]["tracer"] == "fan"]
        for photons in sorted({r["settings"]["photons"] for r in fan}):
            by = {r["settings"]["gather"]: r for r in fan if r["settings"]["photons"] == photons}
            lgv, lpv, splat = by.get("lgv"), by.get("lpv"), by.get("splat")
            if not (lgv and splat):
                continue
            cost = lambda r: "-" if r is None else f"{gather_ms(r):.0f}"
            err = lambda r: "-" if r is None else f(r["error"]["total"]["rel_mse"])
            rows.append([name, photons, f"{ms(lgv, 'photons'):.0f}", cost(lgv), cost(lpv), cost(splat),
                         f"{lgv['frame_ms']:.0f}", err(lgv), err(lpv), err(splat),
                         f(lgv["equal_time"]["total"]["rel_mse"])])
    return table(["scene", "photons", "photons ms", "lgv ms", "lpv ms", "splat ms", "frame ms, lgv", "lgv relMSE",
                  "lpv relMSE", "splat relMSE", "PT relMSE at the lgv's time"], rows)


def gatherers(named_runs):
    """Every gatherer against photons (fan), with the path tracer given each run's time."""
    rows = []
    for name, runs in named_runs:
        for r in runs:
            s, e, t = r["settings"], r["error"]["total"], r["equal_time"]["total"]
            rows.append([name, s["photons"], s["gather"], s.get("lgv_resolution") or "-", f"{gather_ms(r):.0f}",
                         f"{r['frame_ms']:.0f}", f(e["rel_mse"]), f(e["luminance_ratio"], 3),
                         f(layer(r, "indirect")), f(layer(r, "indirect", "luminance_ratio"), 3),
                         r["equal_time"]["spp"], f(t["rel_mse"]), f(t["luminance_ratio"], 3),
                         f(e["rel_mse"] / t["rel_mse"], 2) if t["rel_mse"] else "-"])
    return table(["scene", "photons", "gather", "lgv res", "gather ms", "frame ms", "relMSE", "luminance ratio",
                  "indirect relMSE", "indirect ratio", "PT spp (equal time)", "PT relMSE", "PT luminance ratio",
                  "relMSE / PT's"], rows)


def probes(runs):
    rows = []
    for count in sorted({r["settings"].get("probes") or 0 for r in runs}):
        row = [count]
        for tracer in ("fan", "yao2010"):
            r = next((r for r in runs if r["settings"]["tracer"] == tracer
                      and (r["settings"].get("probes") or 0) == count), None)
            row += ["-", "-", "-"] if r is None else [r.get("impostor_cubes", "-"), f"{ms(r, 'photons'):.0f}",
                                                      f(r["error"]["total"]["rel_mse"])]
        rows.append(row)
    return table(["scene probes asked", "fan: cubes", "fan: photons ms", "fan: relMSE", "yao2010: cubes",
                  "yao2010: photons ms", "yao2010: relMSE"], rows)


def pixels(runs):
    rows = []
    for r in runs:
        s = r["settings"]
        rows.append([f"{s['width']}x{s['height']}", s["gather"], f"{ms(r, 'photons'):.0f}", f"{gather_ms(r):.0f}",
                     f"{ms(r, 'gbuffer', 'direct', 'composite'):.0f}", f"{r['frame_ms']:.0f}",
                     f(r["error"]["total"]["rel_mse"])])
    return table(["size", "gather", "photons ms", "gather ms", "gbuffer + direct + composite ms", "frame ms",
                  "relMSE"], rows)


def triangles(named_runs):
    rows = []
    for name, triangle_count, runs in named_runs:
        for r in runs:
            rows.append([name, triangle_count, r["settings"]["tracer"], r.get("impostor_cubes", "-"),
                         f"{ms(r, 'impostors'):.0f}", f"{ms(r, 'photons'):.0f}", f"{ms(r, *LGV):.0f}",
                         f"{r['frame_ms']:.0f}"])
    return table(["scene", "triangles", "tracer", "cubes", "impostors ms", "photons ms", "lgv ms", "frame ms"],
                 rows)


def lgv(named_runs):
    rows = []
    for name, runs in named_runs:
        for r in runs:
            s = r["settings"]
            rows.append([name, s["gather"], s["lgv_resolution"], s.get("lgv_iterations") or "-",
                         f"{gather_ms(r):.0f}", f"{r['frame_ms']:.0f}", f(r["error"]["total"]["rel_mse"]),
                         f(r["error"]["total"]["luminance_ratio"], 3), f(layer(r, "indirect")),
                         f(layer(r, "indirect", "luminance_ratio"), 3)])
    return table(["scene", "gather", "lgv res", "steps", "gather ms", "frame ms", "relMSE", "luminance ratio",
                  "indirect relMSE", "indirect luminance ratio"], rows)


def sslgv(runs):
    rows = []
    for r in runs:
        s = r["settings"]
        rows.append([s["tracer"], f"{s['sslgv_radius']:.3g}", f"{ms(r, 'sslgv inject', 'sslgv gather'):.0f}",
                     f(layer(r, "caustics")), f(layer(r, "caustics", "luminance_ratio"), 3),
                     f(r["error"]["total"]["rel_mse"]), f(r["error"]["total"]["luminance_ratio"], 3)])
    return table(["tracer", "sslgv radius", "sslgv ms", "caustics relMSE", "caustics luminance ratio",
                  "relMSE", "luminance ratio"], rows)


def analysis(named_runs):
    rows = []
    for name, runs in named_runs:
        for r in runs:
            s = r["settings"]
            passes = ms(r, "sslgv inject", "sslgv gather", "specular")
            rows.append([name, "yes" if s["caustic_passes"] else "no", s.get("probes", "auto"),
                         r.get("impostor_cubes", "-"), f"{passes:.0f}", f"{ms(r, 'impostors', 'photons'):.0f}",
                         f"{r['frame_ms']:.0f}", f(r["error"]["total"]["rel_mse"]),
                         f(layer(r, "indirect"))])
    return table(["scene", "caustic passes", "probes", "cubes", "caustic passes ms", "impostors + photons ms",
                  "frame ms", "relMSE", "indirect relMSE"], rows)


point, bevy = load("CornellBox-Point.json"), load("CornellBox.json")
sections = [
    ("Cornell box with a point light", sweep(point)),
    ("Cornell box with an emissive quad", sweep(bevy)),
    ("Every gatherer, and the path tracer at equal time", gatherers([
        ("Point", load("gatherers/CornellBox-Point.json")), ("Bevy", load("gatherers/CornellBox.json")),
        ("WindowRoom", load("gatherers/WindowRoom.json"))])),
    ("Gatherers against photons", by_photons([("Point", load("photons/CornellBox-Point.json")),
                                              ("Bevy", bevy)])),
    ("Probes (zdm2)", probes(load("probes/zdm2.json"))),
    ("Pixels (Point)", pixels(load("pixels/CornellBox-Point.json"))),
    ("Triangles", triangles([("CornellBox-Point", 34, load("triangles/CornellBox-Point.json")),
                             ("GlassMirror (cornellBox.khr)", 16732, load("triangles/cornellBox-khr.json")),
                             ("zdm2", 58772, load("triangles/zdm2.json"))])),
    ("LGV resolution (and the propagated LGV's steps)", lgv([("Point", load("lgv/CornellBox-Point.json")),
                                                            ("Point", load("lpv/CornellBox-Point.json")),
                                      ("Bevy", load("lgv/CornellBox.json")),
                                      ("zdm2", load("lgv/zdm2.json"))])),
    ("SSLGV radius (GlassMirror)", sslgv(load("sslgv/cornellBox-khr.json"))),
    ("Scene analysis", analysis([("Point", load("analysis/CornellBox-Point.json")),
                                 ("Bevy", load("analysis/CornellBox.json")),
                                 ("GlassMirror", load("analysis/cornellBox-khr.json")),
                                 ("zdm2", load("analysis/zdm2.json"))])),
]
for title, body in sections:
    print(f"## {title}\n\n{body}")
