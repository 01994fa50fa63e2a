"""Rig YAML: the thesis preset's values and one-line errors naming the bad key."""
import math

import pytest
import yaml

from ipb_msgs.rig import RigError, load_rig, preset_names, rig_from_dict

THESIS = load_rig("thesis")


@pytest.mark.parametrize("key, value", [
    ("cart.mass", 0.7087), ("pendulum.mass", 0.085), ("pendulum.com_distance", 0.2585),
    ("pendulum.inertia_com", 0.005), ("cart.viscous_friction", 0.001),
    ("pendulum.viscous_friction", 0.0008), ("actuator.torque_constant", 0.7007),
    ("actuator.back_emf_constant", 0.7007), ("actuator.resistance", 4.5562),
    ("actuator.inertia", 0.011355), ("actuator.damping", 7.4356e-3),
    ("actuator.pulley_radius", 0.006), ("actuator.voltage_limit", 12.0),
    ("encoders.counts_per_rev", 10000), ("track.length", 1.48), ("gravity", 9.81)])
def test_thesis_preset_values(key, value):
    node = THESIS.to_dict()
    for part in key.split("."):
        node = node[part]
    assert node == value


def test_every_thesis_value_cites_the_thesis():
    from importlib import resources
    text = resources.files("ipb_msgs").joinpath("rigs/thesis.yaml").read_text()
    for line in text.splitlines():
        if ":" in line and not line.strip().startswith("#"):
            key, _, rest = line.partition(":")
            if rest.strip() and rest.split("#")[0].strip().replace(".", "").replace("-", "").isdigit():
                assert "#" in rest, f"{key.strip()} has no citation"


def good():
    return THESIS.to_dict()


def with_change(path, value, delete=False):
    data = good()
    node = data
    parts = path.split(".")
    for part in parts[:-1]:
        node = node[part]
    if delete:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return data


@pytest.mark.parametrize("path, value, delete, expect", [
    ("cart.mass", -1.0, False, "cart.mass must be positive"),
    ("pendulum.com_distance", math.nan, False, "pendulum.com_distance must be finite"),
    ("pendulum.inertia_com", "heavy", False, "pendulum.inertia_com must be a number"),
    ("cart.viscous_friction", -0.1, False, "cart.viscous_friction must not be negative"),
    ("actuator.resistance", None, True, "actuator.resistance is missing"),
    ("track", None, True, "track is missing"),
    ("actuator.type", "hydraulic", False, "actuator.type must be dc_motor or force"),
    ("encoders.counts_per_rev", 2500.5, False, "must be a whole number"),
    ("cart.colour", "red", False, "cart.colour is not a known key"),
    ("cart.fixed", "yes", False, "cart.fixed must be true or false"),
])
def test_bad_values_name_the_key(path, value, delete, expect):
    with pytest.raises(RigError, match=expect.replace(".", r"\.")) as info:
        rig_from_dict(with_change(path, value, delete), source="bad.yaml")
    assert "\n" not in str(info.value) and "bad.yaml" in str(info.value)


def test_round_trip_through_yaml(tmp_path):
    path = tmp_path / "r.yaml"
    THESIS.with_overrides({"cart.mass": 0.8}).save(path, header="test rig")
    again = load_rig(str(path))
    assert again.cart["mass"] == 0.8 and again.pendulum == THESIS.pendulum
    assert path.read_text().startswith("# test rig")


@pytest.mark.parametrize("text, expect", [
    ("cart: [1, 2", "not valid YAML"), ("- 1\n- 2\n", "top level must be a mapping")])
def test_unreadable_files(tmp_path, text, expect):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(RigError, match=expect):
        load_rig(str(path))


def test_missing_file_and_unknown_preset(tmp_path):
    with pytest.raises(RigError, match="cannot read"):
        load_rig(str(tmp_path / "nope.yaml"))
    with pytest.raises(RigError, match="no such preset"):
        load_rig("nonexistent")
    assert "thesis" in preset_names()


def test_pendulum_only_and_cart_only_rigs():
    data = good()
    data["cart"]["fixed"] = True
    data.pop("actuator")
    data["encoders"]["cart_pulley_radius"] = 0.006
    assert rig_from_dict(data).cart_fixed
    data = good()
    data.pop("pendulum")
    assert not rig_from_dict(data).has_pendulum
    data = good()
    data.pop("actuator")
    with pytest.raises(RigError, match="cart_pulley_radius"):
        del data["encoders"]["cart_pulley_radius"]
        rig_from_dict(data)


def test_yaml_dump_is_loadable():
    assert yaml.safe_load(yaml.safe_dump(THESIS.to_dict()))["name"] == "thesis"
