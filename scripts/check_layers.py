#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The library's layering (docs/design.md §1), checked on its includes:

    scripts/check_layers.py [SOURCE_DIR]

Every header under include/prodeb/ belongs to a layer (by its folder, or its own name for the
headers at the top); a header may include headers of its own layer or of layers below it, never
above. The report writers (prodeb/report/) are above everything the library is made of: no library
header includes them, and neither single header (single_include/) contains them. Exit status 1
with each offending include named.
"""
import os
import re
import sys

# Lowest first. A part missing here is an error, so that a new folder gets its place.
LAYERS = [
    ["config", "decimal", "median", "aligned_buffer", "fft"],
    ["simd", "thread_pool"],
    ["tensor", "image"],
    ["nn"],
    ["io", "colour", "scene", "metrics", "calibration"],
    ["prodebnet", "baselines", "stream"],
    ["eval", "inference"],
    ["report"],
    ["interop", "prodeb"],  # optional interop with third-party libraries; the umbrella header
]
LEVEL = {part: i for i, parts in enumerate(LAYERS) for part in parts}
INCLUDE = re.compile(r'^\s*#\s*include\s+[<"]prodeb/([^">]+)[">]', re.M)


def part_of(rel):
    """'nn/conv3x3.hpp' -> 'nn', 'tensor.hpp' -> 'tensor'."""
    return rel.split("/")[0] if "/" in rel else rel[: -len(".hpp")]


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), ".."))
    inc = os.path.join(root, "include", "prodeb")
    problems = []
    headers = 0
    for d, _, files in os.walk(inc):
        for f in sorted(files):
            if not f.endswith(".hpp"):
                continue
            headers += 1
            rel = os.path.relpath(os.path.join(d, f), inc).replace(os.sep, "/")
            src = part_of(rel)
            if src not in LEVEL:
                problems.append(f"prodeb/{rel}: its part '{src}' has no layer in scripts/check_layers.py")
                continue
            with open(os.path.join(d, f), encoding="utf-8") as fh:
                text = fh.read()
            for m in INCLUDE.finditer(text):
                dst = part_of(m.group(1))
                if dst not in LEVEL:
                    problems.append(f"prodeb/{rel} includes prodeb/{m.group(1)}, whose part '{dst}' has no layer")
                elif LEVEL[dst] > LEVEL[src]:
                    problems.append(f"prodeb/{rel} ({src}) includes prodeb/{m.group(1)} ({dst}): an arrow up the layers")
                elif dst == "report" and src != "report":
                    problems.append(f"prodeb/{rel} ({src}) includes prodeb/{m.group(1)}: no library header includes the report writers")
    single = os.path.join(root, "single_include", "prodeb")
    for f in sorted(os.listdir(single)) if os.path.isdir(single) else []:
        with open(os.path.join(single, f), encoding="utf-8") as fh:
            for n, line in enumerate(fh, 1):
                if line.startswith("// ---- begin prodeb/report"):
                    problems.append(f"single_include/prodeb/{f}:{n}: contains a report writer ({line.split()[3]})")
    for p in problems:
        print(p, file=sys.stderr)
    print(f"check_layers: {headers} headers, {len(problems)} problems", file=sys.stderr)
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
