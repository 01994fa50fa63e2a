"""Read small YAML files (rigs, tracker and camera configs) that may be hostile or broken.

``yaml.safe_load`` constructs no Python objects, but it still expands
aliases: ten lines of ``&a [*b, *b, ...]`` (a "billion laughs" bomb) build a
structure that every later walk (validation, ``copy.deepcopy``, printing)
traverses exponentially, and a 50 MB file takes a minute to parse.  This
module reads at most :data:`MAX_BYTES`, insists on UTF-8 text, and uses a
safe loader that refuses aliases outright (``*name``; an anchor alone is
harmless), so every bad file fails in milliseconds with one line.  It also
refuses what would fail later with a traceback: nesting deeper than
:data:`MAX_DEPTH` (the parser recurses per level: 5000 ``[`` overflow the
stack), an integer too large for a float (a 5000-digit one), and a path
that is not a regular file (a FIFO would block ``open`` for ever).
"""
from pathlib import Path

import yaml

from .errors import IpbError
from .paths import PathError, require_regular_file

#: largest YAML description read [B]; the shipped rigs are ~3 kB, a tracker config ~2 kB.
MAX_BYTES = 1 << 20

#: deepest nesting of lists/mappings accepted; the shipped descriptions nest 4 levels.
MAX_DEPTH = 50


class YamlFileError(IpbError, ValueError):
    """A YAML file that is unreadable, too large, not text, not YAML or uses aliases."""


class NoAliasSafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that raises on the first alias (the C loader composes in C: no hook)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"alias *{event.anchor} is not allowed (write the value out)",
                event.start_mark)
        return super().compose_node(parent, index)


def _nesting_depth(text):
    """Upper bound of the flow/block nesting of ``text``: brackets and indentation levels, without parsing."""
    depth = deepest = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(0, depth - 1)
    indents = {len(line) - len(line.lstrip(" -")) for line in text.splitlines() if line.strip()}
    return max(deepest, len(indents))


def _check_values(node, source, depth=0):
    """Refuse nesting beyond :data:`MAX_DEPTH` and integers no float can hold (walked with a stack)."""
    stack = [(node, depth)]
    while stack:
        value, level = stack.pop()
        if level > MAX_DEPTH:
            raise YamlFileError(f"{source}: nested deeper than {MAX_DEPTH} levels")
        if isinstance(value, dict):
            stack.extend((v, level + 1) for v in (*value.keys(), *value.values()))
        elif isinstance(value, list):
            stack.extend((v, level + 1) for v in value)
        elif isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 1000:
            raise YamlFileError(f"{source}: an integer of {value.bit_length()} bits is too large")


def parse_yaml(text, source="<text>"):
    """Parse YAML ``text`` with :class:`NoAliasSafeLoader`; raises :class:`YamlFileError`."""
    if "\0" in text:
        raise YamlFileError(f"{source}: not a text file (NUL bytes)")
    if _nesting_depth(text) > MAX_DEPTH:
        raise YamlFileError(f"{source}: nested deeper than {MAX_DEPTH} levels")
    try:
        data = yaml.load(text, Loader=NoAliasSafeLoader)  # noqa: S506 - a safe loader
    except (RecursionError, ValueError, OverflowError) as exc:  # a 5000-digit int: int() refuses it
        raise YamlFileError(f"{source}: not usable YAML ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise YamlFileError(f"{source}: not valid YAML{where}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise YamlFileError(f"{source}: not valid YAML ({' '.join(str(exc).split())})") from None
    _check_values(data, source)
    return data


def read_yaml(path, max_bytes=MAX_BYTES):
    """Read and parse the YAML file ``path`` (at most ``max_bytes`` bytes).

    Parameters
    ----------
    path : str or Path
        File to read.
    max_bytes : int
        Size limit [B]; a larger file raises before it is parsed.

    Returns
    -------
    object
        The parsed document (dict, list, scalar or None).

    Raises
    ------
    YamlFileError
        Unreadable, larger than ``max_bytes``, not UTF-8 text, not YAML, or
        using an alias.
    """
    try:
        require_regular_file(path, "YAML")
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except PathError as exc:
        raise YamlFileError(str(exc)) from None
    except OSError as exc:
        raise YamlFileError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > max_bytes:
        raise YamlFileError(f"{path}: larger than the {max_bytes} B limit of a YAML description")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlFileError(f"{path}: not a UTF-8 text file (byte {exc.start}: 0x{raw[exc.start]:02x})") from None
    return parse_yaml(text, str(Path(path)))
