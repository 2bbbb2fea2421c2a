#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs what prodeb needs on Debian 12 (only the packages that are missing), as listed in
# scripts/packages.tsv, then checks that every program the scripts call is there
# (scripts/check_programs.sh).
#   scripts/install_deps.sh        what the library, the tool, a plain build of the tests and the .deb need
#   scripts/install_deps.sh test   also what scripts/test.sh and scripts/fuzz.sh need: clang and its
#                                  sanitizer and libFuzzer runtimes (which clang only recommends),
#                                  OpenCV (interop/opencv.hpp's test and example), the aarch64
#                                  cross compiler and qemu-user (the aarch64 configuration), Open MPI
#                                  (the MPI configuration: -DPRODEB_WITH_MPI=ON, mpirun)
set -euo pipefail
here=$(dirname "$0")
sets=build
case "${1:-}" in
  "") ;;
  test) sets="build test" ;;
  *) echo "install_deps.sh: unknown set '$1' (expected nothing or 'test')" >&2; exit 2 ;;
esac
need=()
while read -r pkg set _; do
  case "$pkg" in ''|'#'*) continue ;; esac
  [[ " $sets " == *" $set "* ]] || continue
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q ' installed$' || need+=("$pkg")
done <"$here/packages.tsv"
if [ ${#need[@]} -gt 0 ]; then
  echo "install_deps.sh: installing ${#need[@]} Debian packages (scripts/packages.tsv, set: $sets): ${need[*]}" >&2
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}"
fi
"$here/check_programs.sh" ${1:-}
