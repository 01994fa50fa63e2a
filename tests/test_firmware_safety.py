"""Watchdog, limit latch, homing and duty mapping: the C rules and the emulator's Python model."""
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "host"))
import fwlib  # noqa: E402

from ipb_daq import firmware_model as fm  # noqa: E402
from ipb_daq import protocol as P  # noqa: E402

LEFT, RIGHT = fm.LIMIT_LEFT, fm.LIMIT_RIGHT


def lib():
    """The compiled firmware C, built once per process (hypothesis tests cannot take fixtures)."""
    try:
        return fwlib.shared_build()
    except fwlib.BuildError as exc:
        pytest.skip(f"host C compiler unavailable: {exc}")


class Twin:
    """The C state machine and the Python model, driven in lockstep."""

    def __init__(self, now=0):
        self.L = lib()
        self.c = fwlib.Safety()
        self.L.lib.ipb_safety_init(self.c, now)
        self.py = fm.Safety(now)

    def command(self, cmd, now, count=0):
        a = self.L.lib.ipb_safety_command(self.c, fwlib.CommandC(**cmd.__dict__), now, count)
        b = self.py.command(cmd, now, count)
        assert bool(a) == b
        return b

    def limits(self, pressed, count=0):
        self.L.lib.ipb_safety_limits(self.c, pressed, count)
        self.py.limits(pressed, count)

    def tick(self, now, fault=False):
        self.L.lib.ipb_safety_tick(self.c, now, int(fault))
        self.py.tick(now, fault)

    def output(self):
        o = self.L.lib.ipb_safety_output(self.c)
        p = self.py.output()
        assert (o.duty, o.brake) == (p.duty, p.brake)
        assert self.L.lib.ipb_safety_flags(self.c) == self.py.flags()
        assert self.c.limit_count == self.py.limit_count
        return p


@pytest.mark.parametrize("mv,supply,duty", [
    (12000, 12000, 400), (-12000, 12000, -400), (6000, 12000, 200), (24000, 12000, 400),
    (15, 12000, 1), (-15, 12000, -1), (14, 12000, 0), (0, 12000, 0), (5000, 0, 0),
    (32767, 1, 400), (-32768, 1, -400),
])
def test_voltage_to_duty(mv, supply, duty):
    # duty = round(400 V / Vs) half away from zero, clamped; 15 mV * 400 / 12 V = 0.5 -> 1
    assert lib().lib.ipb_voltage_to_duty(mv, supply) == duty == fm.voltage_to_duty(mv, supply)


def test_starts_braked_by_watchdog_and_drives_after_a_command():
    tw = Twin(now=100)
    assert tw.output() == fm.Output(0, 400) and tw.py.flags() & P.FLAG_WATCHDOG
    tw.command(P.set_voltage(6.0, 12.0), now=200)
    assert tw.output() == fm.Output(200, 0)


@pytest.mark.parametrize("age_us,tripped", [(50_000, False), (50_001, True)])
def test_watchdog_trips_after_50_ms(age_us, tripped):
    tw = Twin()
    tw.command(P.set_voltage(3.0, 12.0), now=1000)
    tw.tick(1000 + age_us)
    assert tw.output() == (fm.Output(0, 400) if tripped else fm.Output(100, 0))


def test_watchdog_across_micros_wrap():
    tw = Twin()
    start = 2**32 - 10_000
    tw.command(P.set_voltage(3.0, 12.0), now=start)
    tw.tick((start + 40_000) % 2**32)
    assert tw.output().duty == 100
    tw.tick((start + 60_000) % 2**32)
    assert tw.output().brake == 400


def test_limit_press_latches_and_captures_count_until_cleared():
    tw = Twin()
    tw.command(P.set_voltage(-6.0, 12.0), now=0)
    tw.limits(LEFT, count=-12345)
    out = tw.output()
    assert out == fm.Output(0, 400) and tw.py.limit_count == -12345
    tw.limits(0, count=-12000)          # released: latch holds
    tw.command(P.set_voltage(-6.0, 12.0), now=10)
    assert tw.output() == fm.Output(0, 400)
    tw.command(P.clear_latch(), now=20)
    assert tw.output() == fm.Output(-200, 0)


