"""What the diagnoser knows about each effect: how to start a fit of it and what it means.

One :class:`EffectSpec` per catalogue effect (:mod:`ipb_sim.effects`): the
words a report uses, where its signature lives, which rigs it can occur on,
and a coarse grid of starting points scaled to the rig and the recording
(fits of non-smooth effects need a start in the right basin).  A user's own
effect is tried when its term class has ``fit_grid`` (a list of parameter
dicts) and optionally ``fit_scale`` ({param: (scale, lower, upper)}).
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ..effects import cart_reversal_times
from ..effects.encoder_slip import MAX_EVENTS, event_params
from ..terms import term_class
from .slips import detect_slips


@dataclass
class Context:
    """What a grid needs: the model, the training recording and the nominal residual."""

    model: object
    rec: object
    residual: np.ndarray  # (n, 2) measured minus nominal prediction
    weights: np.ndarray


@dataclass
class EffectSpec:
    """How to try one effect (see module docstring)."""

    name: str
    words: str
    signature: str
    needs: tuple                 # of "cart", "pendulum", "input", "motor", "cart_reversals"
    grid: object                 # ctx -> list of {param: value}
    scale: object                # (ctx, start) -> {param: (scale, lower, upper)}
    fixed: tuple = ()            # parameters held at the grid value (discrete)
    neutral: dict = field(default_factory=dict)
    structural: bool = False     # changes the state vector (own compiled model)
    #: Optional ``point -> label``: the best grid point of *each* label is fitted and the
    #: fit with the lowest fit-part cost kept (for effects whose cost has separate basins).
    start_groups: object = None
    #: Parameters held at the grid point's value (not fitted, not stepped, e.g. event times).
    held: tuple = ()
    #: Sparse parameters: those at 0 in the start point are held at 0 (events that did not happen).
    sparse: bool = False
    #: Optional ``(params, stderr, units) -> (params, stderr, text)``: what a report shows.
    describe: object = None
    #: Optional ``(ctx, values, effect, t_cut) -> {name: (value, scale or None)}``: events of
    #: the held-out part (after ``t_cut``) whose sizes are estimated there (scale not None).
    holdout_events: object = None
    #: Optional ``(params, model) -> reason or None``: why fitted ``params`` ({param: value}) lie
    #: outside the effect's physical range, where it mimics another effect (not a finding).
    implausible: object = None


def _mgl(ctx):
    core = ctx.model.plant.core
    return core[1] * core[4] * core[2]


def _rate_rms(ctx, j):
    d = np.gradient(ctx.rec.q[:, j], ctx.rec.dt)
    return float(np.sqrt(np.mean(d ** 2))) + 1e-9


def _force_per_input(ctx):
    rig = ctx.model.rig
    act = rig.actuator
    if act is None:
        return ctx.model.plant.core[0] * rig.gravity
    if act["type"] == "dc_motor":
        return act["torque_constant"] / (act["resistance"] * act["pulley_radius"])
    return act["gain"]


def _u_peak(ctx):
    return float(np.max(np.abs(ctx.rec.u))) + 1e-9


_FRACTIONS = (0.0005, 0.001, 0.002, 0.004, 0.008, 0.016, 0.03)


def _rel(start, key, lower=0.0, floor=1e-12):
    return {key: (max(0.3 * abs(start[key]), floor), lower, math.inf)}


def _grid_pend_coulomb(ctx):
    return [{"torque": f * _mgl(ctx)} for f in _FRACTIONS]


def _grid_air_drag(ctx):
    w2 = _rate_rms(ctx, 1) ** 2
    return [{"coefficient": f * _mgl(ctx) / w2} for f in _FRACTIONS]


def _grid_cart_coulomb(ctx):
    fu = _force_per_input(ctx) * _u_peak(ctx)
    return [{"force": f * fu} for f in (0.002, 0.005, 0.01, 0.02, 0.04, 0.08, 0.15)]


#: Whole-sample delays of the delay grid (1 .. 45 samples, about x1.4 apart).
DELAY_SAMPLES = (1, 2, 3, 4, 6, 8, 11, 16, 23, 32, 45)
#: Delays shorter than a sample (fractions of it) are searched too: a sub-sample delay is a phase lag.
SUB_SAMPLE = (0.25, 0.5)
#: Edges [s] of the delay start groups: one fit from the best whole-sample start of each.
DELAY_GROUP_EDGES = (0.0025, 0.012)


def _grid_delay(ctx):
    """Delays of whole samples first (the cost is smooth within a sample, not across many).

    The interval-mean delay (:mod:`ipb_sim.effects.input_delay`) is exact at
    whole samples and linear in between, so the fit's cost is a chain of
    parabolas with a kink at every sample, and a refit nominal model absorbs
    part of a long delay (as a larger moving mass or a slower motor): a
    gradient fit started one basin away stops there (a 32 ms delay came back
    at a few ms, explained better by a soft belt).  Every whole-sample delay of
    :data:`DELAY_SAMPLES` is scored at the start, the best of each start group
    (:func:`_delay_group`: short, middle, long) is fitted, and the fit refines
    the delay continuously; the cheapest fit is kept.
    """
    dt = float(ctx.rec.dt)
    return [{"delay": f * dt} for f in SUB_SAMPLE] + [{"delay": k * dt} for k in DELAY_SAMPLES]


def _delay_group(point):
    """Start group of a delay: 0 below 2.5 ms, 1 below 12 ms, 2 above."""
    return sum(point["delay"] > edge for edge in DELAY_GROUP_EDGES)


def _scale_delay(ctx, start):
    dt = float(ctx.rec.dt)
    return {"delay": (max(0.3 * start["delay"], 0.5 * dt) if start["delay"] >= dt else 0.3 * dt,
                      0.0, math.inf)}


def _grid_deadzone(ctx):
    return [{"threshold": f * _u_peak(ctx)} for f in (0.002, 0.005, 0.01, 0.02, 0.04, 0.08, 0.15)]


def _grid_tilt(ctx):
    return [{"angle": s * a} for a in (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2) for s in (1, -1)]


def _grid_slip(ctx):
    """One start: a jump at each cart reversal where the reference residual steps (:mod:`.slips`).

    Reversals without a significant step get no event (their sizes are held
    at 0); the fit then refines the sizes of the events found.
    """
    t, x = ctx.rec.t, ctx.rec.q[:, 0]
    rev = cart_reversal_times(t, x)
    count = 2 * math.pi / ctx.model.rig.encoders["counts_per_rev"]
    times, sizes, _ = detect_slips(t, ctx.residual[:, 1], rev, count)
    if times.size > MAX_EVENTS:  # keep the largest
        keep = np.sort(np.argsort(-np.abs(sizes))[:MAX_EVENTS])
        times, sizes = times[keep], sizes[keep]
    points = [{"events": 0.0, "offset": 0.0, **event_params(times, sizes)}]
    # The uniform form too (the same slip at each of the first ``events`` reversals, the total by
    # linear least squares): it also predicts the held-out part's slips when they are alike.
    r = ctx.residual[:, 1]
    for events in range(1, min(rev.size, 30) + 1):
        basis = np.searchsorted(rev[:events], t, side="right") / events
        denom = float(basis @ basis)
        if denom > 0:
            points.append({"events": float(events), "offset": float(basis @ r / denom)})
    return points


def _slip_form(point):
    """Start group of a slip start: events as they happen (0) or the uniform form (1)."""
    return int(point.get("events", 0.0) > 0)


def _scale_slip(ctx, start):
    count = 2 * math.pi / ctx.model.rig.encoders["counts_per_rev"]
    return {k: (max(0.3 * abs(v), 0.3 * count), -math.inf, math.inf)
            for k, v in start.items() if (k.startswith("size_") or k == "offset") and v != 0.0}


def _holdout_slips(ctx, values, effect, t_cut):
    """Slips at the held-out part's reversals, put into the slots the fit part left empty."""
    t, x = ctx.rec.t, ctx.rec.q[:, 0]
    rev = cart_reversal_times(t, x)
    rev = rev[rev > t_cut]
    count = 2 * math.pi / ctx.model.rig.encoders["counts_per_rev"]
    times, sizes, _ = detect_slips(t, ctx.residual[:, 1], rev, count)
    free = [k for k in range(1, MAX_EVENTS + 1) if values.get(f"{effect}.size_{k}", 0.0) == 0.0]
    out = {}
    for k, tk, sk in zip(free, times, sizes):
        out[f"{effect}.time_{k}"] = (float(tk), None)
        out[f"{effect}.size_{k}"] = (float(sk), max(0.3 * abs(sk), 0.3 * count))
    return out


