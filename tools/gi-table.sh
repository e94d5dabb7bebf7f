#!/usr/bin/env bash
# Renders the test scenes (tests/data/scenes) that have Mitsuba references (tests/data/reference) with full GI
# (fan photons, gathered by each of $GATHERS, default the density LGV `lgv`, its SH reading `lgv-sh`, the
# propagated `lpv` and the splatting baseline) at the references' sizes and prints a markdown table: error of the
# full image and of the indirect light (ours `indirect` vs Mitsuba's full - direct), and GPU ms per pass group.
# Usage: tools/gi-table.sh [render options...]. EXR, PNG (NAME.png: lgv | lpv | splat | Mitsuba), error maps and
# JSON in out/gi/.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
out=out/gi
mkdir -p "$out"
data=tests/data
declare -A files=([CornellBox-Point]=CornellBox-Point.gltf [CornellBox-Bevy]=CornellBox.glb
    [CornellBox-GlassMirror-nvpro]=cornellBox.khr.gltf)
declare -A size=([CornellBox-Point]="256 256" [CornellBox-Bevy]="256 256" [CornellBox-GlassMirror-nvpro]="320 240")
declare -A camera=([CornellBox-Bevy]="--eye=-278,273,800 --target=-278,273,-280 --fov 39.3")
echo "| scene | gather | full: lum ratio | full: relMSE | full: FLIP | indirect: lum ratio | indirect: relMSE | photons ms | gather ms | total ms |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for name in CornellBox-Point CornellBox-Bevy CornellBox-GlassMirror-nvpro; do
    read -r w h <<<"${size[$name]}"
    ref="$data/reference/$name"
    for gather in ${GATHERS:-lgv lgv-sh lpv splat}; do
        base="$out/$name-$gather"
        # Twice: lavapipe compiles each pipeline at its first dispatch; the second run is the one timed.
        for run in 1 2; do
            "$bin" render "$data/scenes/$name/${files[$name]}" -o "$base.exr" --png "$base.png" --width "$w" \
                --height "$h" --gather "$gather" ${camera[$name]:-} --timings-json "$base.timings.json" "$@" \
                >"$base.log" 2>&1
        done
        "$bin" compare "$base.exr" "$ref/full.exr" --error-png "$base.error.png" >"$base.full.json" 2>>"$base.log"
        "$bin" compare "$base.exr" "$ref/full.exr" --layer indirect --reference-layer "" \
            --reference-minus "$ref/direct.exr" >"$base.indirect.json" 2>>"$base.log"
        python3 - "$name" "$gather" "$base" <<'PY'
import json, sys
name, gather, base = sys.argv[1:]
full = json.load(open(base + ".full.json"))
ind = json.load(open(base + ".indirect.json"))
t = json.load(open(base + ".timings.json"))
ms = {p["pass"]: p["ms"] or 0.0 for p in t["passes"]}
group = sum(v for k, v in ms.items() if k.startswith(("lgv", "splat", "sslgv")))
f, i = full["metrics"], ind["metrics"]
print(f"| {name} | {gather} | {f['luminance_ratio']:.3f} | {f['rel_mse']:.4f} | {full['flip_mean']:.3f} | "
      f"{i['luminance_ratio']:.3f} | {i['rel_mse']:.4f} | {ms.get('photons', 0):.0f} | {group:.0f} | {t['total_ms']:.0f} |")
PY
    done
    # Side by side: the density LGV, the propagated one, splatting, Mitsuba (with the default $GATHERS).
    if [ -z "${GATHERS:-}" ]; then
        "$bin" preview "$out/$name-lgv.exr" "$out/$name-lpv.exr" "$out/$name-splat.exr" "$ref/full.exr" \
            -o "$out/$name.png" >/dev/null
    fi
done
echo
echo "device: $(python3 -c "import json; print(json.load(open('$out/CornellBox-Point-lgv.timings.json'))['device']['name'])")"
