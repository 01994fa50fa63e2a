"""Watch the DAQ firmware's telemetry on a serial port (no ROS): counts, units, flags, errors.

For bringing up the real bench: turn each encoder by hand and check the sign
and scale, press each limit switch and see it latch, unplug and replug.  The
monitor sends no voltage, so the firmware stays braked by its watchdog;
``--clear-latch`` sends CLEAR_LATCH once at start.
"""
import sys
import time

import serial

from ipb_msgs.arguments import number
from ipb_msgs.errors import UsageError

from . import protocol as P
from .bridge_core import TelemetryDecoder, flag_names
from .conversions import CountScale
from .serial_link import LinkError


def add_arguments(parser):
    parser.add_argument("--port", default="/dev/ttyACM0", help="serial device (or emulator pty link)")
    parser.add_argument("--baud", type=number(1, 100_000_000, integer=True), default=1_000_000,
                        help="baud rate [bit/s]")
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML path (counts -> m/rad)")
    parser.add_argument("--duration", type=number(0), default=0.0, help="stop after this many s (0: Ctrl-C)")
    parser.add_argument("--print-rate", type=number(0, 1000, low_open=True), default=5.0, help="lines per second")
    parser.add_argument("--clear-latch", action="store_true", help="send CLEAR_LATCH once at start")


def format_line(sample, decoder):
    """One status line for a :class:`~ipb_daq.bridge_core.Sample`."""
    t = sample.telemetry
    x, th = sample.position
    s = decoder.parser.stats
    return (f"seq {t.seq:5d}  cart {t.count_cart:8d} = {x * 1000:8.2f} mm  "
            f"pend {t.count_pend:7d} = {th * 57.29577951308232:8.2f} deg  duty {t.duty:4d}  "
            f"err {decoder.err_cart.total}/{decoder.err_pend.total}  "
            f"lost {s.frames_lost}  bad {s.rejected()}  [{','.join(flag_names(t.flags))}]")


def main(args):
    if args.print_rate <= 0 or args.duration < 0:
        raise UsageError("--print-rate must be > 0 and --duration >= 0")
    from ipb_msgs.rig import load_rig
    scale = CountScale.from_rig(load_rig(args.rig))
    try:
        port = serial.Serial(args.port, args.baud, timeout=0.05)
    except (serial.SerialException, OSError, ValueError) as exc:  # pyserial: ValueError for a bad baud
        raise LinkError(f"cannot open {args.port}: {exc}") from None
    decoder = TelemetryDecoder(scale)
    start = time.monotonic()
    next_print = start
    try:
        if args.clear_latch:
            port.write(P.pack_command(P.clear_latch()))
        while args.duration <= 0 or time.monotonic() - start < args.duration:
            samples = decoder.feed(port.read(max(1, port.in_waiting)), time.time())
            if samples and time.monotonic() >= next_print:
                print(format_line(samples[-1], decoder), flush=True)
                next_print += 1.0 / args.print_rate
    except KeyboardInterrupt:
        pass
    except (serial.SerialException, OSError) as exc:
        print(f"ipb daq-monitor: port lost: {exc}", file=sys.stderr)
        return 1
    finally:
        port.close()
    s = decoder.parser.stats
    print(f"frames {s.frames_ok}, lost {s.frames_lost}, rejected {s.rejected()}, "
          f"decode errors cart {decoder.err_cart.total} pendulum {decoder.err_pend.total}")
    return 0
