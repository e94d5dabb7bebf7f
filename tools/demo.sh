#!/usr/bin/env bash
# Renders the embedded default scene (a Cornell box with a point light) to out/default.exr and a PNG preview.
# Installs what is missing (see setup-vulkan.sh). Extra arguments go to `photongi render`.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/setup-vulkan.sh
mkdir -p out
cargo run --locked --release --quiet -- render -o out/default.exr --png out/default.png "$@"
