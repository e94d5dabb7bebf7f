#!/usr/bin/env bash
# The table of docs/ANIMATION.md "Where a single render's time goes": `render` at 128x128 (interactive preset)
# of the default scene and three test scenes, REPEATS runs each in turn; per scene the median of the process's
# wall time, of the frame's GPU time and of each host phase (`--timings-json`), and wall / (GPU + loading).
# The driver's shader cache is left as it is (warm after the first run); the pipeline cache too.
#   tools/wall-table.sh              # markdown on stdout, JSON in out/wall/
#   PHOTONGI=target/debug/photongi REPEATS=5 tools/wall-table.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
OUT=out/wall
mkdir -p "$OUT"
REPEATS=${REPEATS:-5}
SCENES=(
    "default -"
    "CornellBox-Bevy tests/data/scenes/CornellBox-Bevy/CornellBox.glb"
    "CornellBox-GlassMirror tests/data/scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf"
    "zdm2 tests/data/scenes/zdm2-Sauerbraten-Godot/zdm2.glb --sun=-0.3,-1,-0.2:3"
)

echo "device: $($bin info --devices 2>/dev/null | head -1)"
# Warm the driver's shader cache for every scene first: the table is of a warm cache.
for entry in "${SCENES[@]}"; do
    read -r name scene <<<"$entry"
    [[ "$scene" == "-" ]] && scene=""
    # shellcheck disable=SC2086
    $bin render $scene --width 128 --height 128 -o "$OUT/$name.exr" >"$OUT/$name.log" 2>&1 ||
        { cat "$OUT/$name.log" >&2; exit 1; }
done
for run in $(seq "$REPEATS"); do
    for entry in "${SCENES[@]}"; do
        read -r name scene <<<"$entry"
        [[ "$scene" == "-" ]] && scene=""
        start=$(date +%s%N)
        # shellcheck disable=SC2086
        $bin render $scene --width 128 --height 128 -o "$OUT/$name.exr" \
            --timings-json "$OUT/$name-$run.json" >"$OUT/$name.log" 2>&1 || { cat "$OUT/$name.log" >&2; exit 1; }
        end=$(date +%s%N)
        python3 -c "
import json, sys
path, wall_ns = sys.argv[1], int(sys.argv[2])
t = json.load(open(path))
t['process_wall_ms'] = wall_ns / 1e6
json.dump(t, open(path, 'w'))
" "$OUT/$name-$run.json" "$((end - start))"
    done
done
python3 - "$OUT" "$REPEATS" "${SCENES[@]}" <<'EOF'
import json, statistics, sys
out, repeats, scenes = sys.argv[1], int(sys.argv[2]), [s.split()[0] for s in sys.argv[3:]]
runs = {name: [json.load(open(f"{out}/{name}-{r}.json")) for r in range(1, repeats + 1)] for name in scenes}
phases = []
for name in scenes:
    for h in runs[name][0]["host"]:
        if h["phase"] not in phases:
            phases.append(h["phase"])
med = statistics.median
def phase_ms(t, phase):
    return sum(h["ms"] for h in t["host"] if h["phase"] == phase)
print(f"\nmedians of {repeats} runs, ms")
print()
print("| | " + " | ".join(scenes) + " |")
print("|---|" + "---|" * len(scenes))
for phase in phases:
    print(f"| {phase} | " + " | ".join(f"{med(phase_ms(t, phase) for t in runs[n]):.0f}" for n in scenes) + " |")
print("| **process wall** | " + " | ".join(f"**{med(t['process_wall_ms'] for t in runs[n]):.0f}**" for n in scenes) + " |")
print("| GPU (the frame's passes) | " + " | ".join(f"{med(t['total_ms'] for t in runs[n]):.0f}" for n in scenes) + " |")
setup_gpu = lambda t: sum(p["ms"] or 0.0 for p in t.get("setup_passes", []))
print("| GPU before the frame (probe placement's rays) | " + " | ".join(f"{med(setup_gpu(t) for t in runs[n]):.0f}" for n in scenes) + " |")
ratio = lambda t: t["process_wall_ms"] / (t["total_ms"] + phase_ms(t, "load"))
print("| wall / (GPU + load) | " + " | ".join(f"{med(ratio(t) for t in runs[n]):.2f}" for n in scenes) + " |")
all_gpu = lambda t: t["process_wall_ms"] / (t["total_ms"] + setup_gpu(t) + phase_ms(t, "load"))
print("| wall / (GPU with placement's + load) | " + " | ".join(f"{med(all_gpu(t) for t in runs[n]):.2f}" for n in scenes) + " |")
EOF
