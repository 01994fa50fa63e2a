"""The interface contract: names, conventions, JointState helpers, the documented tables."""
import math
from pathlib import Path

import pytest

from ipb_msgs import contract
from ipb_msgs.convert import ContractError, joint_state_to_arrays, make_joint_state
from ipb_msgs.units import seconds_to_stamp, stamp_to_seconds

ROOT = Path(__file__).resolve().parents[1]
CONTRACT_TABLES = (ROOT / "README.md", ROOT / "docs" / "contract-and-rigs.md")


def test_topic_names():
    assert contract.JOINT_STATES == "/ipb/joint_states"
    assert contract.MOTOR_VOLTAGE == "/ipb/motor/voltage"
    assert contract.JOINT_NAMES == ("cart", "pendulum")
    assert all(topic.startswith("/ipb/") for topic, _, _ in contract.TOPICS)


@pytest.mark.parametrize("doc", CONTRACT_TABLES, ids=lambda p: p.name)
@pytest.mark.parametrize("topic, mtype, _meaning", contract.TOPICS)
def test_contract_tables_list_every_topic(doc, topic, mtype, _meaning):
    rows = [line for line in doc.read_text().splitlines() if line.startswith(f"| `{topic}`")]
    assert rows, f"{doc.name} contract table lacks {topic}"
    assert mtype.replace("/msg/", "/") in rows[0] or mtype in rows[0]


@pytest.mark.parametrize("theta, err", [(math.pi, 0.0), (math.pi + 0.1, 0.1), (-math.pi + 0.1, 0.1),
                                        (0.5, 0.5 - math.pi), (3 * math.pi - 0.2, -0.2)])
def test_wrap_upright_error(theta, err):
    assert abs(contract.wrap_upright_error(theta)) == pytest.approx(abs(err), abs=1e-12)
    if err:
        assert math.copysign(1, contract.wrap_upright_error(theta)) == math.copysign(1, err)


def test_joint_state_round_trip():
    msg = make_joint_state(12.345678901, [0.1, 3.0], [0.2, -1.0])
    t, pos, vel = joint_state_to_arrays(msg)
    assert t == pytest.approx(12.345678901, abs=1e-9)
    assert list(pos) == [0.1, 3.0] and list(vel) == [0.2, -1.0]
    assert list(msg.name) == ["cart", "pendulum"]


def test_joint_order_by_name_and_missing_velocity():
    msg = make_joint_state(1.0, [3.0, 0.1], names=("pendulum", "cart"))
    _, pos, vel = joint_state_to_arrays(msg)
    assert list(pos) == [0.1, 3.0] and all(math.isnan(v) for v in vel)


def test_missing_joint_raises():
    msg = make_joint_state(1.0, [3.0], names=("pendulum",))
    with pytest.raises(ContractError, match="cart"):
        joint_state_to_arrays(msg)


@pytest.mark.parametrize("t", [0.0, 1.5, 1797068334.123456789, 2.999999999])
def test_stamp_round_trip(t):
    sec, ns = seconds_to_stamp(t)
    assert 0 <= ns < 1_000_000_000
    assert stamp_to_seconds(sec, ns) == pytest.approx(t, abs=1e-9)
