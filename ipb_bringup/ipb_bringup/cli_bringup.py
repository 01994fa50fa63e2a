"""Start the bench graph (plant or DAQ, controller, recorder) as separate processes.

``ipb bringup sim`` runs the plant simulator, a controller and the recorder;
``ipb bringup hil`` runs the firmware emulator on a pseudo-terminal, the DAQ
bridge, a controller and the recorder, so the serial link is in the loop
(``--port /dev/ttyACM0`` drives the real bench instead of the emulator).
Prints a live status line, stops after ``--duration`` seconds (SIGINT, then
SIGTERM) and prints a summary of the recorded bag.

``ipb bringup sim`` runs in lockstep by default (each sample waits for the
command answering it, paced to the wall clock and slowing down uniformly
when the machine cannot keep up, so a run is repeatable and its
``--duration`` is sim time); ``--free-run`` gives the wall-clock-paced plant
for timing studies.  The status line and the summary say how fast the run
was ("0.62x real time") and where samples or commands were lost
(:mod:`ipb_bringup.delivery`).  The run's clock starts at the first
command: a run in which no command reached the graph fails (exit 1).

Every option is checked before a node starts (:mod:`ipb_bringup.bringup_checks`:
one line, exit 2).  SIGINT, SIGTERM and SIGHUP stop the graph within 4.5 s
and the summary names any node that had to be killed (exit 130); no node
outlives this process, however it dies (:mod:`ipb_msgs.lifeline`,
docs/ros.md "Lifecycle").  The recorder writes ``NAME.partial.mcap``, renamed
to ``--record`` only when the run succeeded; an existing bag is never
overwritten.
"""
import math
import os
import signal
import sys
import time

from ipb_msgs import bag, contract
from ipb_msgs.dds import apply_loopback_env
from ipb_msgs.errors import UsageError
from . import bringup_checks
from .delivery import delivery_report, read_stats, stats_path
from .graph import Graph, NodeSpec
from .monitor import Monitor

IMAGE_TOPIC = contract.CAMERA_IMAGE
from .summary import summarize

#: The main job: LQR holding the pendulum up on the `upgraded` rig after a 5° disturbance.
DEFAULTS = {"controller": "lqr", "rig": "upgraded", "duration": 10.0, "theta0": 5.0}


def add_arguments(parser):
    parser.add_argument("mode", choices=["sim", "hil"],
                        help="sim: plant simulator node; hil: DAQ bridge to the emulator (or --port)")
    parser.add_argument("--port", default=None,
                        help="hil: serial port of the real DAQ (default: start the firmware emulator on a pty)")
    parser.add_argument("--controller", default=DEFAULTS["controller"],
                        help="control law for ipb_control's controller node (default %(default)s)")
    parser.add_argument("--rig", default=DEFAULTS["rig"], help="rig preset or YAML (default %(default)s)")
    parser.add_argument("--theta0", type=float, default=DEFAULTS["theta0"],
                        help="initial pendulum angle, degrees from upright (default %(default)s)")
    parser.add_argument("--hanging", type=float, default=None, metavar="DEG",
                        help="start hanging, released DEG degrees from straight down (overrides --theta0)")
    parser.add_argument("--initial-state", default=None,
                        help="x,theta,x_dot,theta_dot in SI (overrides --theta0)")
    parser.add_argument("--duration", type=float, default=DEFAULTS["duration"], help="seconds (default %(default)s)")
    parser.add_argument("--rate", type=float, default=500.0, help="plant sample rate Hz (default %(default)s)")
    parser.add_argument("--controller-rate", type=float, default=500.0, help="control rate Hz (default %(default)s)")
    parser.add_argument("--record", default=None, help="output bag (default out/ipb_sim_<time>.mcap)")
    parser.add_argument("--vision", action="store_true",
                        help="also run the synthetic camera (ipb_sim camera) and the tracker (ipb_vision tracker)")
    parser.add_argument("--camera-lag", type=float, default=0.0, metavar="S",
                        help="with --vision: extra camera latency to inject [s] (default 0)")
    parser.add_argument("--record-images", action="store_true",
                        help="with --vision: record the camera images too (~165 MB/s)")
    parser.add_argument("--view", action="store_true",
                        help="also run the viewer: Foxglove on ws://127.0.0.1:8765, the page on http://127.0.0.1:8766/")
    parser.add_argument("--lockstep", action="store_true", default=None,
                        help="sim (the default): the plant waits for the command answering each sample "
                             "and runs on sim time, paced to the wall clock (repeatable on a loaded "
                             "machine; --duration is sim time)")
    parser.add_argument("--free-run", action="store_true",
                        help="sim: the plant runs on the wall clock and the controller on its timer "
                             "(timing studies); a machine that cannot keep up slows the plant's clock")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:KEY=VALUE",
                        help="extra node parameter, e.g. controller:q_theta=100 (repeatable)")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: inherited or 0)")
    parser.add_argument("--quiet", action="store_true", help="no live status")
    parser.add_argument("--start-timeout", type=float, default=60.0, metavar="S",
                        help="longest wait for the first sample and the first command (default %(default)s)")


