#!/usr/bin/env bash
# Renders the EnvSpheres test scene (tests/data/scenes/EnvSpheres) under each environment map of tests/data/env
# and the uniform sky with `render` (the interactive preset) and our path tracer, against Mitsuba 3's renders
# (tests/data/reference/EnvSpheres), and prints a markdown table: mean luminance ratio and relMSE of the full image,
# of `render`'s direct and indirect light against the path tracer's, and GPU ms. Usage: tools/env-table.sh
# [render options...]; SPP (default 256) for the path tracer. EXR, JSON and side-by-side PNGs
# (NAME.png: render | path tracer | Mitsuba) in out/env/.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
out=out/env
mkdir -p "$out"
data=tests/data
scene=$data/scenes/EnvSpheres/EnvSpheres.gltf
echo "| map | render: lum ratio | render: relMSE | path tracer: lum ratio | path tracer: relMSE | direct vs PT: lum ratio | indirect vs PT: lum ratio | indirect vs PT: relMSE | photons ms | direct ms | total ms |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for map in studio sky apartment sunset uniform; do
    if [ "$map" = uniform ]; then light=(--sky 1,1,1); else light=(--env "$data/env/$map.exr"); fi
    ref="$data/reference/EnvSpheres/$map.exr"
    base="$out/$map"
    # Twice: lavapipe compiles each pipeline at its first dispatch; the second run is the one timed.
    for run in 1 2; do
        "$bin" render "$scene" "${light[@]}" -o "$base.exr" --width 128 --height 96 \
            --timings-json "$base.timings.json" "$@" >"$base.log" 2>&1
    done
    "$bin" reference "$scene" "${light[@]}" -o "$base.pt.exr" --width 128 --height 96 --spp "${SPP:-256}" \
        >>"$base.log" 2>&1
    "$bin" compare "$base.exr" "$ref" >"$base.full.json" 2>>"$base.log"
    "$bin" compare "$base.pt.exr" "$ref" >"$base.pt.json" 2>>"$base.log"
    for layer in direct indirect; do
        "$bin" compare "$base.exr" "$base.pt.exr" --layer $layer --reference-layer $layer \
            >"$base.$layer.json" 2>>"$base.log"
    done
    python3 - "$map" "$base" <<'PY'
import json, sys
name, base = sys.argv[1:]
m = {k: json.load(open(f"{base}.{k}.json"))["metrics"] for k in ["full", "pt", "direct", "indirect"]}
t = json.load(open(base + ".timings.json"))
ms = {p["pass"]: p["ms"] or 0.0 for p in t["passes"]}
print(f"| {name} | {m['full']['luminance_ratio']:.3f} | {m['full']['rel_mse']:.4f} | {m['pt']['luminance_ratio']:.3f} | "
      f"{m['pt']['rel_mse']:.4f} | {m['direct']['luminance_ratio']:.3f} | {m['indirect']['luminance_ratio']:.3f} | "
      f"{m['indirect']['rel_mse']:.4f} | {ms.get('photons', 0):.0f} | {ms.get('direct', 0):.0f} | {t['total_ms']:.0f} |")
PY
    "$bin" preview "$base.exr" "$base.pt.exr" "$ref" -o "$out/$map.png" >/dev/null
done
echo
echo "device: $(python3 -c "import json; print(json.load(open('$out/studio.timings.json'))['device']['name'])")"
