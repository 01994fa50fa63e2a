"""Tests of ``ipb track``: tracking a rendered video against its ground truth."""
import json

import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_sim.camera import cli_render
from ipb_vision import cli_track


def _run(module, argv):
    """Run ``ipb render`` / ``ipb track`` through the one CLI error handler."""
    return ipb_main([{cli_render: "render", cli_track: "track"}[module], *argv])


def test_rendered_video_tracks_within_targets(tmp_path):
    video = tmp_path / "swing.mkv"
    assert _run(cli_render, [str(video), "--seconds", "0.3", "--peak-rate-deg", "600", "--lighting-drift", "0.1"]) == 0
    summary_path = tmp_path / "s.json"
    assert _run(cli_track, [str(video), "--truth", str(tmp_path / "swing.csv"), "--json", str(summary_path)]) == 0
    summary = json.loads(summary_path.read_text())
    assert summary["frames"] == 18 and summary["lost"] == 0 and summary["compared"] == 18
    assert summary["reacquisitions"] == 0
    assert summary["angle_error_deg"]["mean"] < 0.3 and summary["angle_error_deg"]["p95"] < 0.8
    rows = np.genfromtxt(tmp_path / "swing.track.csv", delimiter=",", names=True, dtype=None, encoding=None)
    assert len(rows) == 18 and np.all(rows["ok"] == 1)


@pytest.mark.parametrize("argv,message", [
    (["missing.mkv"], "cannot open video"),
    (["VIDEO", "--truth", "missing.csv"], "cannot read truth"),
])
def test_bad_input_is_one_line_error(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _run(cli_render, ["v.mkv", "--seconds", "0.05"]) == 0
    capsys.readouterr()
    assert _run(cli_track, ["v.mkv" if a == "VIDEO" else a for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb track: error:") and message in err
