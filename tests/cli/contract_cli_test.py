#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""What a new user of the tool meets, one case per ctest test (tests/cli/CMakeLists.txt):

    contract_cli_test.py EXE DATA WORK CASE

EXE the tool, DATA examples/data, WORK a scratch folder (emptied), CASE one of the functions named
in CASES below. Each case runs the tool as a user would and fails (exit 1, saying what) unless the
output, the exit code and the error text are what the tool's contract says (README, --help)."""
import os
import re
import shutil
import struct
import subprocess
import sys


def run(exe, args, stdout=subprocess.PIPE, stdin=None):
    p = subprocess.run([exe] + args, stdout=stdout, stderr=subprocess.PIPE, stdin=stdin, timeout=600)
    out = p.stdout.decode() if isinstance(p.stdout, bytes) else ""
    return p.returncode, out, p.stderr.decode()


def check(ok, what, detail=""):
    if not ok:
        sys.exit("FAIL: " + what + ("\n" + detail if detail else ""))
    print("ok: " + what)


def expect(exe, args, rc, text, what, stdout=subprocess.PIPE):
    got, out, err = run(exe, args, stdout)
    check(got == rc and text in err, what, "exit %d (expected %d), stderr:\n%s\nexpected to contain: %s" % (got, rc, err, text))
    return out, err


def write_pgm(path, w, h, value=lambda x, y: (x * 7 + y * 3) % 256):
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (w, h) + bytes(value(x, y) for y in range(h) for x in range(w)))


def write_pfm(path, w, h, value):
    rows = [struct.pack("<%df" % w, *[value(x, y) for x in range(w)]) for y in range(h)]
    with open(path, "wb") as f:
        f.write(b"Pf\n%d %d\n-1.0\n" % (w, h) + b"".join(reversed(rows)))  # PFM rows are stored bottom-up


def numbers(line):
    return [float(v) for v in re.findall(r"(?:PSNR|SSIM|dE00) (-?[0-9.]+|inf)", line)]


# ---- the cases ----

def sizes_wxh(exe, data, work):
    """Sizes print as WxH (width first) in results and in errors."""
    t, d, other = (os.path.join(work, n) for n in ("t40x24.pgm", "d40x24.pgm", "o24x40.pgm"))
    write_pgm(t, 40, 24)
    write_pgm(d, 40, 24, lambda x, y: 100 + x)
    write_pgm(other, 24, 40)
    rc, out, err = run(exe, ["project", "--image", t, "--depth", d, "--out", os.path.join(work, "r.pfm")])
    check(rc == 0 and "(40x24, grey)" in out, "project prints 40x24 for a 40-wide, 24-high image", out + err)
    rc, out, err = run(exe, ["baseline", "none", "--target", t, "--depth", d, "--out", os.path.join(work, "p.pfm")])
    check(rc == 0 and "(40x24, grey)" in out, "baseline prints 40x24", out + err)
    rc, out, err = run(exe, ["compensate", "--target", t, "--observed", t, "--out", os.path.join(work, "p.pfm")])
    check(rc == 0 and "prodeb compensate: 40x24 grey" in err, "compensate prints 40x24", err)
    expect(exe, ["compensate", "--target", t, "--observed", other, "--out", os.path.join(work, "p.pfm")], 1,
           "is 40x24 but observed " + other + " is 24x40", "the size mismatch error gives both sizes as WxH")
    expect(exe, ["project", "--image", other, "--depth", d, "--out", os.path.join(work, "r.pfm")], 1,
           "is 40x24 (WxH) but image '" + other + "' is 24x40", "the depth map mismatch error gives WxH")
    rc, out, err = run(exe, ["score", "--target", t, "--projected", t])
    check(rc == 0 and "40x24 grey" in out, "score prints 40x24", out + err)


