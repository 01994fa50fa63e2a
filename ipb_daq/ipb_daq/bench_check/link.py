"""The byte pipe to the DAQ firmware: a template a serial port or an emulator fills in.

A :class:`BenchLink` moves bytes only; time is the firmware's own (the
telemetry's ``t_us``), so a bench that runs faster than real time (an
emulator) is checked exactly like a real one.
"""
import serial

from ipb_msgs.errors import IpbError


class BenchLinkError(IpbError, ValueError):
    """The DAQ cannot be opened, does not answer, or stopped answering."""


class BenchLink:
    """Template: :meth:`read` returns the bytes that arrived (b"" if none, waiting at most a few ms),
    :meth:`write` sends bytes, :meth:`close` releases the port."""

    name = "link"

    def read(self):
        raise NotImplementedError

    def write(self, data):
        raise NotImplementedError

    def close(self):
        """Release the port (default: nothing to release)."""


class SerialBenchLink(BenchLink):
    """A serial port (``/dev/ttyACM0``, or an emulator's pty) through pyserial.

    Parameters
    ----------
    port : str
        Device path.
    baud : int
        Baud rate [bit/s] (the firmware's 1 000 000; a pty ignores it).
    """

    def __init__(self, port, baud=1_000_000):
        self.name = port
        try:
            self._serial = serial.Serial(port, baud, timeout=0.005, write_timeout=0.5)
            self._serial.reset_input_buffer()
        except (serial.SerialException, OSError, ValueError) as exc:
            raise BenchLinkError(f"cannot open {port}: {exc}") from None

    def read(self):
        try:
            return self._serial.read(max(1, self._serial.in_waiting))
        except (serial.SerialException, OSError, TypeError) as exc:  # TypeError: a vanished pty
            raise BenchLinkError(f"DAQ port {self.name} lost: {exc}") from None

    def write(self, data):
        try:
            self._serial.write(data)
        except (serial.SerialException, OSError) as exc:
            raise BenchLinkError(f"DAQ port {self.name} lost: {exc}") from None

    def close(self):
        try:
            self._serial.close()
        except (serial.SerialException, OSError):
            pass
