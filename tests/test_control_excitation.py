"""Set-point steps and dither of a closed-loop run (ipb_control.excitation)."""
import numpy as np
import pytest

from ipb_control.excitation import Excitation, ExcitationError, splitmix64


def test_splitmix64_reference_value():
    # first output of SplitMix64 seeded with 0 (the reference implementation's next() from state 0)
    assert splitmix64(0) == 0xE220A8397B1DCDAF


def test_setpoint_cycles_levels_from_t0():
    ex = Excitation(levels=[0.08, -0.08], hold=3.0, t0=10.0)
    assert [ex.reference(t) for t in (9.0, 10.0, 12.999, 13.0, 16.0)] == [0.0, 0.08, 0.08, -0.08, 0.08]


def test_boundary_stamp_falls_on_the_same_side_whatever_rounding():
    ex = Excitation(levels=[1.0, 2.0], hold=0.002 * 1500, t0=0.002)
    # 1501 samples of 2 ms accumulated in floating point lands a hair off 3.002
    t = 0.002
    for _ in range(1500):
        t += 0.002
    assert ex.reference(t) == ex.reference(0.002 + 3.0) == 2.0


def test_dither_is_binary_deterministic_and_balanced():
    ex = Excitation(dither=1.5, dither_hold=0.02, seed=4, t0=0.0)
    t = np.arange(0, 40, 0.002)
    d = np.array([ex.dither_at(s) for s in t])
    assert set(np.unique(d)) == {-1.5, 1.5}
    assert abs(np.mean(d)) < 0.1                       # 2000 levels: mean ~ 1.5/sqrt(2000)
    assert np.all(d[:10] == d[0])                      # held 10 samples of 2 ms
    again = Excitation(dither=1.5, dither_hold=0.02, seed=4, t0=0.0)
    assert [again.dither_at(s) for s in t[:500]] == list(d[:500])
    other = Excitation(dither=1.5, dither_hold=0.02, seed=5, t0=0.0)
    assert [other.dither_at(s) for s in t[:500]] != list(d[:500])


def test_start_sets_t0_once_and_round_trips():
    ex = Excitation(levels=[0.1], dither=0.5)
    assert not Excitation().active and ex.active
    ex.start(2.5)
    ex.start(7.0)
    assert ex.t0 == 2.5
    assert Excitation.from_dict(ex.to_dict()) == ex


@pytest.mark.parametrize("kwargs", [{"levels": "0.1"}, {"levels": [float("nan")]}, {"hold": 0},
                                    {"dither": -1}, {"dither_hold": -0.1}, {"seed": 1.5},
                                    {"levels": [True]}])
def test_bad_parameters_raise(kwargs):
    with pytest.raises(ExcitationError):
        Excitation(**kwargs)


def test_unknown_key_raises():
    with pytest.raises(ExcitationError, match="unknown parameter 'amplitude'"):
        Excitation.from_dict({"amplitude": 1.0})
