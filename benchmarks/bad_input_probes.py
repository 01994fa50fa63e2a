"""Bad-input probe table: every ``ipb`` tool fed broken files and arguments.

The promise (README): bad input gives exit status 2 and one line
``ipb <tool>: error: ...`` on stderr, fast, no traceback; input that is only
partly bad (a few NaN samples) is repaired with one ``ipb <tool>: warning:``
line saying what was skipped, and the result holds no NaN.  Each probe runs
``python -m ipb_bringup.cli ...`` in a subprocess with a 60 s limit and is
"kept" when it behaves so.  An error must also change nothing in the probe
folder (no input touched, no output left behind: a snapshot before and
after); a repaired input must leave the inputs as they were.  After each
probe the folder is restored from a pristine copy, so one broken probe
cannot spoil the inputs of the next.  Each subprocess gets a
:data:`PROBE_MEMORY_LIMIT` address-space limit; :data:`SIGINT_PROBES` are
interrupted mid-run and must print ``ipb <tool>: interrupted``, exit 130
and leave nothing.  The issue 21 cases (``bad_input_cases_21.py``) have one list per failure
class (``PROBES_TRACEBACKS``, ``PROBES_HANGS``, ...).

    python benchmarks/bad_input_probes.py [--markdown] [--with-bringup] [--only TEXT] [--repeat-sigint N]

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
sys.path.insert(0, str(Path(__file__).resolve().parent))
# issue 21 part 6: one block of cases per failure class, with their inputs
from bad_input_cases_21 import (PROBE_CLASS, PROBES_EXIT0, PROBES_HANGS, PROBES_LEFT_BEHIND,  # noqa: E402,F401
                                PROBES_MULTILINE, PROBES_OUTPUT_IS_INPUT, PROBES_TRACEBACKS, SIGINT_PROBES,
                                make_inputs_21)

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


PROBES_21 = (PROBES_TRACEBACKS + PROBES_HANGS + PROBES_OUTPUT_IS_INPUT + PROBES_LEFT_BEHIND + PROBES_EXIT0
             + PROBES_MULTILINE)
PROBES = PROBES + PROBES_21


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
    return make_inputs_21(d, p)


def snapshot(folder):
    """``{relative path: fingerprint}`` of everything under ``folder`` (a FIFO is never opened)."""
    import hashlib
    import stat

    out = {}
    for path in sorted(Path(folder).rglob("*")):
        st = path.lstat()
        if stat.S_ISREG(st.st_mode):
            digest = hashlib.sha1(path.read_bytes()).hexdigest() if st.st_size < (4 << 20) else st.st_mtime_ns
            out[str(path.relative_to(folder))] = ("file", st.st_size, digest)
        elif stat.S_ISLNK(st.st_mode):
            out[str(path.relative_to(folder))] = ("link", os.readlink(path))
        else:
            out[str(path.relative_to(folder))] = (stat.S_IFMT(st.st_mode),)
    return out


def changed_files(before, after, inputs=None):
    """What a probe changed: every difference for an error (``inputs`` None), else only input files."""
    if inputs is not None:
        names = {Path(v).name for k, v in inputs.items() if k not in ("dir", "out")}
        before = {k: v for k, v in before.items() if k in names}
        after = {k: v for k, v in after.items() if k in before}
    return sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))


def judge(expect, code, err, out, before=None, after=None, inputs=None):
    """``(kept, why)`` for one probe's exit status, stderr and stdout.

    ``before``/``after`` are :func:`snapshot` s of the probe folder: an error
    must change nothing there (no input touched, no output left behind); a
    repaired or accepted input must leave every input file as it was.
    """
    lines = [line for line in err.splitlines() if line.strip()]
    if "Traceback" in err:
        return False, "traceback"
    changed = changed_files(before, after, None if expect == "error" else inputs) if before is not None else []
    if expect == "error":
        if code != 2:
            return False, f"exit {code}"
        if len(lines) != 1 or not lines[0].startswith("ipb ") or ": error: " not in lines[0]:
            return False, f"{len(lines)} stderr lines"
        if changed:
            return False, "files changed: " + ", ".join(changed[:3])
        return True, ""
    if code != 0:
        return False, f"exit {code}"
    if changed:
        return False, "input changed: " + ", ".join(changed[:3])
    if expect == "ok":
        return (not lines), ("stderr: " + lines[0] if lines else "")
    if not any(": warning: " in line and "skipped" in line for line in lines):
        return False, "no warning"
    if re.search(r"\bnan\b", out.lower()):
        return False, "nan in the output"
    return True, ""


class PristineInputs:
    """A copy of the probe folder as :func:`make_inputs` left it; :meth:`restore` undoes a probe.

    Without it one broken probe (``kpi --json`` onto the bag) would destroy an
    input of every later probe, and those would then "keep" the promise by
    refusing a file that is no longer a bag.
    """

    def __init__(self, folder, copy_to):
        import shutil
        import stat

        self.folder, self.copy = Path(folder), Path(copy_to)
        shutil.copytree(self.folder, self.copy, symlinks=True,
                        ignore=lambda d, names: [n for n in names
                                                 if stat.S_ISFIFO((Path(d) / n).lstat().st_mode)])
        self.state = snapshot(self.folder)

    def restore(self):
        """Put every changed, removed or created entry back as it was; returns their names."""
        import shutil

        now = snapshot(self.folder)
        changed = changed_files(self.state, now)
        for name in sorted(changed, key=len, reverse=True):  # children before their folders
            target = self.folder / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()
        for name in sorted(changed, key=len):
            if name in self.state and self.state[name][0] == "file":
                shutil.copy2(self.copy / name, self.folder / name)
            elif name in self.state and self.state[name][0] == "link":
                os.symlink(self.state[name][1], self.folder / name)
            elif name in self.state and not (self.folder / name).exists():
                if (self.copy / name).is_dir():
                    (self.folder / name).mkdir()
                else:
                    os.mkfifo(self.folder / name)
        return changed


#: Address-space limit of a probe subprocess [B]: a regression that allocates without bound fails
#: fast instead of taking the machine's memory (a probe of 2026-12 reached 20 GB).
PROBE_MEMORY_LIMIT = 6 << 30


def _limit_memory():
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (PROBE_MEMORY_LIMIT, PROBE_MEMORY_LIMIT))


def run_probe(argv, expect, inputs, timeout=60.0):
    """Run one probe in a subprocess; returns ``(kept, why, code, first stderr line, seconds)``."""
    args = [a.format(**inputs) for a in argv]
    before = snapshot(inputs["dir"])
    start = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-m", "ipb_bringup.cli", *args], capture_output=True,
                              text=True, timeout=timeout, cwd=inputs["dir"], preexec_fn=_limit_memory)
    except subprocess.TimeoutExpired:
        return False, f"hung > {timeout:g} s", None, "", time.monotonic() - start
    seconds = time.monotonic() - start
    kept, why = judge(expect, proc.returncode, proc.stderr, proc.stdout, before, snapshot(inputs["dir"]),
                      inputs)
    first = next((line for line in proc.stderr.splitlines() if line.strip()), "")
    return kept, why, proc.returncode, first, seconds


def run_sigint_probe(argv, delay, inputs, timeout=30.0):
    """Start a probe, SIGINT it after ``delay`` s of its CPU time: it must say "interrupted" on one line,
    exit 130 and leave nothing in the folder; returns ``(kept, why, code, first stderr line, seconds)``."""
    import psutil

    args = [a.format(**inputs) for a in argv]
    before = snapshot(inputs["dir"])
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=inputs["dir"], preexec_fn=_limit_memory)
    watched, until = psutil.Process(proc.pid), time.monotonic() + 120.0
    while proc.poll() is None and time.monotonic() < until:
        cpu = watched.cpu_times()
        if cpu.user + cpu.system >= delay:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return False, f"still running {timeout:g} s after SIGINT", None, "", time.monotonic() - start
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("[")]
    first = lines[0] if lines else ""
    changed = changed_files(before, snapshot(inputs["dir"]))
    if "Traceback" in err:
        why = "traceback"
    elif proc.returncode != 130:
        why = f"exit {proc.returncode}"
    elif len(lines) != 1 or not lines[0].endswith(": interrupted"):
        why = f"{len(lines)} stderr lines"
    elif changed:
        why = "partial outputs left: " + ", ".join(changed[:3])
    else:
        why = ""
    return not why, why, proc.returncode, first, time.monotonic() - start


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
    ap.add_argument("--repeat-sigint", type=int, default=1, metavar="N",
                    help="run each SIGINT probe N times (where the interrupt lands varies)")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="ipb_probes_") as top:
        folder = os.path.join(top, "in")
        os.makedirs(Path(folder) / "suite")
        inputs = make_inputs(folder)
        pristine = PristineInputs(folder, os.path.join(top, "pristine"))
        for name, probe, expect in PROBES:
            if args.only and args.only not in name:
                continue
            rows.append((name, expect, *run_probe(probe, expect, inputs)))
            pristine.restore()
            print(("kept  " if rows[-1][2] else "BROKEN") + f" {name}", file=sys.stderr, flush=True)
        for name, probe, delay in [p for p in SIGINT_PROBES for _ in range(args.repeat_sigint)]:
            if args.only and args.only not in name:
                continue
            rows.append((name, "interrupted", *run_sigint_probe(probe, delay, inputs)))
            pristine.restore()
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
    by_class = {}
    for name, _, ok, *_ in rows:
        by_class.setdefault(PROBE_CLASS.get(name, "earlier probes (issue 11.6 and others)"), []).append(ok)
    for label, oks in by_class.items():
        print(f"  {label}: {sum(oks)} of {len(oks)} kept")
    return 0 if kept == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
