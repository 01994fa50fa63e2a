"""Issue 21 part 6: bad-input probe cases for every tool but ``ipb bringup``, one list per failure class.

Used by ``benchmarks/bad_input_probes.py`` (which judges them: exit 2, one
line, no file of the probe folder changed) and, through it, by
``tests/test_bad_input_probes.py``.  :func:`make_inputs_21` writes the
inputs (no ipb_sim import).  Placeholders in ``{braces}`` are the keys of
the inputs dict.
"""
import math
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "ipb_msgs" / "ipb_msgs" / "rigs" / "thesis.yaml"

# --- issue 21 part 6 (every tool but bringup): one block per failure class --------------------------
# Each block has cases of its own; ``judge`` checks every probe the same way (exit 2, one line, no
# file in the probe folder changed or created).  "ok" probes must exit 0 with an empty stderr.

#: Bags that are MCAP but not what a reader expects, fed to every bag-reading tool.
_BROKEN_BAGS = ("cdr", "noschema", "foreign", "jsonenc", "badmeta")
#: Bags with well-formed messages whose values or types are wrong.
_BAD_VALUE_BAGS = ("onejoint", "negstamp", "huge", "bigvolt", "equalstamps", "jump")

PROBES_TRACEBACKS = [
    *[(f"kpi bag {b}", ["kpi", f"{{{b}}}"], "error") for b in _BROKEN_BAGS],
    *[(f"simulate --input bag {b}", ["simulate", "--input", f"{{{b}}}", "--out", "{out}"], "error")
      for b in _BROKEN_BAGS],
    *[(f"simulate --closed-loop bag {b}", ["simulate", "--closed-loop", f"{{{b}}}", "--controller", "lqr",
                                           "--out", "{out}"], "error") for b in _BROKEN_BAGS],
    *[(f"view bag {b}", ["view", f"{{{b}}}", "--stop-after", "0.1"], "error") for b in _BROKEN_BAGS],
    *[(f"diagnose bag {b}", ["diagnose", f"{{{b}}}", "--quiet"], "error") for b in _BROKEN_BAGS],
    *[(f"compare bag {b}", ["compare", f"{{{b}}}", "--vision-topic", "/ipb/joint_states"], "error")
      for b in _BROKEN_BAGS],
    *[(f"bag recover bag {b}", ["bag", "recover", f"{{{b}}}", "{out}"], "error")
      for b in ("noschema", "foreign", "jsonenc", "badmeta")],
    ("bag recover garbage CDR (copied, not decoded)", ["bag", "recover", "{cdr}", "{dir}/cdr_copy.mcap"], "ok"),
    ("kpi --topic /ipb/motor/voltage (a Float64 topic)", ["kpi", "{rec}", "--topic", "/ipb/motor/voltage"], "error"),
    ("compare --vision-topic /ipb/motor/voltage", ["compare", "{rec}", "--vision-topic", "/ipb/motor/voltage"],
     "error"),
    *[(f"{tool} bag {b}", [a.replace("@", f"{{{b}}}") for a in argv], "error")
      for b in ("onejoint", "negstamp", "huge")
      for tool, argv in (("kpi", ["kpi", "@"]),
                         ("simulate", ["simulate", "--input", "@", "--out", "{out}"]),
                         ("diagnose", ["diagnose", "@", "--quiet"]))],
    *[(f"{tool} --rig {r}", [a.replace("@", f"{{{r}}}") for a in argv], "error")
      for r in ("deeprig", "longint")
      for tool, argv in (("rig check", ["rig", "check", "@"]),
                         ("simulate", ["simulate", "--rig", "@", "--input", "{rec}", "--out", "{out}"]),
                         ("diagnose", ["diagnose", "{rec}", "--rig", "@", "--quiet"]),
                         ("feasibility", ["feasibility", "--rig", "@"]),
                         ("view", ["view", "{rec}", "--rig", "@", "--stop-after", "0.1"]),
                         ("daq-monitor", ["daq-monitor", "--rig", "@", "--port", "x"]),
                         ("bench-suite", ["bench-suite", "{dir}/suite", "--rig", "@"]))],
    ("track --config nested 5000 deep", ["track", "{video}", "--config", "{deeprig}", "--out", "{dir}/t.csv"],
     "error"),
    ("render --config 5000-digit integer", ["render", "{dir}/r.mkv", "--config", "{longint}"], "error"),
    *[(f"bag import --time-scale {v}", ["bag", "import", "{csvt}", "{out}", "--theta", "angle", "--time", "t",
                                        "--time-scale", v], "error") for v in ("-1", "1e300", "nan")],
    *[(f"bag import --delimiter {v!r}", ["bag", "import", "{csvt}", "{out}", "--theta", "angle", "--time", "t",
                                         "--delimiter", v], "error") for v in ("", ",;")],
    *[(f"render {flag} {v}", ["render", "{dir}/r.mkv", flag, v], "error")
      for flag, v in (("--fps", "inf"), ("--seconds", "1e12"), ("--swing-hz", "0"), ("--seed", "-1"))],
    *[(f"feasibility {' '.join(a)}", ["feasibility", *a], "error")
      for a in (("--duration", "inf"), ("--duration", "1e7"), ("--param", "Q=abc"),
                ("--search", "--base-ratio", "0"))],
    *[(f"bench-suite --closed-loop --duration {v}", ["bench-suite", "{dir}/suite", "--closed-loop",
                                                     "--duration", v], "error") for v in ("0", "nan", "inf")],
    ("view --port 70000", ["view", "{rec}", "--port", "70000", "--stop-after", "0.1"], "error"),
    ("bag play --delay inf", ["bag", "play", "{rec}", "--delay", "inf"], "error"),
    ("compare --max-lag inf", ["compare", "{rec}", "--vision-topic", "/ipb/joint_states", "--max-lag", "inf"],
     "error"),
    ("run '' ''", ["run", "", ""], "error"),
]

