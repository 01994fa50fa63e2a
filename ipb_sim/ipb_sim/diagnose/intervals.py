"""What a held nominal parameter adds to a finding's interval.

The nominal refit holds a parameter the recording does not determine at its rig
value (:func:`~.refit.worst_undetermined`): a balancing run fixes the motor gain
over the moving mass, not either alone.  The Jacobian covariance of the fit is
then conditional on the held value being exact, but the rig value is only known
to the tolerance of how it was obtained.  Along such a direction a finding moves
with the held value: with the torque constant held 2.8 % below the truth the
moving mass fits 2.8 % low and a track tilt, whose force is read through the
mass, 2.7 % low, at 4 standard errors of the Jacobian (closed-loop suite,
``cl_track_tilt_1``).

To first order a change ``dh`` of a held parameter moves the fitted parameters
by ``dp = -S^-1 Jp~^T j_h dh`` (``S`` the Schur complement of the segment states
in ``J^T J``, ``Jp~`` the parameter columns with the states projected out,
``j_h`` the residual's derivative by ``h``), so the variance the held value's
uncertainty ``sigma_h`` adds is ``(S^-1 Jp~^T j_h)^2 sigma_h^2``, summed over
the held parameters (independent tolerances).  ``sigma_h`` is the standard
deviation of a uniform spread over the tolerance range
(:data:`RIG_VALUE_TOLERANCE`), ``(high - low) / sqrt(12)`` times the rig
value; a parameter without a stated range is known no better than the hold
rule's own limit, :data:`~.refit.MAX_RELATIVE_STDERR` of its rig value (1 mrad
for the encoder offset).
"""
import math

import numpy as np
from scipy import sparse

from .refit import MAX_RELATIVE_STDERR
from .spd import factor_spd

#: Multiplicative range [low, high] around the rig file's value of each nominal parameter, from
#: how the thesis obtained it: pivot inertia +-20 % (the one-figure 0.005 kg m^2 of table 3.9 is
#: 88 % of it), B2 x0.5-2 (hand-tuned, table 3.8), the motor gains +-10 % (Kt / Ra is what the
#: cart feels; Ra +-10 % is a 25 K warm-up of the copper, table 3.2), the moving mass +-15 %
#: (dominated by the gear-scaled rotor inertia Jm of the grey-box fit, table 3.4: assumed).
RIG_VALUE_TOLERANCE = {
    "pendulum.pivot_inertia": (0.8, 1.2),
    "pendulum.viscous_friction": (0.5, 2.0),
    "actuator.torque_constant": (0.9, 1.1),
    "actuator.back_emf_constant": (0.9, 1.1),
    "cart.moving_mass": (0.85, 1.15),
}
#: Reference of the encoder offset's tolerance (rig value 0) [rad], as in :func:`~.refit.relative_stderr`.
OFFSET_REFERENCE_RAD = 1e-3


def rig_value_sigma(name, rig_value):
    """Standard deviation of the rig file's value of nominal parameter ``name`` (its unit)."""
    if name in RIG_VALUE_TOLERANCE:
        low, high = RIG_VALUE_TOLERANCE[name]
        return abs(rig_value) * (high - low) / math.sqrt(12.0)
    return MAX_RELATIVE_STDERR * (abs(rig_value) if rig_value != 0 else OFFSET_REFERENCE_RAD)


def held_sensitivity(jac, ng, dr_dh):
    """``dp / dh`` in the fit's scaled units: (ng, n_held) from the Jacobian and ``dr_dh`` (rows, n_held).

    ``jac`` is the weighted Jacobian at the solution (parameter columns first, then the
    segment states); ``dr_dh`` the weighted residual's derivatives by the held parameters.
    """
    J = sparse.csc_matrix(jac)
    D = np.asarray(dr_dh, dtype=float).reshape(J.shape[0], -1)
    H = (J.T @ J).tocsc()
    Jp = J[:, :ng].toarray()
    if H.shape[0] > ng:
        Hss = H[ng:, ng:]
        Hsp = H[ng:, :ng].toarray()
        reg = 1e-12 * max(float(Hss.diagonal().max()), 1e-300)
        lu = factor_spd(Hss + reg * sparse.identity(Hss.shape[0], format="csc"))
        proj = lu.solve(Hsp)
        schur = H[:ng, :ng].toarray() - Hsp.T @ proj
        Jp = Jp - J[:, ng:] @ proj  # parameter columns with the segment states projected out
    else:
        schur = H.toarray()
    return -np.linalg.pinv(schur) @ (Jp.T @ D)


def held_variance(engine, score):
    """``{name: variance}`` the held nominal parameters' rig tolerances add to ``score``'s parameters.

    ``engine`` is the :class:`~.candidates.Engine` that fitted ``score`` (its
    ``held`` parameters, problem layout and rig values).  Empty when nothing is
    held or the fit kept no Jacobian.
    """
    held = [h for h in engine.held if h in score.model.free]
    names = tuple(score.cov_names)
    if not held or score.jac is None or not names:
        return {}
    prob = engine.problem(score.model)
    r0 = prob._residual_vector(score.values, score.states)
    if r0.size != score.jac.shape[0]:
        return {}
    rig = score.model.nominal_values()
    cols, sigmas = [], []
    for h in held:
        step = 1e-4 * max(abs(score.values[h]), score.model.free[h].scale)
        trial = dict(score.values)
        trial[h] += step
        cols.append((prob._residual_vector(trial, score.states) - r0) / step)
        sigmas.append(rig_value_sigma(h, rig[h]))
    sens = held_sensitivity(score.jac, len(names), np.column_stack(cols))
    scale = np.array([score.model.free[k].scale for k in names])
    spread = (sens * scale[:, None]) * np.array(sigmas)[None, :]
    return {k: float(np.sum(spread[i] ** 2)) for i, k in enumerate(names)}
