"""The outcome of one bench-check step, and the facts the later steps build on."""
from dataclasses import asdict, dataclass, field

PASS, FAIL, SKIP = "PASS", "FAIL", "SKIP"


@dataclass
class StepResult:
    """One step: PASS/FAIL/SKIP, what was measured, the cause in words and the fix.

    ``faults`` names what a FAIL found (the emulator's fault names, e.g.
    ``swap_cart_encoder``), so a benchmark can score the check.
    ``masked_by`` names, for a SKIP, the faults found earlier that kept this
    step from running (what it would detect is hidden until they are fixed).
    """

    name: str
    title: str
    status: str
    measured: dict = field(default_factory=dict)
    cause: str = ""
    fix: str = ""
    faults: list = field(default_factory=list)
    masked_by: list = field(default_factory=list)

    def as_dict(self):
        return asdict(self)

    def line(self):
        text = f"[{self.status}] {self.title}"
        if self.cause:
            text += f": {self.cause}"
        if self.masked_by:
            text += f" (hidden by {', '.join(self.masked_by)})"
        if self.status == FAIL and self.fix:
            text += f" -> fix: {self.fix}"
        return text


@dataclass
class BenchFacts:
    """What the steps found out (None: not known)."""

    rest_pressed: tuple = ()      #: inputs pressed with the cart in the middle
    hand_pressed: dict = field(default_factory=dict)  #: physical switch -> inputs that came on when pressed by hand
    pend_sign: int = None         #: +1 if the pendulum counts up counter-clockwise
    pend_cpr: int = None          #: measured pendulum counts per turn
    breakaway: dict = field(default_factory=dict)   #: voltage sign -> smallest |V| that moved the cart
    blocked: tuple = ()           #: voltage signs the firmware refused (a pressed switch that way)
    motor_sign: int = None        #: physical direction (+1 = +x) of a positive voltage
    cart_sign: int = None         #: +1 if the cart counts up towards +x
    counts_per_volt_s: float = None  #: cart speed per volt above the breakaway [counts/s/V]
    ends: dict = field(default_factory=dict)  #: physical end (+1/-1) -> (outcome, count)
    cart_m_per_count: float = None   #: measured cart scale [m/count] (track length / span)
    found: list = field(default_factory=list)  #: faults the FAILs so far named


    def as_dict(self):
        d = asdict(self)
        d["ends"] = {str(k): v for k, v in self.ends.items()}
        d["breakaway"] = {str(k): v for k, v in self.breakaway.items()}
        return d


#: Faults that keep the cart from travelling between the switches (a later step that needs it is masked).
TRAVEL_BLOCKERS = ("reverse_motor", "swap_limits", "stuck_limit_left", "stuck_limit_right", "dead_limit_left",
                   "dead_limit_right")


def masking(facts, blockers=TRAVEL_BLOCKERS):
    """The faults found so far that block travel (a SKIP's ``masked_by``), sorted."""
    return sorted(f for f in set(facts.found) if f in blockers)
