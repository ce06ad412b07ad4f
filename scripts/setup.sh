#!/usr/bin/env bash
# vilrt setup: installs the Debian 12 packages the project needs (only those missing) and builds
# Release into build/ (the CLI lands at build/bin/vilrt). Idempotent; quick when all is present.
#   scripts/setup.sh            install + configure + build
#   VILRT_SETUP_NO_BUILD=1 ...  install only
#   scripts/setup.sh --target aarch64   the lean runtime cross-built for aarch64 into build-aarch64/
#                                       (CLI build-aarch64/bin/vilrt), tests run under qemu-aarch64
set -euo pipefail
cd "$(dirname "$0")/.."

if [[ "${1:-}" == "--target" ]]; then
  [[ "${2:-}" == "aarch64" ]] || { echo "setup: --target takes aarch64, got '${2:-}'" >&2; exit 2; }
  exec scripts/setup_aarch64.sh
fi

PACKAGES=(
  # toolchain
  cmake ninja-build g++ pkg-config
  # libraries
  libeigen3-dev libopencv-dev libflatbuffers-dev flatbuffers-compiler
  nlohmann-json3-dev libcli11-dev libxxhash-dev libfmt-dev libspdlog-dev
  libonnx-dev libprotobuf-dev protobuf-compiler
  # Vulkan: loader, headers, lavapipe (CPU implementation), validation layers, glslang
  libvulkan-dev mesa-vulkan-drivers vulkan-tools vulkan-validationlayers glslang-tools spirv-tools
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # Python reference model and exports (run with /usr/bin/python3)
  python3 python3-numpy python3-torch python3-torchvision python3-onnx
  # the Python module (python/) and its tests
  pybind11-dev python3-pytest
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${#missing[@]} package(s): ${missing[*]}"
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#PACKAGES[@]} packages present"
fi

if [[ "${VILRT_SETUP_NO_BUILD:-0}" == "1" ]]; then exit 0; fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
echo "setup: built build/bin/vilrt"
