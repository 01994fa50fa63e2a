"""What ``ipb bringup`` checks before any node starts.

A bad value used to start the whole graph, which then died with "node
controller exited early (code 2)" and the reason only in a log file.  Each
check here raises :class:`BringupError` with one line naming the option,
so the CLI exits 2 before a process is started.
"""
import math
import os
import stat

from ipb_msgs.errors import UsageError

#: Highest sample or control rate [Hz]: the emulator's ceiling (ipb_sim.daq_emulator_main),
#: ten times the default 500 Hz; the Python loops keep up with about 1 kHz.
MAX_RATE_HZ = 5000.0
#: ROS_DOMAIN_ID range: Fast DDS derives its UDP ports as 7400 + 250 * id, which must stay
#: below 65536 (the ROS 2 "Domain ID" concept page gives 0..232 on Linux).
DOMAIN_ID_RANGE = (0, 232)


class BringupError(UsageError):
    """An ``ipb bringup`` option that cannot start a graph (bad rate, law, rig, port, path, ...)."""


def finite(name, value, low=None, high=None, low_open=True):
    """``value`` if finite and in range, else :class:`BringupError` naming option ``name``."""
    if value is None:
        return value
    ok = math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        bounds = ("" if low is None else f"{'>' if low_open else '>='} {low:g}") + \
                 ("" if high is None else f"{' and ' if low is not None else ''}<= {high:g}")
        raise BringupError(f"{name} {value!r}: must be a finite number{' ' + bounds if bounds else ''}")
    return value


def check_numbers(args):
    """Rates, durations, angles, the domain id and the start timeout."""
    finite("--rate", args.rate, 0.0, MAX_RATE_HZ)
    finite("--controller-rate", args.controller_rate, 0.0, MAX_RATE_HZ)
    finite("--duration", args.duration, 0.0)
    finite("--start-timeout", args.start_timeout, 0.0)
    finite("--theta0", args.theta0)
    finite("--hanging", args.hanging)
    finite("--camera-lag", args.camera_lag, 0.0, low_open=False)
    if args.domain_id is not None and not DOMAIN_ID_RANGE[0] <= args.domain_id <= DOMAIN_ID_RANGE[1]:
        raise BringupError(f"--domain-id {args.domain_id}: must be in {DOMAIN_ID_RANGE[0]}..{DOMAIN_ID_RANGE[1]}")


def check_state(values):
    """The initial state: four finite numbers."""
    if not all(math.isfinite(v) for v in values):
        raise BringupError(f"--initial-state {','.join(f'{v:g}' for v in values)}: must be 4 finite numbers")
    return values


def check_law(name):
    """The control law, against the plug-in registry (built-ins, entry points, module:Class)."""
    from ipb_control.plugin import ControllerError, controller_class

    try:
        controller_class(name)
    except ControllerError as exc:  # says which laws there are
        raise BringupError(f"--controller: {exc}") from None


def check_rig(name):
    """The rig preset or YAML file (loaded as the nodes will load it)."""
    from ipb_msgs.rig import load_rig

    load_rig(name)  # RigError: an IpbError already naming the rig


def check_port(port):
    """``hil --port``: a character device (a serial port or a pty) that exists.

    Not opened: opening an Arduino's port resets the board.
    """
    try:
        mode = os.stat(port).st_mode
    except OSError as exc:
        raise BringupError(f"--port {port}: {exc.strerror}") from None
    if not stat.S_ISCHR(mode):
        raise BringupError(f"--port {port}: not a serial port (character device)")


def check_record(record):
    """The bag: not there yet (never overwritten), in a folder that can be made and written."""
    path = os.path.abspath(record)
    if os.path.lexists(path):
        raise BringupError(f"--record {record}: already exists (bringup never overwrites a bag; "
                           "remove it or choose another name)")
    folder = os.path.dirname(path)
    existing = folder
    while not os.path.isdir(existing):
        if os.path.lexists(existing):
            raise BringupError(f"--record {record}: {existing} is not a folder")
        existing = os.path.dirname(existing)
    if not os.access(existing, os.W_OK | os.X_OK):
        raise BringupError(f"--record {record}: cannot write in {existing}")


def check(args, record, initial_state):
    """Every check, cheapest first; raises :class:`BringupError` on the first failure."""
    check_numbers(args)
    check_state(initial_state)
    check_record(record)
    if args.mode == "hil" and args.port is not None:
        check_port(args.port)
    check_rig(args.rig)
    check_law(args.controller)
