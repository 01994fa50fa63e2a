"""Parameter checks shared by the effect plug-ins."""
from ..terms import TermError


def require_nonnegative(term, *names):
    """Raise :class:`~ipb_sim.terms.TermError` if any named parameter is negative."""
    for key in names:
        if term.params[key] < 0:
            raise TermError(f"{term.name}.{key} must not be negative, got {term.params[key]!r}")


def require_whole(term, name):
    """Raise :class:`~ipb_sim.terms.TermError` unless the parameter is a whole number >= 0."""
    value = term.params[name]
    if value < 0 or value != int(value):
        raise TermError(f"{term.name}.{name} must be a whole number >= 0, got {value!r}")