PROBES_HANGS = [
    ("simulate a 1e6 s stamp jump", ["simulate", "--input", "{jump}", "--out", "{out}"], "error"),
    ("diagnose a 1e6 s stamp jump", ["diagnose", "{jump}", "--quiet"], "error"),
    ("kpi a 1e6 s stamp jump", ["kpi", "{jump}"], "error"),
    ("simulate --closed-loop --command-delay 1e9", ["simulate", "--closed-loop", "{rec}", "--controller", "lqr",
                                                    "--command-delay", "1000000000", "--out", "{out}"], "error"),
    ("rig check a FIFO", ["rig", "check", "{fifo}"], "error"),
    ("bag info a FIFO", ["bag", "info", "{fifo}"], "error"),
    ("bag recover a FIFO", ["bag", "recover", "{fifo}", "{out}"], "error"),
    ("kpi a FIFO", ["kpi", "{fifo}"], "error"),
    ("simulate --rig a FIFO", ["simulate", "--rig", "{fifo}", "--input", "{rec}", "--out", "{out}"], "error"),
    ("track --config a FIFO", ["track", "{video}", "--config", "{fifo}", "--out", "{dir}/t.csv"], "error"),
]

PROBES_OUTPUT_IS_INPUT = [
    ("bag import X.csv X.csv", ["bag", "import", "{csvt}", "{csvt}", "--theta", "angle", "--time", "t"], "error"),
    ("simulate --input B --out B", ["simulate", "--input", "{rec}", "--out", "{rec}"], "error"),
    ("simulate --input B --out link-to-B", ["simulate", "--input", "{rec}", "--out", "{reclink}"], "error"),
    ("simulate --closed-loop B --out B", ["simulate", "--closed-loop", "{rec}", "--controller", "lqr",
                                          "--out", "{rec}"], "error"),
    ("simulate --rig R --out R", ["simulate", "--rig", "{rigfile}", "--input", "{rec}", "--out", "{rigfile}"],
     "error"),
    ("kpi --json onto the bag", ["kpi", "{rec}", "--json", "{rec}"], "error"),
    ("kpi --json onto a link to the bag", ["kpi", "{rec}", "--json", "{reclink}"], "error"),
    ("compare --json onto the bag", ["compare", "{rec}", "--vision-topic", "/ipb/joint_states", "--json", "{rec}"],
     "error"),
    ("diagnose --json onto the bag", ["diagnose", "{rec}", "--quiet", "--json", "{rec}"], "error"),
    ("diagnose --rig-out onto --rig", ["diagnose", "{rec}", "--quiet", "--rig", "{rigfile}", "--rig-out",
                                       "{rigfile}"], "error"),
    ("track V --out V", ["track", "{video}", "--out", "{video}"], "error"),
    ("track --json onto the video", ["track", "{video}", "--out", "{dir}/t.csv", "--json", "{video}"], "error"),
    ("vision-calibrate --out onto --points", ["vision-calibrate", "--points", "{points}", "--out", "{points}"],
     "error"),
    ("vision-calibrate --out onto --config", ["vision-calibrate", "--points", "{points}", "--config",
                                              "{trackcfg}", "--out", "{trackcfg}"], "error"),
    ("render --truth equal to --states", ["render", "{dir}/r.mkv", "--states", "{states}", "--truth",
                                          "{states}", "--seconds", "0.1"], "error"),
    ("render OUT equal to --states", ["render", "{states}", "--states", "{states}"], "error"),
    ("feasibility --json onto --rig", ["feasibility", "--rig", "{rigfile}", "--json", "{rigfile}"], "error"),
]