def stdout_failures(exe, data, work):
    """A failed write to stdout is an error with its reason and exit code 1."""
    image, depth = os.path.join(data, "sample_image.png"), os.path.join(data, "sample_depth.png")
    with open("/dev/full", "wb") as full:
        expect(exe, ["demo", "--colour", "grey", "--out", os.path.join(work, "demo")], 1,
               "prodeb demo: error: cannot write to stdout: No space left on device", "demo > /dev/full", stdout=full)
        expect(exe, ["baseline", "none", "--target", image, "--depth", depth, "--out", os.path.join(work, "p.png")], 1,
               "prodeb baseline: error: cannot write to stdout: No space left on device", "baseline > /dev/full", stdout=full)
        expect(exe, ["score", "--target", image, "--projected", image], 1, "cannot write to stdout: No space left on device",
               "score > /dev/full", stdout=full)
        expect(exe, ["--help"], 1, "prodeb: error: cannot write to stdout: No space left on device", "--help > /dev/full", stdout=full)
        expect(exe, ["project", "--help"], 1, "prodeb project: error: cannot write to stdout", "project --help > /dev/full", stdout=full)
        frame, d16 = os.path.join(work, "frame.raw"), os.path.join(work, "d16.pgm")
        with open(frame, "wb") as f:
            f.write(bytes(range(256)))  # one 16x16 grey frame
        write_pgm(d16, 16, 16, lambda x, y: 100 + 5 * x)
        with open(frame, "rb") as stdin:
            rc, _, err = run(exe, ["stream", "--size", "16x16", "--pix-fmt", "gray", "--depth", d16], stdout=full, stdin=stdin)
        check(rc == 1 and "cannot write frame 1 to stdout: No space left on device" in err, "stream > /dev/full names the reason", err)


def calibrate_sample(exe, data, work):
    """calibrate on the shipped sample: the error names the option that allows partial fits; with it,
    it succeeds. A pattern that does not fit the image is known only after reading it: exit 1."""
    depth = os.path.join(data, "sample_depth.png")
    s = os.path.join(work, "S.pfm")
    _, err = expect(exe, ["calibrate", "--depth", depth, "--out", s], 1, "--allow-partial", "calibrate on the sample names --allow-partial")
    check("allow_partial" not in err and "prodeb: " not in err, "no library field name, one prefix", err)
    rc, out, err = run(exe, ["calibrate", "--depth", depth, "--out", s, "--allow-partial"])
    check(rc == 0 and os.path.exists(s) and "dots:" in out, "calibrate --allow-partial succeeds on the sample", out + err)
    _, err = expect(exe, ["calibrate", "--depth", depth, "--out", s, "--allow-partial", "--min-usable", "0.99"], 1, "--min-usable",
                    "the partial-fit minimum names --min-usable")
    tiny = os.path.join(work, "d4x4.pgm")
    write_pgm(tiny, 4, 4)
    expect(exe, ["calibrate", "--depth", tiny, "--out", s], 1, "--dot-size, --spacing and --grid set the pattern",
           "a pattern that does not fit a 4x4 depth map: exit 1, naming the options")


def one_prefix(exe, data, work):
    """Each error line has one 'prodeb <command>: ' prefix; the library's own 'prodeb: ' is dropped."""
    empty = os.path.join(work, "empty.png")
    open(empty, "wb").close()
    _, err = expect(exe, ["compensate", "--target", empty, "--observed", empty, "--out", os.path.join(work, "p.png")], 1,
                    "prodeb compensate: error: '" + empty + "': file is empty", "an empty file")
    check(err.count("prodeb") == 1, "one prefix", err)
    _, err = expect(exe, ["project", "--image", os.path.join(data, "sample_image.png"), "--depth", os.path.join(data, "sample_depth.png"),
                          "--noise", "0.5", "--out", os.path.join(work, "r.png")], 1, "prodeb project: error: the result has",
                    "a runtime error written by the command itself")
    check(err.count("prodeb") == 1, "one prefix", err)


def option_names(exe, data, work):
    """Errors name the options (--max-pixels), not the library's fields (max_pixels)."""
    image, depth = os.path.join(data, "sample_image.png"), os.path.join(data, "sample_depth.png")
    _, err = expect(exe, ["project", "--image", image, "--depth", depth, "--max-pixels", "1000", "--out", os.path.join(work, "r.pfm")], 1,
                    "exceeds the limit of 1000 pixels (--max-pixels)", "the pixel limit is named as --max-pixels")
    check("max_pixels" not in err, "no field name", err)
    expect(exe, ["project", "--image", image, "--depth", depth, "--max-side", "100", "--out", os.path.join(work, "r.pfm")], 1,
           "pixels per side (--max-side)", "the side limit is named as --max-side")


def model_by_name(exe, data, work):
    """--model NAME finds a shipped model in the build tree as in an installed tool; an unknown name says where it looked."""
    image = os.path.join(data, "sample_image.png")
    rc, out, err = run(exe, ["compensate", "--model", "prodebnet_default", "--target", image, "--observed", image, "--out",
                             os.path.join(work, "p.png")])
    check(rc == 0, "--model prodebnet_default from the build tree", err)
    _, err = expect(exe, ["compensate", "--model", "prodebnet_nosuch", "--target", image, "--observed", image, "--out",
                          os.path.join(work, "p.png")], 1, "--model 'prodebnet_nosuch': no such file, and no model of that name in",
                    "an unknown model name says where it was looked for")
    check("prodebnet_default" in err, "and lists the models there", err)
    rc, out, err = run(exe, ["--version"])
    check(rc == 0 and "models (--model NAME): " in out, "--version names the models folder", out)


