"""One plug-in idiom for the whole project: a built-in table plus an entry-point group.

Control laws (``ipb_control.plugin``, group ``ipb.controllers``) and plant
effects (``ipb_sim.terms``, group ``ipb.effects``) are both found the same
way.  A name resolves, in this order, to

* a built-in: the owning package's table ``{name: "package.module:Class"}``
  (imported only when asked for, so nothing registers by import side effect);
* a name an installed package adds in the entry-point group, e.g. in its
  ``setup.py``: ``entry_points={"ipb.effects": ["spring = my_pkg.spring:PivotSpring"]}``;
* ``my_pkg.my_module:MyClass`` written out directly.

The resolver never imports a package's own plug-in modules by name at import
time, which is what keeps the import graph free of circles.
"""
import importlib
from importlib import metadata


def import_spec(spec, error, kind):
    """The object named by ``"package.module:Attr"``.

    Parameters
    ----------
    spec : str
        ``package.module:Attr``.
    error : type
        Exception class raised (with one line naming ``spec``) when it cannot be imported.
    kind : str
        Word for the plug-in in messages (``"controller"``, ``"effect"``).
    """
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise error(f"{kind} {spec!r}: expected 'package.module:Class'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise error(f"{kind} {spec!r}: cannot import {module_name} ({exc})") from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise error(f"{kind} {spec!r}: {module_name} has no {attr!r}") from None


def plugin_names(builtin, group):
    """Sorted names: the built-in table's plus those installed packages add to ``group``."""
    names = set(builtin)
    names.update(ep.name for ep in metadata.entry_points(group=group))
    return sorted(names)


def resolve(name, builtin, group, error, kind):
    """Resolve a plug-in ``name`` (see the module docstring) to the object it names.

    Raises ``error`` with one line when the name is unknown or fails to load.
    """
    name = str(name).strip()
    if ":" in name:
        return import_spec(name, error, kind)
    if name in builtin:
        return import_spec(builtin[name], error, kind)
    eps = [ep for ep in metadata.entry_points(group=group) if ep.name == name]
    if not eps:
        raise error(f"unknown {kind} {name!r} (known: {', '.join(plugin_names(builtin, group))}, "
                    "or package.module:Class)")
    try:
        return eps[0].load()
    except Exception as exc:  # an installed plug-in failing to import is the user's to see
        raise error(f"{kind} {name!r}: entry point failed to load ({exc})") from None
