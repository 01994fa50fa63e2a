"""A complete custom control law in a few lines: state feedback about upright.

Run it with ``ros2 run ipb_control controller --ros-args -p controller:=
ipb_control.examples.balance_pd:BalancePD -p balance_pd.k_angle:=400.0``.
The default gains are the ``lqr`` law's on the ``upgraded`` rig, rounded.
"""
import math

from ipb_control.plugin import Controller


class BalancePD(Controller):
    """``V = -(k_angle phi + k_rate theta' + k_x x + k_v x')`` [V], phi from upright."""

    name = "balance_pd"   # node parameters: balance_pd.k_angle, ...
    upright_only = True   # the safety envelope's deviation cutoff applies
    defaults = {"k_angle": 390.0, "k_rate": 67.0, "k_x": -120.0, "k_v": -104.0}

    def update(self, t, state):
        x, theta, x_dot, theta_dot = state
        phi = math.remainder(theta - math.pi, 2 * math.pi)  # CCW positive, 0 upright
        p = self.params
        return -(p["k_angle"] * phi + p["k_rate"] * theta_dot + p["k_x"] * x + p["k_v"] * x_dot)
