"""One-paragraph summary of a recorded run (pure: reads the bag only)."""
import math

import numpy as np

from ipb_msgs import contract
from ipb_msgs import bag

from .gaps import gap_text, sample_gaps


def summarize(path):
    """Return ``(text, facts)`` describing the bag at ``path``."""
    data = bag.read_bag(path)  # one pass over the file for every figure below
    counts = {topic: len(msgs) for topic, msgs in data.items()}
    facts = {"messages": counts}
    parts = [f"Recorded {sum(counts.values())} messages on {len(counts)} topics to {path}."]
    if counts.get(contract.JOINT_STATES):
        t, pos, _ = bag.joint_state_arrays(data[contract.JOINT_STATES])
        order = np.argsort(t, kind="stable")
        t, pos = t[order], pos[order]
        dur = float(t[-1] - t[0]) if len(t) > 1 else 0.0
        rate = (len(t) - 1) / dur if dur > 0 else float("nan")
        err = np.degrees(np.remainder(pos[:, 1], 2 * math.pi) - math.pi)  # from upright
        facts.update(duration=dur, rate=rate, x_min=float(pos[:, 0].min()),
                     x_max=float(pos[:, 0].max()), final_from_upright_deg=float(err[-1]),
                     max_abs_from_upright_deg=float(np.abs(err).max()))
        parts.append(f"Encoders: {len(t)} samples over {dur:.2f} s ({rate:.0f} Hz); cart x in "
                     f"[{pos[:, 0].min():+.4f}, {pos[:, 0].max():+.4f}] m; pendulum angle from "
                     f"upright {err[0]:+.2f}° at the start, {err[-1]:+.2f}° at the end "
                     f"(largest |deviation| {np.abs(err).max():.2f}°).")
        gaps = sample_gaps(t)
        facts.update(missing_samples=gaps["missing"], gaps=gaps["gaps"], longest_gap=gaps["longest_s"])
        if gaps["missing"]:
            parts.append(gap_text("Encoders", t, t0=t[0]))
    if counts.get(contract.MOTOR_VOLTAGE):
        v = np.array([m.data for _, m in data[contract.MOTOR_VOLTAGE]], dtype=float)
        facts.update(peak_voltage=float(np.abs(v).max()), rms_voltage=float(np.sqrt(np.mean(v ** 2))))
        parts.append(f"Motor commands: {len(v)}, peak |V| {np.abs(v).max():.2f} V, "
                     f"RMS {np.sqrt(np.mean(v ** 2)):.2f} V.")
    for topic, name in ((contract.LIMIT_LEFT, "left"), (contract.LIMIT_RIGHT, "right")):
        if counts.get(topic):
            if any(m.data for _, m in data[topic]):
                parts.append(f"The {name} limit switch was pressed.")
    return " ".join(parts), facts
