"""Benchmark: the kick of a law swap from the lab panel (LQR -> PID), with and without bumpless start.

The closed loop in one process (``ipb_control.closed_loop``'s stepping: the controller node's
:class:`~ipb_control.loop.ControlLoop` against the simulated bench, one period per sample) on the
``upgraded`` rig: LQR balances from a 3 deg lean, and at ``t_swap`` the law is swapped to PID as
the node does on ``controller:=pid`` (:meth:`ControlLoop.swap` with the current time).  For each of
several swap instants it reports the voltage step at the swap (the command of the first PID
cycle minus the LQR's last) and the angle kick: the largest lean in the 2 s after the swap minus
the largest in the 1 s before [deg].  ``integrator``: PID's start sets its integrator so that
its first output equals the LQR's last voltage (before issue 25); ``cold``: no previous voltage
handed over (integrator at 0: a voltage step); ``fade``: the first output equals the LQR's last
and the difference fades with ``transfer_time`` (the PID's default since issue 25: 0.05 s).

    python benchmarks/viewer_swap_kick.py
"""
import math

import numpy as np

from ipb_control.loop import ControlLoop
from ipb_msgs.rig import load_rig
from ipb_sim.bench import SimulatedBench

RATE = 500.0


def swap_run(rig, t_swap, bumpless=True, duration=3.0, params=None):
    """``(voltage step [V], kick [deg])`` of one LQR -> PID swap at ``t_swap`` [s]."""
    bench = SimulatedBench(rig, rate=RATE, initial_state=[0.0, math.pi + math.radians(3.0), 0.0, 0.0])
    loop = ControlLoop(rig, "lqr", {}, RATE)
    n = int(round((t_swap + duration) * RATE))
    phi, u = np.empty(n), np.empty(n)
    sample, k_swap = bench._sample(0.0), None
    for k in range(n):
        loop.on_state(sample.t, sample.position, sample.velocity)
        loop.on_limits(sample.limit_left, sample.limit_right)
        if k_swap is None and sample.t >= t_swap:
            k_swap = k
            if not bumpless:
                loop.u_last = math.nan  # no usable previous voltage: the law starts from its own
                loop.reason = "stale_state"
            loop.swap("pid", params or {}, t=sample.t)
        u[k] = loop.tick(sample.t)
        phi[k] = math.degrees(abs(bench.state[1] - math.pi))
        bench.command(u[k], sample.t)
        sample = bench.advance()
    before = phi[k_swap - int(RATE):k_swap].max()
    return float(u[k_swap] - u[k_swap - 1]), float(phi[k_swap:].max() - before)


def main():
    rig = load_rig("upgraded")
    swaps = [3.0 + 0.137 * k for k in range(8)]  # instants spread over the LQR's residual motion
    print(f"LQR -> PID on rig {rig.name} at {RATE:g} Hz, swap at t = {swaps[0]:.2f} ... {swaps[-1]:.2f} s")
    print(f"{'start':<30} {'|dV| median':>12} {'|dV| max':>9} {'kick median deg':>16} {'kick range deg':>16}")
    variants = [("integrator (transfer_time 0)", True, {"transfer_time": 0.0}),
                ("cold (no transfer)", False, {"transfer_time": 0.0})]
    variants += [(f"fade transfer_time {tt:g} s", True, {"transfer_time": tt}) for tt in (0.02, 0.05, 0.1, 0.2, 0.5)]
    for name, bumpless, params in variants:
        rows = np.array([swap_run(rig, t, bumpless, params=params) for t in swaps])
        dv, kick = np.abs(rows[:, 0]), rows[:, 1]
        print(f"{name:<30} {np.median(dv):12.3f} {dv.max():9.3f} {np.median(kick):16.3f} "
              f"{kick.min():7.3f} .. {kick.max():.3f}")


if __name__ == "__main__":
    main()
