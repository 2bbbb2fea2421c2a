#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Checks scripts/packages.tsv against this machine: every package of the asked sets is installed (a
# minbase package must also be Priority: required, i.e. in every Debian 12), and every program listed
# for it is in the system's folders *and* comes from that package or one it depends on — a program
# found only elsewhere (/usr/local, a Python environment, another package) would be missing on a
# fresh machine. Exit 1 naming each problem.
#   scripts/check_programs.sh        the build and minbase sets
#   scripts/check_programs.sh test   also the test set
# A program the scripts start to call must get a row (or a name in its package's row) in
# scripts/packages.tsv; scripts/fresh_machine_test.sh checks the whole list on a fresh Debian 12.
set -euo pipefail
here=$(dirname "$0")
sets="build minbase"
[ "${1:-}" = test ] && sets="build test minbase"
problems=0
problem() { echo "check_programs.sh: $*" >&2; problems=$((problems + 1)); }
while read -r pkg set programs _; do
  case "$pkg" in ''|'#'*) continue ;; esac
  [[ " $sets " == *" $set "* ]] || continue
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q ' installed$'; then
    problem "package $pkg ($set) is not installed"
    continue
  fi
  if [ "$set" = minbase ] && [ "$(dpkg-query -W -f='${Priority}' "$pkg")" != required ]; then
    problem "package $pkg is listed as minbase but its priority is not 'required': list it under build or test"
  fi
  [ "$programs" = - ] && continue
  closure=""  # the package's dependencies, recursively: worked out only when a program needs them
  IFS=, read -r -a names <<<"$programs"
  for name in "${names[@]}"; do
    # Looked up in the system's folders, not PATH: on a fresh machine nothing else is there.
    path=$(PATH=/usr/sbin:/usr/bin:/sbin:/bin command -v "$name" || true)
    if [ -z "$path" ]; then
      problem "program '$name' (package $pkg) is not in /usr/sbin, /usr/bin, /sbin or /bin"
      continue
    fi
    real=$(realpath "$path") owner=""
    # With merged /usr, dpkg may know the file as /bin/X while the path resolves to /usr/bin/X.
    for file in "$real" "${real#/usr}"; do
      owner=$(dpkg-query -S "$file" 2>/dev/null | head -n1 | sed 's/[:,].*//' || true)
      [ -n "$owner" ] && break
    done
    # A program may be an alternative or a link into a dependency (g++ -> g++-12, awk -> mawk,
    # pkg-config -> pkgconf-bin).
    if [ -n "$owner" ] && [ "$owner" != "$pkg" ] && [ -z "$closure" ]; then
      closure=" $(apt-cache depends --recurse --installed --no-recommends --no-suggests --no-conflicts \
        --no-breaks --no-replaces --no-enhances "$pkg" | grep -v '^ ' | sed 's/:.*//' | tr '\n' ' ') "
    fi
    if [ -z "$owner" ] || { [ "$owner" != "$pkg" ] && [[ "$closure" != *" $owner "* ]]; }; then
      problem "program '$name' is $real, ${owner:+from package $owner, }not from $pkg or its dependencies: fix scripts/packages.tsv"
    fi
  done
done <"$here/packages.tsv"
if [ "$problems" -gt 0 ]; then
  echo "check_programs.sh: $problems problems (sets: $sets); scripts/install_deps.sh${1:+ $1} installs the packages" >&2
  exit 1
fi
