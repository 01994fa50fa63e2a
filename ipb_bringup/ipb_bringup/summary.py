"""One-paragraph summary of a recorded run (pure: reads the bag only)."""
import math

import numpy as np

from ipb_msgs import contract
from ipb_msgs import bag


def summarize(path):
    """Return ``(text, facts)`` describing the bag at ``path``."""
    counts = bag.topics(path)
    facts = {"messages": counts}
    parts = [f"Recorded {sum(counts.values())} messages on {len(counts)} topics to {path}."]
    if counts.get(contract.JOINT_STATES):
        t, pos, _ = bag.read_joint_states(path)
        dur = float(t[-1] - t[0]) if len(t) > 1 else 0.0
        rate = (len(t) - 1) / dur if dur > 0 else float("nan")
        err = np.degrees(np.remainder(pos[:, 1] - math.pi + math.pi, 2 * math.pi) - math.pi)
        facts.update(duration=dur, rate=rate, x_min=float(pos[:, 0].min()),
                     x_max=float(pos[:, 0].max()), final_from_upright_deg=float(err[-1]),
                     max_abs_from_upright_deg=float(np.abs(err).max()))
        parts.append(f"Encoders: {len(t)} samples over {dur:.2f} s ({rate:.0f} Hz); cart x in "
                     f"[{pos[:, 0].min():+.4f}, {pos[:, 0].max():+.4f}] m; pendulum angle from "
                     f"upright {err[0]:+.2f}° at the start, {err[-1]:+.2f}° at the end "
                     f"(largest |deviation| {np.abs(err).max():.2f}°).")
    if counts.get(contract.MOTOR_VOLTAGE):
        _, v = bag.read_float64(path)
        facts.update(peak_voltage=float(np.abs(v).max()), rms_voltage=float(np.sqrt(np.mean(v ** 2))))
        parts.append(f"Motor commands: {len(v)}, peak |V| {np.abs(v).max():.2f} V, "
                     f"RMS {np.sqrt(np.mean(v ** 2)):.2f} V.")
    for topic, name in ((contract.LIMIT_LEFT, "left"), (contract.LIMIT_RIGHT, "right")):
        if counts.get(topic):
            _, pressed = bag.read_bool(path, topic)
            if pressed.any():
                parts.append(f"The {name} limit switch was pressed.")
    return " ".join(parts), facts
