# SPDX-License-Identifier: MIT
# Independent implementation of docs/design.md §4 (Zhang-Nayar, upper limit, Wiener literal) with scipy sparse
# matrices, scored with scikit-image SSIM: methods.py IMG DEPTH FOCUS PREFIX also scores PREFIX<method>.pfm written by
# `prodeb baseline <method> --target IMG --depth DEPTH --focus FOCUS` and prints both. Not a test dependency.
import os, sys, numpy as np, scipy.sparse as sp
from PIL import Image
from skimage.metrics import structural_similarity
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from forward_model import load_gray, load_depth, read_pfm

def blur_matrix(sig):
    H, W = sig.shape; N = H * W
    rows, cols, vals = [], [], []
    ys, xs = np.mgrid[0:H, 0:W]
    r = np.ceil(3 * sig).astype(int); R = r.max()
    safe = np.where(sig > 0, sig, 1.0)
    Z = np.zeros(sig.shape)
    offs = [(di, dj) for di in range(-R, R + 1) for dj in range(-R, R + 1)]
    def mask(di, dj):
        return (r >= max(abs(di), abs(dj))) & (ys + di >= 0) & (ys + di < H) & (xs + dj >= 0) & (xs + dj < W)
    for di, dj in offs:
        m = mask(di, dj) & (sig > 0)
        Z += np.where(m, np.exp(-(di*di + dj*dj) / (2 * safe**2)), 0)
    for di, dj in offs:
        m = mask(di, dj) & (sig > 0)
        src = (ys * W + xs)[m]; dst = ((ys + di) * W + (xs + dj))[m]
        rows.append(dst); cols.append(src); vals.append((np.exp(-(di*di + dj*dj) / (2 * safe**2)) / np.where(Z > 0, Z, 1))[m])
    m0 = (sig == 0).ravel(); idx = np.nonzero(m0)[0]
    rows.append(idx); cols.append(idx); vals.append(np.ones(len(idx)))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N))

def zhang_nayar(F, t, iters=10):
    p = t.copy()
    for _ in range(iters):
        g = F.T @ (F @ p - t)
        g[(p <= 0) & (g > 0)] = 0; g[(p >= 1) & (g < 0)] = 0
        Fg = F @ g; den = Fg @ Fg
        if den == 0: break
        p = np.clip(p - (g @ g) / den * g, 0, 1)
    return p

def upper_limit(F, t, tol=1e-7, cap=5000):
    x = np.random.default_rng(0).random(F.shape[1])
    for _ in range(100): x = F.T @ (F @ x); x /= np.linalg.norm(x)
    L = x @ (F.T @ (F @ x)) * 1.01
    p = t.copy(); y = p.copy(); k = 1.0; fprev = np.inf
    for it in range(cap):
        pn = np.clip(y - (F.T @ (F @ y - t)) / L, 0, 1)
        f = np.sum((F @ pn - t) ** 2)
        if f > fprev: k = 1.0; y = p.copy(); continue   # restart
        kn = (1 + np.sqrt(1 + 4 * k * k)) / 2
        y = pn + (k - 1) / kn * (pn - p)
        rel = np.linalg.norm(pn - p) / max(np.linalg.norm(pn), 1e-30)
        p, k, fprev = pn, kn, f
        if rel < tol: break
    return p

def gauss_otf(s, T):
    h = np.zeros(T)
    if s == 0: h[0] = 1
    else:
        r = int(np.ceil(3 * s)); d = np.arange(-r, r + 1); g = np.exp(-d**2 / (2 * s * s)); g /= g.sum()
        for di, gi in zip(d, g): h[di % T] += gi
    return np.real(np.fft.fft(h))

def wiener(t, a, sig, T=64, K=0.01):
    q = t / a; H, W = q.shape; half = T // 2
    acc = np.zeros_like(q); ws = np.zeros_like(q)
    w1 = np.sin(np.pi * (np.arange(T) + 0.5) / T) ** 2
    def refl(i, n):
        i = np.mod(i, 2 * n); return np.where(i < n, i, 2 * n - 1 - i)
    for ty in range(-half, H, half):
        for tx in range(-half, W, half):
            yy = refl(np.arange(ty, ty + T), H); xx = refl(np.arange(tx, tx + T), W)
            tile = q[np.ix_(yy, xx)]
            cy, cx = refl(np.array([ty + half]), H)[0], refl(np.array([tx + half]), W)[0]
            h = gauss_otf(float(sig[cy, cx]), T); Hf = np.outer(h, h)
            out = np.clip(np.real(np.fft.ifft2(Hf * np.fft.fft2(tile) / (Hf**2 + K))), 0, 1)
            for i in range(T):
                y = ty + i
                if y < 0 or y >= H: continue
                for_x = [(j, tx + j) for j in range(T) if 0 <= tx + j < W]
                js = np.array([j for j, _ in for_x]); xs_ = np.array([x for _, x in for_x])
                acc[y, xs_] += w1[i] * w1[js] * out[i, js]; ws[y, xs_] += w1[i] * w1[js]
    return acc / ws

img, dep, focus = sys.argv[1], sys.argv[2], float(sys.argv[3])
T = load_gray(img); D = load_depth(dep)
sig = 3.0 / 255 * np.abs(D - focus); a = 1 / (0.15 * D / 255 + 1) ** 2
ts = T / 1.15**2
A = blur_matrix(sig); F = sp.diags(a.ravel()) @ A
def score(p):
    fp = (F @ p.ravel()).reshape(T.shape)
    mse = np.mean((fp - ts) ** 2)
    return 10 * np.log10(1 / mse), structural_similarity(fp, ts, gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=1.0)
t = ts.ravel()
res = {'none': ts, 'zhang-nayar': zhang_nayar(F, t).reshape(T.shape), 'upper-limit': upper_limit(F, t).reshape(T.shape), 'wiener': wiener(ts, a, sig)}
for name, p in res.items():
    ps, ss = score(p)
    line = "%-12s ref PSNR %.3f SSIM %.4f" % (name, ps, ss)
    try:
        got = read_pfm(sys.argv[4] + name + '.pfm'); gp, gs = score(got)
        line += " | prodeb PSNR %.3f SSIM %.4f | max|dP| %.2g" % (gp, gs, np.abs(got - p).max())
    except FileNotFoundError: pass
    print(line)
