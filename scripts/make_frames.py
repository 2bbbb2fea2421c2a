#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Writes a synthetic moving sequence for `prodeb stream`: N frames of W x H, binary PPM (colour) or
PGM (--grey), 8 bits, named frame_00000.ppm ... Deterministic, no dependencies beyond Python.

The content moves every frame (a colour gradient, a sinusoidal grating and discs, panned by 2 px a
frame, and a sharp-edged bright bar sweeping across at 7 px a frame), so that every frame differs and
has edges for the compensation to sharpen. The static content is rendered once, so 300 frames of
640x360 take seconds.

usage: scripts/make_frames.py W H N OUT_DIR [--grey]
       scripts/make_frames.py W H N - [--grey]      raw frames (rgb24 or gray) to stdout, for
                                                    `prodeb stream --size WxH` or ffmpeg's rawvideo
       scripts/make_frames.py W H depth FILE.pgm    a W x H depth map for such a stream (8-bit: a
                                                    tilted plane with a dome, 0 = near, 255 = far)
"""
import math
import os
import sys


def canvas(cw, h, grey):
    """The static content, cw wide: a colour gradient, a sinusoidal grating and three discs."""
    c = 1 if grey else 3
    rows = []
    discs = [(0.2 + 0.3 * k, 0.5 + 0.25 * math.sin(k * 2.1), 0.1 + 0.03 * k) for k in range(3)]
    for y in range(h):
        fy = y / h
        row = bytearray()
        for x in range(cw):
            fx = x / h  # square pixels: the canvas is wider than high
            grating = 0.5 + 0.5 * math.sin(2.0 * math.pi * (4.0 * fx + 2.0 * fy))
            r = 0.25 + 0.5 * ((x % 400) / 400.0) * grating
            g = 0.25 + 0.5 * fy
            b = 0.25 + 0.5 * (1.0 - grating) * (1.0 - fy)
            for k, (cx, cy, rad) in enumerate(discs):
                if ((fx % 1.0) - cx) ** 2 + (fy - cy) ** 2 < rad * rad:
                    r, g, b = [(0.95, 0.2, 0.15), (0.15, 0.85, 0.25), (0.2, 0.3, 0.95)][k]
            if grey:
                row.append(int(255.0 * (0.299 * r + 0.587 * g + 0.114 * b) + 0.5))
            else:
                row.extend((int(255.0 * r + 0.5), int(255.0 * g + 0.5), int(255.0 * b + 0.5)))
        rows.append(bytes(row))
    return rows, c


def frame(rows, c, w, t):
    """Frame t: the canvas panned by 2t pixels, with a bright bar sweeping across (7 px a frame)."""
    bar = (t * 7) % (w + 40) - 20
    lo, hi = max(0, bar - 6), min(w, bar + 6)
    out = bytearray()
    for row in rows:
        line = bytearray(row[2 * t * c:(2 * t + w) * c])
        if hi > lo:
            line[lo * c:hi * c] = bytes([240]) * ((hi - lo) * c)
        out.extend(line)
    return bytes(out)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    grey = "--grey" in sys.argv[1:]
    if len(args) != 4:
        sys.exit(__doc__)
    if len(args) == 4 and args[2] == "depth":
        w, h = int(args[0]), int(args[1])
        px = bytearray()
        for y in range(h):
            for x in range(w):
                d = 60.0 + 140.0 * x / max(w - 1, 1) - 90.0 * math.exp(-(((x - 0.6 * w) / (0.2 * w)) ** 2 + ((y - 0.5 * h) / (0.3 * h)) ** 2))
                px.append(max(0, min(255, int(d + 0.5))))
        with open(args[3], "wb") as f:
            f.write(b"P5\n%d %d\n255\n" % (w, h) + bytes(px))
        return
    w, h, n, out_dir = int(args[0]), int(args[1]), int(args[2]), args[3]
    if w < 4 or h < 4 or n < 1:
        sys.exit("make_frames.py: W and H must be >= 4 and N >= 1")
    rows, c = canvas(w + 2 * n, h, grey)
    if out_dir == "-":
        for t in range(n):
            sys.stdout.buffer.write(frame(rows, c, w, t))
        sys.stdout.buffer.flush()
        return
    os.makedirs(out_dir, exist_ok=True)
    ext, magic = (".pgm", b"P5") if grey else (".ppm", b"P6")
    for t in range(n):
        path = os.path.join(out_dir, "frame_%05d%s" % (t, ext))
        tmp = path + ".tmp"
        with open(tmp, "wb") as f:
            f.write(magic + b"\n%d %d\n255\n" % (w, h))
            f.write(frame(rows, c, w, t))
        os.replace(tmp, path)


if __name__ == "__main__":
    main()
