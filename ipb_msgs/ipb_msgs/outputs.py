"""All-or-nothing outputs: a tool's files appear only when it succeeds.

A tool that fails half-way (bad input found late, a write error, Ctrl-C)
must leave no stub bag, no 531 B video, no CSV without its JSON, no
improved rig beside an error.  :class:`Outputs` gives every output a
temporary name in its own folder (same suffix, so writers that pick a format
from it still work); leaving the ``with`` block normally renames them all
to their real names, leaving it by an exception (``KeyboardInterrupt``
included) deletes them.  It also refuses, before any work starts, an output
that is an input (:func:`ipb_msgs.paths.refuse_overlap`), a file output that
is a directory, and an output in a folder that does not exist::

    with Outputs(inputs=[args.input, args.rig], out=args.out) as outs:
        write_bag(outs.out, ...)          # a hidden temporary file beside args.out
    print(f"-> {outs.final('out')}")      # renamed: now the real file
"""
import os
import secrets
import shutil
from pathlib import Path

from .paths import PathError, refuse_overlap


def temporary_name(path):
    """A hidden sibling of ``path`` with the same suffix: ``dir/.NAME.part-XXXX.SUFFIX``."""
    path = Path(path)
    return path.with_name(f".{path.name}.part-{secrets.token_hex(4)}{path.suffix}")


def _merge_directory(source, target):
    """Move every entry of folder ``source`` into folder ``target`` (replacing same names)."""
    for entry in Path(source).iterdir():
        dest = Path(target) / entry.name
        if dest.is_dir() and not dest.is_symlink():
            shutil.rmtree(dest)
        os.replace(entry, dest)
    Path(source).rmdir()


def _remove(path):
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink()


class Outputs:
    """The output files (and folders) of one tool run; see the module docstring.

    Parameters
    ----------
    inputs : iterable of str, optional
        Paths the tool reads (None entries and preset names are harmless).
    directories : iterable of str, optional
        Names among ``outputs`` that are folders (an existing folder is merged into).
    make_parents : bool
        Create a missing parent folder (removed again on failure) instead of refusing.
    labels : dict, optional
        How messages name an output (default ``--NAME``; e.g. ``{"output": "OUTPUT"}`` for a positional).
    **outputs : str or None
        ``name=path`` of each output; None means "not written this run".
    """

    def __init__(self, inputs=(), directories=(), make_parents=False, labels=None, **outputs):
        self._final = {k: (None if v is None else Path(v)) for k, v in outputs.items()}
        self._dirs = set(directories)
        label = {k: "--" + k.replace("_", "-") for k in outputs} | dict(labels or {})
        refuse_overlap({label[k]: v for k, v in self._final.items()}, inputs)
        self._made = []
        for name, path in self._final.items():
            if path is None:
                continue
            if name not in self._dirs and path.is_dir():
                raise PathError(f"{label[name]} {path}: is a directory, not a file")
            if name in self._dirs and path.exists() and not path.is_dir():
                raise PathError(f"{label[name]} {path}: exists and is not a directory")
            parent = path.parent
            if not parent.is_dir():
                if not make_parents or parent.exists():
                    raise PathError(f"{label[name]} {path}: cannot write (folder {parent} does not exist)")
                self._make_parents(parent)
            elif not os.access(parent, os.W_OK | os.X_OK):
                raise PathError(f"{label[name]} {path}: cannot write (permission denied on folder {parent})")
        self._temp = {k: (None if v is None else temporary_name(v)) for k, v in self._final.items()}

    def _make_parents(self, folder):
        missing = []
        while not folder.exists():
            missing.append(folder)
            folder = folder.parent
        for folder in reversed(missing):
            folder.mkdir()
            self._made.append(folder)

    def __getattr__(self, name):
        temp = self.__dict__.get("_temp", {})
        if name in temp:
            return None if temp[name] is None else str(temp[name])
        raise AttributeError(name)

    def final(self, name):
        """The real path of output ``name`` (str, or None when not written)."""
        path = self._final[name]
        return None if path is None else str(path)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.commit()
        else:
            self.discard()
        return False

    def commit(self):
        """Rename every temporary output that was written to its real name."""
        for name, temp in self._temp.items():
            if temp is None or not (temp.exists() or temp.is_symlink()):
                continue
            final = self._final[name]
            if name in self._dirs and final.is_dir():
                _merge_directory(temp, final)
            else:
                os.replace(temp, final)

    def discard(self):
        """Delete every temporary output and the folders this run created."""
        for temp in self._temp.values():
            if temp is not None:
                _remove(temp)
        for folder in reversed(self._made):
            try:
                folder.rmdir()
            except OSError:
                pass
