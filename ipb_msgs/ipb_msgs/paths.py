"""Checks on the files a tool is given: inputs that can be read, outputs that destroy no input.

Two failure classes share these checks across every ``ipb`` tool:

* an input that is not a regular file (a FIFO blocks ``open`` for ever, a
  device never ends): :func:`require_regular_file` refuses it from its
  ``stat`` alone, before anything opens it;
* an output that is one of the inputs (``--out`` onto ``--input``, ``--json``
  onto the bag, through a link or not): :func:`refuse_overlap` compares
  resolved paths and inode identity (``os.path.samefile``), so a symbolic or
  hard link to the input is caught as well.
"""
import os
import stat
from pathlib import Path

from .errors import IpbError


class PathError(IpbError, ValueError):
    """An input that cannot be read as a file, or an output that would overwrite an input."""


def require_regular_file(path, what="input"):
    """Raise :class:`PathError` unless ``path`` is a regular file (links followed).

    A missing path raises ``FileNotFoundError`` (the one handler prints it);
    a FIFO, socket or device is refused without being opened.
    """
    st = os.stat(path)  # FileNotFoundError/PermissionError: the one handler's OSError line
    if stat.S_ISDIR(st.st_mode):
        raise PathError(f"{path}: is a directory, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        kind = "a FIFO" if stat.S_ISFIFO(st.st_mode) else "not a regular file"
        raise PathError(f"{path}: {kind} (the {what} must be a regular file)")
    return Path(path)


def same_file(a, b):
    """Whether paths ``a`` and ``b`` name one file: same resolved path, or same inode (hard link)."""
    try:
        if os.path.realpath(a) == os.path.realpath(b):
            return True
        return os.path.samefile(a, b)
    except OSError:  # one does not exist (yet): only the resolved paths can say
        return False


def refuse_overlap(outputs, inputs):
    """Raise :class:`PathError` when an output path names an input file.

    Parameters
    ----------
    outputs : dict
        ``{option name: path or None}`` of what the tool will write
        (``{"--out": "sim.mcap"}``); None entries are skipped.
    inputs : iterable
        Paths (or preset names, which match no file) the tool reads; None skipped.
    """
    given = [str(p) for p in inputs if p is not None and str(p) != ""]
    for option, out in outputs.items():
        if out is None:
            continue
        for source in given:
            if same_file(out, source):
                raise PathError(f"{option} {out} is the input {source}; write the output elsewhere")
