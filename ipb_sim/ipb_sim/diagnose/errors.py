"""Exception types of the diagnoser."""


class DiagnoseError(ValueError):
    """Bad input to the diagnoser: unreadable bag, missing topics, unusable recording or rig."""
