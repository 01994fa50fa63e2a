"""The stamps of every JointState a source published, kept for the delivery check (pure).

A source node (the plant, the DAQ bridge) appends each published stamp to an
``array('d')`` (8 bytes a sample, 2.4 MB for 5 min at 1 kHz) and writes it
beside its ``stats_file`` at exit; ``ipb_bringup.delivery`` compares it with
the stamps in the bag, so a lost sample is counted and located.
"""


def stamps_path(stats_file):
    """Where a source writes the stamps of its published JointStates (raw float64)."""
    return stats_file + ".stamps"


def write_stamps(stats_file, stamps):
    """Write ``stamps`` (an ``array('d')`` of seconds) beside ``stats_file``."""
    with open(stamps_path(stats_file), "wb") as f:
        stamps.tofile(f)
