"""The one base of every ipb bad-input error.

Every package's dedicated exception type (``RigError``, ``BagError``,
``PlantError``, ...) derives from :class:`IpbError` and, for callers written
before it existed, from ``ValueError`` too::

    class RigError(IpbError, ValueError):
        \"\"\"A rig description that cannot be used.\"\"\"

The ``ipb`` command (``ipb_bringup.cli``) catches :class:`IpbError` (and
``OSError`` and a few other well-defined bad-input errors) in one place and
prints ``ipb <tool>: error: <message>`` with exit status 2, so a tool raises
and never prints its own error line.  The message must therefore be one line
that a user can act on: what was wrong and where (file, topic, sample).
"""


class IpbError(Exception):
    """Base class of every ipb error caused by bad input (file, argument, data)."""


class UsageError(IpbError, ValueError):
    """A command-line value argparse cannot check (``--rate -1``, ``--param X``, two flags that exclude each other)."""
