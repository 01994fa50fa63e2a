"""CSV/.mat -> contract arrays -> MCAP bag (ipb_sim.importers)."""
import math

import numpy as np
import pytest
import scipy.io

from conftest import REAL_MULTIARM, import_real_multiarm
from ipb_msgs import bag
from ipb_sim import importers
from ipb_sim.importers import ColumnSpec, ImportSpecError



def _csv(tmp_path, text, name="run.csv"):
    path = tmp_path / name
    path.write_text(text)
    return importers.read_table(path)


def _cells(*arrays):
    cells = np.empty((len(arrays), 1), dtype=object)
    for i, a in enumerate(arrays):
        cells[i, 0] = a
    return cells


@pytest.fixture
def mat_table(tmp_path):
    """Two segments of 2 x N [angle; rate] with times, like the MultiArm files."""
    t1, t2 = np.arange(0, 5) * 0.01, np.arange(5, 8) * 0.01
    path = tmp_path / "rec.mat"
    scipy.io.savemat(path, {
        "Y": _cells(np.vstack([np.pi + 0.1 * t1, np.ones(5)]), np.vstack([np.pi + 0.1 * t2, 2 * np.ones(3)])),
        "T": _cells(t1.reshape(-1, 1), t2.reshape(-1, 1)),
        "dt": np.array([[0.01]]),
        "info": {"a": 1.0},
    })
    return importers.read_table(path)


def test_csv_with_header_converts_units_and_sign(tmp_path):
    table = _csv(tmp_path, "t,angle_deg,cart_mm,u\n0.0,10,5,1.5\n0.002,20,-5,-1.5\n0.004,30,0,0\n")
    rec = importers.build_recording(table, ColumnSpec(
        time="t", theta="angle_deg", x="cart_mm", voltage="u", theta_unit="deg", theta_sign=-1,
        x_scale=1e-3))
    np.testing.assert_allclose(rec.t, [0.0, 0.002, 0.004])
    np.testing.assert_allclose(rec.position[:, 1], -np.radians([10, 20, 30]))
    np.testing.assert_allclose(rec.position[:, 0], [0.005, -0.005, 0.0])
    np.testing.assert_allclose(rec.voltage, [1.5, -1.5, 0.0])
    assert rec.velocity is None


def test_headerless_semicolon_csv_names_columns_c0_c1(tmp_path):
    table = _csv(tmp_path, "0;0.1\n1;0.2\n2;0.3\n")
    rec = importers.build_recording(table, ColumnSpec(theta="c1", rate=1000.0))
    np.testing.assert_allclose(rec.t, [0.0, 0.001, 0.002])
    np.testing.assert_allclose(rec.position[:, 1], [0.1, 0.2, 0.3])
    assert any("x = 0" in n for n in rec.notes) and any("voltage = 0" in n for n in rec.notes)


@pytest.mark.parametrize("zero, sign, source, expected", [
    ("hanging", 1, 0.2, 0.2),
    ("upright", 1, math.pi + 0.2, 0.2),    # MultiArm: pi = hanging
    ("upright", -1, math.pi + 0.2, -0.2),
    ("upright", 1, 0.0, math.pi),           # their upright is our pi
    ("hanging", 1, 4 * math.pi + 0.1, 0.1),  # whole turns removed
])
def test_angle_convention(tmp_path, zero, sign, source, expected):
    table = _csv(tmp_path, f"t,a\n0,{source}\n1,{source}\n")
    rec = importers.build_recording(table, ColumnSpec(time="t", theta="a", theta_zero=zero,
                                                      theta_sign=sign))
    np.testing.assert_allclose(rec.position[:, 1], expected, atol=1e-12)


def test_mat_cells_are_concatenated_segments(mat_table):
    rec = importers.build_recording(mat_table, ColumnSpec(time="T", theta="Y[0]", theta_dot="Y[1]",
                                                          theta_zero="upright", x="0"))
    np.testing.assert_allclose(rec.t, np.arange(8) * 0.01)
    np.testing.assert_allclose(rec.position[:, 1], 0.1 * rec.t, atol=1e-12)
    np.testing.assert_allclose(rec.velocity, np.column_stack([np.zeros(8), [1] * 5 + [2] * 3]))


