#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Resource limits and full disks through the CLI (docs/robustness.md).

    limits_cli_test.py EXE DATA WORK

Every case runs EXE under an address-space limit of 4 GiB, so that a check that came after an
allocation of what a file claims would show as an out-of-memory error instead of the message
expected. Cases:
  * a PGM claiming 100000x100000 pixels: exit 1 naming the pixel limit; with --max-pixels raised,
    the side limit; with both raised, the file is found truncated (nothing allocated first);
  * a model claiming 2^40 parameters: exit 1 naming the parameter limit; raised, truncated;
  * PFM scales: negative (little-endian) and positive work, zero and 1e39 are errors;
  * a full disk (RLIMIT_FSIZE, SIGXFSZ ignored) while writing an output image and while writing a
    training checkpoint: exit 1 with a clear error, the previous file intact, no temporary left.
"""
import hashlib
import os
import resource
import shutil
import signal
import struct
import subprocess
import sys

FAILURES = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        FAILURES.append(what)


def limited(fsize=None):
    def pre():
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
        if fsize is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
    return pre


def run(exe, args, fsize=None):
    return subprocess.run([exe] + args, capture_output=True, text=True, preexec_fn=limited(fsize))


def expect(exe, args, rc, text, what, fsize=None):
    r = run(exe, args, fsize)
    check(r.returncode == rc and text in r.stderr, "%s: exit %d (want %d), stderr has '%s'%s" %
          (what, r.returncode, rc, text, "" if text in r.stderr else ": " + r.stderr.strip()[-400:]))
    return r


def sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def temporaries(folder):
    return [n for n in os.listdir(folder) if ".prodeb-tmp-" in n]


def pfm(w, h, scale, value=0.5):
    """A grey PFM of w x h samples `value`, in the byte order its scale's sign gives."""
    order = "<" if scale.startswith("-") else ">"
    return ("Pf\n%d %d\n%s\n" % (w, h, scale)).encode() + struct.pack(order + "%df" % (w * h), *([value] * (w * h)))


def model_claiming(source, out, values_log2):
    """The shipped model with its first tensor claiming 2^values_log2 values."""
    b = bytearray(open(source, "rb").read())
    pos = 8 + 4
    (n,) = struct.unpack_from("<I", b, pos)
    pos += 4 + n + 4 + 4  # name, width, tensor count
    (n,) = struct.unpack_from("<I", b, pos)
    pos += 4 + n + 4  # tensor name, rank
    half = values_log2 // 2
    struct.pack_into("<IIIIQ", b, pos, 1 << half, 1 << (values_log2 - half), 1, 1, 1 << values_log2)
    open(out, "wb").write(bytes(b))


def main():
    exe, data, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    image = os.path.join(data, "sample_image.png")
    depth = os.path.join(data, "sample_depth.png")

    # ---- images claiming 100000x100000 pixels ----
    huge = os.path.join(work, "huge.pgm")
    open(huge, "wb").write(b"P5 100000 100000 255\n" + bytes(64))
    project = ["project", "--image", huge, "--depth", depth, "--out", os.path.join(work, "never.pfm")]
    expect(exe, project, 1, "exceeds the limit of 268435456 pixels (--max-pixels)", "100000x100000 image")
    expect(exe, project + ["--max-pixels", "10000000000"], 1, "exceeds the limit of 65536 pixels per side (--max-side)",
           "100000x100000 image, --max-pixels 1e10")
    expect(exe, project + ["--max-pixels", "10000000000", "--max-side", "100000"], 1, "truncated",
           "100000x100000 image, both limits raised")
    expect(exe, project + ["--max-pixels", "0"], 2, "--max-pixels", "--max-pixels 0")
    expect(exe, project + ["--max-side", "x"], 2, "--max-side", "--max-side x")
    check(not os.path.exists(os.path.join(work, "never.pfm")), "no output after the refusals")

    # ---- a model claiming 2^40 parameters ----
    shipped = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models", "prodebnet_default.pdnm")
    if os.path.exists(shipped):
        crafted = os.path.join(work, "claims_2e40.pdnm")
        model_claiming(shipped, crafted, 40)
        comp = ["compensate", "--target", image, "--observed", image, "--model", crafted, "--out", os.path.join(work, "never.png")]
        expect(exe, comp, 1, "claims 1099511627776 parameters, more than the limit of 67108864", "model claiming 2^40 parameters")
        expect(exe, comp + ["--max-model-parameters", str(1 << 40)], 1, "truncated", "2^40 parameters, limit raised")
        expect(exe, comp + ["--max-model-parameters", "1000"], 1, "(--max-model-parameters)", "--max-model-parameters 1000")
    else:
        print("note: no shipped model in this checkout; the model limit is checked by the unit tests")

    # ---- PFM scales ----
    for scale, ok in (("-1", True), ("1.0", True), ("-0.0039", True), ("0", False), ("1e39", False), ("-1e-50", False)):
        f = os.path.join(work, "scale.pfm")
        open(f, "wb").write(pfm(4, 4, scale))
        args = ["project", "--image", f, "--sigma-map", f, "--atten-map", f, "--out", os.path.join(work, "scaled.pfm")]
        if ok:
            expect(exe, args, 0, "", "PFM scale %s" % scale)
        else:
            expect(exe, args, 1, "scale", "PFM scale %s refused" % scale)

    # ---- a full disk while writing an output image ----
    out = os.path.join(work, "out.pfm")
    proj = ["project", "--image", image, "--depth", depth, "--out", out]
    expect(exe, proj, 0, "", "project (output written)")
    before = sha(out)
    expect(exe, proj, 1, "File too large", "project with RLIMIT_FSIZE 4096", fsize=4096)
    check(sha(out) == before, "the previous output is intact")
    check(temporaries(work) == [], "no temporary file left after the failed write: %s" % temporaries(work))

    # ---- a full disk while writing a checkpoint ----
    model = os.path.join(work, "train.pdnm")
    train = ["train", "--images", data, "--depths", data, "--width", "8", "--steps", "4", "--crop", "16", "--batch", "1",
             "--validation-every", "0", "--validation-samples", "0", "--checkpoint-every", "2", "--threads", "1", "--out", model]
    expect(exe, train + ["--stop-after", "2"], 0, "stopped at step 2", "train to step 2")
    ckpt_sha, model_sha = sha(model + ".ckpt"), sha(model)
    limit = os.path.getsize(model) + 1024  # the model fits, the checkpoint (weights and Adam's moments) does not
    check(os.path.getsize(model + ".ckpt") > limit, "the checkpoint is larger than the file size limit")
    expect(exe, train + ["--resume"], 1, "File too large", "resume with RLIMIT_FSIZE below the checkpoint's size", fsize=limit)
    check(sha(model + ".ckpt") == ckpt_sha, "the previous checkpoint is intact")
    check(sha(model) == model_sha, "the previous model is intact")
    check(temporaries(work) == [], "no temporary file left after the failed checkpoint: %s" % temporaries(work))
    expect(exe, train + ["--resume"], 0, "resumed from", "resume once the disk has room again")

    if FAILURES:
        print("%d check(s) failed" % len(FAILURES), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
