"""The effect catalogue: registered names/parameters/units (JSON contract), rig-YAML round trip."""
import numpy as np
import pytest
import yaml

import ipb_sim.effects as effects
from ipb_sim.plant import Plant
from ipb_msgs.rig import load_rig
from ipb_sim.terms import registered_names, term_class
from conftest import install_entry_point
from sim_effects_rigs import THESIS

# The table: name -> {parameter: unit}.
CONTRACT = {
    "pendulum_coulomb_friction": {"torque": "N m"},
    "cart_coulomb_friction": {"force": "N"},
    "pendulum_air_drag": {"coefficient": "N m s^2"},
    "input_delay": {"delay": "s"},
    "voltage_deadzone": {"threshold": "V"},
    "pendulum_encoder_slip": {"events": "count", "offset": "rad"},
    "belt_compliance": {"stiffness": "N/m", "damping": "N s/m"},
    "track_tilt": {"angle": "rad"},
}

EXAMPLES = [
    {"name": "pendulum_coulomb_friction", "torque": 0.004},
    {"name": "cart_coulomb_friction", "force": 0.6},
    {"name": "pendulum_air_drag", "coefficient": 3e-4},
    {"name": "input_delay", "delay": 0.013},
    {"name": "voltage_deadzone", "threshold": 0.7},
    {"name": "pendulum_encoder_slip", "events": 3, "offset": 0.02},
    {"name": "belt_compliance", "stiffness": 3e4, "damping": 4.0},
    {"name": "track_tilt", "angle": 0.01},
]

T = np.arange(0.0, 1.5, 0.002)
U = 4.0 * np.sign(np.sin(2 * np.pi * 1.5 * T))


def _rig_file(tmp_path, effect_list):
    data = dict(THESIS, effects=effect_list)
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_catalogue_matches_the_contract_table():
    assert effects.CATALOGUE == tuple(CONTRACT)
    assert set(CONTRACT) <= set(registered_names())
    for name, units in CONTRACT.items():
        cls = term_class(name)
        assert cls.param_names == tuple(units) and cls.units == units


@pytest.mark.parametrize("spec", EXAMPLES, ids=lambda s: s["name"])
def test_rig_yaml_round_trip_builds_and_simulates(tmp_path, spec):
    rig = load_rig(_rig_file(tmp_path, [spec]))
    assert list(rig.effects) == [spec]
    plant = Plant(rig, compiled=False)
    assert plant.terms[-1].to_dict() == {k: float(v) if k != "name" else v for k, v in spec.items()}
    states = plant.simulate([0.0, 0.3, 0.0, 0.0], T, U)
    measured = plant.measure(T, states)
    assert states.shape == (T.size, 4) and measured.shape == (T.size, 2)
    assert np.all(np.isfinite(states))
    saved = tmp_path / "saved.yaml"
    rig.save(saved, header="round trip")
    assert load_rig(saved).effects == rig.effects


def _compiled_matches_uncompiled(rig):
    states = [Plant(rig).compile().simulate([0.0, 0.3, 0.0, 0.0], T, U),
              Plant(rig, compiled=False).simulate([0.0, 0.3, 0.0, 0.0], T, U)]
    np.testing.assert_allclose(states[0], states[1], rtol=0, atol=1e-9)


def test_all_effects_together_compiled_equals_uncompiled(tmp_path):
    # One numba build (~6 s on a loaded 2-core box) covers every effect's kernel.
    _compiled_matches_uncompiled(load_rig(_rig_file(tmp_path, EXAMPLES)))


@pytest.mark.slow
@pytest.mark.parametrize("spec", EXAMPLES, ids=lambda s: s["name"])
def test_each_effect_compiled_equals_uncompiled(tmp_path, spec):
    _compiled_matches_uncompiled(load_rig(_rig_file(tmp_path, [spec])))


@pytest.mark.parametrize("spec", [EXAMPLES[0], EXAMPLES[1], EXAMPLES[2], EXAMPLES[6]],
                         ids=lambda s: s["name"])
def test_passive_effects_never_add_energy(spec):
    """Unpowered thesis bench (motor shorted through its driver): energy only goes down."""
    plant = Plant(load_rig("thesis").with_overrides({"effects": [spec]}), compiled=False,
                  max_step=0.0005)
    t = np.linspace(0.0, 3.0, 3001)
    state0 = [0.1, 1.2, 0.3, -2.0] + [0.1, 0.3] * (plant.n_states == 6)  # full belt state
    energy = plant.energy(plant.simulate(state0, t, 0.0))
    assert np.all(np.diff(energy) <= 1e-9)
    assert energy[-1] < energy[0]


def test_effects_plug_in_like_laws_through_the_entry_point_group(tmp_path, monkeypatch):
    """A user's effect, installed under ``ipb.effects``, is named in a rig like a built-in one."""
    from ipb_msgs.rig import rig_from_dict
    from ipb_sim import terms
    from ipb_sim.plant import Plant

    (tmp_path / "my_spring.py").write_text(
        "from ipb_sim.terms import Term\n"
        "class PivotSpring(Term):\n"
        "    name = 'pivot_spring'\n"
        "    param_names = ('stiffness',)\n"
        "    units = {'stiffness': 'N m/rad'}\n"
        "    @staticmethod\n"
        "    def force(x, th, xd, thd, u, p, i):\n"
        "        return 0.0, -p[i] * th\n")
    install_entry_point(tmp_path, monkeypatch, terms.ENTRY_POINT_GROUP,
                        "pivot_spring = my_spring:PivotSpring", dist_name="my_spring")
    assert "pivot_spring" in terms.registered_names()
    data = load_rig("thesis").to_dict()
    data["effects"] = [{"name": "pivot_spring", "stiffness": 0.01}]
    plant = Plant(rig_from_dict(data))
    assert [t.name for t in plant.terms][-1] == "pivot_spring"


def test_a_term_name_that_is_not_a_term_is_refused():
    from ipb_sim.terms import TermError
    with pytest.raises(TermError, match="not a subclass"):
        term_class("json:loads")
