#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""prodeb, PyTorch and ONNX Runtime timed in one run on this machine.

Inference of ProDebNet (docs/design.md §2) at C = 8, 16, 32, 64 and 256x256, 512x512, 608x864 on
1 and 2 threads, and a training step (batch 8, 256x256, Adam) at C = 16 and 32:

- prodeb: build/benchmarks/bench_prodebnet (its own medians), run from this script;
- PyTorch (Debian's python3-torch) at its best on this machine: tcmalloc preloaded when
  libtcmalloc.so.4 is installed (the script re-executes itself with LD_PRELOAD), OpenBLAS
  when installed, and the fastest of NCHW, channels-last and a frozen JIT trace;
- ONNX Runtime (npm onnxruntime-node, CPU): the PyTorch definition exported with
  torch.onnx.export, all graph optimisations, 1 or 2 intra-op threads (benchmarks/ort_time.js);
  and its int8 copy in QDQ form (Debian's python3-onnx; qdq_model below): every 3x3 convolution
  with u8 activations (QuantizeLinear/DequantizeLinear on its input and after its ReLU) and s8
  per-output-channel weights, int32 bias, which ONNX Runtime runs as QLinearConv; transposed
  convolutions, pooling and the sigmoid head stay fp32, as in prodeb's int8. The scales are
  placeholders (one activation scale throughout, weights by their range): the time of ONNX
  Runtime's int8 kernels does not depend on them, only the accuracy would. Its scales are static,
  so prodeb's int8 runs with static scales too (bench_prodebnet --precision int8 --calibrated, as a
  calibrated model file does).

The weights are random (He); time does not depend on them. The PyTorch training step uses the
same loss as prodeb's trainer, (1 - SSIM(T', F(P))) + (1 - SSIM(T, T-hat)), with F a fixed
Gaussian blur (sigma 1.5) and attenuation: cheaper than prodeb's spatially varying F, so the
ratio is conservative; so is prodeb's side, whose training time includes sampling each scene
(the forward model applied to the target). prodeb's numbers come from its own benchmark run at
the start, PyTorch's and ONNX Runtime's after it. Prints tables with the ratios prodeb / best other.

    /usr/bin/python3 benchmarks/side_by_side.py --prodeb build/benchmarks/bench_prodebnet \
        [--ort-modules DIR/node_modules] [--quick] [--int8]
