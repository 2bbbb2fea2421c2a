#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The Debian package, end to end: `cpack -G DEB` in BUILD_DIR (a configured and built tree with the
# tool), `dpkg -i` of the package, the installed `prodeb --version` and a compensate run from an
# empty directory (the built-in model, and the installed model by name, give the same P), then
# `dpkg -r`. Needs root (or sudo). Usage: scripts/test_deb.sh BUILD_DIR
set -euo pipefail
build=$(realpath "${1:?usage: scripts/test_deb.sh BUILD_DIR}")
src=$(realpath "$(dirname "$0")/..")
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
rm -f "$build"/prodeb_*.deb
(cd "$build" && cpack -G DEB >/dev/null)
deb=$(ls "$build"/prodeb_*.deb)
echo "=== package: $(basename "$deb") ($(du -k "$deb" | cut -f1) KiB)" >&2
dpkg-deb --info "$deb" | grep -E '^ (Package|Version|Architecture|Depends):' >&2
if dpkg -s prodeb >/dev/null 2>&1; then
  echo "a prodeb package is already installed; not replacing it" >&2
  exit 1
fi
work=$(mktemp -d)
cleanup() { $SUDO dpkg -r prodeb >/dev/null 2>&1 || true; rm -rf "$work"; }
trap cleanup EXIT  # before the install: a failed or partial install is removed too
$SUDO dpkg -i "$deb" >/dev/null
cd "$work"
/usr/bin/prodeb --version | tee version.txt
grep -q '^models (--model NAME): /usr/share/prodeb$' version.txt
test -f /usr/share/prodeb/prodebnet_default.pdnm
test -f /usr/share/pkgconfig/prodeb.pc
test -f /usr/share/doc/prodeb/copyright
test -f /usr/include/prodeb/prodeb.hpp
/usr/bin/prodeb project --image "$src/examples/data/sample_image.png" --depth "$src/examples/data/sample_depth.png" --out observed.pfm
/usr/bin/prodeb compensate --target "$src/examples/data/sample_image.png" --observed observed.pfm --out p_builtin.png
/usr/bin/prodeb compensate --model prodebnet_default --target "$src/examples/data/sample_image.png" --observed observed.pfm --out p_installed.png
cmp p_builtin.png p_installed.png
echo "=== the .deb installs, runs and removes cleanly" >&2
