#!/usr/bin/env bash
# The benchmark sweeps of docs/BENCHMARKS.md: speed against error on the Cornell boxes (photons x tracer x
# gatherer, 128x128, references by the path tracer at 1024 spp, cached), and the tracers' cost against the probe
# count on the zdm2 level (lit by a sun), and the cost against pixels and triangles. Outputs (JSON, markdown, SVG
# plots) in out/bench/.
# Usage: tools/bench-table.sh [extra bench options...]
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/setup-vulkan.sh
cargo build --locked --release --quiet
bin=target/release/photongi
scenes=../shared/scenes
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 4096,16384,65536,262144 \
    --tracer fan,yao2010,exact --gather lgv,splat --reference-spp 1024 --out out/bench "$@"
"$bin" bench "$scenes/CornellBox-Bevy/CornellBox.glb" --eye=-278,273,800 --target=-278,273,-280 --fov 39.3 \
    --photons 4096,16384,65536,262144 --tracer fan,yao2010,exact --gather lgv,splat --reference-spp 1024 \
    --out out/bench "$@"
"$bin" bench "$scenes/zdm2-Sauerbraten-Godot/zdm2.glb" --sun=-0.3,-1,-0.2:3 --photons 65536 \
    --tracer fan,yao2010 --gather lgv --probes 2,4,8,16 --reference-spp 256 --out out/bench/probes "$@"
# Scaling with pixels (Point, 65536 photons) and with triangles (every shared scene, 65536 photons, 128x128;
# the references only need to exist: 64 spp).
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 65536 --tracer fan --gather lgv,splat \
    --sizes 64x64,128x128,256x256 --reference-spp 256 --out out/bench/pixels "$@"
"$bin" bench "$scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf" --photons 65536 --tracer fan,exact \
    --gather lgv --reference-spp 64 --out out/bench/triangles "$@"
"$bin" bench "$scenes/zdm2-Sauerbraten-Godot/zdm2.glb" --sun=-0.3,-1,-0.2:3 --photons 65536 --tracer fan,exact \
    --gather lgv --reference-spp 64 --out out/bench/triangles "$@"
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 65536 --tracer fan,exact \
    --gather lgv --reference-spp 64 --out out/bench/triangles "$@"