def _describe_slip(params, stderr, units):
    """Slip events as a report shows them: their number, times and sizes (zero slots dropped)."""
    events = [(params[f"time_{k}"], params[f"size_{k}"], stderr.get(f"size_{k}", 0.0))
              for k in range(1, MAX_EVENTS + 1) if params.get(f"size_{k}", 0.0) != 0.0]
    events.sort()
    if params.get("events", 0.0) > 0 and params.get("offset", 0.0) != 0.0:  # the uniform form won
        n = int(params["events"])
        shown = {"events": float(n), "offset": float(params["offset"])}
        errs = {"events": 0.0, "offset": float(stderr.get("offset", 0.0))}
        text = (f"{n} slip event(s) of {1e3 * params['offset'] / n:+.2g} mrad each at the first {n} cart "
                f"reversals, total {1e3 * params['offset']:+.3g} mrad")
        return shown, errs, text
    shown = {"events": float(len(events)), "offset": float(sum(e[1] for e in events))}
    errs = {"events": 0.0, "offset": float(math.sqrt(sum(e[2] ** 2 for e in events)))}
    for k, (tk, sk, ek) in enumerate(events, 1):
        shown[f"time_{k}"], shown[f"size_{k}"] = float(tk), float(sk)
        errs[f"time_{k}"], errs[f"size_{k}"] = 0.0, float(ek)
    listed = ", ".join(f"{1e3 * sk:+.2g} mrad at {tk:.2f} s" for tk, sk, _ in events[:8])
    more = f" and {len(events) - 8} more" if len(events) > 8 else ""
    text = f"{len(events)} slip event(s), total {1e3 * shown['offset']:+.3g} mrad: {listed}{more}"
    return shown, errs, text


