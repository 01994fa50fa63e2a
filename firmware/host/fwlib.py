"""Load the firmware's plain-C modules on the host through ctypes.

``build(outdir)`` compiles ``firmware/ipb_daq_fw/src/*.c`` with the host gcc
into a shared library and returns a :class:`FirmwareLib` with typed
wrappers.  Used by ``tests/test_firmware_*.py`` so that the code flashed to
the Mega 2560 is the code under test.
"""
import ctypes as C
import shutil
import subprocess
import tempfile
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "ipb_daq_fw" / "src"
CMD_MAX_WIRE_LEN = 9
TELEMETRY_WIRE_LEN = 33


class BuildError(RuntimeError):
    """The host compiler is missing or rejected the firmware sources."""


class Quad(C.Structure):
    _fields_ = [("count", C.c_int32), ("errors", C.c_uint16), ("state", C.c_uint8)]


class TelemetryC(C.Structure):
    _fields_ = [("seq", C.c_uint16), ("t_us", C.c_uint32), ("count_cart", C.c_int32),
                ("count_pend", C.c_int32), ("limit_count", C.c_int32), ("duty", C.c_int16),
                ("flags", C.c_uint16), ("err_cart", C.c_uint16), ("err_pend", C.c_uint16),
                ("rx_bad", C.c_uint16)]


class CommandC(C.Structure):
    _fields_ = [("type", C.c_uint8), ("voltage_mv", C.c_int16), ("supply_mv", C.c_uint16),
                ("brake", C.c_uint16), ("duty", C.c_int16)]


class Rx(C.Structure):
    _fields_ = [("buf", C.c_uint8 * CMD_MAX_WIRE_LEN), ("len", C.c_uint8),
                ("overflow", C.c_uint8), ("bad", C.c_uint16)]


class Safety(C.Structure):
    _fields_ = [("mode", C.c_uint8), ("duty_req", C.c_int16), ("brake_req", C.c_uint16),
                ("pressed", C.c_uint8), ("latch", C.c_uint8), ("watchdog", C.c_uint8),
                ("fault", C.c_uint8), ("homing_done", C.c_uint8), ("last_cmd_us", C.c_uint32),
                ("limit_count", C.c_int32)]


class Output(C.Structure):
    _fields_ = [("duty", C.c_int16), ("brake", C.c_uint16)]


def _sig(fn, res, *args):
    fn.restype = res
    fn.argtypes = list(args)
    return fn


class FirmwareLib:
    """Typed access to the compiled firmware modules."""

    def __init__(self, path):
        lib = C.CDLL(str(path))
        self.lib = lib
        self.table = (C.c_int8 * 16).in_dll(lib, "IPB_QUAD_TABLE")
        _sig(lib.ipb_quad_init, None, C.POINTER(Quad), C.c_uint8)
        _sig(lib.ipb_quad_step, None, C.POINTER(Quad), C.c_uint8)
        _sig(lib.ipb_crc16, C.c_uint16, C.c_uint16, C.c_char_p, C.c_size_t)
        _sig(lib.ipb_cobs_encode, C.c_size_t, C.c_char_p, C.c_size_t, C.c_char_p)
        _sig(lib.ipb_cobs_decode, C.c_int, C.c_char_p, C.c_size_t, C.c_char_p)
        _sig(lib.ipb_pack_telemetry, C.c_size_t, C.POINTER(TelemetryC), C.c_char_p)
        _sig(lib.ipb_pack_command, C.c_size_t, C.POINTER(CommandC), C.c_char_p)
        _sig(lib.ipb_parse_command, C.c_int, C.c_char_p, C.c_size_t, C.POINTER(CommandC))
        _sig(lib.ipb_rx_init, None, C.POINTER(Rx))
        _sig(lib.ipb_rx_feed, C.c_int, C.POINTER(Rx), C.c_uint8, C.POINTER(CommandC))
        _sig(lib.ipb_safety_init, None, C.POINTER(Safety), C.c_uint32)
        _sig(lib.ipb_voltage_to_duty, C.c_int16, C.c_int16, C.c_uint16)
        _sig(lib.ipb_safety_command, C.c_int, C.POINTER(Safety), C.POINTER(CommandC),
             C.c_uint32, C.c_int32)
        _sig(lib.ipb_safety_limits, None, C.POINTER(Safety), C.c_uint8, C.c_int32)
        _sig(lib.ipb_safety_tick, None, C.POINTER(Safety), C.c_uint32, C.c_uint8)
        _sig(lib.ipb_safety_output, Output, C.POINTER(Safety))
        _sig(lib.ipb_safety_flags, C.c_uint16, C.POINTER(Safety))

    def crc16(self, data, crc=0xFFFF):
        return self.lib.ipb_crc16(crc, bytes(data), len(data))

    def cobs_encode(self, data):
        out = C.create_string_buffer(len(data) + len(data) // 254 + 2)
        n = self.lib.ipb_cobs_encode(bytes(data), len(data), out)
        return out.raw[:n]

    def cobs_decode(self, data):
        out = C.create_string_buffer(max(len(data), 1))
        n = self.lib.ipb_cobs_decode(bytes(data), len(data), out)
        return None if n < 0 else out.raw[:n]

    def pack_telemetry(self, **fields):
        t = TelemetryC(**fields)
        out = C.create_string_buffer(TELEMETRY_WIRE_LEN)
        n = self.lib.ipb_pack_telemetry(C.byref(t), out)
        return out.raw[:n]

    def pack_command(self, **fields):
        c = CommandC(**fields)
        out = C.create_string_buffer(CMD_MAX_WIRE_LEN)
        n = self.lib.ipb_pack_command(C.byref(c), out)
        return out.raw[:n]


def build(outdir, cc=None):
    """Compile the firmware sources into ``outdir/libipbfw.so``; returns a FirmwareLib."""
    cc = cc or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise BuildError("no host C compiler (gcc/cc) on PATH")
    out = Path(outdir) / "libipbfw.so"
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-shared",
           "-fPIC", "-o", str(out)] + sorted(str(p) for p in SRC.glob("*.c"))
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{res.stderr}")
    return FirmwareLib(out)


_SHARED = None


def shared_build():
    """One build per process in a temporary folder, for tests that cannot take fixtures
    (hypothesis); raises :class:`BuildError` like :func:`build`."""
    global _SHARED
    if _SHARED is None:
        _SHARED = build(tempfile.mkdtemp(prefix="ipbfw"))
    return _SHARED
