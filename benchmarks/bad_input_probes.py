"""Bad-input probe table: every ``ipb`` tool fed broken files and arguments.

The promise (README): bad input gives exit status 2 and one line
``ipb <tool>: error: ...`` on stderr, fast, no traceback; input that is only
partly bad (a few NaN samples) is repaired with one ``ipb <tool>: warning:``
line saying what was skipped, and the result holds no NaN.  Each probe runs
``python -m ipb_bringup.cli ...`` in a subprocess with a 60 s limit and is
"kept" when it behaves so.

    python benchmarks/bad_input_probes.py [--markdown] [--with-bringup] [--only TEXT]

``--with-bringup`` adds the slow probe (a 6 s ``ipb bringup sim`` whose
recorder is killed with SIGKILL half-way).  The inputs are generated into a
temporary folder by :func:`make_inputs` (no ipb_sim import: an independent
generator).  ``tests/test_bad_input_probes.py`` runs the same table
in-process.
"""
import argparse
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "ipb_msgs" / "ipb_msgs" / "rigs" / "thesis.yaml"

#: (name, argv with {placeholders} for make_inputs paths, expected "error" or "warning")
PROBES = [
    ("bag recover X X (output = input)", ["bag", "recover", "{rec}", "{rec}"], "error"),
    ("bag recover into a directory", ["bag", "recover", "{rec}", "{dir}"], "error"),
    ("bag recover into a missing folder", ["bag", "recover", "{rec}", "{dir}/no/such/out.mcap"], "error"),
    ("bag recover MCAP magic + garbage", ["bag", "recover", "{garbage}", "{out}"], "error"),
    ("bag recover MCAP magic only", ["bag", "recover", "{magic}", "{out}"], "error"),
    ("bag recover not an MCAP", ["bag", "recover", "{text}", "{out}"], "error"),
    ("bag info MCAP magic + garbage", ["bag", "info", "{garbage}"], "error"),
    ("bag info missing file", ["bag", "info", "{dir}/none.mcap"], "error"),
    ("bag info a directory", ["bag", "info", "{dir}"], "error"),
    ("bag play --rate 0", ["bag", "play", "{rec}", "--rate", "0"], "error"),
    ("bag import missing column", ["bag", "import", "{csv}", "{out}", "--theta", "nope"], "error"),
    ("rig check alias bomb", ["rig", "check", "{bomb}"], "error"),
    ("rig check 50 MB file", ["rig", "check", "{big}"], "error"),
    ("rig check binary file", ["rig", "check", "{binary}"], "error"),
    ("rig check no such preset", ["rig", "check", "nosuchrig"], "error"),
    ("simulate --rig alias bomb", ["simulate", "--rig", "{bomb}", "--input", "{rec}", "--out", "{out}"], "error"),
    ("diagnose --rig alias bomb", ["diagnose", "{rec}", "--rig", "{bomb}", "--quiet"], "error"),
    ("feasibility --rig alias bomb", ["feasibility", "--rig", "{bomb}"], "error"),
    ("feasibility --rig binary file", ["feasibility", "--rig", "{binary}"], "error"),
    ("feasibility bad --param", ["feasibility", "--param", "R"], "error"),
    ("bench-suite --rig alias bomb", ["bench-suite", "{dir}/suite", "--rig", "{bomb}"], "error"),
    ("simulate NaN samples", ["simulate", "--rig", "thesis", "--input", "{nan}", "--out", "{out}"], "warning"),
    ("simulate all-NaN recording", ["simulate", "--rig", "thesis", "--input", "{allnan}", "--out", "{out}"], "error"),
    ("simulate MCAP magic + garbage", ["simulate", "--input", "{garbage}", "--out", "{out}"], "error"),
    ("diagnose all-NaN recording", ["diagnose", "{allnan}", "--rig", "thesis", "--quiet"], "error"),
    ("compare all-NaN recording", ["compare", "{allnan}", "--vision-topic", "/ipb/joint_states"], "error"),
    ("compare NaN samples", ["compare", "{nan}", "--vision-topic", "/ipb/joint_states"], "warning"),
    ("kpi all-NaN recording", ["kpi", "{allnan}"], "error"),
    ("kpi NaN samples", ["kpi", "{nan}"], "warning"),
    ("kpi --json into a directory", ["kpi", "{rec}", "--json", "{dir}"], "error"),
    ("track bad --truth cell", ["track", "{video}", "--truth", "{badtruth}", "--out", "{dir}/t.csv"], "error"),
    ("track bad --config", ["track", "{video}", "--config", "{badconfig}", "--out", "{dir}/t.csv"], "error"),
    ("track --config alias bomb", ["track", "{video}", "--config", "{bomb}", "--out", "{dir}/t.csv"], "error"),
    ("track broken video", ["track", "{badvideo}", "--out", "{dir}/t.csv"], "error"),
    ("render --config binary", ["render", "{dir}/r.png", "--config", "{binary}"], "error"),
    ("vision-calibrate missing points", ["vision-calibrate", "--points", "{dir}/none.csv", "--out", "{out}"], "error"),
    ("daq-monitor no such port", ["daq-monitor", "--port", "{dir}/none"], "error"),
    ("daq-monitor --rig binary", ["daq-monitor", "--rig", "{binary}", "--port", "x"], "error"),
    ("run no such package", ["run", "no_such_pkg", "x"], "error"),
    ("bringup bad --param", ["bringup", "sim", "--param", "nonode:x=1", "--record", "{dir}/b.mcap"], "error"),
    ("bringup bad --initial-state", ["bringup", "sim", "--initial-state", "1,2", "--record", "{dir}/b.mcap"],
     "error"),
]


