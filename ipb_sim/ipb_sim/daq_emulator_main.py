"""``ros2 run ipb_sim emulator`` / ``python -m ipb_sim.daq_emulator_main``: the firmware on a pty.

Options come as ``--name value`` or, so that ``ipb run``/launch graphs can start
it like a node, as ROS parameters ``--ros-args -p name:=value`` (names with
underscores: ``link``, ``rig``, ``initial_state``, ``rate``, ``duration``,
``supply_voltage``, ``edge_capacity``, ``hold_until_command``, ``realtime_priority``).

Opens a pseudo-terminal, prints its path, optionally links it at ``--link``
(a stable path for the bridge's ``port`` parameter) and runs a
:class:`~ipb_sim.daq_emulator.FirmwareEmulator` against the wall clock at
``--rate`` Hz, reading commands and writing telemetry like the Mega 2560
does.  No ROS needed.  Stops after ``--duration`` seconds (0 = until
SIGINT/SIGTERM).  The firmware it stands for runs on its own microcontroller:
``--realtime-priority N`` puts its loop under ``SCHED_FIFO`` so that, like
the board, it keeps its rate on a busy PC (refused cleanly without the
privilege, see :mod:`ipb_msgs.realtime`).

    python -m ipb_sim.daq_emulator_main --link /tmp/ipb_daq --rig thesis --initial-state 0 0.2 0 0
    ros2 run ipb_daq bridge --ros-args -p port:=/tmp/ipb_daq
"""
import argparse
import json
import math
import os
import sys
import time
import tty
from dataclasses import asdict, dataclass

from ipb_daq import protocol as P
from ipb_msgs import realtime
from ipb_msgs.lifeline import Stopper

from .daq_emulator import EmulatorError, FirmwareEmulator
from .daq_emulator_faults import parse_faults


class PtyEndpoint:
    """The firmware's side of a pseudo-terminal; the slave is what the bridge opens."""

    def __init__(self, link=None):
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)          # no echo, no CR/LF translation before the bridge opens it
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self._slave)
        self.link = link
        if link:
            if os.path.islink(link):
                os.unlink(link)
            os.symlink(self.path, link)
        self.dropped_bytes = 0

    def read(self):
        """All bytes the host has written so far (b"" if none)."""
        chunks = []
        while True:
            try:
                data = os.read(self.master, 4096)
            except (BlockingIOError, OSError):
                break
            if not data:
                break
            chunks.append(data)
        return b"".join(chunks)

    def write(self, data):
        """Write without blocking; bytes that do not fit are dropped (a UART does not wait)."""
        try:
            n = os.write(self.master, data)
        except (BlockingIOError, OSError):
            n = 0
        self.dropped_bytes += len(data) - n

    def close(self):
        if self.link and os.path.islink(self.link):
            os.unlink(self.link)
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


class StopWhenHostDone:
    """``run``'s stop test: after a stop request (or the launcher's death), the host's BRAKE.

    The real firmware outlives its host; the emulator plays it, so when the
    graph stops (the DAQ bridge with it) it keeps serving until the bridge
    has braked the motor, or :data:`LINGER_S` passed (within the lifeline's
    budget when the launcher died).
    """

    LINGER_S = 0.25

    def __init__(self, emulator, stopping):
        self.emulator, self.stopping = emulator, stopping
        self.asked_at = self.brakes_then = None

    def __call__(self):
        if not self.stopping:
            return False
        if self.asked_at is None:
            self.asked_at, self.brakes_then = time.monotonic(), self.emulator.brake_commands
        return (self.emulator.brake_commands > self.brakes_then
                or time.monotonic() - self.asked_at >= self.LINGER_S)


#: protocol command type -> name (the exit line and the stats file say which came last).
COMMAND_NAMES = {P.CMD_SET_VOLTAGE: "SET_VOLTAGE", P.CMD_BRAKE: "BRAKE", P.CMD_CLEAR_LATCH: "CLEAR_LATCH",
                 P.CMD_START_HOMING: "START_HOMING"}


