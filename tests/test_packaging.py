"""Each ipb_* folder is a real ament_python package; its entry points import."""
import configparser
import importlib
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["ipb_msgs", "ipb_sim", "ipb_control", "ipb_daq", "ipb_vision", "ipb_bringup"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_ament_python_layout(pkg):
    root = ROOT / pkg
    xml = ET.parse(root / "package.xml").getroot()
    assert xml.get("format") == "3"
    assert xml.findtext("name") == pkg
    assert xml.find("export/build_type").text == "ament_python"
    assert xml.findall("exec_depend"), "no exec_depend"
    cfg = configparser.ConfigParser()
    cfg.read(root / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{pkg}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{pkg}"
    assert (root / "resource" / pkg).is_file()
    assert (root / pkg / "__init__.py").is_file()
    setup_py = (root / "setup.py").read_text()
    assert '"share/" + PACKAGE, ["package.xml"]' in setup_py
    assert "share/ament_index/resource_index/packages" in setup_py


@pytest.mark.parametrize("pkg", PACKAGES)
def test_entry_points_resolve(pkg):
    eps = [ep for ep in metadata.distribution(pkg).entry_points if ep.group == "console_scripts"]
    for ep in eps:
        module, _, attr = ep.value.partition(":")
        assert callable(getattr(importlib.import_module(module), attr))


@pytest.mark.parametrize("pkg", PACKAGES)
def test_exec_depends_cover_ros_imports(pkg):
    """Every ROS package a module imports is declared in package.xml."""
    ros_pkgs = {"rclpy", "sensor_msgs", "std_msgs", "rosgraph_msgs", "diagnostic_msgs", "std_srvs",
                "builtin_interfaces"}
    declared = {e.text for e in ET.parse(ROOT / pkg / "package.xml").getroot().iter()
                if e.tag in ("exec_depend", "depend")}
    used = set()
    for path in (ROOT / pkg / pkg).rglob("*.py"):
        for line in path.read_text().splitlines():
            words = line.split()
            if len(words) >= 2 and words[0] in ("import", "from"):
                top = words[1].split(".")[0]
                if top in ros_pkgs or top.startswith("ipb_"):
                    used.add(top)
    used.discard(pkg)
    assert used <= declared, f"{pkg} imports {sorted(used - declared)} without declaring them"
