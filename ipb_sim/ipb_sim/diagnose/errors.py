"""Exception types of the diagnoser."""


from ipb_msgs.errors import IpbError


class DiagnoseError(IpbError, ValueError):
    """Bad input to the diagnoser: unreadable bag, missing topics, unusable recording or rig."""


class DiagnosisInterrupted(KeyboardInterrupt):
    """Ctrl-C during a diagnosis, after the nominal refit: ``diagnosis`` holds the partial result.

    Its JSON has ``"complete": false`` and ``fit.interrupted`` (where it stopped); its
    findings are those accepted before the interrupt.  A ``KeyboardInterrupt``, so a
    caller that does not look for the partial result still stops as on any Ctrl-C.
    """

    def __init__(self, diagnosis, stage):
        super().__init__(f"interrupted {stage}")
        self.diagnosis = diagnosis
        self.stage = stage
