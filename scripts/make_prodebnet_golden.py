#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Golden outputs of ProDebNet at C=8 from the PyTorch definition in benchmarks/torch_compare.py.

An independent check of the C++ topology (tests/test_prodebnet.cpp reads the result): weights
and inputs follow closed formulas that the test evaluates the same way (double precision,
rounded to float32), the PyTorch network computes P-hat and T-hat in float64, and both are
written to tests/data/prodebnet_golden_c8.txt with 17 significant digits. The golden values
are thereby exact to about 1e-15: the test compares prodeb's double-precision network with them
tightly (the topology) and its float32 network within float32 kernel error.

    /usr/bin/python3 scripts/make_prodebnet_golden.py   # needs Debian's python3-torch
"""
import math
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from torch_compare import ProDebNet  # noqa: E402

C, H, W = 8, 32, 32
UPCONV = {"m7", "m10", "s7", "s10"}


def shapes(c):
    """name -> (shape, fan_in) for every parameter tensor of ProDebNet at width c."""
    conv = {  # name: (in, out)
        "s1": (1, c), "s2": (c, c), "s3": (c, 2 * c), "s4": (2 * c, 2 * c), "s5": (2 * c, 4 * c), "s6": (4 * c, 4 * c),
        "s8": (4 * c, 2 * c), "s9": (2 * c, 2 * c), "s11": (2 * c, c), "s12": (c, c),
        "m1": (2, c), "m2": (2 * c, c), "m3": (2 * c, 2 * c), "m4": (4 * c, 2 * c), "m5": (4 * c, 4 * c), "m6": (8 * c, 4 * c),
        "m8": (8 * c, 2 * c), "m9": (4 * c, 2 * c), "m11": (4 * c, c), "m12": (2 * c, c),
        "p_head": (2 * c, 1), "t_head": (c, 1)}
    up = {"s7": (4 * c, 2 * c), "s10": (2 * c, c), "m7": (8 * c, 2 * c), "m10": (4 * c, c)}
    out = {}
    for n, (i, o) in conv.items():
        out[n + ".weight"] = ((o, i, 3, 3), i * 9)
        out[n + ".bias"] = ((o,), i * 9)
    for n, (i, o) in up.items():
        out[n + ".weight"] = ((i, o, 2, 2), i)
        out[n + ".bias"] = ((o,), i)
    return out


def golden_values(name, count, fan_in):
    seed = sum((j + 1) * ord(ch) for j, ch in enumerate(name))
    if name.endswith(".bias"):
        v = [0.1 * math.sin(1.37 * i + 0.017 * seed) for i in range(count)]
    else:
        a = 2.0 / math.sqrt(fan_in)
        v = [a * math.sin(0.7071 * i + 0.013 * seed) for i in range(count)]
    return torch.tensor(v, dtype=torch.float64).to(torch.float32).to(torch.float64)


def main():
    params = {}
    for name, (shape, fan_in) in shapes(C).items():
        count = math.prod(shape)
        full = tuple(shape) + (1,) * (4 - len(shape))
        params[name] = (full, golden_values(name, count, fan_in))
    net = ProDebNet(params)
    t = torch.tensor([[0.5 + 0.4 * math.sin(0.31 * x + 0.17 * y) for x in range(W)] for y in range(H)], dtype=torch.float64)
    r = torch.tensor([[0.75 * (0.5 + 0.4 * math.sin(0.31 * x + 0.17 * y)) + 0.1 * math.cos(0.23 * x - 0.41 * y) for x in range(W)]
                      for y in range(H)], dtype=torch.float64)
    t = t.to(torch.float32).to(torch.float64).view(1, 1, H, W)
    r = r.to(torch.float32).to(torch.float64).view(1, 1, H, W)
    with torch.no_grad():
        p, th = net(t, r, with_t_hat=True)
    path = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "prodebnet_golden_c8.txt")
    with open(path, "w") as f:
        f.write(f"# ProDebNet C={C}, {H}x{W}, PyTorch {torch.__version__} float64 (scripts/make_prodebnet_golden.py): P-hat then T-hat, row-major\n")
        for img in (p, th):
            f.write(" ".join(f"{v:.16e}" for v in img.flatten().tolist()) + "\n")
    print(f"wrote {path}: P-hat mean {p.mean().item():.4f}, T-hat mean {th.mean().item():.4f}")


if __name__ == "__main__":
    main()
