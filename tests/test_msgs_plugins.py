"""One plug-in idiom: built-in table, entry-point group, or package.module:Class (ipb_msgs.plugins)."""
import pytest

from conftest import install_entry_point
from ipb_msgs import plugins


class PluginError(ValueError):
    pass


BUILTIN = {"json_loads": "json:loads"}


def test_builtin_name_resolves_lazily():
    import json
    assert plugins.resolve("json_loads", BUILTIN, "ipb.test_none", PluginError, "thing") is json.loads


def test_spec_written_out_resolves():
    import json
    assert plugins.resolve(" json:dumps ", BUILTIN, "ipb.test_none", PluginError, "thing") is json.dumps


def test_entry_point_group_adds_a_name(tmp_path, monkeypatch):
    (tmp_path / "ep_demo_mod.py").write_text("VALUE = 42\n")
    install_entry_point(tmp_path, monkeypatch, "ipb.test_group", "answer = ep_demo_mod:VALUE")
    assert plugins.plugin_names(BUILTIN, "ipb.test_group") == ["answer", "json_loads"]
    assert plugins.resolve("answer", BUILTIN, "ipb.test_group", PluginError, "thing") == 42


def test_entry_point_that_fails_to_load_is_one_error(tmp_path, monkeypatch):
    install_entry_point(tmp_path, monkeypatch, "ipb.test_group", "broken = no_such_module_xyz:X")
    with pytest.raises(PluginError, match="thing 'broken': entry point failed to load"):
        plugins.resolve("broken", BUILTIN, "ipb.test_group", PluginError, "thing")


@pytest.mark.parametrize("name, message", [
    ("nope", "unknown thing 'nope' \\(known: json_loads, or package.module:Class\\)"),
    ("no_such_module_xyz:X", "cannot import"),
    ("json:no_such_attr", "has no"),
    ("json:", "expected"),
])
def test_bad_names_raise_the_given_error(name, message):
    with pytest.raises(PluginError, match=message):
        plugins.resolve(name, BUILTIN, "ipb.test_none", PluginError, "thing")