def test_clear_latch_on_pressed_switch_lets_it_stand_or_leave_but_not_push():
    tw = Twin()
    tw.command(P.set_voltage(-6.0, 12.0), now=0)
    tw.limits(LEFT, count=-5)
    tw.command(P.clear_latch(), now=1, count=-5)      # still requesting -x: latched again
    assert tw.output().brake == 400 and tw.py.latch == LEFT
    tw.command(P.set_voltage(0.0, 12.0), now=2)       # stop pushing; still latched
    assert tw.output().brake == 400
    tw.command(P.clear_latch(), now=3)                # standing on the switch: cleared
    assert tw.output() == fm.Output(0, 0) and tw.py.latch == 0
    tw.command(P.set_voltage(-1.0, 12.0), now=4)      # into the switch again: latched
    assert tw.output().brake == 400
    tw.command(P.set_voltage(6.0, 12.0), now=5)
    tw.command(P.clear_latch(), now=6)
    assert tw.output() == fm.Output(200, 0)           # leaving
    tw.limits(0)
    tw.limits(LEFT)                                   # bounce while leaving: no latch
    assert tw.output() == fm.Output(200, 0)


def test_press_while_braked_latches():
    tw = Twin()
    tw.command(P.brake(200), now=0)
    tw.limits(RIGHT, count=7)
    assert tw.output() == fm.Output(0, 400) and tw.py.latch == RIGHT


def test_homing_stops_at_its_switch_and_reports_done():
    tw = Twin()
    tw.command(P.start_homing(-100), now=0)
    assert tw.output() == fm.Output(-100, 0) and tw.py.flags() & P.FLAG_HOMING
    tw.limits(RIGHT, count=3)           # the switch behind it (bounce): ignored
    assert not tw.py.homing_done and tw.output() == fm.Output(-100, 0)
    tw.limits(0)
    tw.command(P.start_homing(-100), now=1)   # repeated: keeps the watchdog fed
    tw.limits(LEFT, count=-9000)
    flags = tw.py.flags()
    assert tw.output() == fm.Output(0, 400)
    assert flags & P.FLAG_HOMING_DONE and not flags & P.FLAG_HOMING
    assert tw.py.limit_count == -9000


@pytest.mark.parametrize("cmd", [P.Command(P.CMD_SET_VOLTAGE, 1000, 0), P.brake(401),
                                 P.start_homing(0), P.start_homing(401), P.Command(0x7F)])
def test_out_of_range_commands_are_ignored_and_do_not_feed_watchdog(cmd):
    tw = Twin()
    assert tw.command(cmd, now=5) is False
    assert tw.py.watchdog and tw.output().brake == 400


def test_driver_fault_brakes():
    tw = Twin()
    tw.command(P.set_voltage(6.0, 12.0), now=0)
    tw.tick(10, fault=True)
    assert tw.output().brake == 400 and tw.py.flags() & P.FLAG_DRIVER_FAULT


events = st.lists(st.one_of(
    st.tuples(st.just("cmd"), st.sampled_from([
        P.set_voltage(6.0, 12.0), P.set_voltage(-6.0, 12.0), P.set_voltage(0.0, 12.0),
        P.brake(0), P.brake(400), P.clear_latch(), P.start_homing(150), P.start_homing(-150),
        P.brake(500)])),
    st.tuples(st.just("limits"), st.integers(0, 3)),
    st.tuples(st.just("tick"), st.booleans()),
    st.tuples(st.just("wait"), st.integers(0, 80_000))), max_size=60)


@settings(max_examples=150, deadline=None)
@given(events, st.integers(0, 2**32 - 1))
def test_python_model_matches_c_on_random_event_sequences(seq, start):
    tw = Twin(now=start)
    now, count = start, 0
    for kind, arg in seq:
        if kind == "cmd":
            tw.command(arg, now, count)
        elif kind == "limits":
            count += 17
            tw.limits(arg, count)
        elif kind == "tick":
            tw.tick(now, arg)
        else:
            now = (now + arg) % 2**32
        tw.output()
