"""The firmware's quadrature table (plain C, compiled with the host gcc) and its Python twin."""
import random
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "host"))
import fwlib  # noqa: E402

from ipb_daq import firmware_model as fm  # noqa: E402

# (old A, old B, new A, new B) -> step, from the definition "A leads B is +":
# the positive cycle (A,B) = 00 -> 10 -> 11 -> 01 -> 00.
POSITIVE_CYCLE = [(0, 0), (1, 0), (1, 1), (0, 1)]


def expected_step(old, new):
    """+1 one step along the positive cycle, -1 one step back, 0 none, 'illegal' two steps."""
    i, j = POSITIVE_CYCLE.index(old), POSITIVE_CYCLE.index(new)
    return {0: 0, 1: +1, 3: -1, 2: "illegal"}[(j - i) % 4]


TRANSITIONS = [(oa, ob, na, nb) for ob in (0, 1) for oa in (0, 1) for nb in (0, 1) for na in (0, 1)]


@pytest.fixture(scope="module")
def fw(tmp_path_factory):
    try:
        return fwlib.build(tmp_path_factory.mktemp("fw"))
    except fwlib.BuildError as exc:
        pytest.skip(f"host C compiler unavailable: {exc}")


def state(a, b):
    return (b << 1) | a


@pytest.mark.parametrize("oa,ob,na,nb", TRANSITIONS)
def test_each_of_16_transitions(fw, oa, ob, na, nb):
    want = expected_step((oa, ob), (na, nb))
    q = fwlib.Quad()
    fw.lib.ipb_quad_init(q, state(oa, ob))
    fw.lib.ipb_quad_step(q, state(na, nb))
    if want == "illegal":
        assert (q.count, q.errors) == (0, 1)
    else:
        assert (q.count, q.errors) == (want, 0)
    assert q.state == state(na, nb)
    both_changed = oa != na and ob != nb
    assert (want == "illegal") == both_changed


def test_python_table_equals_c_table(fw):
    assert tuple(fw.table) == fm.QUAD_TABLE


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_walk_counts_net_edges_and_illegal_jumps(fw, seed):
    rng = random.Random(seed)
    q = fwlib.Quad()
    fw.lib.ipb_quad_init(q, 0)
    model = fm.QuadratureDecoder(0)
    position, counted, jumps = 0, 0, 0
    for _ in range(5000):
        r = rng.random()
        if r < 0.05:            # a lost edge: the state jumps two steps
            position += 2
            jumps += 1
        elif r < 0.55:
            position += 1
            counted += 1
        else:
            position -= 1
            counted -= 1
        s = fm.quadrature_state(position)
        fw.lib.ipb_quad_step(q, s)
        model.update(s)
    assert (q.count, q.errors) == (counted, jumps)
    assert (model.count, model.errors) == (counted, jumps)


def test_error_counter_wraps_at_16_bits(fw):
    q = fwlib.Quad()
    fw.lib.ipb_quad_init(q, 0)
    for _ in range(65537):
        fw.lib.ipb_quad_step(q, 3 if q.state == 0 else 0)
    assert q.errors == 1 and q.count == 0