def suspicious_inputs(exe, data, work):
    """Inputs that are probably not what the user meant are refused with a clear error, or used with a
    warning that says so."""
    image, depth, colour = (os.path.join(data, n) for n in ("sample_image.png", "sample_depth.png", "sample_colour.png"))
    out_p = os.path.join(work, "p.pfm")
    expect(exe, ["project", "--image", image, "--depth", colour, "--out", os.path.join(work, "r.pfm")], 1,
           "a depth map has one channel, but this is a colour image", "a colour PNG as --depth is refused")
    expect(exe, ["baseline", "none", "--target", image, "--depth", colour, "--out", out_p], 1, "is a colour image",
           "also by baseline")
    huge = os.path.join(work, "t_1e38.pfm")
    write_pfm(huge, 32, 32, lambda x, y: 1e38)
    expect(exe, ["compensate", "--target", huge, "--observed", huge, "--out", out_p], 1, "1024 of 1024 values outside [0, 1]",
           "a PFM target of 1e38 is refused")
    check(not os.path.exists(out_p), "and nothing is written")
    d32 = os.path.join(work, "d32.pgm")
    write_pgm(d32, 32, 32)
    expect(exe, ["baseline", "none", "--target", huge, "--depth", d32, "--out", out_p], 1, "max 1e+38", "by baseline too")
    negative = os.path.join(work, "o_neg.pfm")
    write_pfm(negative, 32, 32, lambda x, y: -5.0)
    ok = os.path.join(work, "t_ok.pfm")
    write_pfm(ok, 32, 32, lambda x, y: 0.5)
    expect(exe, ["compensate", "--target", ok, "--observed", negative, "--out", out_p], 1, "the observation '" + negative + "' has",
           "an observation of -5 is refused")
    bright = os.path.join(work, "t_bright.pfm")
    write_pfm(bright, 32, 32, lambda x, y: 1.25 if x == 0 else 0.5)
    rc, out, err = run(exe, ["compensate", "--target", bright, "--observed", ok, "--out", out_p])
    check(rc == 0 and "prodeb compensate: warning: the target '" + bright + "' has 32 of 1024 values outside [0, 1] (min 0.5, max 1.25): used as given" in err,
          "a target a little above 1 is used, with a warning that says so", err)
    for option, value in (("--focus", "0x10"), ("--focus", "inf"), ("--focus", " 16"), ("--blur-gain", "1e400")):
        expect(exe, ["project", "--image", image, "--depth", depth, option, value, "--out", os.path.join(work, "r.pfm")], 2,
               "option " + option + ": '" + value + "' is not a decimal number", option + " " + value + " is refused")
    expect(exe, ["project", "--image", image, "--depth", depth, "--noise", "0.1", "--seed", "0x10", "--out", os.path.join(work, "r.pfm")], 2,
           "option --seed: '0x10' is not a decimal integer", "--seed 0x10 is refused")
    expect(exe, ["eval", "--images", data, "--depths", "procedural", "--focus-values", "0x10"], 2, "'0x10' is not a number in [0, 255]",
           "eval --focus-values 0x10 is refused")
    expect(exe, ["project", "--image", image, "--depth", depth, "--colour-mixing", "1,0,0,0,1,0,0,0,0x1", "--out", os.path.join(work, "r.pfm")], 2,
           "'0x1' is not a finite decimal number", "--colour-mixing with a hexadecimal entry is refused")
    rc, out, err = run(exe, ["project", "--image", image, "--depth", depth, "--focus", "+1.6e2", "--out", os.path.join(work, "r.pfm")])
    check(rc == 0 and "focus 160" in out, "a decimal with sign and exponent is taken", out + err)