class HandFifo:
    """A named pipe through which a test or ``ipb bench check --hand-fifo`` moves the emulated hand.

    Each line is ``hold RAD`` (hold the pendulum still at RAD), ``release``, or
    ``do ACTION`` (a scripted hand move, :meth:`FirmwareEmulator.hand_actions`: the pendulum's
    moves and a press on a limit switch).
    """

    def __init__(self, path, emulator):
        self.path, self.emulator = path, emulator
        if os.path.exists(path):
            os.unlink(path)
        os.mkfifo(path)
        self.fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        self._buf = b""

    def poll(self):
        try:
            data = os.read(self.fd, 4096)
        except (BlockingIOError, OSError):
            return
        self._buf += data
        while b"\n" in self._buf:
            line, self._buf = self._buf.split(b"\n", 1)
            words = line.decode("ascii", "replace").split()
            if words[:1] == ["hold"] and len(words) == 2:
                try:
                    self.emulator.hold_pendulum(float(words[1]))
                except ValueError:
                    pass
            elif words[:1] == ["release"]:
                self.emulator.hold_pendulum(None)
            elif words[:1] == ["do"] and len(words) == 2 and words[1] in self.emulator.hand_actions():
                self.emulator.hand_do(words[1])

    def close(self):
        os.close(self.fd)
        if os.path.exists(self.path):
            os.unlink(self.path)