def initial_state(args):
    if args.initial_state:
        try:
            values = [float(v) for v in args.initial_state.split(",")]
        except ValueError:
            values = []
        if len(values) != 4:
            raise UsageError(f"--initial-state {args.initial_state!r}: needs 4 comma-separated numbers")
        return values
    if args.hanging is not None:
        return [0.0, math.radians(args.hanging), 0.0, 0.0]
    return [0.0, math.pi + math.radians(args.theta0), 0.0, 0.0]


def lockstep(args):
    """Whether this run is in lockstep: the default of ``sim`` unless --free-run."""
    if args.free_run and args.lockstep:
        raise UsageError("--lockstep and --free-run exclude each other")
    if args.mode != "sim":
        if args.lockstep:
            raise UsageError("--lockstep needs the plant simulator (mode sim)")
        return False
    return not args.free_run


def graph_nodes(args, record, log_dir=None):
    # Time starts once controller, recorder and the status monitor listen.
    plant = {"rig": args.rig, "rate": args.rate, "initial_state": initial_state(args),
             "wait_for_subscribers": 3, "wait_for_command": True, "wait_timeout": 60.0}
    control = {"rig": args.rig, "controller": args.controller, "rate": args.controller_rate}
    recorder = {"output": os.path.abspath(record)}
    if log_dir:  # each node says what it sent and received (the delivery summary)
        plant["stats_file"] = stats_path(log_dir, "plant")
        recorder["stats_file"] = stats_path(log_dir, "recorder")
    if lockstep(args):  # each sample answered once, everything on the plant's /clock
        plant.update(lockstep=True, wait_for_command=False)
        control.update(trigger="state", use_sim_time=True)
        control["rate"] = args.rate  # the timer only covers a stale input, in sim time
    if getattr(args, "view", False):  # the viewer subscribes too: time starts once the others listen as well
        plant["wait_for_subscribers"] += 1
    if args.vision:  # the camera renders from the ground truth: start once it listens
        plant["wait_for_truth_subscribers"] = 2
    if args.vision and not args.record_images:
        recorder["exclude"] = [IMAGE_TOPIC]
    camera = {"lag": args.camera_lag}
    tracker = {"source": "topic", "image_topic": IMAGE_TOPIC}
    if lockstep(args):  # frames carry the plant's sim stamps: its latency on the same clock
        tracker["use_sim_time"] = True
    viewer = {"rig": args.rig}
    if getattr(args, "view", False) and args.vision:
        tracker["overlay_every"] = 6  # 10 Hz of annotated frames for the viewer's camera panel
    bridge_extra = {}
    emulator_extra = {}  # hil: e.g. emulator:fault=motor_seed=3 (ipb_sim.daq_emulator_faults)
    extra = {"plant": plant, "controller": control, "recorder": recorder, "camera": camera,
             "tracker": tracker, "viewer": viewer, "bridge": bridge_extra, "emulator": emulator_extra}
    for item in args.param:
        node, _, kv = item.partition(":")
        key, _, value = kv.partition("=")
        if node not in extra or not key:
            raise UsageError(f"--param {item!r}: use NODE:KEY=VALUE with NODE one of {', '.join(extra)}")
        extra[node][key] = _literal(value)
    views = [NodeSpec("ipb_bringup", "viewer", viewer)] if getattr(args, "view", False) else []
    if (bridge_extra or emulator_extra) and args.mode != "hil":
        raise UsageError("--param bridge:/emulator:...: the DAQ bridge and the emulator run only in hil mode")
    if args.mode == "hil":
        return hil_nodes(args, plant, control, recorder, log_dir, bridge_extra, emulator_extra) + views
    nodes = views + [NodeSpec("ipb_sim", "plant", plant), NodeSpec("ipb_control", "controller", control),
             NodeSpec("ipb_bringup", "recorder", recorder)]
    if args.vision:
        nodes += [NodeSpec("ipb_sim", "camera", camera), NodeSpec("ipb_vision", "tracker", tracker)]
    return nodes


