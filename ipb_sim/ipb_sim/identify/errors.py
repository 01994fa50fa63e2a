"""The identification's bad-input error."""
from ipb_msgs.errors import IpbError


class IdentifyError(IpbError, ValueError):
    """A recording or option the motor identification cannot use (the message says what to record)."""