def wall_us():
    """Firmware clock of the emulator: wall-clock microseconds modulo 2**32."""
    return (time.time_ns() // 1000) & 0xFFFFFFFF


class Lateness:
    """How late frames left the emulator versus their sample time [s] (histogram, bounded memory)."""

    BIN = 10e-6
    BINS = 20_000  # up to 200 ms; later ones land in the last bin

    def __init__(self):
        self.counts = [0] * self.BINS
        self.n = 0

    def add(self, late_s):
        self.counts[min(self.BINS - 1, max(0, int(late_s / self.BIN)))] += 1
        self.n += 1

    def percentile(self, q):
        """Upper edge of the bin holding the ``q``-th percentile [s] (nan if empty)."""
        if not self.n:
            return float("nan")
        target, seen = q / 100.0 * self.n, 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= target:
                return (i + 1) * self.BIN
        return self.BINS * self.BIN


@dataclass
class RunStats:
    """What :func:`run` did: frames sent and how far the emulated clock fell behind the wall clock."""

    rate: float
    sent: int = 0            #: frames written, one per sample (none skipped)
    slips: int = 0           #: stalls longer than the catch-up burst, after which the clock slipped
    slipped_s: float = 0.0   #: wall time the emulated clock (firmware time and physics) stood still [s]
    wall_s: float = 0.0      #: wall time of the run [s]

    @property
    def realtime_factor(self):
        """Emulated seconds per wall second (1.0: kept up; nan before the first frame)."""
        return self.sent / self.rate / self.wall_s if self.wall_s > 0 else float("nan")

    def describe(self):
        if not math.isfinite(self.realtime_factor):
            return f"{self.sent} frames (no real-time factor)"
        return (f"{self.sent} frames, ran at {self.realtime_factor:.2f}x real time "
                f"({self.slips} stalls longer than the catch-up burst, {self.slipped_s:.3f} s slipped)")


def run(emulator, endpoint, rate=1000.0, duration=0.0, stop=lambda: False, max_burst_s=0.02,
        lateness=None, time_scale=1.0, poll=None):
    """Serve ``emulator`` on ``endpoint`` until ``duration`` [s] (0: forever) or ``stop()``.

    Sample ``i`` is stamped ``t0 + i / rate`` on the emulator's firmware clock,
    like the firmware's timer-paced samples.  After a stall of this process
    (CPU contention) the missed samples are sent in a burst of at most
    ``max_burst_s`` of them, reading the host's commands before every sample;
    a longer stall slips the emulated clock (firmware time and physics stop
    together, the samples are late but none is skipped and no sequence gap
    appears).  A burst used to be 200 ms of physics with only the commands
    queued before it: the firmware watchdog (50 ms) tripped inside the burst
    while the bridge was commanding (issue 11).  ``time_scale`` emulated
    seconds pass per wall second (``duration`` is wall time); ``poll()``, if
    given, runs before each burst (the hand FIFO).  Returns a :class:`RunStats`.
    """
    period = 1.0 / rate / time_scale  # wall seconds per sample
    stamp_period = 1.0 / rate         # firmware seconds per sample
    stats = RunStats(rate=float(rate))
    start = wall_start = time.monotonic()
    t0_us = wall_us()
    emulator.rebase(t0_us)
    index = 0
    max_burst = max(1, int(max_burst_s * rate))
    end_index = math.ceil(duration / period - 1e-9) if duration > 0 else None
    try:
        while not stop() and (end_index is None or index < end_index):
            wake = start + index * period
            now = time.monotonic()
            if now < wake:
                time.sleep(wake - now)
                now = time.monotonic()
            due = int((now - start) / period) + 1 - index
            if due > max_burst:  # slip: the clock stands still for what a burst cannot catch up
                slip = (due - max_burst) * period
                start += slip
                stats.slips += 1
                stats.slipped_s += slip
                due = max_burst
            if end_index is not None:  # a burst after a stall must not run past the end
                due = min(due, end_index - index)
            if poll is not None:
                poll()
            for _ in range(due):
                t_us = (t0_us + round(index * stamp_period * 1e6)) & 0xFFFFFFFF
                data = endpoint.read()
                if data:
                    emulator.receive(data, t_us)
                endpoint.write(emulator.step(t_us))
                if lateness is not None:
                    lateness.add(time.monotonic() - (start + index * period))
                index += 1
                stats.sent += 1
    finally:
        stats.wall_s = time.monotonic() - wall_start
    return stats


def ros_parameters(rest):
    """``{name: value}`` of ``-p name:=value`` pairs after ``--ros-args`` (values parsed as YAML)."""
    import yaml

    out, i = {}, 0
    rest = rest or []
    while i < len(rest):
        if rest[i] in ("-p", "--param") and i + 1 < len(rest) and ":=" in rest[i + 1]:
            name, value = rest[i + 1].split(":=", 1)
            out[name] = yaml.safe_load(value)
            i += 2
        else:
            i += 1
    return out


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="ipb_sim emulator", description=__doc__.splitlines()[0])
    ap.add_argument("--link", default="", help="create a symlink to the pty at this path")
    ap.add_argument("--rig", default="thesis", help="rig preset or YAML path")
    ap.add_argument("--initial-state", type=float, nargs=4, default=[0.0, 0.0, 0.0, 0.0],
                    metavar=("X", "THETA", "XDOT", "THETADOT"))
    ap.add_argument("--rate", type=float, default=1000.0, help="telemetry rate [Hz]")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many s (0: never)")
    ap.add_argument("--supply-voltage", type=float, default=0.0, help="driver supply [V] (0: rig's)")
    ap.add_argument("--edge-capacity", type=float, default=0.0,
                    help="edges/s each decoder serves (0: unlimited)")
    ap.add_argument("--hold-until-command", action="store_true",
                    help="freeze the plant until the first SET_VOLTAGE (pendulum held by hand)")
    ap.add_argument("--stats-file", default="", help="write the run's counts here as JSON at exit")
    ap.add_argument("--fault", default="", help="wiring/hardware faults to inject, e.g. "
                    "swap_pendulum_encoder,belt_slip=8N, or a YAML file (ipb_sim.daq_emulator_faults)")
    ap.add_argument("--time-scale", type=float, default=1.0,
                    help="emulated seconds per wall second (>1: faster than real time)")
    ap.add_argument("--hand-fifo", default="",
                    help="create a FIFO here; lines 'hold RAD' / 'release' move the emulated hand")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help=f"SCHED_FIFO priority of the loop, 1..{realtime.MAX_PRIORITY} (0: normal)")
    ap.add_argument("--ros-args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    for name, value in ros_parameters(args.ros_args).items():
        if not hasattr(args, name) or name == "ros_args":
            raise EmulatorError(f"unknown parameter {name!r}")
        setattr(args, name, value)
    try:
        args.initial_state = [float(v) for v in args.initial_state]
    except (TypeError, ValueError):
        raise EmulatorError(f"initial_state must be 4 numbers, got {args.initial_state!r}") from None
    if len(args.initial_state) != 4:
        raise EmulatorError(f"initial_state must be 4 numbers, got {args.initial_state!r}")
    return args


def main(argv=None):
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except EmulatorError as exc:
        print(f"ipb_sim emulator: error: {exc}", file=sys.stderr)
        return 2
    if not 0 < args.rate <= 5000:
        print("ipb_sim emulator: error: --rate must be in (0, 5000] Hz", file=sys.stderr)
        return 2
    if not 0 < args.time_scale <= 20:
        print("ipb_sim emulator: error: --time-scale must be in (0, 20]", file=sys.stderr)
        return 2
    try:
        refused = realtime.make_realtime(args.realtime_priority)
    except realtime.RealtimeError as exc:
        print(f"ipb_sim emulator: error: {exc}", file=sys.stderr)
        return 2
    if refused:
        print(f"ipb_sim emulator: {refused}", file=sys.stderr, flush=True)
    try:
        emu = FirmwareEmulator(args.rig, args.initial_state, args.supply_voltage or None,
                               edge_capacity=args.edge_capacity or None, now_us=wall_us(),
                               hold_until_command=args.hold_until_command,
                               faults=parse_faults(args.fault))
        hand = HandFifo(args.hand_fifo, emu) if args.hand_fifo else None
    except (EmulatorError, ValueError, OSError) as exc:
        print(f"ipb_sim emulator: error: {exc}", file=sys.stderr)
        return 2
    stopping = []
    Stopper(stopping.append).install()
    endpoint = PtyEndpoint(args.link or None)
    print(f"ipb_sim emulator: rig {emu.rig.name}, {args.rate:g} Hz on {endpoint.path}"
          + (f" (link {args.link})" if args.link else ""), flush=True)
    late = Lateness()
    try:
        stats = run(emu, endpoint, args.rate, args.duration, stop=StopWhenHostDone(emu, stopping),
                    lateness=late, time_scale=args.time_scale, poll=hand.poll if hand else None)
    finally:
        endpoint.close()
        if hand:
            hand.close()
    print(f"ipb_sim emulator: {stats.describe()}, {endpoint.dropped_bytes} bytes dropped, "
          f"{emu.rx.stats.frames_ok} commands ({emu.brake_commands} BRAKE, last "
          f"{COMMAND_NAMES.get(emu.last_command, 'none')}), rx_bad {emu.rx_bad}, write lateness "
          f"p50 {late.percentile(50) * 1e6:.0f} us p99 {late.percentile(99) * 1e6:.0f} us", flush=True)
    if args.stats_file:  # read by `ipb bringup` for its delivery summary
        facts = dict(asdict(stats), realtime_factor=stats.realtime_factor, commands=emu.rx.stats.frames_ok,
                     dropped_bytes=endpoint.dropped_bytes, rx_bad=emu.rx_bad,
                     brake_commands=emu.brake_commands, last_command=COMMAND_NAMES.get(emu.last_command),
                     braked_at_exit=emu.safety.output().brake > 0 and emu.safety.output().duty == 0,
                     lateness_p99_s=late.percentile(99), first_commands=emu.first_commands)
        try:
            with open(args.stats_file, "w") as f:
                json.dump(facts, f)
        except OSError as exc:  # e.g. the run's folder was removed under it
            print(f"ipb_sim emulator: could not write {args.stats_file}: {exc.strerror}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
