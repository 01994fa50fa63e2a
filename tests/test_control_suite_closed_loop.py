"""Tests of ipb_control.suite_closed_loop: the closed-loop half of the concealed-effect suite."""
import math

import numpy as np
import pytest

from ipb_control import suite_closed_loop as scl


def test_the_suite_has_every_excitable_effect_at_three_sizes_pairs_and_nulls():
    cases = scl.suite_cases()
    assert len(cases) >= 30
    singles = [c for c in cases if len(c.effects) == 1]
    assert {c.effects[0]["name"] for c in singles} == set(scl.SINGLE)
    assert all(sum(c.effects[0]["name"] == e for c in singles) == 3 for e in scl.SINGLE)
    assert sum(len(c.effects) == 2 for c in cases) == 6 and sum(not c.effects for c in cases) == 10
    assert {c.excitation for c in cases} == {"steps", "push", "pid", "swingup"}
    delays = [p["delay"] for p in scl.SINGLE["input_delay"]]
    assert all(abs(d * scl.RATE_HZ - round(d * scl.RATE_HZ)) < 1e-9 and 1 <= round(d * scl.RATE_HZ) <= 5
               for d in delays)  # whole samples, 1 .. 5
    assert set(scl.NOT_EXCITABLE) == {"pendulum_air_drag", "pendulum_encoder_slip"}


@pytest.mark.parametrize("excitation", ["steps", "push", "pid"])
def test_each_balancing_excitation_stays_upright_and_on_the_track(excitation):
    case = scl.ClosedLoopCase("t", [], excitation, 5, duration=4.0)
    stamps, q, t, u, states = scl.simulate_case(case)
    dev = np.abs((q[:, 1] - math.pi + math.pi) % (2 * math.pi) - math.pi)
    assert np.max(dev) < 0.3 and np.max(np.abs(q[:, 0])) < 0.3
    assert np.max(np.abs(u)) <= 12.0 and np.max(np.abs(stamps - t)) <= 4 * scl.JITTER_S
    steps = np.diff(q[:, 1]) / (2 * math.pi / 10000)  # quantised angle: whole counts apart
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_the_input_delay_acts_in_the_loop():
    # Per-step simulation applies the input transforms: 3 samples late is a different run.
    base = scl.ClosedLoopCase("t", [], "steps", 5, duration=2.0)
    late = scl.ClosedLoopCase("t", [{"name": "input_delay", "delay": 0.006}], "steps", 5, duration=2.0)
    _, q0, _, _, _ = scl.simulate_case(base)
    _, q1, _, _, _ = scl.simulate_case(late)
    assert np.max(np.abs(q1[:, 1] - q0[:, 1])) > 1e-3


def test_the_reference_is_the_schedule_the_law_followed():
    case = scl.ClosedLoopCase("t", [], "steps", 5, duration=8.0)
    t = np.arange(0, 8.0, 1 / scl.RATE_HZ)
    ref = scl.reference(case, t)
    assert set(np.round(np.unique(ref), 3)) <= {-0.08, 0.0, 0.08} and np.all(ref[t < 1.0] == 0.0)


def test_bench_suite_closed_loop_writes_bags_and_the_manifest(tmp_path):
    # `ipb bench-suite` is ipb_control's command: ipb_sim's open-loop half knows nothing of the laws.
    import argparse
    import json

    from ipb_control import cli_bench_suite
    parser = argparse.ArgumentParser()
    cli_bench_suite.add_arguments(parser)
    args = parser.parse_args([str(tmp_path), "--closed-loop", "--only", "cl_null_1_", "--duration", "1.0"])
    assert cli_bench_suite.main(args) == 0
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["loop"] == "closed" and manifest["rig"] == "upgraded"
    assert [c["name"] for c in manifest["cases"]] == ["cl_null_1_steps"]
    assert (tmp_path / "cl_null_1_steps.mcap").stat().st_size > 0
    assert set(manifest["not_excitable"]) == set(scl.NOT_EXCITABLE)
