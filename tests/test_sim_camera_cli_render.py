"""Tests of ``ipb render`` (ipb_sim.camera.cli_render): video + ground truth CSV."""
import math

import cv2
import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_sim.camera import cli_render


def _run(argv):
    """Run ``ipb render`` through the one CLI error handler."""
    return ipb_main(["render", *argv])


def test_video_and_truth(tmp_path):
    out = tmp_path / "swing.mkv"
    assert _run([str(out), "--seconds", "0.1", "--peak-rate-deg", "300"]) == 0
    rows = np.genfromtxt(tmp_path / "swing.csv", delimiter=",", names=True)
    assert len(rows) == 6 and rows.dtype.names == cli_render.TRUTH_COLUMNS
    np.testing.assert_allclose(rows["t"], np.arange(6) / 60.0, atol=1e-6)
    assert rows["theta_dot"][0] == pytest.approx(math.radians(300.0))
    cap = cv2.VideoCapture(str(out))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert frames == 6


def test_still_png_and_states_csv(tmp_path):
    states = tmp_path / "states.csv"
    states.write_text("t,x,theta\n0,0.25,1.0\n1,0.25,2.0\n")
    assert _run([str(tmp_path / "a.png"), "--states", str(states)]) == 0
    row = np.genfromtxt(tmp_path / "a.csv", delimiter=",", names=True)
    assert (float(row["x"]), float(row["theta"]), float(row["theta_dot"])) == (0.25, 1.0, 1.0)
    assert cv2.imread(str(tmp_path / "a.png")).shape == (720, 1280, 3)


@pytest.mark.parametrize("argv,message", [
    (["x.gif"], "unknown output type"),
    (["x.mkv", "--fps", "0"], "--fps: must be positive and <= 1000, got 0"),
    (["x.png", "--states", "missing.csv"], "cannot read states"),
    (["x.png", "--config", "missing.yaml"], "cannot read"),
])
def test_bad_input_is_one_line_error(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb render: error:") and message in err and err.count("\n") == 1
