#!/usr/bin/env bash
# The tables of docs/PIXELS.md: the direct light of every scene with a Mitsuba direct render (tests/data/reference)
# at 1, 4 and 16 sub-pixel samples (with as many batches of shadow rays in penumbrae, as the presets), with shadow
# rays and shadow maps; then the cost of the sub-pixel samples in the default render (global illumination,
# interactive preset: 4 batches in penumbrae either way) at 128^2 and 512^2, and of one sample with one batch.
#   tools/pixels-table.sh            # markdown on stdout, EXRs and JSON in out/pixels/
#   PHOTONGI=target/debug/photongi tools/pixels-table.sh   # skip the release build
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
OUT=out/pixels
mkdir -p "$OUT"
REPEATS=${REPEATS:-3}
BEVY_CAMERA="--eye=-278,273,800 --target=-278,273,-280 --fov 39.3"

# ms of pass $2 in timings JSON $1 ("total" for the frame).
ms() {
    python3 -c "
import json, sys
t = json.load(open(sys.argv[1]))
print(round(t['total_ms'] if sys.argv[2] == 'total' else sum(p['ms'] for p in t['passes'] if p['pass'] == sys.argv[2]), 1))
" "$1" "$2"
}

echo "device: $($bin info --devices 2>/dev/null | head -1)"
echo
echo "| scene | samples | shadows | relMSE | lum ratio | edge pixels | edge relMSE | interior relMSE | direct ms | frame ms |"
echo "|---|---|---|---|---|---|---|---|---|---|"
while read -r name scene camera; do
    [[ "$camera" == "-" ]] && camera="" || camera="$BEVY_CAMERA"
    for shadows in rays maps; do
        [[ "$name" == CornellBox-Bevy && "$shadows" == maps ]] && continue  # no punctual light
        for aa in 1 4 16; do
            stem="$OUT/$name-$aa-$shadows"
            # shellcheck disable=SC2086
            $bin render "tests/data/scenes/$scene" $camera --width 256 --height 256 --gather none \
                --aa "$aa" --penumbra-batches "$aa" --shadows "$shadows" -o "$stem.exr" --timings-json "$stem.timings.json" >"$stem.log" 2>&1 ||
                { cat "$stem.log" >&2; exit 1; }
            $bin compare "$stem.exr" "tests/data/reference/$name/direct.exr" --layer direct \
                --reference-layer "" >"$stem.compare.json"
            python3 -c "
import json, sys
d = json.load(open(sys.argv[1])); m, e = d['metrics'], d['edges']
print(f\"{m['rel_mse']:.5f} | {m['luminance_ratio']:.4f} | {100 * e['edge_share']:.1f}% | {e['edge_rel_mse']:.5f} | {e['interior_rel_mse']:.6f}\")
" "$stem.compare.json" | {
                read -r errors
                echo "| $name | $aa | $shadows | $errors | $(ms "$stem.timings.json" direct) | $(ms "$stem.timings.json" total) |"
            }
        done
    done
done <<'EOF'
CornellBox-Point CornellBox-Point/CornellBox-Point.gltf -
CornellBox-Spot CornellBox-Point/CornellBox-Spot.gltf -
WindowRoom WindowRoom/WindowRoom.gltf -
CornellBox-Bevy CornellBox-Bevy/CornellBox.glb bevy
EOF

echo
echo "| scene | size | frame ms, 1 sample | frame ms, 4 samples | ratio | gbuffer ms (1 / 4) | direct ms (1 / 4) | composite ms (1 / 4) | frame ms, 1 sample, 1 batch |"
echo "|---|---|---|---|---|---|---|---|---|"
while read -r name args; do
    for size in 128 512; do
        stem="$OUT/cost-${name%% *}-$size"
        for run in $(seq "$REPEATS"); do
            for how in "1 4" "4 4" "1 1"; do
                read -r aa batches <<<"$how"
                # shellcheck disable=SC2086
                $bin render $args --width $size --height $size --aa $aa --penumbra-batches $batches \
                    -o "$OUT/cost.exr" --timings-json "$stem-$aa-$batches-$run.json" >"$stem.log" 2>&1 ||
                    { cat "$stem.log" >&2; exit 1; }
            done
        done
        # lavapipe's times vary from run to run by up to 2x: each pass at its fastest of the runs, and the passes
        # whose work the sub-pixel samples do not change (photons, impostors, grids) at their fastest of all.
        python3 - "$name" "$size" "$stem" "$REPEATS" <<'PY'
import json, sys
name, size, stem, repeats = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
SCREEN = ("gbuffer", "direct", "specular", "composite", "readback")
def runs(how):
    return [json.load(open(f"{stem}-{how}-{r}.json")) for r in range(1, repeats + 1)]
def fastest(how, p):
    return min(sum(x["ms"] for x in t["passes"] if x["pass"] == p) for t in runs(how))
hows = ("1-4", "4-4", "1-1")
passes = {x["pass"] for how in hows for t in runs(how) for x in t["passes"]}
common = sum(min(fastest(how, p) for how in ("1-4", "4-4")) for p in passes if p not in SCREEN)
def frame(how, shared=common):
    return shared + sum(fastest(how, p) for p in passes if p in SCREEN)
one, four = frame("1-4"), frame("4-4")
draft_common = sum(fastest("1-1", p) for p in passes if p not in SCREEN)
cols = [f"{fastest('1-4', p):.1f} / {fastest('4-4', p):.1f}" for p in ("gbuffer", "direct", "composite")]
print(f"| {name} | {size}x{size} | {one:.1f} | {four:.1f} | {four / one:.2f} | {' | '.join(cols)} | "
      f"{frame('1-1', draft_common):.1f} |")
PY
    done
done <<EOF
default
CornellBox-Bevy tests/data/scenes/CornellBox-Bevy/CornellBox.glb $BEVY_CAMERA
WindowRoom tests/data/scenes/WindowRoom/WindowRoom.gltf
GlassMirror tests/data/scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf
zdm2 tests/data/scenes/zdm2-Sauerbraten-Godot/zdm2.glb --sun=-0.3,-1,-0.2:3
EOF
