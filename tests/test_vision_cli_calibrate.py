"""Tests of ``ipb vision-calibrate`` on rendered calibration frames."""

import cv2
import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_sim.camera import model, render
from ipb_vision import config


def _run(argv):
    """Run ``ipb vision-calibrate`` through the one CLI error handler."""
    return ipb_main(["vision-calibrate", *argv])


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    cam = render.BenchRenderer(model.load_setup(), seed=2)
    paths = {}
    for x in (-0.5, 0.1, 0.7):
        paths[x] = d / f"cal_{x}.png"
        cv2.imwrite(str(paths[x]), cam.render([x, 0.0])[0])
    return paths


def test_calibration_from_hanging_frames(tmp_path, frames):
    out = tmp_path / "cal.yaml"
    argv = [a for x, p in frames.items() for a in ("--image", str(p), str(x))] + ["--out", str(out)]
    assert _run(argv) == 0
    setup = model.load_setup()
    expected = np.linalg.inv(model.plane_to_normalized_homography(setup))
    got = config.load_config(out).homography
    probe = np.array([[0.3, 0.4, 1.0], [-0.8, -0.2, 1.0]])
    for p in probe:
        a, b = got @ p, expected @ p
        np.testing.assert_allclose(a[:2] / a[2], b[:2] / b[2], atol=1e-3)
    assert "RMS residual" in out.read_text().splitlines()[0]


def test_points_csv(tmp_path):
    setup = model.load_setup()
    plane = np.array([[-0.6, 0.0], [0.6, 0.0], [-0.6, -0.517], [0.6, -0.517], [0.0, 0.3]])
    px = model.project(setup, model.plane_points(setup, plane))
    pts = tmp_path / "pts.csv"
    np.savetxt(pts, np.column_stack([px, plane]), delimiter=",", header="u,v,X,Y", comments="")
    assert _run(["--points", str(pts), "--out", str(tmp_path / "c.yaml")]) == 0


@pytest.mark.parametrize("argv,message", [
    (["--image", "missing.png", "0"], "unreadable image"),
    ([], "at least 4"),
    (["--points", "missing.csv"], "cannot read"),
])
def test_bad_input_is_one_line_error(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _run(argv + ["--out", "o.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb vision-calibrate: error:") and message in err


def test_wrong_position_is_caught(tmp_path, frames, capsys):
    (a, pa), (b, pb) = list(frames.items())[:2]
    assert _run(["--image", str(pa), str(a), "--image", str(pb), str(a + 0.2), "--image",
                 str(frames[0.7]), "0.7", "--out", str(tmp_path / "o.yaml")]) == 2
    assert "disagree" in capsys.readouterr().err