# ---- bringup: checked before any node starts (issue 21 part 3; owner: the bringup lifecycle work) ----
#: ``ipb bringup`` probes: every one must fail in validation, exit 2 with one line, start nothing.
BRINGUP_PROBES = [
    (f"bringup {' '.join(extra)}", ["bringup", mode, *extra, "--record", "{dir}/bringup_probe.mcap"], "error")
    for mode, extra in (
        ("sim", ["--rate", "0"]), ("sim", ["--rate", "nan"]), ("sim", ["--rate", "1e9"]),
        ("sim", ["--controller", "nosuch"]), ("sim", ["--rig", "nosuch"]), ("sim", ["--rig", "{binary}"]),
        ("sim", ["--rig", "{bomb}"]), ("sim", ["--theta0", "nan"]), ("sim", ["--initial-state", "nan,0,0,0"]),
        ("sim", ["--start-timeout", "0"]), ("sim", ["--domain-id", "999"]), ("sim", ["--domain-id", "-1"]),
        ("sim", ["--duration", "-1"]), ("sim", ["--duration", "nan"]), ("sim", ["--param", "controller:x=[1,"]),
        ("hil", ["--port", "/dev/ttyNOPE0"]))
] + [("bringup --record onto an existing bag", ["bringup", "sim", "--record", "{rec}"], "error")]
PROBES += BRINGUP_PROBES
# ---- end of the bringup block ----


def _write_recording(path, n=1500, rate=500.0, nan_rows=(), theta_nan_everywhere=False):
    """A pendulum swinging at 0.7 Hz plus its voltage, written with ipb_msgs.bag (no ipb_sim)."""
    from ipb_msgs import bag, contract

    with bag.BagWriter(path) as out:
        for k in range(n):
            t = 1.0e9 + k / rate  # epoch-like stamps
            theta = 0.3 * math.cos(2 * math.pi * 0.7 * k / rate)
            x = 0.01 * math.sin(2 * math.pi * 0.2 * k / rate)
            if theta_nan_everywhere or k in nan_rows:
                theta = float("nan") if k % 2 else float("inf")
            out.write_joint_state(contract.JOINT_STATES, t, [x, theta])
            out.write_float64(contract.MOTOR_VOLTAGE, t, 0.5 * math.sin(2 * math.pi * 0.2 * k / rate))


def _alias_bomb_rig():
    bomb = "[&a0 [" + ",".join(["l"] * 9) + "]" + "".join(
        f", &a{k} [" + ",".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, 9)) + "]"
    lines = RIG.read_text().splitlines()
    return "\n".join(f"gravity: {bomb}" if line.startswith("gravity:") else line for line in lines) + "\n"


def _video(path, frames=3):
    import cv2
    import numpy as np

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 60.0, (320, 240))
    for _ in range(frames):
        writer.write(np.zeros((240, 320, 3), np.uint8))
    writer.release()


def make_inputs(folder):
    """Write every probe input into ``folder``; returns ``{placeholder: path}``."""
    d = Path(folder)
    p = {name: str(d / file) for name, file in (
        ("rec", "rec.mcap"), ("nan", "some_bad.mcap"), ("allnan", "all_bad.mcap"), ("garbage", "garbage.mcap"),
        ("magic", "magic.mcap"), ("text", "text.mcap"), ("bomb", "bomb.yaml"), ("big", "big.yaml"),
        ("binary", "binary.yaml"), ("csv", "run.csv"), ("video", "v.mkv"), ("badvideo", "bad.mkv"),
        ("badtruth", "truth.csv"), ("badconfig", "tracker.yaml"), ("out", "out.mcap"))}
    p["dir"] = str(d)
    _write_recording(p["rec"])
    _write_recording(p["nan"], nan_rows=(100, 101, 700))
    _write_recording(p["allnan"], theta_nan_everywhere=True)
    magic = b"\x89MCAP0\r\n"
    Path(p["garbage"]).write_bytes(magic + bytes((k * 7919) % 251 for k in range(5000)))
    Path(p["magic"]).write_bytes(magic)
    Path(p["text"]).write_text("not a bag\n" * 20)
    Path(p["bomb"]).write_text(_alias_bomb_rig())
    with open(p["big"], "w") as fh:
        fh.write(RIG.read_text())
        fh.write("# padding\n" * (5 << 20))  # 50 MiB
    Path(p["binary"]).write_bytes(bytes(range(256)) * 16)
    Path(p["csv"]).write_text("t,angle\n0,0\n0.01,0.1\n0.02,0.2\n")
    _video(p["video"])
    Path(p["badvideo"]).write_bytes(b"\x1aE\xdf\xa3" + bytes(3000))
    Path(p["badtruth"]).write_text("frame,x,theta\n0,0.0,0.1\n1,abc,0.1\n2,0.0,0.1\n")
    Path(p["badconfig"]).write_text("camera: {image_size: [1280, 720], fx: 1, fy: 1, cx: 1, cy: 1, "
                                    "distortion: [1, 2]}\nmarkers: {}\nplane: {}\n")
    return p


