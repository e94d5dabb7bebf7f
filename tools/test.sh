#!/usr/bin/env bash
# Runs every test of photongi: GPU-free unit tests and the GPU tests on a real Vulkan device (lavapipe when
# there is no GPU) with validation and synchronization validation on. Installs what is missing (see
# setup-vulkan.sh). Extra arguments go to `cargo test` (e.g. a test name filter).
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/setup-vulkan.sh
# Pipelines cached in the build folder, not the user's cache (where a driver keeps any).
export PHOTONGI_CACHE_DIR="${PHOTONGI_CACHE_DIR:-$PWD/target/pipeline-cache}"
cargo test --locked "$@"
