"""Exception types of the diagnoser."""


from ipb_msgs.errors import IpbError


class DiagnoseError(IpbError, ValueError):
    """Bad input to the diagnoser: unreadable bag, missing topics, unusable recording or rig."""