def judge(expect, code, err, out, before=None, after=None):
    """``(kept, why)`` for one probe's exit status, stderr and stdout."""
    lines = [line for line in err.splitlines() if line.strip()]
    if "Traceback" in err:
        return False, "traceback"
    if expect == "error":
        if code != 2:
            return False, f"exit {code}"
        if len(lines) != 1 or not lines[0].startswith("ipb ") or ": error: " not in lines[0]:
            return False, f"{len(lines)} stderr lines"
        if before is not None and before != after:
            return False, "input changed"
        return True, ""
    if code != 0:
        return False, f"exit {code}"
    if not any(": warning: " in line and "skipped" in line for line in lines):
        return False, "no warning"
    if re.search(r"\bnan\b", out.lower()):
        return False, "nan in the output"
    return True, ""


def run_probe(argv, expect, inputs, timeout=60.0):
    """Run one probe in a subprocess; returns ``(kept, why, code, first stderr line, seconds)``."""
    args = [a.format(**inputs) for a in argv]
    watched = Path(args[2]) if args[:2] == ["bag", "recover"] and args[2] == args[3] else None
    before = watched.read_bytes() if watched else None
    start = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-m", "ipb_bringup.cli", *args], capture_output=True,
                              text=True, timeout=timeout, cwd=inputs["dir"])
    except subprocess.TimeoutExpired:
        return False, f"hung > {timeout:g} s", None, "", time.monotonic() - start
    seconds = time.monotonic() - start
    after = watched.read_bytes() if watched else None
    kept, why = judge(expect, proc.returncode, proc.stderr, proc.stdout, before, after)
    first = next((line for line in proc.stderr.splitlines() if line.strip()), "")
    return kept, why, proc.returncode, first, seconds


def bringup_recorder_killed(folder, duration=6.0):
    """``ipb bringup sim`` whose recorder gets SIGKILL half-way; returns ``(kept, why, code, line, s)``."""
    import psutil

    record = Path(folder) / "killed.mcap"
    written = Path(folder) / "killed.partial.mcap"  # the recorder's name for it until the run succeeded
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "bringup", "sim", "--duration",
                             str(duration), "--record", str(record), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=folder)
    killed = False
    end = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < end and not killed:
        if written.exists() and written.stat().st_size > 200_000:
            for child in psutil.Process(proc.pid).children(recursive=True):
                if "recorder" in " ".join(child.cmdline()):
                    child.send_signal(signal.SIGKILL)
                    killed = True
        time.sleep(0.1)
    try:
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    errors = [line for line in err.splitlines() if ": error: " in line]
    first = next(iter(errors), "")
    if not killed:
        return False, "recorder not found/killed", proc.returncode, first, time.monotonic() - start
    ok = "Traceback" not in err and len(errors) == 1 and "recovered" in out and "Summary:" in out
    return ok, "" if ok else "no one-line report", proc.returncode, first, time.monotonic() - start


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    ap.add_argument("--with-bringup", action="store_true", help="add the killed-recorder bringup probe")
    ap.add_argument("--only", help="only probes whose name contains this")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="ipb_probes_") as folder:
        inputs = make_inputs(folder)
        os.makedirs(Path(folder) / "suite", exist_ok=True)
        for name, probe, expect in PROBES:
            if args.only and args.only not in name:
                continue
            rows.append((name, expect, *run_probe(probe, expect, inputs)))
            print(("kept  " if rows[-1][2] else "BROKEN") + f" {name}", file=sys.stderr, flush=True)
        if args.with_bringup:
            rows.append(("bringup sim, recorder killed", "one line", *bringup_recorder_killed(folder)))
    kept = sum(r[2] for r in rows)
    if args.markdown:
        print("| probe | expected | exit | kept | s | first stderr line |\n|---|---|---|---|---|---|")
        for name, expect, ok, why, code, first, sec in rows:
            line = first.replace(folder, "$TMP").replace("|", "\\|")
            print(f"| {name} | {expect} | {code} | {'kept' if ok else 'BROKEN: ' + why} | {sec:.1f} | `{line}` |")
    else:
        for name, expect, ok, why, code, first, sec in rows:
            print(f"{'kept  ' if ok else 'BROKEN'} {name:42s} exit {code}  {sec:5.1f} s  {why}  {first[:100]}")
    print(f"\n{kept} of {len(rows)} probes kept")
    return 0 if kept == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
