"""The diagnose HTML report: times from the start, absent values, the closed-loop section."""
import argparse
import json

import numpy as np
import pytest

from ipb_control.closed_loop import run_closed_loop
from ipb_control.excitation import Excitation
from ipb_control.replay import recording_from_run
from ipb_control import cli_diagnose as cli
from ipb_sim.loop_recording import save_loop_recording
from ipb_msgs.rig import load_rig

EPOCH = 1700000000.0


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A 3 s LQR run with set-point steps and dither, stamped in epoch time, diagnosed with a report."""
    folder = tmp_path_factory.mktemp("diag")
    ex = Excitation(levels=[0.04, -0.04], hold=1.0, dither=1.0, seed=2)
    run = run_closed_loop(load_rig("upgraded"), "lqr", {}, theta0_deg=3.0, duration=3.0, excitation=ex,
                          stop_on_trip=False)
    rec = recording_from_run(run)
    rec.t, rec.t_log, rec.t_cmd_log = rec.t + EPOCH, rec.t_log + EPOCH, rec.t_cmd_log + EPOCH
    law = json.loads(rec.statuses[0][1])
    law["law"]["excitation"]["t0"] += EPOCH
    rec.statuses = [(EPOCH, json.dumps(law))]
    save_loop_recording(rec, folder / "run.mcap")
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    args = parser.parse_args([str(folder / "run.mcap"), "--rig", "upgraded", "--report", str(folder / "rep"),
                              "--json", str(folder / "d.json"), "--effects", "cart_coulomb_friction", "--quiet"])
    assert cli.main(args) == 0
    return (folder / "rep" / "index.html").read_text(), json.loads((folder / "d.json").read_text())


def test_times_are_seconds_from_the_start_with_the_start_once(report):
    page, res = report
    assert page.count("1700000000") == 1
    assert "starting at stamp 1700000000.000 s (2023-11-14 22:13:20.000 UTC)" in page
    hold = res["fit"]["holdout"]
    assert f"Held out {hold['start'] - EPOCH:.1f} .. {hold['end'] - EPOCH:.1f} s" in page
    assert "nan" not in page.replace("data:image/png;base64,", "").split("<img")[0].lower()


def test_closed_loop_section_compares_the_models(report):
    page, res = report
    assert "5. Closed-loop simulation (the recording's own law)" in page
    assert page.count("data:image/png;base64,") == 5
    loop = res["closed_loop"]
    # below a count (3.8 um): the bag's nanosecond stamps at epoch size put the recorded stamps a
    # fraction of a microsecond off the simulated samples, which the comparison interpolates over
    assert loop["rig file"]["rms"]["x"] < 1e-6 and loop["rig file"]["law_match_rms"] < 1e-9
    assert loop["rig file"]["rms"]["x"] < 0.1 * loop["nominal (refit)"]["rms"]["x"]
    assert loop["rig file"]["law_source"] == "recorded" and "nominal (refit)" in loop


def test_absent_rig_value_is_a_dash():
    from ipb_sim.diagnose.report import ABSENT, fmt_value
    assert fmt_value(None) == fmt_value(float("nan")) == ABSENT == "\u2014"
    assert fmt_value(0.5) == "0.5"