"""
import argparse
import glob
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def preload_tcmalloc():
    """Re-executes under LD_PRELOAD=libtcmalloc.so.4 when it exists and is not loaded yet."""
    if "tcmalloc" in os.environ.get("LD_PRELOAD", ""):
        return "preloaded"
    libs = glob.glob("/usr/lib/*/libtcmalloc.so.4") + glob.glob("/usr/lib/libtcmalloc.so.4")
    if not libs:
        return "not installed (glibc malloc: PyTorch is slower)"
    env = dict(os.environ, LD_PRELOAD=libs[0])
    os.execve(sys.executable, [sys.executable] + sys.argv, env)


TCMALLOC = preload_tcmalloc()

import torch  # noqa: E402  (after the re-exec)
import torch.nn.functional as Fn  # noqa: E402

sys.path.insert(0, HERE)
from torch_compare import ProDebNet  # noqa: E402


def parameter_shapes(c):
    """Parameter shapes of ProDebNet at width c, derived from the layer table of design §2."""
    # (name, in, out, kind): kind "conv" (3x3) or "up" (2x2 transposed, weight [in, out, 2, 2]).
    s = [("s1", 1, c), ("s2", c, c), ("s3", c, 2 * c), ("s4", 2 * c, 2 * c), ("s5", 2 * c, 4 * c), ("s6", 4 * c, 4 * c),
         ("s7", 4 * c, 2 * c), ("s8", 4 * c, 2 * c), ("s9", 2 * c, 2 * c), ("s10", 2 * c, c), ("s11", 2 * c, c), ("s12", c, c)]
    shapes = {}
    for name, i, o in s:
        up = name in ("s7", "s10")
        shapes[name] = (i, o, up)
        # M's layer has the same output and twice the inputs (its own input plus S's, injected).
        shapes["m" + name[1:]] = (2 * i, o, up)
    shapes["t_head"] = (c, 1, False)
    shapes["p_head"] = (2 * c, 1, False)
    params = {}
    g = torch.Generator().manual_seed(c)
    for name, (i, o, up) in shapes.items():
        k = 2 if up else 3
        fan_in = i * k * k if not up else i
        w = torch.randn((i, o, k, k) if up else (o, i, k, k), generator=g) * math.sqrt(2.0 / fan_in)
        params[name + ".weight"] = (w.shape, w.flatten())
        params[name + ".bias"] = ((o, 1, 1, 1), torch.zeros(o))
    return params


def median_ms(f, repeats, warmup=3):
    """Median of `repeats` (made odd) timed calls after `warmup` calls (a frozen JIT trace is
    optimised by PyTorch's profiling executor during its first runs)."""
    repeats += 1 - repeats % 2
    for _ in range(warmup):
        f()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return 1e3 * sorted(times)[len(times) // 2]


def torch_inference(net, net_cl, h, w, threads, repeats):
    """Median ms of the fastest PyTorch variant, and its name."""
    torch.set_num_threads(threads)
    t, r = torch.full((1, 1, h, w), 0.5), torch.full((1, 1, h, w), 0.4)
    cl = lambda x: x.contiguous(memory_format=torch.channels_last)  # noqa: E731
    res = {}
    with torch.no_grad():
        res["NCHW"] = median_ms(lambda: net(t, r), repeats)
        res["channels-last"] = median_ms(lambda: net_cl(cl(t), cl(r)), repeats)
        traced = torch.jit.freeze(torch.jit.trace(TracedWrapper(net_cl).eval(), (cl(t), cl(r)), check_trace=False))
        res["frozen JIT (channels-last)"] = median_ms(lambda: traced(cl(t), cl(r)), repeats)
    best = min(res, key=res.get)
    return res[best], best, res


class TracedWrapper(torch.nn.Module):
    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, t, r):
        return self.net(t, r)


def ort_inference(net, h, w, threads, repeats, modules, tmp, int8=False):
    path = os.path.join(tmp, f"prodebnet_{h}x{w}.onnx")
    if not os.path.exists(path):
        t, r = torch.full((1, 1, h, w), 0.5), torch.full((1, 1, h, w), 0.4)
        torch.onnx.export(TracedWrapper(net).eval(), (t, r), path, input_names=["t", "r"], output_names=["p"], opset_version=13)
    if int8:
        q = os.path.join(tmp, f"prodebnet_{h}x{w}_qdq.onnx")
        if not os.path.exists(q) and qdq_model(path, q) is None:
            raise RuntimeError("python3-onnx is not installed (apt-get install python3-onnx)")
        path = q
    env = dict(os.environ, NODE_PATH=modules)
    env.pop("LD_PRELOAD", None)
    out = subprocess.run(["node", os.path.join(HERE, "ort_time.js"), path, str(h), str(w), str(threads), str(repeats)],
                         capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise RuntimeError("ONNX Runtime failed: " + out.stderr.strip())
    d = json.loads(out.stdout)
    return d["ms"], d["version"]


def qdq_model(src, dst):
    """The int8 QDQ form of an exported fp32 model (see the module docstring); None without python3-onnx."""
    try:
        import numpy as np
        import onnx
        from onnx import helper, numpy_helper, TensorProto
    except ImportError:
        return None
    m = onnx.load(src)
    g = m.graph
    inits = {t.name: t for t in g.initializer}
    # The exporter may write parameters as Constant nodes: read those as initializers too.
    for n in g.node:
        if n.op_type == "Constant" and n.attribute and n.attribute[0].name == "value":
            inits[n.output[0]] = n.attribute[0].t
    consumers = {}
    for n in g.node:
        for i in n.input:
            consumers.setdefault(i, []).append(n)
    act_scale, act_zero = "qdq_act_scale", "qdq_act_zero"
    g.initializer.extend([numpy_helper.from_array(np.array(0.02, dtype=np.float32), act_scale),
                          numpy_helper.from_array(np.array(0, dtype=np.uint8), act_zero)])
    new_nodes, counter = [], [0]

    def qdq(tensor):
        counter[0] += 1
        q, dq = f"{tensor}_q{counter[0]}", f"{tensor}_dq{counter[0]}"
        new_nodes.append(helper.make_node("QuantizeLinear", [tensor, act_scale, act_zero], [q]))
        new_nodes.append(helper.make_node("DequantizeLinear", [q, act_scale, act_zero], [dq]))
        return dq

    relu_outputs = set()
    for n in g.node:
        if n.op_type != "Conv" or n.input[1] not in inits:
            continue
        w = numpy_helper.to_array(inits[n.input[1]]).astype(np.float32)
        if w.shape[2:] != (3, 3) or n.output[0] not in consumers or consumers[n.output[0]][0].op_type != "Relu":
            continue  # the sigmoid head stays fp32
        relu_outputs.add(consumers[n.output[0]][0].output[0])
        o = w.shape[0]
        ws = np.maximum(np.abs(w).reshape(o, -1).max(axis=1), 1e-8) / 127.0
        wq = np.clip(np.round(w / ws[:, None, None, None]), -127, 127).astype(np.int8)
        name = n.name or n.output[0]
        g.initializer.extend([numpy_helper.from_array(wq, name + "_wq"), numpy_helper.from_array(ws.astype(np.float32), name + "_ws"),
                              numpy_helper.from_array(np.zeros(o, dtype=np.int8), name + "_wz")])
        new_nodes.append(helper.make_node("DequantizeLinear", [name + "_wq", name + "_ws", name + "_wz"], [name + "_wdq"], axis=0))
        inputs = [qdq(n.input[0]), name + "_wdq"]
        if len(n.input) > 2 and n.input[2]:
            b = numpy_helper.to_array(inits[n.input[2]]).astype(np.float32)
            bs = (0.02 * ws).astype(np.float32)
            g.initializer.extend([numpy_helper.from_array(np.round(b / bs).astype(np.int32), name + "_bq"),
                                  numpy_helper.from_array(bs, name + "_bs"), numpy_helper.from_array(np.zeros(o, dtype=np.int32), name + "_bz")])
            new_nodes.append(helper.make_node("DequantizeLinear", [name + "_bq", name + "_bs", name + "_bz"], [name + "_bdq"], axis=0))
            inputs.append(name + "_bdq")
        del n.input[:]
        n.input.extend(inputs)
    # Q/DQ after each quantised convolution's ReLU: its consumers read the dequantised copy.
    for r in relu_outputs:
        dq = qdq(r)
        for c in consumers.get(r, []):
            for k, i in enumerate(c.input):
                if i == r:
                    c.input[k] = dq
        for out in g.output:
            if out.name == r:
                raise RuntimeError("a graph output follows a quantised convolution")
    # Producers before consumers: the Q/DQ nodes first is not topological; sort.
    nodes = list(g.node) + new_nodes
    produced = {i.name for i in g.input} | set(inits) | {t.name for t in g.initializer}
    ordered = []
    while nodes:
        rest = []
        for n in nodes:
            if all(i == "" or i in produced for i in n.input):
                ordered.append(n)
                produced.update(n.output)
            else:
                rest.append(n)
        if len(rest) == len(nodes):
            raise RuntimeError("QDQ graph has a cycle")
        nodes = rest
    del g.node[:]
    g.node.extend(ordered)
    onnx.save(m, dst)
    return dst


def gaussian_window(sigma=1.5, radius=5):
    x = torch.arange(-radius, radius + 1, dtype=torch.float32)
    g = torch.exp(-x * x / (2 * sigma * sigma))
    return g / g.sum()


def ssim(x, y, g):
    """design §5's SSIM (Gaussian window 11 taps, sigma 1.5, reflect borders, crop 5)."""
    k = g.view(1, 1, 1, -1)

    def filt(z):
        z = Fn.pad(z, (5, 5, 5, 5), mode="reflect")
        return Fn.conv2d(Fn.conv2d(z, k), k.transpose(2, 3))

    mx, my = filt(x), filt(y)
    vx, vy, cxy = filt(x * x) - mx * mx, filt(y * y) - my * my, filt(x * y) - mx * my
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    s = ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))
    return s[..., 5:-5, 5:-5].mean()


