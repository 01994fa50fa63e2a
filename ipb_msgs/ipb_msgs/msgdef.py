"""Message definitions and CDR serialisation for bags, without a ROS install.

What rosbag2 writes into an MCAP schema (encoding ``ros2msg``) is the
message's definition followed by every nested type after a separator line
and ``MSG: pkg/Type``.  :func:`full_definition` takes it from rosbags' Jazzy
type store (``Typestore.generate_msgdef``: every standard message, with its
constants, no ``.msg`` file to find); a type the store lacks (a user's own
message the recorder meets) is described from its installed Python class
(``get_fields_and_field_types()``, the rosidl introspection every generated
class carries; comments and constants are not part of it and are not needed
to decode CDR).

:func:`serializer` turns a message given as a dict of its fields into CDR
with rosbags' ``Typestore.serialize_cdr`` (public API; the exact CDR size,
which ``rclpy.serialization`` overestimates by alignment padding that
strict readers reject).
"""
import importlib
import re
from functools import lru_cache

import numpy as np

from .errors import IpbError

#: rosidl introspection names -> .msg names.
_IDL_TO_MSG = {"double": "float64", "float": "float32", "boolean": "bool", "octet": "byte",
               "long double": "float64"}
_SEPARATOR = "=" * 80 + "\n"


class MessageTypeError(IpbError, ValueError):
    """A message type name cannot be resolved to an installed message class."""


def message_class(type_name):
    """``pkg/msg/Name`` (or ``pkg/Name``) -> the generated Python message class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise MessageTypeError(f"message type {type_name!r}: expected pkg/msg/Name")
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise MessageTypeError(f"message type {type_name!r} is not installed "
                               f"(no {pkg}.{kind}.{name})") from None


def _msg_field_type(idl):
    """One introspection type string -> (.msg type string, nested 'pkg/Name' or None)."""
    m = re.fullmatch(r"sequence<(.+?)(?:, (\d+))?>", idl)
    if m:
        base, nested = _msg_field_type(m.group(1))
        return (f"{base}[<={m.group(2)}]" if m.group(2) else f"{base}[]"), nested
    m = re.fullmatch(r"(.+)\[(\d+)\]", idl)
    if m:
        base, nested = _msg_field_type(m.group(1))
        return f"{base}[{m.group(2)}]", nested
    if "/" in idl:
        return idl, idl
    return _IDL_TO_MSG.get(idl, idl), None


def _own_definition(cls):
    lines, nested = [], []
    for field, idl in cls.get_fields_and_field_types().items():
        text, dep = _msg_field_type(idl)
        lines.append(f"{text} {field}")
        if dep is not None:
            nested.append(dep)
    return "\n".join(lines) + "\n", nested


@lru_cache(maxsize=1)
def typestore():
    """rosbags' type store of ROS 2 Jazzy's standard messages."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _normal(type_name):
    parts = type_name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else type_name


def full_definition(type_name):
    """rosbag2-style full ``ros2msg`` text of ``type_name`` with every nested type appended."""
    store = typestore()
    if _normal(type_name) in store.fielddefs:
        return store.generate_msgdef(_normal(type_name), ros_version=2)[0]
    return _class_definition(type_name)


def _class_definition(type_name):
    text, queue = _own_definition(message_class(type_name))
    out, seen = [text], set()
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text, more = _own_definition(message_class(dep))
        out.append(f"{_SEPARATOR}MSG: {dep}\n{dep_text}")
        queue.extend(more)
    return "".join(out)


_NUMERIC = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
            "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
            "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64}


def _value(store, node, value):
    from rosbags.interfaces import Nodetype as Kind

    kind, info = node
    if kind == Kind.NAME:
        return build(store, info, value or {})
    if kind == Kind.BASE:
        name = info[0]
        if value is None:
            return "" if name in ("string", "wstring") else _NUMERIC[name](0).item()
        return value
    (sub_kind, sub_info), _ = info
    value = [] if value is None else value
    if sub_kind == Kind.BASE and sub_info[0] in _NUMERIC:
        return np.asarray(value, dtype=_NUMERIC[sub_info[0]])
    return [_value(store, (sub_kind, sub_info), v) for v in value]


def build(store, type_name, fields):
    """rosbags message object of ``type_name`` from a dict of its fields (missing: zero/empty)."""
    type_name = _normal(type_name)
    if type_name not in store.fielddefs:
        raise MessageTypeError(f"message type {type_name!r} is not in the ROS 2 Jazzy type store")
    _, defs = store.fielddefs[type_name]
    unknown = set(fields) - {name for name, _ in defs}
    if unknown:
        raise MessageTypeError(f"{type_name} has no field {sorted(unknown)[0]!r}")
    return store.types[type_name](**{name: _value(store, node, fields.get(name)) for name, node in defs})


def serializer(type_name):
    """A function ``dict -> CDR bytes`` for messages of ``type_name`` (a standard message type)."""
    store = typestore()
    name = _normal(type_name)
    build(store, name, {})  # fail now on an unknown type
    return lambda fields: bytes(store.serialize_cdr(build(store, name, fields), name))