PROBES_LEFT_BEHIND = [
    ("bag import bad --every leaves no bag", ["bag", "import", "{csvt}", "{dir}/imp.mcap", "--theta", "angle",
                                              "--time", "t", "--every", "0"], "error"),
    ("bag import non-increasing times leaves no bag", ["bag", "import", "{csvback}", "{dir}/imp.mcap",
                                                       "--theta", "angle", "--time", "t"], "error"),
    ("bag recover garbage leaves no bag", ["bag", "recover", "{garbage}", "{dir}/rec_out.mcap"], "error"),
    ("bench-suite --only zzz leaves no suite", ["bench-suite", "{dir}/suite", "--only", "zzz"], "error"),
    ("render bad --states leaves no video", ["render", "{dir}/r.mkv", "--states", "{badtruth}"], "error"),
    ("render --truth in a missing folder leaves no video", ["render", "{dir}/r.mkv", "--seconds", "0.1",
                                                            "--truth", "{dir}/no/such/t.csv"], "error"),
    ("track --json in a missing folder leaves no CSV", ["track", "{video}", "--out", "{dir}/t.csv",
                                                        "--json", "{dir}/no/such/t.json"], "error"),
    ("diagnose --json into a directory leaves no rig", ["diagnose", "{rec}", "--quiet", "--rig-out",
                                                        "{dir}/imp.yaml", "--json", "{dir}"], "error"),
    ("simulate all-NaN leaves no bag", ["simulate", "--input", "{allnan}", "--out", "{dir}/sim.mcap"], "error"),
    ("vision-calibrate too few points leaves no config", ["vision-calibrate", "--points", "{badpoints}",
                                                          "--out", "{dir}/cal.yaml"], "error"),
]

PROBES_EXIT0 = [
    ("kpi all-equal stamps", ["kpi", "{equalstamps}"], "error"),
    ("kpi 1e300 V", ["kpi", "{bigvolt}"], "error"),
    ("simulate 1e300 V", ["simulate", "--input", "{bigvolt}", "--out", "{out}"], "error"),
    ("diagnose 1e300 V", ["diagnose", "{bigvolt}", "--quiet"], "error"),
    ("bag import --x-scale nan", ["bag", "import", "{csvt}", "{out}", "--theta", "angle", "--time", "t",
                                  "--x", "angle", "--x-scale", "nan"], "error"),
    ("bag import negative times", ["bag", "import", "{csvneg}", "{out}", "--theta", "angle", "--time", "t"],
     "error"),
    ("bag import complex .mat", ["bag", "import", "{complexmat}", "{out}", "--theta", "th", "--rate", "100"],
     "error"),
    ("render --noise nan", ["render", "{dir}/r.mkv", "--noise", "nan", "--seconds", "0.1"], "error"),
    ("render --lighting-drift nan", ["render", "{dir}/r.mkv", "--lighting-drift", "nan", "--seconds", "0.1"],
     "error"),
    ("track --fps -1", ["track", "{video}", "--fps", "-1", "--out", "{dir}/t.csv"], "error"),
    ("track --fps nan", ["track", "{video}", "--fps", "nan", "--out", "{dir}/t.csv"], "error"),
    ("bench-suite --only zzz", ["bench-suite", "{dir}/suite2", "--only", "zzz"], "error"),
    ("simulate --command-delay -1", ["simulate", "--closed-loop", "{rec}", "--controller", "lqr",
                                     "--command-delay", "-1", "--out", "{out}"], "error"),
    ("bag play --domain-id -1", ["bag", "play", "{rec}", "--domain-id", "-1"], "error"),
    ("bag play --domain-id 999", ["bag", "play", "{rec}", "--domain-id", "999"], "error"),
]

