#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The README's commands on a fresh Debian 12: a `debootstrap --variant=minbase bookworm` system in
# WORK_DIR/root (made once, then copied for each run so that every run starts from the same bare
# system), the committed tree (`git archive HEAD`) copied to /project in it, ../shared/data beside
# it when this checkout has one, then `scripts/setup.sh` and `scripts/test.sh` (or the command given
# after --) run inside as root with nothing else installed. Needs root, debootstrap and the network
# to Debian's mirror. Run it before resolving a change to the scripts, packages.tsv or the build's
# use of external programs.
#     scripts/fresh_machine_test.sh WORK_DIR                  setup.sh, then test.sh
#     scripts/fresh_machine_test.sh WORK_DIR -- scripts/test.sh quick
# The log of the run is WORK_DIR/run.log; the system it ran in is kept in WORK_DIR/run until the next run.
set -euo pipefail
work=${1:?usage: scripts/fresh_machine_test.sh WORK_DIR [-- COMMAND...]}
shift
command=(bash -c 'scripts/setup.sh && scripts/test.sh')
if [ "${1:-}" = -- ]; then shift; command=("$@"); fi
[ ${#command[@]} -gt 0 ] || { echo "fresh_machine_test.sh: no command after --" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "fresh_machine_test.sh: needs root (debootstrap, chroot, mounts)" >&2; exit 2; }
src=$(realpath "$(dirname "$0")/..")
mkdir -p "$work"
work=$(realpath "$work")
if [ ! -x "$work/root/bin/bash" ]; then
  command -v debootstrap >/dev/null || { echo "fresh_machine_test.sh: debootstrap is not installed (apt-get install debootstrap)" >&2; exit 1; }
  rm -rf "$work/root.partial"
  debootstrap --variant=minbase bookworm "$work/root.partial" http://deb.debian.org/debian >"$work/debootstrap.log" 2>&1 ||
    { echo "fresh_machine_test.sh: debootstrap failed; see $work/debootstrap.log" >&2; exit 1; }
  mv "$work/root.partial" "$work/root"
fi
run=$work/run
mounts=()
cleanup() {
  local i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do umount -l "${mounts[$i]}" 2>/dev/null || true; done
}
trap cleanup EXIT
rm -rf "$run"
cp -a "$work/root" "$run"
mount_into() {  # mount_into TARGET mount-args...
  local target=$run$1; shift
  mkdir -p "$target"
  mount "$@" "$target"
  mounts+=("$target")
}
mount_into /proc -t proc proc
mount_into /sys -t sysfs sys
mount_into /dev --bind /dev
mount_into /dev/pts --bind /dev/pts
mount_into /dev/shm -t tmpfs tmpfs   # Open MPI's shared memory
cp /etc/resolv.conf "$run/etc/resolv.conf"
mkdir -p "$run/project"
git -C "$src" archive HEAD | tar -x -C "$run/project"
if [ -d "$src/../shared/data" ]; then
  mkdir -p "$run/shared"
  cp -a "$src/../shared/data" "$run/shared/data"
fi
echo "=== fresh Debian 12 minbase in $run; the tree of $(git -C "$src" rev-parse --short HEAD); running: ${command[*]}" >&2
set +e
chroot "$run" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 \
  /bin/bash -c 'cd /project && exec "$@"' bash "${command[@]}" 2>&1 | tee "$work/run.log"
status=${PIPESTATUS[0]}
set -e
echo "=== fresh machine run: exit status $status (log: $work/run.log)" >&2
exit "$status"
