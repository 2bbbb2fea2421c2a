#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Front-end check of a configured build: every translation unit in BUILD_DIR's
compile_commands.json is compiled with -fsyntax-only (parsing, template instantiation and the
front end's warnings, with the build's own flags, so -Werror applies), in parallel.

    scripts/syntax_check.py BUILD_DIR [PATH_PART...]

With PATH_PARTs only the translation units whose path contains one of them (e.g. benchmarks/).

scripts/test.sh uses it for clang's warnings on the targets it does not otherwise build with
clang (the CLI, benchmarks, examples: from the asan configuration's compile commands), and for
gcc's on the benchmarks (which no test runs): a tenth of the time of compiling them. Sources generated
at build time (embedded model and sample bytes) are skipped: they are arrays of numbers.

Each file is checked with -DPRODEB_MODEL_INSTANCES_ELSEWHERE (prodebnet/model.hpp): the network code
behind prodebnet::Model and the kernels' fp32 entry points are then declared extern and not
instantiated in every file again. That code is compiled, warnings included, where the configuration
compiles its test programs' model_instances.cpp; what each checked file itself holds is checked whole.
"""
import concurrent.futures
import json
import os
import shlex
import subprocess
import sys


def syntax_only(entry):
    args = shlex.split(entry["command"]) if "command" in entry else list(entry["arguments"])
    out, i = [], 0
    while i < len(args):
        if args[i] == "-o":
            i += 2
            continue
        if args[i] != "-c":
            out.append(args[i])
        i += 1
    out[1:1] = ["-fsyntax-only", "-DPRODEB_MODEL_INSTANCES_ELSEWHERE"]
    r = subprocess.run(out, cwd=entry["directory"], capture_output=True, text=True)
    return entry["file"], r.returncode, r.stdout + r.stderr


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    parts = sys.argv[2:] or [""]
    build = os.path.abspath(sys.argv[1])
    path = os.path.join(build, "compile_commands.json")
    if not os.path.isfile(path):
        sys.exit(f"syntax_check: {path} not found (configure with -DCMAKE_EXPORT_COMPILE_COMMANDS=ON)")
    with open(path) as f:
        entries = [e for e in json.load(f) if os.sep + "generated" + os.sep not in e["file"] and any(p in e["file"] for p in parts)]
    if not entries:
        sys.exit(f"syntax_check: {path} lists no translation units")
    failed = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        for name, rc, text in pool.map(syntax_only, entries):
            if rc != 0:
                failed += 1
                print(f"--- {name}\n{text}", file=sys.stderr)
    print(f"syntax_check: {len(entries) - failed} of {len(entries)} translation units clean", file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
