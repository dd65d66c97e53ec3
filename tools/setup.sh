#!/usr/bin/env bash
# Installs what brume needs on Debian 12 (idempotent): lavapipe (software Vulkan), the Vulkan
# loader, the validation layers, Debian's static shaderc/glslang libraries, and a Rust toolchain
# through rustup when cargo is missing. Runs apt-get as root (through sudo when not root).
set -euo pipefail
packages=(mesa-vulkan-drivers libvulkan1 vulkan-tools vulkan-validationlayers libshaderc-dev glslc)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi
if ! command -v cargo >/dev/null 2>&1; then
    if [ -x "$HOME/.cargo/bin/cargo" ]; then
        echo "cargo is in ~/.cargo/bin: run 'source ~/.cargo/env' first" >&2
    else
        echo "installing Rust with rustup (https://rustup.rs)" >&2
        curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal
        echo "Rust installed: run 'source ~/.cargo/env' and then this command again" >&2
    fi
    exit 1
fi
echo "brume setup: system packages present"
