# Sourced by the scripts that make the docs' tables: sets up Vulkan (setup-vulkan.sh; its messages to stderr, the
# tables go to stdout) and sets `bin` to the photongi to run: $PHOTONGI where given (the GPU passes time the same
# in any build), else a release build, in $CARGO_TARGET_DIR where that is set.
source tools/setup-vulkan.sh >&2
bin=${PHOTONGI:-}
if [ -z "$bin" ]; then
    cargo build --locked --release --quiet || exit 1
    bin=${CARGO_TARGET_DIR:-target}/release/photongi
fi
