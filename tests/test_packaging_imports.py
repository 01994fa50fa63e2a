"""The import graph: each package imports only what its layer allows, and no module circle exists.

Every ``import`` in a package's modules is read with ``ast`` (function-level ones too, since a lazy
import is still a dependency the package needs installed).  ``ipb_msgs`` is the ground floor; the
DAQ bridge must run on a bench PC without the simulator, numba or OpenCV.
"""
import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ipb_msgs", "ipb_sim", "ipb_control", "ipb_daq", "ipb_vision", "ipb_bringup")

#: Which other ipb packages each package may import.
ALLOWED_IPB = {
    "ipb_msgs": set(),
    "ipb_sim": {"ipb_msgs", "ipb_daq"},
    "ipb_control": {"ipb_msgs", "ipb_sim"},
    "ipb_daq": {"ipb_msgs"},
    "ipb_vision": {"ipb_msgs"},
    "ipb_bringup": set(PACKAGES) - {"ipb_bringup"},
}
#: Third-party modules a package must never import (heavy or unrelated to its job).
FORBIDDEN = {
    "ipb_msgs": {"numba", "cv2", "scipy", "matplotlib", "control"},
    "ipb_daq": {"numba", "cv2", "scipy", "matplotlib", "control"},
    "ipb_vision": {"numba"},
}


def modules(package):
    return sorted((ROOT / package / package).rglob("*.py"))


def imports(path):
    """Top-level names and dotted module names ``path`` imports (absolute and resolved relative)."""
    parts = path.relative_to(ROOT / path.relative_to(ROOT).parts[0]).with_suffix("").parts
    here = list(parts[:-1])  # the package this module is in (an __init__ is in its own)
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level:
            base = here[:len(here) - (node.level - 1)]
            mod = ".".join(base + ([node.module] if node.module else []))
            out.add(mod)
            out.update(f"{mod}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            out.add(node.module)
    return out


@pytest.mark.parametrize("package", PACKAGES)
def test_package_imports_only_its_allowed_layers(package):
    bad = []
    for path in modules(package):
        for name in imports(path):
            top = name.split(".")[0]
            if top in PACKAGES and top != package and top not in ALLOWED_IPB[package]:
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
            if top in FORBIDDEN.get(package, ()):
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not bad, "\n".join(bad)


def _module_graph():
    names = {}
    for package in PACKAGES:
        for path in modules(package):
            rel = path.relative_to(ROOT / package).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            names[".".join(parts)] = path
    graph = {}
    for mod, path in names.items():
        deps = set()
        for name in imports(path):
            parts = name.split(".")
            for k in range(len(parts), 0, -1):  # longest prefix that is one of our modules
                cand = ".".join(parts[:k])
                if cand in names and cand != mod:
                    deps.add(cand)
                    break
        graph[mod] = deps
    return graph


def test_no_module_import_circle():
    graph = _module_graph()
    sys.setrecursionlimit(10000)
    state, stack, circles = {}, [], []

    def visit(mod):
        state[mod] = "open"
        stack.append(mod)
        for dep in sorted(graph[mod]):
            # a package's __init__ re-exporting its submodules is not a circle with them
            if mod.startswith(dep + ".") or dep.startswith(mod + "."):
                continue
            if state.get(dep) == "open":
                circles.append(" -> ".join(stack[stack.index(dep):] + [dep]))
            elif dep not in state:
                visit(dep)
        stack.pop()
        state[mod] = "done"

    for mod in sorted(graph):
        if mod not in state:
            visit(mod)
    assert not circles, "\n".join(circles)


#: Entry-point groups: plug-ins that users add (laws, plant effects), not a package's own core.
PLUGIN_GROUPS = {"console_scripts", "ipb.controllers", "ipb.effects"}


@pytest.mark.parametrize("package", PACKAGES)
def test_entry_points_are_only_plugins(package):
    """An entry point may not stand in for an import the layering forbids (a circle the graph cannot see)."""
    tree = ast.parse((ROOT / package / "setup.py").read_text())
    groups = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "entry_points" and isinstance(node.value, ast.Dict):
            groups |= {ast.literal_eval(k) for k in node.value.keys}
    assert groups <= PLUGIN_GROUPS, f"{package}/setup.py declares {sorted(groups - PLUGIN_GROUPS)}"