PROBES_MULTILINE = [
    ("ipb bag (no action)", ["bag"], "error"),
    ("ipb rig frobnicate", ["rig", "frobnicate"], "error"),
    ("ipb kpi (no bag)", ["kpi"], "error"),
    ("render --fps abc", ["render", "{dir}/r.mkv", "--fps", "abc"], "error"),
    ("track a text file (OpenCV warnings)", ["track", "{text}", "--out", "{dir}/t.csv"], "error"),
    ("vision-calibrate missing image (OpenCV warnings)", ["vision-calibrate", "--image", "{dir}/none.png", "0",
                                                          "--image", "{dir}/none.png", "0.1", "--out",
                                                          "{dir}/cal.yaml"], "error"),
    ("track missing video (FFmpeg/OpenCV warnings)", ["track", "{dir}/none.mkv", "--out", "{dir}/t.csv"], "error"),
    ("vision-calibrate unreadable image (OpenCV warnings)", ["vision-calibrate", "--image", "{text}", "0",
                                                             "--image", "{text}", "0.1", "--out",
                                                             "{dir}/cal.yaml"], "error"),
    ("diagnose 1e200 positions (no RuntimeWarnings)", ["diagnose", "{huge}", "--quiet"], "error"),
]

#: Probes run as a subprocess that gets SIGINT once it has used ``delay`` s of CPU (past its
#: imports, whatever the machine's load): (name, argv, delay).
SIGINT_PROBES = [
    ("SIGINT to diagnose", ["diagnose", "{rec}", "--quiet", "--json", "{dir}/int.json", "--report", "{dir}/int_report"], 3.0),
    ("SIGINT to bench-suite", ["bench-suite", "{dir}/int_suite"], 3.0),
]

#: Failure class of each issue 21 probe (for the summary), by probe name.
PROBE_CLASS = {p[0]: label for label, block in (
    ("tracebacks", PROBES_TRACEBACKS), ("hangs and memory", PROBES_HANGS),
    ("output equal to input", PROBES_OUTPUT_IS_INPUT), ("outputs left behind", PROBES_LEFT_BEHIND),
    ("exit 0 on bad input", PROBES_EXIT0), ("multi-line errors", PROBES_MULTILINE),
    ("SIGINT", SIGINT_PROBES)) for p in block}


# --- issue 21 part 6 inputs ----------------------------------------------------------------------------
def _raw_bag(path, channels, n=200, rate=100.0, chunked=True):
    """An MCAP written with the bare mcap writer: ``channels`` = [(topic, schema (name, encoding, text)
    or None, message encoding, payload(k) -> bytes, metadata)]."""
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        writer = Writer(fh, use_chunking=chunked)
        writer.start(profile="ros2", library="probe")
        ids = []
        for topic, schema, encoding, payload, meta in channels:
            sid = writer.register_schema(*schema) if schema else 0
            ids.append((writer.register_channel(topic, encoding, sid, meta), payload))
        for k in range(n):
            for cid, payload in ids:
                writer.add_message(cid, log_time=int(1e18) + k * int(1e9 / rate), data=payload(k),
                                   publish_time=int(1e18) + k * int(1e9 / rate))
        writer.finish()


def _value_bag(path, n=600, rate=200.0, names=("cart", "pendulum"), stamp=None, position=None, volts=None):
    """A bag of contract topics whose values come from ``stamp(k)``, ``position(k)``, ``volts(k)``."""
    from ipb_msgs import bag, contract

    stamp = stamp or (lambda k: 1.0e9 + k / rate)
    position = position or (lambda k: [0.0, 0.3 * math.cos(2 * math.pi * 0.7 * k / rate)][:len(names)])
    volts = volts or (lambda k: 0.5 * math.sin(2 * math.pi * 0.2 * k / rate))
    with bag.BagWriter(path) as out:
        for k in range(n):
            log_ns = int(1e18) + k * int(1e9 / rate)
            sec, nsec = divmod(int(round(stamp(k) * 1e9)), 1_000_000_000)
            out.write(contract.JOINT_STATES, "sensor_msgs/msg/JointState",
                      {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""}, "name": list(names),
                       "position": [float(v) for v in position(k)], "velocity": [], "effort": []}, log_ns)
            out.write(contract.MOTOR_VOLTAGE, "std_msgs/msg/Float64", {"data": float(volts(k))}, log_ns)


