"""ipb_bringup.viewer.playback: bag time against a wall clock the test owns."""
import pytest

from ipb_bringup.viewer.playback import Playback, PlaybackError

STAMPS = [10.0 + 0.1 * k for k in range(101)]  # 10 s .. 20 s


def test_plays_at_its_rate_and_stops_at_the_end():
    p = Playback(STAMPS, rate=2.0)
    p.play(wall=100.0)
    assert p.advance(100.0) == (0, 1)
    assert p.advance(100.5) == (1, 11)  # 1 s of bag time in 0.5 s
    assert p.position(100.5) == pytest.approx(11.0)
    assert p.advance(200.0) == (11, 101) and not p.playing and p.position(300.0) == 20.0


def test_pause_freezes_and_play_resumes():
    p = Playback(STAMPS)
    p.play(0.0)
    p.advance(1.0)
    p.pause(1.0)
    assert p.advance(50.0) == (11, 11) and p.position(50.0) == pytest.approx(11.0)
    p.play(50.0)
    assert p.position(50.5) == pytest.approx(11.5)


def test_seek_back_replays_and_rate_changes_keep_position():
    p = Playback(STAMPS)
    p.play(0.0)
    p.advance(5.0)
    p.seek(12.0, wall=5.0)
    first, stop = p.advance(5.0)
    assert STAMPS[first] == pytest.approx(12.0) and stop == first + 1
    p.set_rate(4.0, wall=5.0)
    assert p.position(6.0) == pytest.approx(16.0)


def test_play_from_the_end_starts_over_and_seek_clamps():
    p = Playback(STAMPS)
    p.seek(99.0, 0.0)
    assert p.position(0.0) == 20.0
    p.play(0.0)
    assert p.position(0.0) == 10.0
    p.seek(-5.0, 0.0)
    assert p.position(0.0) == 10.0


@pytest.mark.parametrize("stamps,rate,match", [([], 1.0, "nothing to play"), ([2.0, 1.0], 1.0, "sorted"),
                                              ([1.0], 0.0, "rate"), ([1.0], 1000.0, "rate")])
def test_bad_input_is_refused(stamps, rate, match):
    with pytest.raises(PlaybackError, match=match):
        Playback(stamps, rate)
