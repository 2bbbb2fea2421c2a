#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""mpi_cli_test.py PRODEB DATA WORK MPIEXEC [NP...]: the tool under mpirun (docs/distributed.md,
docs/benchmarks.md). `mpirun -np N prodeb train` ends with the one-process run's model and
checkpoint byte for byte, for each N given (default 2 3; 1 is `mpirun -np 1`), also when a run of one N is resumed by
another, and its log has the same rows (but the timing column); `mpirun -np N prodeb eval` prints
the one-process table and writes its CSV, but for the times; a command that does not run under MPI
is refused with exit code 2."""
import hashlib
import os
import shutil
import subprocess
import sys

prodeb, data, work, mpiexec = sys.argv[1:5]
counts = [int(n) for n in sys.argv[5:]] or [2, 3]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
# Root in a container: Open MPI wants to be told; no ptrace there for its shared-memory single copy.
env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_btl_vader_single_copy_mechanism="none")
common = ["train", "--images", data, "--depths", data, "--width", "8", "--steps", "4", "--crop", "32", "--batch", "5",
          "--procedural", "0.5", "--validation-every", "0", "--validation-samples", "0", "--checkpoint-every", "100",
          "--threads", "1", "--seed", "7"]
failures = []


def launch(np_, args):
    launcher = [mpiexec, "--oversubscribe", "-np", str(np_)] if np_ else []
    cmd = launcher + [prodeb] + args
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}:\n{r.stderr[-3000:]}")
    return r


def run(np_, out, *extra):
    return launch(np_, common + ["--out", os.path.join(work, out)] + list(extra)).stderr


def digest(name):
    with open(os.path.join(work, name), "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def rows(name):  # the log without its timing column
    with open(os.path.join(work, name)) as f:
        return [line.rsplit(",", 1)[0] for line in f]


run(0, "single.pdnm")
for n in counts:
    err = run(n, f"np{n}.pdnm")
    if n > 1 and f"in each of {n} processes (MPI)" not in err:
        failures.append(f"N={n}: the run does not say it ran on {n} processes:\n{err}")
    for suffix in ("", ".ckpt"):
        if digest(f"np{n}.pdnm{suffix}") != digest(f"single.pdnm{suffix}"):
            failures.append(f"N={n}: {'checkpoint' if suffix else 'model'} differs from the one-process run's")
    if rows(f"np{n}.pdnm.log.csv") != rows("single.pdnm.log.csv"):
        failures.append(f"N={n}: the log's rows differ from the one-process run's")
# Stopped after 2 steps on the first N, resumed on the last (or on one process).
first = next((n for n in counts if n > 1), counts[0])
last = counts[-1] if counts[-1] != first else 0
run(first, "joined.pdnm", "--stop-after", "2")
if digest("joined.pdnm") == digest("single.pdnm"):
    failures.append("the model after 2 of 4 steps equals the finished one: the test cannot tell them apart")
run(last, "joined.pdnm", "--resume")
if digest("joined.pdnm") != digest("single.pdnm"):
    failures.append(f"stopped on {first} processes and resumed on {last}: the model differs from the one-process run's")
# eval: the same table and CSV, the times (columns of milliseconds) aside.
evaluation = ["eval", "--images", data, "--depths", "procedural", "--crop", "32", "--methods", "none,zhang-nayar:3,wiener,prodebnet",
              "--threads-list", "1", "--repeats", "1"]


def without_times(text, sep):
    """The table's or CSV's rows without the columns whose header names milliseconds."""
    out, drop = [], None
    for line in text.splitlines():
        cells = [c.strip() for c in line.split(sep)]
        if drop is None and any(c.startswith("ms") or c.endswith("ms") or "_ms" in c or c.startswith("ms_") for c in cells):
            drop = {i for i, c in enumerate(cells) if c.startswith("ms") or c.endswith("ms") or "_ms" in c}
        out.append([c for i, c in enumerate(cells) if not (drop and i in drop)] if len(cells) > 1 else cells)
    return out


one = launch(0, evaluation + ["--csv", os.path.join(work, "single.csv")])
for n in counts:
    many = launch(n, evaluation + ["--csv", os.path.join(work, f"np{n}.csv")])
    if n > 1 and f"shared among {n} processes" not in many.stderr:
        failures.append(f"eval N={n}: does not say the scenes were shared:\n{many.stderr[-1000:]}")
    if without_times(many.stdout, "|") != without_times(one.stdout, "|") or "zhang-nayar" not in many.stdout:
        failures.append(f"eval N={n}: the table differs from the one-process one:\n{many.stdout}\n---\n{one.stdout}")
    with open(os.path.join(work, "single.csv")) as a, open(os.path.join(work, f"np{n}.csv")) as b:
        if without_times(a.read(), ",") != without_times(b.read(), ","):
            failures.append(f"eval N={n}: the CSV differs from the one-process one")
# A command that does not run under MPI.
r = subprocess.run([mpiexec, "--oversubscribe", "-np", "2", prodeb, "selfcheck", "--size", "16"], env=env, capture_output=True,
                   text=True, timeout=300)
if r.returncode != 2 or "only train and eval do" not in r.stderr:
    failures.append(f"selfcheck under mpirun -np 2: exit {r.returncode}, {r.stderr[-500:]!r}")
for f in failures:
    print("FAIL:", f)
print(f"mpi train and eval: N = {counts}, resume {first} -> {last}: {'FAILED' if failures else 'as one process'}")
sys.exit(1 if failures else 0)
