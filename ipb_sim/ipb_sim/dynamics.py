"""Equations of motion of the cart-pendulum (derived in docs/plant-model.md).

Pure scalar math (``math`` only) so the same source runs as plain Python and
compiled by numba.  Generalised coordinates ``x`` [m] (cart, +x right) and
``theta`` [rad] (0 hanging down, counter-clockwise positive, bob at
``(x + l sin theta, -l cos theta)``).  With ``M`` the mass moving with the
cart excluding the pendulum [kg] (cart plus reflected motor inertia), ``m``
the pendulum mass [kg], ``l`` pivot to centre of mass [m] and
``J = I_com + m l^2`` the pendulum inertia about the pivot [kg m^2]::

    (M + m) x'' + m l cos(theta) theta'' - m l sin(theta) theta'^2 = F
    m l cos(theta) x'' + J theta''       + m g l sin(theta)          = tau

``F`` [N] and ``tau`` [N m] are the generalised forces of all the plant's
terms (motor, friction, effects).
"""
import math

#: ``mode`` values: which coordinates move.
CART_AND_PENDULUM = 0
CART_FIXED = 1
CART_ONLY = 2


def accelerations(th, thd, F, tau, M, m, l, J, g, mode):
    """Return ``(x'', theta'')`` [m/s^2, rad/s^2] for generalised forces F, tau."""
    if mode == CART_ONLY:
        return F / M, 0.0
    s = math.sin(th)
    c = math.cos(th)
    if mode == CART_FIXED:
        return 0.0, (tau - m * g * l * s) / J
    mlc = m * l * c
    rhs_x = F + m * l * s * thd * thd
    rhs_th = tau - m * g * l * s
    det = (M + m) * J - mlc * mlc
    xdd = (J * rhs_x - mlc * rhs_th) / det
    thdd = ((M + m) * rhs_th - mlc * rhs_x) / det
    return xdd, thdd


def energy(x, th, xd, thd, M, m, l, J, g, mode):
    """Mechanical energy [J]; potential zero at the pivot height."""
    if mode == CART_ONLY:
        return 0.5 * M * xd * xd
    if mode == CART_FIXED:
        xd = 0.0
    c = math.cos(th)
    return (0.5 * (M + m) * xd * xd + m * l * c * xd * thd + 0.5 * J * thd * thd
            - m * g * l * c)


def end_stop_impact(th, thd, xd_before, m, l, J, mode):
    """Pendulum rate [rad/s] after the cart is stopped dead by an end stop.

    The stop's impulse acts on ``x`` only, so the pendulum's generalised
    momentum ``m l cos(theta) x' + J theta'`` is conserved through the impact.
    """
    if mode != CART_AND_PENDULUM:
        return thd
    return thd + m * l * math.cos(th) * xd_before / J