def _grid_belt(ctx):
    core = ctx.model.plant.core
    m_cart = core[7] + core[1]
    out = []
    for f_hz in (3.0, 6.0, 12.0, 25.0, 50.0):
        k = m_cart * (2 * math.pi * f_hz) ** 2
        for zeta in (0.05, 0.2, 0.7):
            out.append({"stiffness": k, "damping": 2 * zeta * math.sqrt(k * m_cart)})
    return out


def _belt_damping_ratio(point):
    """Grid label of a belt start: its damping ratio, rounded (0.05, 0.2, 0.7 on the grid).

    A lightly damped belt rings at its resonance; a heavily damped one acts as a
    first-order lag.  The two are separate basins of the fit's cost, so one
    start of each is fitted.
    """
    k, c = point["stiffness"], point["damping"]
    return round(c / (2 * math.sqrt(k)), 6)  # proportional to zeta (same cart mass for all)


def _scale_belt(ctx, start):
    return {"stiffness": (0.3 * start["stiffness"], 1e-3 * start["stiffness"], math.inf),
            "damping": (0.3 * start["damping"] + 1e-3, 0.0, math.inf)}


#: Largest damping ratio of a belt finding.  A toothed belt drive is lightly damped (the suites'
#: belts: 0.07-0.09); beyond critical damping a "belt" no longer rings and only lags the force,
#: the signature of an input delay, which the search then reported as a belt (issue 10: a pure
#: 32 ms delay came back as a 1.15e3 N/m belt; closed loop: a 4 ms delay as a belt with zeta 2).
BELT_MAX_DAMPING_RATIO = 1.0


def _belt_implausible(params, model):
    core = model.plant.core
    m_cart = core[7] + core[1]
    k, c = params["stiffness"], params["damping"]
    zeta = c / (2 * math.sqrt(max(k, 1e-300) * m_cart))
    if zeta <= BELT_MAX_DAMPING_RATIO:
        return None
    return (f"damping ratio {zeta:.2g} > {BELT_MAX_DAMPING_RATIO:g}: a belt that does not ring only lags "
            f"the force, an input delay's signature")


