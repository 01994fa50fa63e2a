"""A serial port that reconnects by itself, read by a background thread.

Pure Python (pyserial); the bridge node gives it callbacks.  When the port
disappears (USB unplugged, emulator stopped) the reader logs it once, closes
the port and retries every ``reconnect_period`` seconds; on success it logs
again and calls ``on_connect`` so the decoder starts a fresh stream.
"""
import threading
import time

import serial
from ipb_msgs import realtime
from ipb_msgs.errors import IpbError


class LinkError(IpbError, ValueError):
    """Bad link parameters."""


class SerialLink:
    """Background reader + locked writer on ``port``.

    Parameters
    ----------
    port : str
        Device path (``/dev/ttyACM0``, a pty, or a symlink to one).
    baud : int
        Baud rate [bit/s] (the firmware uses 1 000 000; a pty ignores it).
    on_data : callable(bytes, float)
        Called from the reader thread with each chunk and its arrival time.
    clock : callable() -> float
        Arrival time source [s] (the node's ROS clock).
    log : callable(str)
        Info logger.
    on_connect : callable(), optional
        Called after each (re)connection, before the first chunk.
    reconnect_period : float
        Seconds between open attempts while disconnected.
    realtime_priority : int
        ``SCHED_FIFO`` priority of the reader thread (0: normal).  A firmware
        that keeps its rate fills the port's buffer when its reader is starved:
        what does not fit is lost (see :mod:`ipb_msgs.realtime`).
    """

    def __init__(self, port, baud, on_data, clock, log, on_connect=None, reconnect_period=1.0,
                 realtime_priority=0):
        if not port:
            raise LinkError("port must be a device path")
        if int(baud) <= 0:
            raise LinkError(f"baud must be > 0, got {baud!r}")
        self.port, self.baud = port, int(baud)
        self.on_data, self.clock, self.log = on_data, clock, log
        self.on_connect = on_connect
        self.reconnect_period = float(reconnect_period)
        self.realtime_priority = realtime.check_priority(realtime_priority)
        self._serial = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        self.connected = threading.Event()
        self.lost_count = 0
        self.bytes_written = 0
        self.write_failures = 0

    def start(self):
        self._thread = threading.Thread(target=self._run, name=f"daq-{self.port}", daemon=True)
        self._thread.start()

    def stop(self, timeout=2.0):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
        self._close()

    def write(self, data):
        """Send ``data``; False (and counted) when not connected or the write failed."""
        with self._lock:
            ser = self._serial
            if ser is None:
                self.write_failures += 1
                return False
            try:
                ser.write(data)
            except (serial.SerialException, OSError):
                self.write_failures += 1
                return False
        self.bytes_written += len(data)
        return True

    def _close(self):
        with self._lock:
            ser, self._serial = self._serial, None
        self.connected.clear()
        if ser is not None:
            try:
                ser.close()
            except (serial.SerialException, OSError):
                pass

    def _open(self):
        ser = serial.Serial(self.port, self.baud, timeout=0.01, write_timeout=0.01)
        ser.reset_input_buffer()  # bytes queued while nobody listened are stale
        with self._lock:
            self._serial = ser
        if self.on_connect is not None:
            self.on_connect()
        self.connected.set()
        return ser

    def _run(self):
        refused = realtime.make_realtime(self.realtime_priority)
        if refused:
            self.log(f"{threading.current_thread().name}: {refused}")
        waiting_logged = False
        while not self._stop.is_set():
            try:
                ser = self._open()
            except (serial.SerialException, OSError, ValueError) as exc:
                if not waiting_logged:
                    self.log(f"DAQ port {self.port} not available ({exc}); "
                             f"retrying every {self.reconnect_period:g} s")
                    waiting_logged = True
                self._stop.wait(self.reconnect_period)
                continue
            self.log(f"DAQ connected on {self.port} at {self.baud} baud")
            waiting_logged = False
            try:
                while not self._stop.is_set():
                    data = ser.read(max(1, ser.in_waiting))
                    if data:
                        self.on_data(data, self.clock())
            except (serial.SerialException, OSError, TypeError) as exc:
                # pyserial raises TypeError from in_waiting on a vanished pty
                self.lost_count += 1
                self.log(f"DAQ port {self.port} lost ({exc}); reconnecting")
            self._close()
            if not self._stop.is_set():
                time.sleep(min(self.reconnect_period, 0.1))