def hil_nodes(args, plant, control, recorder, log_dir=None, bridge_extra=None, emulator_extra=None):
    """Emulator (unless --port) + DAQ bridge + controller + recorder."""
    nodes = []
    port = args.port
    if port is None:
        port = os.path.splitext(recorder["output"])[0] + "_daq.pty"
        # the emulator holds the plant still until the controller's first command
        nodes.append(NodeSpec("ipb_sim", "emulator", {
            "link": port, "rig": args.rig, "initial_state": plant["initial_state"],
            "hold_until_command": True}))
        if log_dir:
            nodes[-1].parameters["stats_file"] = stats_path(log_dir, "emulator")
        nodes[-1].parameters.update(emulator_extra or {})
    bridge = {"port": port, "rig": args.rig, "reconnect_period": 0.2}
    if log_dir:
        bridge["stats_file"] = stats_path(log_dir, "bridge")
    bridge.update(bridge_extra or {})
    nodes += [NodeSpec("ipb_daq", "bridge", bridge),
              NodeSpec("ipb_control", "controller", control),
              NodeSpec("ipb_bringup", "recorder", recorder)]
    return nodes


def check_ports_free(host, ports):
    """Raise UsageError naming the first of ``ports`` on ``host`` that something already listens on.

    With ``--view`` a busy port (another viewer still running) would stop the
    whole graph once the viewer exits; this says so before anything starts.
    """
    import socket

    for port in ports:
        with socket.socket() as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the servers do: TIME_WAIT is no conflict
            try:
                s.bind((host, int(port)))
            except OSError:
                raise UsageError(f"--view: {host}:{port} is in use (another viewer?); choose others with "
                                 f"--param viewer:port=N --param viewer:http_port=M") from None


def _literal(text):
    if text.strip().startswith("["):  # a list, e.g. controller:excitation.levels=[0.08,-0.08]
        import yaml
        try:
            return yaml.safe_load(text)
        except yaml.YAMLError:
            raise bringup_checks.BringupError(f"--param value {text!r}: not a valid list") from None
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def default_record(mode):
    """The bag ``ipb bringup MODE`` (and its launch file) records to without ``--record``."""
    return time.strftime(f"out/ipb_{mode}_%Y%m%d_%H%M%S.mcap")


def partial_path(record):
    """Where the recorder writes until the run succeeded (then renamed to ``record``)."""
    stem, ext = os.path.splitext(record)
    return stem + ".partial" + (ext or ".mcap")