def score_command(exe, data, work):
    """score gives the demo's PSNR, SSIM and dE00 for the demo's projections; --projector P simulates
    F(P) as project does; compensate --report prints what score prints for its P."""
    image, depth, colour = (os.path.join(data, n) for n in ("sample_image.png", "sample_depth.png", "sample_colour.png"))
    demo = os.path.join(work, "demo")
    rc, table, err = run(exe, ["demo", "--out", demo])
    check(rc == 0, "demo runs", err)
    row = next(l for l in table.splitlines() if l.startswith("| wiener"))
    want = [float(c) for c in row.strip("|").split("|")[1:4]]  # PSNR, SSIM, dE00
    rc, out, err = run(exe, ["score", "--target", colour, "--projected", os.path.join(demo, "wiener_projected.pfm")])
    check(rc == 0, "score runs on the demo's projection", err)
    got = numbers(out.splitlines()[1])
    check(len(got) == 3 and abs(got[0] - want[0]) < 0.006 and abs(got[1] - want[1]) < 6e-5 and abs(got[2] - want[2]) < 0.006,
          "score of wiener_projected.pfm gives the demo's PSNR, SSIM and dE00 %s" % want, out)
    rc, out, err = run(exe, ["score", "--target", colour, "--projector", os.path.join(demo, "wiener_P.pfm"), "--depth", depth])
    lines = out.splitlines()
    check(rc == 0 and numbers(lines[1]) == got, "--projector P --depth D simulates the same F(P)", out + err)
    unc = next(l for l in table.splitlines() if l.startswith("| none"))
    check(abs(numbers(lines[2])[0] - float(unc.strip("|").split("|")[1])) < 0.006 and "uncompensated F(T')" in lines[2],
          "and scores the uncompensated projection as the demo does", out)
    p = os.path.join(work, "p.pfm")
    rc, report, err = run(exe, ["compensate", "--target", image, "--observed", image, "--depth", depth, "--report", "--out", p])
    check(rc == 0 and "F(P) of '" + p + "' (simulated): PSNR" in report, "compensate --report prints the simulated projection's scores", report + err)
    rc, out, err = run(exe, ["score", "--target", image, "--projector", p, "--depth", depth])
    check(rc == 0 and numbers(out.splitlines()[1]) == numbers(report.splitlines()[1]) and len(numbers(out.splitlines()[1])) == 2,
          "score --projector gives compensate --report's PSNR and SSIM (grey: no dE00)", report + out)
    expect(exe, ["compensate", "--target", image, "--observed", image, "--report", "--out", p], 2, "missing the scene",
           "--report needs the scene")
    expect(exe, ["score", "--target", image, "--projector", p], 2, "--projector P needs the scene", "score --projector needs the scene")
    expect(exe, ["score", "--target", colour, "--projected", image], 1, "the target is colour but the projection", "colour against grey")


def readme_demo_figures(exe, data, work):
    """The README's table of what to expect of each method holds the demo's current PSNR, SSIM and dE00."""
    readme = open(os.path.join(data, "..", "..", "README.md")).read()
    rows = {r[0].strip(): r[1:] for r in (l.strip("|").split("|") for l in readme.splitlines() if l.startswith("| ") and "SSIM" not in l)}
    names = {"none (uncompensated)": "none (uncompensated)", "prodebnet-C16": "ProDebNet (C16, shipped)",
             "zhang-nayar (10 it)": "Zhang–Nayar (10 it)", "wiener (K=0.01)": "Wiener (K=0.01)"}
    for mode, first in (("per-channel", 0), ("grey", 4)):
        rc, table, err = run(exe, ["demo", "--colour", mode, "--out", os.path.join(work, mode)])
        check(rc == 0, "demo --colour " + mode, err)
        for line in table.splitlines():
            cells = [c.strip() for c in line.strip("|").split("|")]
            if cells[0] not in names:
                continue
            want = [c.strip() for c in rows[names[cells[0]]]]
            got = cells[1:4] if mode != "grey" else cells[1:3]
            check(want[first:first + len(got)] == got, "README's %s row, %s: %s" % (names[cells[0]], mode, got), str(want))


def exit_codes_in_help(exe, data, work):
    """Every command's help has an 'Exit codes' section."""
    rc, out, _ = run(exe, ["--help"])
    commands = re.findall(r"^  ([a-z]+) ", out.split("commands:")[1], re.M)
    check(rc == 0 and "score" in commands and len(commands) >= 10, "--help lists the commands", out)
    for c in commands:
        rc, text, _ = run(exe, [c, "--help"])
        check(rc == 0 and "\nExit codes: " in text, "prodeb %s --help has an 'Exit codes' section" % c, text[-400:])


CASES = {f.__name__: f for f in (sizes_wxh, stdout_failures, calibrate_sample, one_prefix, option_names, model_by_name, suspicious_inputs,
                                 score_command, readme_demo_figures, exit_codes_in_help)}

if __name__ == "__main__":
    exe, data, work, case = sys.argv[1:5]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    CASES[case](exe, data, work)
