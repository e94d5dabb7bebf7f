#!/usr/bin/env bash
# Renders every glTF sample model of a folder (default tests/data/scenes/khronos, the samples the tests use; point
# it at a checkout of the Khronos glTF-Sample-Assets models for the whole corpus) with a sun at 64x64 (draft
# quality) and prints, per model, whether it rendered, its GPU time and the warnings it gave (what photongi does not read): the check of issue 19's "every model renders, none silently
# wrong". PHOTONGI selects the binary (default: a release build).
#   tools/khronos-sweep.sh [DIR] > sweep.md
set -uo pipefail
cd "$(dirname "$0")/.."
dir=${1:-tests/data/scenes/khronos}
source tools/release-binary.sh
out=$(mktemp -d)
echo "| model | result | GPU ms | warnings |"
echo "|---|---|---|---|"
for f in "$dir"/*.glb "$dir"/*.gltf; do
    [ -e "$f" ] || continue
    name=$(basename "${f%.*}")
    log=$("$bin" render "$f" --sun -0.3,-1,-0.5:3 --width 64 --height 64 --quality draft -o "$out/$name.exr" 2>&1)
    rc=$?
    ms=$(grep -oE "total +[0-9.]+ ms" <<<"$log" | grep -oE "[0-9.]+" | head -1)
    warnings=$(grep -E "^warning:" <<<"$log" | sed -E 's/^warning: [^:]*: //' | sort -u | paste -sd ';' -)
    if [ $rc -eq 0 ]; then result=ok; else result="refused: $(grep -E '^error' <<<"$log" | head -1 | sed -E 's/^error: [^:]*: //')"; fi
    echo "| $name | $result | ${ms:--} | ${warnings:-} |"
done
rm -rf "$out"