def torch_training(width, crop, threads, repeats):
    """Images/s of one Adam step at batch 8, channels-last (the faster layout for training too)."""
    torch.set_num_threads(threads)
    params = parameter_shapes(width)
    tensors = []
    net = ProDebNet(params).channels_last()
    for k in net.p:
        net.p[k] = net.p[k].clone().requires_grad_(True)
        tensors.append(net.p[k])
    opt = torch.optim.Adam(tensors, lr=1e-3)
    g = gaussian_window()
    blur = torch.cat([g.view(1, 1, 1, -1)])
    cl = lambda x: x.contiguous(memory_format=torch.channels_last)  # noqa: E731
    t = cl(torch.rand(8, 1, crop, crop))
    atten = torch.full((8, 1, crop, crop), 0.8)

    def F(p):
        z = Fn.pad(p, (5, 5, 5, 5), mode="reflect")
        return atten * Fn.conv2d(Fn.conv2d(z, blur), blur.transpose(2, 3))

    r = cl(F(t))
    ts = t / 1.15 ** 2

    def step():
        opt.zero_grad()
        p, t_hat = net(t, r, with_t_hat=True)  # both heads end in a sigmoid
        loss = (1 - ssim(ts, F(p), g)) + (1 - ssim(t, t_hat, g))
        loss.backward()
        opt.step()

    return 8.0 / (median_ms(step, repeats, warmup=1) / 1e3)


