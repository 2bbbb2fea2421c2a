#!/usr/bin/env bash
# Installs what prodeb needs on Debian 12 (only the packages that are missing); pkg-config and
# dpkg-dev (dpkg-shlibdeps) for the install and .deb tests.
set -euo pipefail
need=()
for pkg in cmake g++ clang libxsimd-dev doctest-dev libstb-dev python3 make pkg-config dpkg-dev; do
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
