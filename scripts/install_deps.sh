#!/usr/bin/env bash
# Installs what prodeb needs on Debian 12 (only the packages that are missing).
#   scripts/install_deps.sh        what the library, the tool and a plain build of the tests need
#                                  (pkg-config and dpkg-dev: the install and .deb tests)
#   scripts/install_deps.sh test   also what scripts/test.sh and scripts/fuzz.sh need: clang and its
#                                  sanitizer and libFuzzer runtimes (which clang only recommends),
#                                  OpenCV (interop/opencv.hpp's test and example), the aarch64
#                                  cross compiler and qemu-user (the aarch64 configuration), Open MPI
#                                  (the MPI configuration: -DPRODEB_WITH_MPI=ON, mpirun)
set -euo pipefail
need=()
packages=(cmake g++ libxsimd-dev doctest-dev libstb-dev python3 make pkg-config dpkg-dev)
if [ "${1:-}" = test ]; then
  packages+=(clang libclang-rt-14-dev libopencv-dev g++-aarch64-linux-gnu qemu-user libopenmpi-dev openmpi-bin)
fi
for pkg in "${packages[@]}"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -eq 0 ]; then
  exit 0
fi
echo "installing: ${need[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${need[@]}"
