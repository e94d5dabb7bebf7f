#!/usr/bin/env bash
# Renders photongi's reference (the GPU path tracer) of every test scene (tests/data/scenes) that has a Mitsuba 3
# render in tests/data/reference, at the same size and camera, and prints how well they agree (mean-luminance
# ratio, relMSE, FLIP) as a markdown table. Usage: tools/mitsuba-agreement.sh [SPP] (default 256). Outputs in
# out/agreement/.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
spp=${1:-256}
data=tests/data
out=out/agreement
mkdir -p "$out"
bevy_camera=(--eye=-278,273,800 --target=-278,273,-280 --fov 39.3)
declare -A files=([CornellBox-Point]=CornellBox-Point.gltf [CornellBox-Bevy]=CornellBox.glb [CornellBox-GlassMirror-nvpro]=cornellBox.khr.gltf)
declare -A sizes=([CornellBox-Point]="256 256" [CornellBox-Bevy]="256 256" [CornellBox-GlassMirror-nvpro]="320 240")
echo "| scene | image | spp | mean luminance (ours / Mitsuba) | ratio | relMSE | LDR-FLIP | ms per spp | M rays/s |"
echo "|---|---|---|---|---|---|---|---|---|"
for name in CornellBox-Point CornellBox-Bevy CornellBox-GlassMirror-nvpro; do
    read -r w h <<<"${sizes[$name]}"
    extra=()
    [ "$name" = CornellBox-Bevy ] && extra=("${bevy_camera[@]}")
    for which in full direct; do
        depth=12
        [ "$which" = direct ] && depth=2
        exr="$out/$name-$which.exr"
        log=$("$bin" reference "$data/scenes/$name/${files[$name]}" "${extra[@]}" --width "$w" --height "$h" \
            --spp "$spp" --max-depth "$depth" -o "$exr" 2>/dev/null | tail -n 1)
        json=$("$bin" compare "$exr" "$data/reference/$name/$which.exr")
        python3 - "$name" "$which" "$spp" "$log" "$json" <<'PY'
import json, re, sys
name, which, spp, log, j = sys.argv[1:]
m = json.loads(j)
k = m["metrics"]
ms = re.search(r"\(([\d.]+) ms per spp\)", log).group(1)
rays = re.search(r"([\d.]+) M rays/s", log).group(1)
print(f"| {name} | {which} | {spp} | {k['mean_luminance_image']:.4f} / {k['mean_luminance_reference']:.4f} | "
      f"{k['luminance_ratio']:.4f} | {k['rel_mse']:.4f} | {m['flip_mean']:.4f} | {ms} | {rays} |")
PY
    done
done
