#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""ProDebNet in PyTorch (Debian's python3-torch), side by side with prodeb.

Builds the identical network of docs/design.md §2 in PyTorch, loads the weights of a prodeb model
file, checks that PyTorch reproduces the model's embedded test vector (the output prodeb
computed when it wrote the file), then times inference at 256x256, 512x512 and 608x864 on
1 and 2 threads. With --prodeb BENCH (build/benchmarks/bench_prodebnet) it also runs prodeb's
benchmark and prints the time ratio per size and thread count.

    /usr/bin/python3 benchmarks/torch_compare.py MODEL.pdnm [--prodeb build/benchmarks/bench_prodebnet]
"""
import argparse
import re
import struct
import subprocess
import sys
import time

import torch
import torch.nn.functional as Fn


def read_model(path):
    b = open(path, "rb").read()
    if b[:8] != b"PRODEBNM":
        sys.exit("not a prodeb model file")
    pos = 8
    version, = struct.unpack_from("<I", b, pos); pos += 4
    n, = struct.unpack_from("<I", b, pos); pos += 4
    name = b[pos:pos + n].decode(); pos += n
    width, count = struct.unpack_from("<II", b, pos); pos += 8
    params = {}
    for _ in range(count):
        n, = struct.unpack_from("<I", b, pos); pos += 4
        pname = b[pos:pos + n].decode(); pos += n
        rank, = struct.unpack_from("<I", b, pos); pos += 4
        shape = struct.unpack_from("<4I", b, pos); pos += 16
        size, = struct.unpack_from("<Q", b, pos); pos += 8
        data = torch.frombuffer(bytearray(b[pos:pos + 4 * size]), dtype=torch.float32).clone(); pos += 4 * size
        if ".int8_input_" not in pname:  # a version-3 file's int8 calibration: not a parameter
            params[pname] = (shape, data)
    pos += 8  # checksum
    h, w = struct.unpack_from("<II", b, pos); pos += 8
    tol, = struct.unpack_from("<f", b, pos); pos += 4
    vec = torch.frombuffer(bytearray(b[pos:pos + 12 * h * w]), dtype=torch.float32).clone().view(3, 1, 1, h, w)
    return version, name, width, params, vec, tol


class ProDebNet(torch.nn.Module):
    """docs/design.md §2 with prodeb's parameter names (s1..s12, m1..m12, p_head)."""

    def __init__(self, params):
        super().__init__()
        self.p = {}
        for k, (shape, data) in params.items():
            layer, kind = k.split(".")
            if kind == "weight":
                t = data.view(*shape)
            else:
                t = data.view(shape[0])
            self.p[k] = t

    def channels_last(self):
        """Weights in channels-last layout: Debian's PyTorch (1.13) runs NCHW float convolutions
        through a slow fallback (about 18 GFLOP/s here) and channels-last ones through oneDNN."""
        for k, t in self.p.items():
            if t.dim() == 4:
                self.p[k] = t.contiguous(memory_format=torch.channels_last)
        return self

    def conv(self, name, x, act=True):
        y = Fn.conv2d(x, self.p[name + ".weight"], self.p[name + ".bias"], padding=1)
        return torch.relu(y) if act else torch.sigmoid(y)

    def up(self, name, x):
        return torch.relu(Fn.conv_transpose2d(x, self.p[name + ".weight"], self.p[name + ".bias"], stride=2))

    def forward(self, t, r, with_t_hat=False):
        c, pool = torch.cat, lambda x: Fn.max_pool2d(x, 2)
        s1 = self.conv("s1", t); s2 = self.conv("s2", s1)
        s3 = self.conv("s3", pool(s2)); s4 = self.conv("s4", s3)
        s5 = self.conv("s5", pool(s4)); s6 = self.conv("s6", s5)
        s7 = self.up("s7", s6); s8 = self.conv("s8", c([s7, s4], 1)); s9 = self.conv("s9", s8)
        s10 = self.up("s10", s9); s11 = self.conv("s11", c([s10, s2], 1)); s12 = self.conv("s12", s11)
        m1 = self.conv("m1", c([r, t], 1)); m2 = self.conv("m2", c([m1, s1], 1))
        m3 = self.conv("m3", c([pool(m2), pool(s2)], 1)); m4 = self.conv("m4", c([m3, s3], 1))
        m5 = self.conv("m5", c([pool(m4), pool(s4)], 1)); m6 = self.conv("m6", c([m5, s5], 1))
        m7 = self.up("m7", c([m6, s6], 1)); m8 = self.conv("m8", c([m7, m4, s7, s4], 1)); m9 = self.conv("m9", c([m8, s8], 1))
        m10 = self.up("m10", c([m9, s9], 1)); m11 = self.conv("m11", c([m10, m2, s10, s2], 1)); m12 = self.conv("m12", c([m11, s11], 1))
        p = self.conv("p_head", c([m12, s12], 1), act=False)
        if with_t_hat:
            return p, self.conv("t_head", s12, act=False)
        return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--prodeb", help="path of bench_prodebnet to run side by side")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    version, name, width, params, vec, tol = read_model(a.model)
    net = ProDebNet(params)
    with torch.no_grad():
        p = net(vec[0], vec[1])
    err = (p - vec[2]).abs().max().item()
    print(f"model {a.model}: {name} v{version}, width C={width}")
    print(f"PyTorch vs prodeb on the model's test vector: max |difference| = {err:.2e} (tolerance {tol:g})")
    if not err <= tol:
        sys.exit("PyTorch and prodeb disagree")
    net_cl = ProDebNet(params).channels_last()
    cl = lambda x: x.contiguous(memory_format=torch.channels_last)
    with torch.no_grad():
        err_cl = (net_cl(cl(vec[0]), cl(vec[1])) - vec[2]).abs().max().item()
    print(f"the same in channels-last layout: max |difference| = {err_cl:.2e}")
    if not err_cl <= tol:
        sys.exit("PyTorch (channels last) and prodeb disagree")
    ours = {}
    if a.prodeb:
        out = subprocess.run([a.prodeb], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            m = re.match(r"\|\s*(\d+)\s*\|\s*(\d+)x(\d+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|", line)
            if m and int(m.group(1)) == width:
                ours[(int(m.group(2)), int(m.group(3)))] = (float(m.group(4)), float(m.group(5)))

    def median_ms(model, t, r):
        with torch.no_grad():
            model(t, r)
            times = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                model(t, r)
                times.append(time.perf_counter() - t0)
        return 1e3 * sorted(times)[len(times) // 2]

    print(f"\nPyTorch {torch.__version__}; median of {a.repeats} runs after a warm-up; ratio against the faster PyTorch layout")
    print("\n| width C | size | threads | PyTorch NCHW ms | PyTorch channels-last ms | prodeb ms | prodeb / PyTorch |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for h, w in [(256, 256), (512, 512), (608, 864)]:
        t = torch.full((1, 1, h, w), 0.5)
        r = torch.full((1, 1, h, w), 0.4)
        for threads in (1, 2):
            torch.set_num_threads(threads)
            ms = median_ms(net, t, r)
            ms_cl = median_ms(net_cl, cl(t), cl(r))
            o = ours.get((h, w))
            om = o[threads - 1] if o else float("nan")
            print(f"| {width} | {h}x{w} | {threads} | {ms:.1f} | {ms_cl:.1f} | {om:.1f} | {om / min(ms, ms_cl):.2f} |")


if __name__ == "__main__":
    main()
