"""An emulated bench in-process: the firmware emulator behind a :class:`BenchLink`, no pty.

The bench check and the motor identification talk to it through the same
bytes as to a real DAQ (COBS frames, the firmware's safety rules); the
emulated clock advances only as the host reads, so a session runs as fast
as the CPU allows and still sees the bench's own 1 kHz time line.

    emu = FirmwareEmulator("upgraded", faults=parse_faults("reverse_motor"), compiled=True)
    link = EmulatedBenchLink(emu)
    check = BenchCheck(BenchSession(link, rig), EmulatedHand(emu), rig)
"""
from ipb_daq.bench_check.link import BenchLink, BenchLinkError
from ipb_daq.bench_check.prompts import HandPrompter


class EmulatedBenchLink(BenchLink):
    """``read`` steps the emulator ``chunk`` samples at ``rate`` Hz and returns their frames.

    Parameters
    ----------
    emulator : FirmwareEmulator
    rate : float
        Telemetry rate [Hz] (the firmware's 1 kHz).
    chunk : int
        Samples per read (the host's reaction latency, in samples).
    die_after_s : float, optional
        Stop answering after this many emulated seconds (a DAQ that dies mid-run).
    """

    name = "emulator"

    def __init__(self, emulator, rate=1000.0, chunk=4, die_after_s=None):
        self.emulator = emulator
        self.period_us = int(round(1e6 / rate))
        self.chunk = int(chunk)
        self.now_us = emulator._last_us
        self.elapsed_s = 0.0
        self.die_after_s = die_after_s
        self.closed = False

    @property
    def dead(self):
        return self.die_after_s is not None and self.elapsed_s >= self.die_after_s

    def read(self):
        if self.closed:
            raise BenchLinkError("emulated DAQ closed")
        if self.dead:
            self.emulator.safety.tick(self.now_us + 100_000)  # no commands arrive: the watchdog brakes
            return b""
        frames = []
        for _ in range(self.chunk):
            self.now_us = (self.now_us + self.period_us) & 0xFFFFFFFF
            self.elapsed_s += self.period_us * 1e-6
            frames.append(self.emulator.step(self.now_us))
        return b"".join(frames)

    def write(self, data):
        if not self.dead:
            self.emulator.receive(data, self.now_us)

    def close(self):
        self.closed = True


class EmulatedHand(HandPrompter):
    """The student's hand on an in-process emulator: each prompt plays the emulator's hand action."""

    def __init__(self, emulator):
        self.emulator = emulator

    def act(self, action):
        self.emulator.hand_do(action)
