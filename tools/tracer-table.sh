#!/usr/bin/env bash
# Traces photons in every test scene (tests/data/scenes) with fan, yao2010, pyramid and exact and prints a markdown table
# of GPU ms, segments, impostor fetches per segment and hit accuracy on the same rays (photongi photons
# --compare-exact), with the BVH fallback's share of the segments. Usage: tools/tracer-table.sh [PHOTONS [photons
# options...]] (default 65536; e.g. --bvh-fallback off for the impostors alone). JSON and PNGs in out/tracers/.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
photons=${1:-65536}
shift || true
scenes=tests/data/scenes
out=out/tracers
mkdir -p "$out"
declare -A files=([CornellBox-Point]=CornellBox-Point.gltf [CornellBox-Bevy]=CornellBox.glb
    [CornellBox-GlassMirror-nvpro]=cornellBox.khr.gltf [zdm2-Sauerbraten-Godot]=zdm2.glb)
echo "| scene | tracer | cubes | trace ms | segments | BVH share | fetches / impostor segment | hit accuracy | false hits | misses | trace ms vs exact |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
# zdm2 has no lights of its own: a sun.
declare -A extra=([zdm2-Sauerbraten-Godot]="--sun=-0.3,-1,-0.2:3")
for name in CornellBox-Point CornellBox-Bevy CornellBox-GlassMirror-nvpro zdm2-Sauerbraten-Godot; do
    "$bin" photons "$scenes/$name/${files[$name]}" --photons "$photons" --compare-exact \
        ${extra[$name]:-} --json "$out/$name.json" --png-prefix "$out/$name" "$@" >/dev/null 2>"$out/$name.log"
    python3 - "$name" "$out/$name.json" <<'PY'
import json, sys
name, path = sys.argv[1:]
j = json.load(open(path))
t = j["tracers"]
exact = t["exact"]["trace_ms"]
for tracer in [k for k in ("fan", "yao2010", "pyramid", "exact") if k in t]:
    r = t[tracer]
    print(f"| {name} | {tracer} | {j['cubes']} | {r['trace_ms']:.1f} | {r['segments']} | {r['fallback_share']:.3f} | "
          f"{r['fetches_per_segment']:.1f} | "
          f"{r['hit_accuracy']:.4f} | {r['false_hits']:.4f} | {r['misses']:.4f} | {r['trace_ms'] / exact:.2f} |")
PY
done
echo
echo "device: $(python3 -c "import json; print(json.load(open('$out/CornellBox-Point.json'))['device']['name'])"), $photons photons"