def _interrupt(signum, _frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _stop_requested(signum, _frame):
    """A second request while the graph is stopping: it is already being stopped within its budget."""


def main(args):
    record = args.record or default_record(args.mode)
    state = initial_state(args)
    bringup_checks.check(args, record, state)  # BringupError: one line, exit 2, nothing started
    log_dir = os.path.splitext(os.path.abspath(record))[0] + "_logs"
    in_lockstep = lockstep(args)  # UsageError: the CLI's one-line error, exit 2
    nodes = graph_nodes(args, record, log_dir)
    for spec in nodes:
        if spec.executable == "viewer":
            check_ports_free(spec.parameters.get("host", "127.0.0.1"),
                             [spec.parameters.get("port", 8765), spec.parameters.get("http_port", 8766)])
    partial = partial_path(os.path.abspath(record))
    for spec in nodes:
        if spec.executable == "recorder":
            spec.parameters["output"] = partial
    os.makedirs(log_dir, exist_ok=True)
    for node in ("plant", "emulator", "bridge", "recorder"):  # no stale counts from an earlier run
        if os.path.exists(stats_path(log_dir, node)):
            os.unlink(stats_path(log_dir, node))
    apply_loopback_env(args.domain_id)
    if any(spec.executable == "viewer" for spec in nodes):
        # the node's log goes to a file: the lab panel's token is printed here instead
        from .viewer.lab_access import new_token

        os.environ.setdefault("IPB_LAB_TOKEN", new_token())
    # SIGTERM and a closed terminal (SIGHUP) stop the graph as Ctrl-C does
    previous = signal.signal(signal.SIGINT, _interrupt)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _interrupt)
    try:
        return _run(args, record, partial, log_dir, nodes, in_lockstep)
    finally:
        # SIGTERM/SIGHUP stay ignored: one arriving while this process exits must not turn the
        # finished stop into a kill by signal (SIG_IGN, since Python resets its own handlers to
        # the default action when the interpreter finalizes)
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)
        signal.signal(signal.SIGINT, previous)


def _run(args, record, partial, log_dir, nodes, in_lockstep):
    graph = Graph(nodes, domain_id=args.domain_id, log_dir=log_dir)
    monitor = None
    t_first = t_last = failure = interrupted = None
    start = wall_end = time.monotonic()
    try:
        graph.start()
        mode = "lockstep" if in_lockstep else ("free-running" if args.mode == "sim" else "serial link")
        print(f"ipb bringup {args.mode} ({mode}): rig {args.rig}, controller {args.controller}, "
              f"{args.duration:g} s, recording {record} (node logs in {log_dir})", flush=True)
        for spec in (s for s in nodes if s.executable == "viewer"):
            p = spec.parameters
            print(f"ipb bringup: the lab panel acts with http://{p.get('host', '127.0.0.1')}:"
                  f"{p.get('http_port', 8766)}/?token={os.environ['IPB_LAB_TOKEN']}", flush=True)
        monitor = Monitor()
        # The run's clock starts with the first command answering a sample: node start-up
        # takes seconds on a loaded machine, and a run that never commanded is no run.
        deadline = time.monotonic() + args.start_timeout
        while (monitor.state is None or not monitor.commands) and time.monotonic() < deadline \
                and not graph.failed():
            time.sleep(0.05)
        start = time.monotonic()
        # lockstep: --duration is sim time; the wall-clock cap only stops a stuck graph
        wall_limit = 20.0 * args.duration + 60.0 if in_lockstep else args.duration
        next_print = start
        while time.monotonic() - start < wall_limit:
            early = graph.failed()
            if early or monitor.state is None or not monitor.commands:
                failure = (f"node {early[0][0].executable} exited early (code {early[0][1]})" if early
                           else f"no /ipb/joint_states within {args.start_timeout:g} s" if monitor.state is None
                           else f"no command on /ipb/motor/voltage within {args.start_timeout:g} s "
                                "(see controller.log)")
                break
            t, x, th = monitor.state
            t_first = t if t_first is None else t_first
            t_last = t
            if in_lockstep and t - t_first >= args.duration:
                break
            if not args.quiet and time.monotonic() >= next_print:
                next_print += 0.5
                dev = math.degrees(contract.wrap_upright_error(th))
                factor = monitor.factor()
                speed = f"  ({factor:.2f}x real time)" if math.isfinite(factor) else ""
                print(f"  t={t - t_first:6.2f} s  x={x:+.4f} m  theta={math.degrees(th):+8.2f}° "
                      f"(from upright {dev:+7.2f}°)  V={monitor.volts:+6.2f}{speed}", flush=True)
            time.sleep(min(0.05, max(0.0, wall_limit - (time.monotonic() - start))))
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP: stop the graph and report
        interrupted = str(exc) or "SIGINT"
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the stop runs to its end
            signal.signal(sig, _stop_requested)
        wall_end = time.monotonic()
        commands = monitor.commands if monitor is not None else 0
        try:
            if monitor is not None:
                monitor.close()
        finally:
            codes = graph.stop(first=("plant", "emulator", "bridge"))
    stopped = ", ".join(f"{k} exit {v}" for k, v in codes.items())
    if graph.killed:
        stopped += f"; killed {', '.join(graph.killed)} (did not stop on SIGINT/SIGTERM)"
    print(f"stopped: {stopped}")
    if interrupted:
        print(f"ipb bringup: interrupted ({interrupted}); the graph is stopped", file=sys.stderr)
    if failure:
        print(f"ipb bringup: error: {failure}; see {log_dir}", file=sys.stderr)
    code = 130 if interrupted else 1 if failure else 0
    return _report(record, partial, log_dir, codes, commands, failure, interrupted, code,
                   wall_end - start, (t_last - t_first) if t_first is not None and t_last is not None else None)


