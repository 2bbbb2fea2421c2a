# SPDX-License-Identifier: MIT
# Independent numpy implementation of docs/design.md §3 (scatter-form blur, attenuation), for cross-checking
# `prodeb project`: forward_model.py IMAGE DEPTH R.pfm [FOCUS] prints the PSNR of R against it.
# Needs python3-numpy and python3-pil; not a test dependency.
import sys, numpy as np
from PIL import Image

def load_gray(path):
    im = Image.open(path)
    a = np.asarray(im)
    if a.dtype == np.uint16 or im.mode.startswith('I'):
        return a.astype(np.float64) / 65535.0
    a = a.astype(np.float64) / 255.0
    if a.ndim == 3:
        a = 0.299 * a[..., 0] + 0.587 * a[..., 1] + 0.114 * a[..., 2]
    return a

def load_depth(path):
    im = Image.open(path)
    a = np.asarray(im).astype(np.float64)
    maxval = 65535.0 if (a.max() > 255 or im.mode.startswith('I')) else 255.0
    if a.ndim == 3: a = a[..., 0]
    return a / maxval * 255.0

def forward(x, D, h, gain=3.0, li=0.15):
    sig = gain / 255.0 * np.abs(D - h)
    H, W = x.shape
    r = np.ceil(3 * sig).astype(int)
    R = r.max()
    ys, xs = np.mgrid[0:H, 0:W]
    Z = np.zeros_like(x)
    safe = np.where(sig > 0, sig, 1.0)
    for di in range(-R, R + 1):
        for dj in range(-R, R + 1):
            m = (r >= max(abs(di), abs(dj))) & (sig > 0) & (ys + di >= 0) & (ys + di < H) & (xs + dj >= 0) & (xs + dj < W)
            Z += np.where(m, np.exp(-(di * di + dj * dj) / (2 * safe * safe)), 0.0)
    out = np.where(sig > 0, 0.0, x)
    for di in range(-R, R + 1):
        for dj in range(-R, R + 1):
            m = (r >= max(abs(di), abs(dj))) & (sig > 0) & (ys + di >= 0) & (ys + di < H) & (xs + dj >= 0) & (xs + dj < W)
            w = np.where(m, np.exp(-(di * di + dj * dj) / (2 * safe * safe)) / np.where(Z > 0, Z, 1), 0.0) * x
            np.add.at(out, (np.clip(ys + di, 0, H - 1)[m], np.clip(xs + dj, 0, W - 1)[m]), w[m])
    Ri = li * D / 255.0 + 1.0
    return out / Ri ** 2

def read_pfm(path):
    with open(path, 'rb') as f:
        assert f.readline().strip() == b'Pf'
        w, h = map(int, f.readline().split())
        s = float(f.readline())
        d = np.frombuffer(f.read(), dtype='<f4' if s < 0 else '>f4').reshape(h, w)
    return np.flipud(d).astype(np.float64)

if __name__ == "__main__":
    x = load_gray(sys.argv[1]); D = load_depth(sys.argv[2])
    h = float(sys.argv[4]) if len(sys.argv) > 4 else float(np.median(D))
    ref = forward(x, D, h)
    got = read_pfm(sys.argv[3])
    mse = np.mean((ref - got) ** 2)
    print("focus %.3f  max|diff| %.3g  PSNR %.1f dB" % (h, np.abs(ref - got).max(), 10 * np.log10(1 / mse) if mse > 0 else float('inf')))
