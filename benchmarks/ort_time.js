// SPDX-License-Identifier: MIT
// Times one ONNX model in ONNX Runtime (npm onnxruntime-node, CPU), for benchmarks/side_by_side.py.
//
//   node benchmarks/ort_time.js MODEL.onnx H W THREADS REPEATS
// Inputs "t" and "r" of shape [1, 1, H, W] (constant 0.5 and 0.4); all graph optimisations,
// sequential execution, THREADS intra-op threads. Prints the median ms of REPEATS runs after a
// warm-up, as one JSON object.
"use strict";
const ort = require("onnxruntime-node");

async function main() {
    const [model, h, w, threads, repeats] = process.argv.slice(2);
    const H = Number(h), W = Number(w), n = Number(repeats);
    const session = await ort.InferenceSession.create(model, {
        graphOptimizationLevel: "all",
        executionMode: "sequential",
        intraOpNumThreads: Number(threads),
        interOpNumThreads: 1,
    });
    const feeds = {
        t: new ort.Tensor("float32", new Float32Array(H * W).fill(0.5), [1, 1, H, W]),
        r: new ort.Tensor("float32", new Float32Array(H * W).fill(0.4), [1, 1, H, W]),
    };
    await session.run(feeds);
    const times = [];
    for (let i = 0; i < n; ++i) {
        const t0 = process.hrtime.bigint();
        await session.run(feeds);
        times.push(Number(process.hrtime.bigint() - t0) / 1e6);
    }
    times.sort((a, b) => a - b);
    console.log(JSON.stringify({ ms: times[Math.floor(times.length / 2)], version: require("onnxruntime-node/package.json").version }));
}

main().catch((e) => {
    console.error(String(e));
    process.exit(1);
});