def prodeb_numbers(bench, quick, extra=()):
    out = subprocess.run([bench] + (["--quick"] if quick else []) + list(extra), capture_output=True, text=True, check=True).stdout
    inf, train = {}, {}
    for line in out.splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|\s*(\d+)x(\d+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|\s*[\d.]+\s*\|\s*\d+\s*\|", line)
        if m:
            inf[(int(m.group(1)), int(m.group(2)), int(m.group(3)))] = (float(m.group(4)), float(m.group(5)))
        m = re.match(r"\|\s*(\d+)\s*\|\s*(\d+)x(\d+)\s*\|\s*8\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|", line)
        if m:
            train[(int(m.group(1)), int(m.group(2)))] = (float(m.group(4)), float(m.group(5)))
    return inf, train, out.splitlines()[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--prodeb", required=True, help="build/benchmarks/bench_prodebnet")
    ap.add_argument("--ort-modules", default=os.environ.get("NODE_PATH", os.path.join(os.getcwd(), "node_modules")),
                    help="the node_modules folder holding onnxruntime-node (npm install --ignore-scripts onnxruntime-node)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="256x256 and C <= 32 only, training at C=16 on 128x128 crops")
    ap.add_argument("--int8", action="store_true", help="also prodeb's int8 (bench_prodebnet --precision int8 --calibrated) against ONNX Runtime's QDQ model")
    a = ap.parse_args()
    widths = [8, 16, 32] if a.quick else [8, 16, 32, 64]
    sizes = [(256, 256)] if a.quick else [(256, 256), (512, 512), (608, 864)]
    openblas = "installed" if glob.glob("/usr/lib/*/libopenblas*.so*") or glob.glob("/usr/lib/*/openblas*/libblas.so*") else "not installed"
    print(f"PyTorch {torch.__version__} (tcmalloc: {TCMALLOC}; OpenBLAS: {openblas})")
    inf, train, prodeb_head = prodeb_numbers(a.prodeb, a.quick)
    inf8 = prodeb_numbers(a.prodeb, a.quick, ["--precision", "int8", "--calibrated"])[0] if a.int8 else {}
    print(f"prodeb: {prodeb_head}\n")
    print("| C | size | threads | prodeb ms | PyTorch best ms (variant) | ONNX Runtime ms | prodeb / best other |"
          + (" prodeb int8 ms | ONNX Runtime int8 (QDQ) ms | prodeb int8 / ORT int8 |" if a.int8 else ""))
    print("|---:|---|---:|---:|---:|---:|---:|" + ("---:|---:|---:|" if a.int8 else ""))
    with tempfile.TemporaryDirectory() as tmp:
        for c in widths:
            params = parameter_shapes(c)
            net, net_cl = ProDebNet(params), ProDebNet(params).channels_last()
            for h, w in sizes:
                sub = os.path.join(tmp, f"c{c}")
                os.makedirs(sub, exist_ok=True)
                for threads in (1, 2):
                    pt, variant, _ = torch_inference(net, net_cl, h, w, threads, a.repeats)
                    try:
                        ort_ms, ort_version = ort_inference(net, h, w, threads, a.repeats, a.ort_modules, sub)
                    except (RuntimeError, FileNotFoundError) as e:
                        ort_ms, ort_version = float("nan"), str(e)
                    ours = inf.get((c, h, w), (float("nan"),) * 2)[threads - 1]
                    best = min(pt, ort_ms) if not math.isnan(ort_ms) else pt
                    row = f"| {c} | {h}x{w} | {threads} | {ours:.1f} | {pt:.1f} ({variant}) | {ort_ms:.1f} | {ours / best:.2f} |"
                    if a.int8:
                        try:
                            ort8 = ort_inference(net, h, w, threads, a.repeats, a.ort_modules, sub, int8=True)[0]
                        except (RuntimeError, FileNotFoundError) as e:
                            ort8 = float("nan")
                            print(f"ONNX Runtime int8: {e}", file=sys.stderr)
                        ours8 = inf8.get((c, h, w), (float("nan"),) * 2)[threads - 1]
                        row += f" {ours8:.1f} | {ort8:.1f} | {ours8 / ort8:.2f} |"
                    print(row, flush=True)
        print(f"\nONNX Runtime {ort_version}")
    crop = 128 if a.quick else 256  # the crops bench_prodebnet trains at (--quick: 128 only)
    print(f"\n| C | training (batch 8, {crop}x{crop}) | threads | prodeb images/s | PyTorch images/s | prodeb / PyTorch |")
    print("|---:|---|---:|---:|---:|---:|")
    for c in ([16] if a.quick else [16, 32]):
        for threads in (1, 2):
            pt = torch_training(c, crop, threads, max(3, a.repeats // 2))
            ours = train.get((c, crop), (float("nan"),) * 2)[threads - 1]
            print(f"| {c} | Adam step | {threads} | {ours:.2f} | {pt:.2f} | {ours / pt:.2f} |", flush=True)


if __name__ == "__main__":
    main()
