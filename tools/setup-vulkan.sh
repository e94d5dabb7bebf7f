# Sourced by tools/test.sh and tools/demo.sh: makes sure a Vulkan loader, a Vulkan device (lavapipe, Mesa's CPU
# driver, when there is no GPU driver) and the Khronos validation layers are installed, from Debian's packages.
# Installs them when run as root (or with sudo); otherwise prints exactly what to install and fails.

vulkan_packages="libvulkan1 mesa-vulkan-drivers vulkan-validationlayers"

vulkan_missing() {
    local missing=""
    # grep reads all of ldconfig's output: with -q it could exit first, and under pipefail ldconfig's SIGPIPE
    # would read as "missing".
    ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null || missing="$missing libvulkan1"
    compgen -G "/usr/share/vulkan/icd.d/*.json" >/dev/null || compgen -G "/etc/vulkan/icd.d/*.json" >/dev/null ||
        missing="$missing mesa-vulkan-drivers"
    [ -f /usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json ] || missing="$missing vulkan-validationlayers"
    echo "$missing"
}

ensure_vulkan() {
    local missing
    missing=$(vulkan_missing)
    [ -z "$missing" ] && return 0
    echo "photongi: installing Vulkan packages:$missing" >&2
    local sudo=""
    if [ "$(id -u)" != 0 ]; then
        if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
            sudo="sudo"
        else
            echo "photongi: missing Vulkan packages:$missing" >&2
            echo "  install them with: sudo apt-get install -y $vulkan_packages" >&2
            return 1
        fi
    fi
    if ! command -v apt-get >/dev/null 2>&1; then
        echo "photongi: no apt-get here; install a Vulkan loader, a Vulkan 1.3 driver (e.g. Mesa lavapipe) and the Khronos validation layers" >&2
        return 1
    fi
    DEBIAN_FRONTEND=noninteractive $sudo apt-get update -qq &&
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $vulkan_packages >/dev/null ||
        { echo "photongi: apt-get install $vulkan_packages failed" >&2; return 1; }
    missing=$(vulkan_missing)
    [ -z "$missing" ] || { echo "photongi: still missing after install:$missing" >&2; return 1; }
}

ensure_vulkan || exit 1