SPECS = {
    "pendulum_coulomb_friction": EffectSpec(
        "pendulum_coulomb_friction", "dry (Coulomb) friction at the pendulum pivot",
        "at pendulum velocity reversals; constant amplitude loss per swing", ("pendulum",),
        _grid_pend_coulomb, lambda c, s: _rel(s, "torque"), neutral={"torque": 0.0}),
    "cart_coulomb_friction": EffectSpec(
        "cart_coulomb_friction", "dry (Coulomb) friction on the cart",
        "when the cart reverses or starts from rest", ("cart",),
        _grid_cart_coulomb, lambda c, s: _rel(s, "force"), neutral={"force": 0.0}),
    "pendulum_air_drag": EffectSpec(
        "pendulum_air_drag", "quadratic air drag on the pendulum",
        "at high pendulum speed; loss growing with swing amplitude", ("pendulum",),
        _grid_air_drag, lambda c, s: _rel(s, "coefficient"), neutral={"coefficient": 0.0}),
    "input_delay": EffectSpec(
        "input_delay", "a transport delay of the motor input",
        "right after each voltage step", ("cart", "input"),
        _grid_delay, _scale_delay, neutral={"delay": 0.0}, start_groups=_delay_group),
    "voltage_deadzone": EffectSpec(
        "voltage_deadzone", "a dead zone of the motor drive (small voltages do nothing)",
        "at small voltages and voltage zero crossings", ("cart", "input"),
        _grid_deadzone, lambda c, s: _rel(s, "threshold"), neutral={"threshold": 0.0}),
    "pendulum_encoder_slip": EffectSpec(
        "pendulum_encoder_slip", "pendulum-encoder counts lost when the cart reverses",
        "steps of the measured angle at cart reversals", ("cart", "pendulum", "cart_reversals"),
        _grid_slip, _scale_slip, fixed=("events",), start_groups=_slip_form,
        held=tuple(f"time_{k}" for k in range(1, MAX_EVENTS + 1)), sparse=True,
        describe=_describe_slip, holdout_events=_holdout_slips, neutral={"events": 0.0, "offset": 0.0}),
    "belt_compliance": EffectSpec(
        "belt_compliance", "an elastic drive belt between motor pulley and cart",
        "oscillation of the cart after voltage steps", ("cart", "input", "motor"),
        _grid_belt, _scale_belt, structural=True, start_groups=_belt_damping_ratio,
        implausible=_belt_implausible),
    "track_tilt": EffectSpec(
        "track_tilt", "a track that is not level",
        "cart drift at zero input; shifted pendulum rest angle", ("cart",),
        _grid_tilt, lambda c, s: {"angle": (max(0.3 * abs(s["angle"]), 1e-5), -0.2, 0.2)},
        neutral={"angle": 0.0}),
}


def user_spec(name):
    """An :class:`EffectSpec` for a registered user term with ``fit_grid``, else None."""
    cls = term_class(name)
    grid = getattr(cls, "fit_grid", None)
    if not grid:
        return None
    scales = getattr(cls, "fit_scale", {})

    def scale(ctx, start):
        return {k: scales.get(k, (max(0.3 * abs(v), 1e-9), -math.inf, math.inf)) for k, v in start.items()}

    neutral = getattr(cls, "fit_neutral", None)
    return EffectSpec(name, getattr(cls, "fit_words", cls.__doc__.strip().splitlines()[0] if cls.__doc__ else name),
                      getattr(cls, "fit_signature", "see the term's documentation"), (),
                      lambda ctx: [dict(g) for g in grid], scale, neutral=neutral or {},
                      structural=neutral is None)


def not_applicable(spec, model, rec):
    """Why ``spec`` cannot be identified on this rig/recording, or None."""
    rig = model.rig
    if "cart" in spec.needs and model.mode == 1:
        return "the cart is fixed"
    if "pendulum" in spec.needs and model.mode == 2:
        return "the rig has no pendulum"
    if "input" in spec.needs and (rig.actuator is None or not np.any(np.abs(rec.u) > 0)):
        return "the recording has no input"
    if "motor" in spec.needs and (rig.actuator is None or rig.actuator["type"] != "dc_motor"
                                  or rig.actuator["inertia"] <= 0):
        return "the rig has no dc_motor with inertia"
    if "cart_reversals" in spec.needs and cart_reversal_times(rec.t, rec.q[:, 0]).size == 0:
        return "the cart never reverses"
    if spec.name == "track_tilt" and model.mode == 1:
        return "with the cart fixed a tilt only shifts the rest angle (same as an encoder offset)"
    return None
