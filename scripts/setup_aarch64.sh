#!/usr/bin/env bash
# The aarch64 lean runtime (scripts/setup.sh --target aarch64): installs the cross g++, qemu-user
# and the arm64 libraries the lean runtime links (Debian multiarch), then configures and builds
# VILRT_RUNTIME_ONLY with cmake/aarch64-linux-gnu.cmake into build-aarch64/ (CLI
# build-aarch64/bin/vilrt; tests run under qemu-aarch64). Idempotent.
# OpenCV (core, imgproc, imgcodecs) for arm64: installed through apt when that removes nothing on
# the host; otherwise (on Debian 12 the arm64 imgcodecs closure clashes with an installed amd64
# OpenCV/GDAL/torch at other versions) its packages are downloaded and unpacked with dpkg -x into
# build-aarch64/sysroot, which the toolchain file searches (VILRT_AARCH64_SYSROOT).
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64
  $SUDO apt-get update -qq
fi

PACKAGES=(g++-aarch64-linux-gnu qemu-user libfmt-dev:arm64 libspdlog-dev:arm64 libxxhash-dev:arm64 libgtest-dev:arm64)
missing=()
for p in "${PACKAGES[@]}"; do installed "$p" || missing+=("$p"); done
if ((${#missing[@]})); then
  echo "setup(aarch64): installing ${#missing[@]} package(s): ${missing[*]}"
  if $SUDO apt-get install -s --no-install-recommends "${missing[@]}" 2>/dev/null | grep -q '^Remv'; then
    echo "setup(aarch64): installing ${missing[*]} would remove host packages; install them by hand" >&2
    exit 1
  fi
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

CV=(libopencv-core-dev:arm64 libopencv-imgproc-dev:arm64 libopencv-imgcodecs-dev:arm64)
SYSROOT="$PWD/build-aarch64/sysroot"
cv_ok=1
for p in "${CV[@]}"; do installed "$p" || cv_ok=0; done
if ((cv_ok == 0)) && [[ ! -e "$SYSROOT/usr/lib/aarch64-linux-gnu/libopencv_imgcodecs.so" ]]; then
  sim=$($SUDO apt-get install -s --no-install-recommends "${CV[@]}" 2>/dev/null)
  if ! grep -q '^Remv' <<<"$sim"; then
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${CV[@]}"
  else
    debs=$(awk '/^Inst/ && /arm64\]/ {print $2}' <<<"$sim" | sort -u)
    echo "setup(aarch64): OpenCV arm64 unpacked into $SYSROOT ($(wc -w <<<"$debs") packages; apt would remove host packages)"
    mkdir -p "$SYSROOT" build-aarch64/debs
    t0=$SECONDS
    (cd build-aarch64/debs && apt-get download -q $debs)
    for f in build-aarch64/debs/*.deb; do dpkg -x "$f" "$SYSROOT"; done
    echo "setup(aarch64): $(du -sm build-aarch64/debs | cut -f1) MB of .deb downloaded and unpacked in $((SECONDS - t0)) s"
  fi
fi

if [[ "${VILRT_SETUP_NO_BUILD:-0}" == "1" ]]; then exit 0; fi
extra=()
[[ -d "$SYSROOT" ]] && extra+=(-DVILRT_AARCH64_SYSROOT="$SYSROOT")
cmake -S . -B build-aarch64 -G Ninja -DCMAKE_BUILD_TYPE=Release -DVILRT_RUNTIME_ONLY=ON \
  -DCMAKE_TOOLCHAIN_FILE="$PWD/cmake/aarch64-linux-gnu.cmake" "${extra[@]}"
cmake --build build-aarch64 -j"$(nproc)"
echo "setup(aarch64): built build-aarch64/bin/vilrt"
