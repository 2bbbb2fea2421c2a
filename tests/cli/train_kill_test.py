#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Crash-safe training: `prodeb train` killed with SIGKILL at random moments, then resumed.

    train_kill_test.py EXE DATA WORK [--trials N] [--seed S]

A reference run trains without interruption. Each trial starts the same run, kills it with SIGKILL
after a random delay (anywhere from its set-up to its end), and checks that
  * the checkpoint MODEL.ckpt exists (one is written before the first step) and loads: `--resume`
    accepts it;
  * resuming loses at most the steps since the last checkpoint: the step it resumes from is at
    most --checkpoint-every below the last step the killed run reported;
  * the resumed run ends with the reference model, byte for byte, and a log with one row per step.
Exit status 1 on the first failure, naming the trial. EXE may be a wrapper (e.g. an emulator).
"""
import argparse
import hashlib
import os
import random
import re
import signal
import subprocess
import sys
import time

STEPS = 12
CHECKPOINT_EVERY = 3


def train_args(data, out):
    return ["train", "--images", data, "--depths", data, "--width", "8", "--steps", str(STEPS), "--crop", "16",
            "--batch", "2", "--procedural", "0.5", "--validation-every", "0", "--validation-samples", "0",
            "--checkpoint-every", str(CHECKPOINT_EVERY), "--threads", "1", "--seed", "5", "--out", out]


def sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def last_reported_step(stderr_text):
    """The last step the run printed as done ('[k/N]' in its progress line), 0 if none."""
    steps = re.findall(r"\[(\d+)/%d\]" % STEPS, stderr_text)
    return int(steps[-1]) if steps else 0


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("exe")
    ap.add_argument("data")
    ap.add_argument("work")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    rng = random.Random(a.seed)

    ref = os.path.join(a.work, "reference.pdnm")
    t0 = time.monotonic()
    r = subprocess.run([a.exe] + train_args(a.data, ref), capture_output=True, text=True)
    duration = time.monotonic() - t0
    if r.returncode != 0:
        fail("the uninterrupted run failed (%d): %s" % (r.returncode, r.stderr))
    reference = sha(ref)
    print("reference run: %d steps in %.2f s" % (STEPS, duration))

    killed_in_training = 0
    lost = []
    for trial in range(a.trials):
        out = os.path.join(a.work, "trial%d.pdnm" % trial)
        ckpt = out + ".ckpt"
        for p in (out, ckpt, out + ".log.csv"):
            if os.path.exists(p):
                os.remove(p)
        delay = rng.uniform(0.0, duration)
        err_path = os.path.join(a.work, "trial%d.stderr" % trial)
        with open(err_path, "w") as err:
            p = subprocess.Popen([a.exe] + train_args(a.data, out), stdout=subprocess.DEVNULL, stderr=err)
            try:
                p.wait(timeout=delay)
                finished = True
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGKILL)
                p.wait()
                finished = False
        with open(err_path) as f:
            killed_stderr = f.read()
        done = last_reported_step(killed_stderr)
        what = "trial %d (killed after %.2f s, at step %d)" % (trial, delay, done) if not finished else "trial %d (finished)" % trial
        if not os.path.exists(ckpt):
            # Only a run still in its set-up (reading images, before step 0's checkpoint) has none.
            if done != 0 or finished:
                fail(what + ": no checkpoint, although the run had started training")
            r = subprocess.run([a.exe] + train_args(a.data, out) + ["--resume"], capture_output=True, text=True)
            if r.returncode != 1 or "cannot open" not in r.stderr:
                fail(what + ": --resume without a checkpoint did not fail clearly (%d): %s" % (r.returncode, r.stderr))
            resume_args = []
            print("%s: killed in its set-up, before any checkpoint; started anew" % what)
        else:
            resume_args = ["--resume"]
        r = subprocess.run([a.exe] + train_args(a.data, out) + resume_args, capture_output=True, text=True)
        if r.returncode != 0:
            fail(what + ": the resumed run failed (%d): %s" % (r.returncode, r.stderr))
        if resume_args:
            m = re.search(r"resumed from .* at step (\d+)", r.stderr)
            if not m:
                fail(what + ": the resumed run did not say where it resumed: " + r.stderr)
            start = int(m.group(1))
            if done - start > CHECKPOINT_EVERY or start > done:
                fail(what + ": resumed at step %d, the killed run had done %d (checkpoints every %d)" % (start, done, CHECKPOINT_EVERY))
            if not finished:
                killed_in_training += 1
                lost.append(done - start)
            print("%s: resumed at step %d (lost %d)" % (what, start, done - start))
        if sha(out) != reference:
            fail(what + ": the resumed run's model differs from the uninterrupted run's")
        with open(out + ".log.csv") as f:
            rows = [line.split(",")[0] for line in f.read().splitlines()[1:]]
        if rows != [str(s) for s in range(1, STEPS + 1)]:
            fail(what + ": the log's steps are %s, expected 1..%d once each" % (",".join(rows), STEPS))
    print("%d trials: %d killed while training, all resumed to the reference model (steps lost: max %d, mean %.1f)" %
          (a.trials, killed_in_training, max(lost) if lost else 0, sum(lost) / len(lost) if lost else 0.0))


if __name__ == "__main__":
    main()
