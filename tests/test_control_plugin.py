"""Controller plug-in resolution: built-ins, module:Class specs, the entry-point group."""
import math
import textwrap

import pytest

from conftest import install_entry_point
from ipb_control import plugin
from ipb_control.plugin import Controller, ControllerError
from ipb_msgs.rig import load_rig


@pytest.fixture(scope="module")
def rig():
    return load_rig("thesis")


@pytest.mark.parametrize("name", sorted(plugin.BUILTIN))
def test_every_builtin_resolves_to_a_controller(name, rig):
    ctrl = plugin.make_controller(name, rig)
    assert isinstance(ctrl, Controller)
    assert ctrl.name == name


def test_module_class_spec_loads_a_user_controller(tmp_path, monkeypatch, rig):
    (tmp_path / "my_laws.py").write_text(textwrap.dedent("""
        from ipb_control.plugin import Controller

        class Gain(Controller):
            name = "gain"
            defaults = {"k": 2.0}

            def update(self, t, state):
                return -self.params["k"] * state[0]
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    ctrl = plugin.make_controller("my_laws:Gain", rig, {"k": 3.0})
    assert ctrl.update(0.0, [0.5, math.pi, 0.0, 0.0]) == pytest.approx(-1.5)
    assert plugin.law_namespace("my_laws:Gain") == "gain"


def test_entry_point_group_adds_names(tmp_path, monkeypatch, rig):
    (tmp_path / "ep_laws.py").write_text(
        "from ipb_control.plugin import Controller\n"
        "class Five(Controller):\n    name = 'five'\n    def update(self, t, s):\n        return 5.0\n")
    install_entry_point(tmp_path, monkeypatch, plugin.ENTRY_POINT_GROUP, "five = ep_laws:Five",
                        dist_name="ep_laws")
    assert "five" in plugin.registered_names()
    assert plugin.make_controller("five", rig).update(0.0, [0, 0, 0, 0]) == 5.0


@pytest.mark.parametrize("name, message", [
    ("no_such_law", "unknown controller"),
    ("no_such_module_xyz:Law", "cannot import"),
    ("ipb_control.plugin:NoSuchClass", "has no"),
    ("ipb_control.plugin:deviation_from_upright", "not a class"),
    ("ipb_control.plugin:", "expected"),
])
def test_bad_names_raise_controller_error(name, message):
    with pytest.raises(ControllerError, match=message):
        plugin.controller_class(name)


def test_unknown_parameter_is_rejected(rig):
    with pytest.raises(ControllerError, match="unknown parameter 'Qx'"):
        plugin.make_controller("lqr", rig, {"Qx": 1.0})


@pytest.mark.parametrize("theta, expected", [
    (math.pi, 0.0), (math.pi + 0.1, 0.1), (math.pi - 0.1, -0.1),
    (3 * math.pi + 0.1, 0.1), (-math.pi + 0.2, 0.2), (0.1, 0.1 - math.pi),
])
def test_deviation_from_upright_wraps(theta, expected):
    assert plugin.deviation_from_upright(theta) == pytest.approx(expected, abs=1e-12)


def test_readme_example_balances_the_upgraded_rig():
    from ipb_control.closed_loop import run_closed_loop

    upgraded = load_rig("upgraded")
    run = run_closed_loop(upgraded, "ipb_control.examples.balance_pd:BalancePD", {"k_angle": 400.0},
                          5.0, 4.0)
    assert abs(plugin.deviation_from_upright(run.state[-1, 1])) < math.radians(0.5)
    assert plugin.law_namespace("ipb_control.examples.balance_pd:BalancePD") == "balance_pd"
