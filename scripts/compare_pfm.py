#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Compares the .pfm pictures of two folders (e.g. two builds' `prodeb demo --out DIR`):

    scripts/compare_pfm.py DIR_A DIR_B [--tolerance T]

For every NAME.pfm in DIR_A, DIR_B/NAME.pfm must exist with the same size and channels, and every
sample must differ by at most T (default 1e-3: a quarter of an 8-bit level). Prints the largest
difference per file; exit status 1 when a file is missing, differs in shape or exceeds T.
"""
import argparse
import math
import pathlib
import struct
import sys


def read_pfm(path):
    data = path.read_bytes()
    parts, pos = [], 0
    while len(parts) < 4:  # magic, width, height, scale: whitespace-separated
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while end < len(data) and not data[end:end + 1].isspace():
            end += 1
        if end == pos:
            sys.exit(f"{path}: truncated PFM header")
        parts.append(data[pos:end].decode("ascii", "replace"))
        pos = end
    pos += 1  # the single whitespace byte before the samples
    channels = {"Pf": 1, "PF": 3}.get(parts[0])
    try:
        w, h, scale = int(parts[1]), int(parts[2]), float(parts[3])
    except ValueError:
        channels = None
    if channels is None or w <= 0 or h <= 0 or scale == 0 or not math.isfinite(scale):
        sys.exit(f"{path}: not a PFM file")
    n = w * h * channels
    if len(data) < pos + 4 * n:
        sys.exit(f"{path}: truncated ({len(data) - pos} bytes of samples, {4 * n} expected)")
    samples = struct.unpack(("<" if scale < 0 else ">") + f"{n}f", data[pos:pos + 4 * n])
    return (w, h, channels), samples


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=pathlib.Path)
    ap.add_argument("b", type=pathlib.Path)
    ap.add_argument("--tolerance", type=float, default=1e-3)
    args = ap.parse_args()
    files = sorted(args.a.glob("*.pfm"))
    if not files:
        sys.exit(f"{args.a}: no .pfm files")
    failed = False
    for fa in files:
        fb = args.b / fa.name
        if not fb.is_file():
            print(f"{fa.name}: missing in {args.b}")
            failed = True
            continue
        (sa, va), (sb, vb) = read_pfm(fa), read_pfm(fb)
        if sa != sb:
            print(f"{fa.name}: {sa} vs {sb} (width, height, channels)")
            failed = True
            continue
        # NaN anywhere counts as an infinite difference (max() would skip it unless it came first)
        worst = max((abs(x - y) if not (math.isnan(x) or math.isnan(y)) else math.inf) for x, y in zip(va, vb))
        ok = worst <= args.tolerance
        failed = failed or not ok
        print(f"{fa.name}: max |difference| {worst:.3g} {'<=' if ok else '>'} {args.tolerance:g}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