def _report(record, partial, log_dir, codes, commands, failure, interrupted, code, wall_s, sim_s):
    """Summary of the bag; it gets its name only when the run succeeded (else stays ``.partial``)."""
    if not os.path.exists(partial):
        print(f"ipb bringup: error: no bag written ({record})", file=sys.stderr)
        return code or 1
    closed = recorder_closed(log_dir, codes.get("recorder"))
    if not failure and closed and (commands or interrupted):
        os.replace(partial, record)
        path = record
        if codes.get("recorder") != 0:
            print(f"(the recorder had closed the bag when it was ended by "
                  f"{signal.Signals(-codes['recorder']).name} in its teardown)")
    else:
        path = partial
    try:
        text, facts = summarize(path)
    except bag.BagError as exc:  # a killed recorder leaves its last chunk incomplete
        text, facts = summarize_incomplete(record, codes.get("recorder"), exc, written=path), None
        if not failure:  # else the early exit was already reported in one line
            failure = f"the recorder (exit {codes.get('recorder')}) did not close {path}"
            print(f"ipb bringup: error: {failure}", file=sys.stderr)
    try:
        stamps = bag.read_joint_states(path)[0]
    except bag.BagError:
        stamps = None
    delivery, _ = delivery_report(read_stats(log_dir), wall_s=wall_s, sim_s=sim_s, recorded_stamps=stamps)
    print("\nSummary: " + text + (" " + delivery if delivery else ""))
    if not failure and not interrupted and commands == 0:
        failure = "no command reached the graph"
        print(f"ipb bringup: error: {failure}; see {log_dir}", file=sys.stderr)
    if path == partial and facts is not None and not sum(facts["messages"].values()):
        os.unlink(partial)  # an empty stub says nothing: no file rather than a misleading one
    elif path == partial:
        print(f"(the run failed: the bag stays at {partial}, not {record})")
        if not failure:  # e.g. a recorder that had to be stopped by force: not a success either
            failure = f"the recorder exited with {codes.get('recorder')}, so the bag was not named {record}"
            print(f"ipb bringup: error: {failure}", file=sys.stderr)
    return code or (1 if failure else 0)


def recorder_closed(log_dir, code):
    """Whether the recorder finished its bag: exit 0, or killed by a signal after it had.

    Its ``close()`` writes the stats file right after the bag's summary and
    index, so a recorder ended by the stop's escalation (SIGALRM of a second
    request, SIGKILL at the budget's end) while tearing DDS down has still
    written a whole bag; stale stats files are removed before the run.
    """
    if code == 0:
        return True
    return code is not None and code < 0 and log_dir is not None \
        and os.path.exists(stats_path(log_dir, "recorder"))


def summarize_incomplete(record, recorder_code, exc, written=None):
    """Summary of a bag the recorder did not close: recover it beside ``record`` and summarize that.

    ``written`` is the file the recorder wrote (``record`` itself, or its
    partial name, :func:`partial_path`); the recovered bag is
    ``<record>_recovered.mcap``.  Returns the summary text, saying first what
    was recovered (or that nothing could be, and why).
    """
    written = written or record
    fixed = os.path.splitext(record)[0] + "_recovered.mcap"
    why = f"The recorder (exit {recorder_code}) did not close {written}"
    try:
        n = bag.recover(written, fixed)
        text, _ = summarize(fixed)
    except bag.BagError as again:
        return f"{why} and nothing is recoverable ({again}; reading it: {exc})."
    return f"{why}; recovered {n} messages into {fixed}. {text}"