def make_inputs_21(d, p):
    """The issue 21 part 6 inputs, added to ``p`` (``{placeholder: path}``) in folder ``d``."""
    from ipb_msgs import contract
    from ipb_msgs.msgdef import full_definition, serializer

    for name in ("cdr", "noschema", "foreign", "jsonenc", "badmeta", "onejoint", "negstamp", "huge", "bigvolt",
                 "equalstamps", "jump"):
        p[name] = str(d / f"{name}.mcap")
    js = ("sensor_msgs/msg/JointState", "ros2msg", full_definition("sensor_msgs/msg/JointState").encode())
    f64 = ("std_msgs/msg/Float64", "ros2msg", full_definition("std_msgs/msg/Float64").encode())
    volt = serializer("std_msgs/msg/Float64")
    good_u = (contract.MOTOR_VOLTAGE, f64, "cdr", lambda k: volt({"data": 0.1}), {})
    _raw_bag(p["cdr"], [(contract.JOINT_STATES, js, "cdr", lambda k: bytes((k * 31 + j * 7) % 256 for j in range(40)),
                         {}), good_u])
    _raw_bag(p["noschema"], [(contract.JOINT_STATES, None, "cdr", lambda k: b"\0\1\0\0" + bytes(36), {}), good_u])
    _raw_bag(p["foreign"], [(contract.JOINT_STATES, ("sensor_msgs/msg/JointState", "protobuf", b"\x0a\x03abc"),
                             "protobuf", lambda k: b"\x08\x01", {}), good_u])
    _raw_bag(p["jsonenc"], [(contract.JOINT_STATES, ("sensor_msgs/msg/JointState", "jsonschema", b"{}"), "json",
                             lambda k: b'{"position": [0.0, 0.1]}', {}), good_u])
    _raw_bag(p["badmeta"], [(contract.JOINT_STATES, js, "cdr", lambda k: serializer("sensor_msgs/msg/JointState")(
        {"header": {"stamp": {"sec": 1, "nanosec": k}, "frame_id": ""}, "name": ["cart", "pendulum"],
         "position": [0.0, 0.1], "velocity": [], "effort": []}), {"offered_qos_profiles": "QQQQQQQQ"}), good_u],
             chunked=False)
    raw = Path(p["badmeta"]).read_bytes()
    Path(p["badmeta"]).write_bytes(raw.replace(b"QQQQQQQQ", b"\xff\xfe\xff\xfe\xff\xfe\xff\xfe"))
    _value_bag(p["onejoint"], names=("pendulum",))
    _value_bag(p["negstamp"], stamp=lambda k: -100.0 + k / 200.0)
    _value_bag(p["huge"], position=lambda k: [1e200 * (1 + k % 3), 1e200])
    _value_bag(p["bigvolt"], volts=lambda k: 1e300)
    _value_bag(p["equalstamps"], stamp=lambda k: 1.0e9)
    _value_bag(p["jump"], stamp=lambda k: 1.0e9 + k / 200.0 + (1e6 if k >= 300 else 0.0))
    deep = "gravity: " + "[" * 5000 + "]" * 5000 + "\n"
    for name, text in (("deeprig", deep), ("longint", "gravity: 1" + "0" * 5000 + "\n")):
        p[name] = str(d / f"{name}.yaml")
        Path(p[name]).write_text(RIG.read_text().replace("gravity:", "gravity_unused:", 1) + text)
    p["csvt"] = str(d / "timed.csv")
    Path(p["csvt"]).write_text("t,angle\n" + "".join(f"{k * 0.01:.2f},{0.1 * math.sin(k / 10):.5f}\n"
                                                    for k in range(100)))
    p["csvneg"] = str(d / "negative.csv")
    Path(p["csvneg"]).write_text("t,angle\n-1,0\n-0.99,0.1\n-0.98,0.2\n")
    p["csvback"] = str(d / "backwards.csv")
    Path(p["csvback"]).write_text("t,angle\n0,0\n0.02,0.1\n0.01,0.2\n0.03,0.2\n")
    p["fifo"] = str(d / "fifo.mcap")
    os.mkfifo(p["fifo"])
    p["reclink"] = str(d / "rec_link.mcap")
    os.symlink(p["rec"], p["reclink"])
    p["rigfile"] = str(d / "rig_copy.yaml")
    Path(p["rigfile"]).write_text(RIG.read_text())
    p["trackcfg"] = str(d / "tracker_copy.yaml")
    Path(p["trackcfg"]).write_text((ROOT / "ipb_vision" / "ipb_vision" / "config" / "zed2_synthetic.yaml").read_text())
    p["points"] = str(d / "points.csv")
    Path(p["points"]).write_text("u,v,X,Y\n100,100,-0.2,0\n600,100,0.2,0\n100,400,-0.2,-0.3\n600,400,0.2,-0.3\n"
                                 "350,250,0,-0.15\n")
    p["badpoints"] = str(d / "badpoints.csv")
    Path(p["badpoints"]).write_text("u,v,X,Y\n100,100,-0.2,0\n")
    p["states"] = str(d / "states.csv")
    Path(p["states"]).write_text("t,x,theta\n" + "".join(f"{k * 0.05:.2f},0.0,{0.1 * k:.2f}\n" for k in range(20)))
    p["complexmat"] = str(d / "complex.mat")
    import numpy as np
    from scipy.io import savemat

    savemat(p["complexmat"], {"th": np.exp(1j * np.linspace(0, 3, 50))})
    return p
