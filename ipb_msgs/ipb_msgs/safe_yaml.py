"""Read small YAML files (rigs, tracker and camera configs) that may be hostile or broken.

``yaml.safe_load`` constructs no Python objects, but it still expands
aliases: ten lines of ``&a [*b, *b, ...]`` (a "billion laughs" bomb) build a
structure that every later walk (validation, ``copy.deepcopy``, printing)
traverses exponentially, and a 50 MB file takes a minute to parse.  This
module reads at most :data:`MAX_BYTES`, insists on UTF-8 text, and uses a
safe loader that refuses aliases outright (``*name``; an anchor alone is
harmless), so every bad file fails in milliseconds with one line.
"""
from pathlib import Path

import yaml

from .errors import IpbError

#: largest YAML description read [B]; the shipped rigs are ~3 kB, a tracker config ~2 kB.
MAX_BYTES = 1 << 20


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


def parse_yaml(text, source="<text>"):
    """Parse YAML ``text`` with :class:`NoAliasSafeLoader`; raises :class:`YamlFileError`."""
    if "\0" in text:
        raise YamlFileError(f"{source}: not a text file (NUL bytes)")
    try:
        return yaml.load(text, Loader=NoAliasSafeLoader)  # noqa: S506 - a safe loader
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise YamlFileError(f"{source}: not valid YAML{where}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise YamlFileError(f"{source}: not valid YAML ({' '.join(str(exc).split())})") from None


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
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise YamlFileError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > max_bytes:
        raise YamlFileError(f"{path}: larger than the {max_bytes} B limit of a YAML description")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlFileError(f"{path}: not a UTF-8 text file (byte {exc.start}: 0x{raw[exc.start]:02x})") from None
    return parse_yaml(text, str(Path(path)))
