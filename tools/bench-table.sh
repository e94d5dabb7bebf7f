#!/usr/bin/env bash
# The benchmark sweeps of docs/BENCHMARKS.md: speed against error on the Cornell boxes (photons x tracer x
# gatherer, 128x128, references by the path tracer at 1024 spp, cached), the tracers' cost against the probe
# count on the zdm2 level (lit by a sun), the cost against pixels and triangles, photons from 1e3 to 1e6, LGV
# resolution x propagation steps, the SSLGV radius, and what the scene analysis leaves out. Outputs (JSON,
# markdown, SVG plots) in out/bench/; every pass's time is its median over 3 frames after a warm-up.
# Usage: tools/bench-table.sh [extra bench options...]
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/release-binary.sh
scenes=tests/data/scenes
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 4096,16384,65536,262144 \
    --tracer fan,yao2010,pyramid,exact --gather lgv,splat --reference-spp 1024 --out out/bench "$@"
"$bin" bench "$scenes/CornellBox-Bevy/CornellBox.glb" --eye=-278,273,800 --target=-278,273,-280 --fov 39.3 \
    --photons 4096,16384,65536,262144 --tracer fan,yao2010,pyramid,exact --gather lgv,splat \
    --reference-spp 1024 --out out/bench "$@"
# Every gatherer (the density LGV, its SH reading, the propagated LGV, splatting) against photons, with the path
# tracer at equal time, on the Cornell boxes and an interior lit through a window.
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 16384,65536,262144 --tracer fan \
    --gather lgv,lgv-sh,lpv,splat --reference-spp 1024 --cache out/bench/cache --out out/bench/gatherers "$@"
"$bin" bench "$scenes/CornellBox-Bevy/CornellBox.glb" --eye=-278,273,800 --target=-278,273,-280 --fov 39.3 \
    --photons 16384,65536,262144 --tracer fan --gather lgv,lgv-sh,lpv,splat --reference-spp 1024 \
    --cache out/bench/cache --out out/bench/gatherers "$@"
"$bin" bench "$scenes/WindowRoom/WindowRoom.gltf" --photons 16384,65536,262144 --tracer fan --gather lgv,lpv,splat \
    --reference-spp 1024 --cache out/bench/cache --out out/bench/gatherers "$@"
"$bin" bench "$scenes/zdm2-Sauerbraten-Godot/zdm2.glb" --sun=-0.3,-1,-0.2:3 --photons 65536 \
    --tracer fan,yao2010,pyramid --gather lgv --probes 2,4,8,16 --reference-spp 256 --cache out/bench/cache \
    --out out/bench/probes "$@"
# Scaling with pixels (Point, 65536 photons) and with triangles (every test scene, 65536 photons, 128x128;
# the references only need to exist: 64 spp).
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 65536 --tracer fan --gather lgv,splat \
    --sizes 64x64,128x128,256x256 --reference-spp 256 --cache out/bench/cache --out out/bench/pixels "$@"
"$bin" bench "$scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf" --photons 65536 --tracer fan,exact \
    --gather lgv --reference-spp 64 --cache out/bench/cache --out out/bench/triangles "$@"
"$bin" bench "$scenes/zdm2-Sauerbraten-Godot/zdm2.glb" --sun=-0.3,-1,-0.2:3 --photons 65536 --tracer fan,exact \
    --gather lgv --reference-spp 64 --cache out/bench/cache --out out/bench/triangles "$@"
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 65536 --tracer fan,exact \
    --gather lgv --reference-spp 64 --cache out/bench/cache --out out/bench/triangles "$@"
# Photons from 1e3 to 1e6 (batched: 262144 photons of 8 bounces fill lavapipe's 128 MiB binding).
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 1000,10000,100000,1000000 --tracer fan \
    --gather lgv,lpv,splat --reference-spp 1024 --cache out/bench/cache --out out/bench/photons "$@"
# LGV resolution (the density LGV's cells; the propagated LGV's cells x steps).
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 65536 --tracer fan --gather lgv \
    --lgv-res auto,6,12,16,24 --reference-spp 1024 --cache out/bench/cache --out out/bench/lgv "$@"
"$bin" bench "$scenes/CornellBox-Point/CornellBox-Point.gltf" --photons 65536 --tracer fan --gather lpv \
    --lgv-res 16,32 --lgv-iterations 8,auto --reference-spp 1024 --cache out/bench/cache --out out/bench/lpv "$@"
"$bin" bench "$scenes/CornellBox-Bevy/CornellBox.glb" --eye=-278,273,800 --target=-278,273,-280 --fov 39.3 \
    --photons 65536 --tracer fan --gather lgv --lgv-res auto,6,12,16,24 --reference-spp 1024 \
    --cache out/bench/cache --out out/bench/lgv "$@"
"$bin" bench "$scenes/zdm2-Sauerbraten-Godot/zdm2.glb" --sun=-0.3,-1,-0.2:3 --photons 65536 --tracer fan,exact \
    --gather lgv --lgv-res auto,32,48 --reference-spp 256 --cache out/bench/cache --out out/bench/lgv "$@"
# SSLGV radius on the glass and mirror box (its caustics AOV against the path tracer's).
"$bin" bench "$scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf" --photons 262144 --tracer fan,exact \
    --gather lgv --sslgv-radius 0.005,0.01,0.02,0.04,0.08 --reference-spp 1024 --cache out/bench/cache \
    --out out/bench/sslgv "$@"
# What the scene analysis leaves out (caustic passes where nothing is a mirror or glass; probes past 99%
# coverage) against forcing it in, on every test scene.
for scene in "$scenes/CornellBox-Point/CornellBox-Point.gltf" "$scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf"; do
    "$bin" bench "$scene" --photons 65536 --tracer fan --gather lgv --caustics auto,on --probes auto,16 \
        --reference-spp 1024 --cache out/bench/cache --out out/bench/analysis "$@"
done
"$bin" bench "$scenes/CornellBox-Bevy/CornellBox.glb" --eye=-278,273,800 --target=-278,273,-280 --fov 39.3 \
    --photons 65536 --tracer fan --gather lgv --caustics auto,on --probes auto,16 --reference-spp 1024 \
    --cache out/bench/cache --out out/bench/analysis "$@"
"$bin" bench "$scenes/zdm2-Sauerbraten-Godot/zdm2.glb" --sun=-0.3,-1,-0.2:3 --photons 65536 --tracer fan \
    --gather lgv --caustics auto,on --probes auto,16 --reference-spp 256 --cache out/bench/cache \
    --out out/bench/analysis "$@"