def test_segment_selection_and_decimation(mat_table):
    rec = importers.build_recording(mat_table, ColumnSpec(time="T", theta="Y[0]", segments=(1,)))
    np.testing.assert_allclose(rec.t, [0.05, 0.06, 0.07])
    rec = importers.build_recording(mat_table, ColumnSpec(time="T", theta="Y[0]", every=2))
    np.testing.assert_allclose(rec.t, [0.0, 0.02, 0.04, 0.06])


@pytest.mark.parametrize("spec, message", [
    (ColumnSpec(time="T", theta="Y"), r"Y\[0\] .. Y\[1\]"),
    (ColumnSpec(time="T", theta="Y[2]"), "only 2 signals"),
    (ColumnSpec(time="T", theta="Z[0]"), "no column or variable 'Z'"),
    (ColumnSpec(time="dt", theta="Y[0]"), "segments of"),
    (ColumnSpec(theta="Y[0]"), "rate"),
    (ColumnSpec(time="T", theta="Y[0]", segments=(5,)), "segment 5"),
    (ColumnSpec(time="T", theta="info"), "info is a struct or nested cell"),
    (ColumnSpec(time="T", theta="Y[0]", theta_zero="down"), "hanging or upright"),
    (ColumnSpec(time="T", theta="1.5"), "not a constant"),
    (ColumnSpec(time="T", theta="Y[0]++Y[1]"), "bad column expression"),
])
def test_bad_mappings_raise_one_clear_error(mat_table, spec, message):
    with pytest.raises(ImportSpecError, match=message):
        importers.build_recording(mat_table, spec)


@pytest.mark.parametrize("text, message", [
    ("t,a\n0,1\n0,2\n", "strictly increasing"),
    ("t,a\n0,1\n1,\n", "non-finite"),
    ("t,a\n0,1\n1,2,3\n", "row 3"),
    ("t,a\n", "no data rows"),
])
def test_bad_csv_content(tmp_path, text, message):
    with pytest.raises(ImportSpecError, match=message):
        importers.build_recording(_csv(tmp_path, text), ColumnSpec(time="t", theta="a"))


@pytest.mark.parametrize("name, content", [("missing.csv", None), ("broken.mat", b"not a mat file")])
def test_unreadable_sources(tmp_path, name, content):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ImportSpecError):
        importers.read_table(path)


def test_bag_round_trip(tmp_path):
    table = _csv(tmp_path, "t,a,x,v,ad\n0.0,0.1,0.01,2.0,0.5\n0.002,0.2,0.02,-2.0,0.6\n")
    rec = importers.build_recording(table, ColumnSpec(time="t", theta="a", x="x", voltage="v",
                                                      theta_dot="ad"))
    out = tmp_path / "out.mcap"
    assert importers.write_bag(out, rec) == 4
    t, pos, vel = bag.read_joint_states(out)
    np.testing.assert_allclose(t, [0.0, 0.002])
    np.testing.assert_allclose(pos, [[0.01, 0.1], [0.02, 0.2]])
    assert np.all(np.isnan(vel[:, 0]))  # x column but no x_dot: unknown, not zero
    np.testing.assert_allclose(vel[:, 1], [0.5, 0.6])
    tv, u = bag.read_float64(out)
    np.testing.assert_allclose(tv, [0.0, 0.002])
    np.testing.assert_allclose(u, [2.0, -2.0])


@pytest.mark.skipif(not REAL_MULTIARM.is_dir(), reason="real MultiArm recording not present")
def test_real_multiarm_recording_imports_and_matches_its_rig_at_first(tmp_path):
    from ipb_sim.plant import Plant
    from ipb_msgs.rig import load_rig

    out = tmp_path / "multiarm.mcap"
    assert import_real_multiarm(out) == 2 * 55001
    t, pos, vel = bag.read_joint_states(out)
    assert t.size == 55001 and t[0] == 0.0 and t[-1] == pytest.approx(55.0)
    assert np.all(pos[:, 0] == 0.0) and np.all(vel[:, 0] == 0.0)
    assert abs(np.median(pos[:, 1])) < 0.05  # a swing about hanging (theta = 0)
    assert 1.5 < pos[0, 1] * -1 < 1.7      # released near horizontal
    plant = Plant(load_rig("multiarm_single"), compiled=False)
    first = t <= 1.0
    sim = plant.simulate([0.0, pos[0, 1], 0.0, vel[0, 1]], t[first], 0.0)
    # The authors' viscous model tracks the first second closely (it drifts later).
    assert np.sqrt(np.mean((sim[:, 1] - pos[first, 1]) ** 2)) < 0.02
