"""Where a run's samples and commands went: the delivery part of ``ipb bringup``'s summary (pure).

Each node of a bringup graph writes its own counts as JSON when it stops
(``stats_file`` parameter: the plant, the firmware emulator, the DAQ
bridge, the recorder).  :func:`delivery_report` puts them side by side, so
a loss is counted and placed ("bridge -> recorder: 120 of 5000 JointStates
lost") instead of being discovered later in the bag (issue 11: 27 % of the
frames the bridge published never reached the bag, and nothing said so).
"""
import json
import math
import os

import numpy as np

from ipb_msgs import contract
from ipb_msgs.stamps import stamps_path

#: Node names whose ``<name>.stats.json`` files the report reads.
NODES = ("plant", "emulator", "bridge", "recorder")


def stats_path(log_dir, node):
    """Where ``node`` writes its counts in a bringup's log directory."""
    return os.path.join(log_dir, f"{node}.stats.json")


def compare_stamps(sent, recorded):
    """``dict`` of what the recorder missed of ``sent`` (stamps [s], 1 us resolution).

    Samples published before the recorder's first one are ``before_recording`` (it had not
    subscribed yet); after it, each missing stamp is ``lost`` and runs of them are gaps.
    Stamps published twice count once in ``sent`` and are counted in ``duplicate_stamps``.
    """
    raw = np.round(np.asarray(sent, dtype=float) * 1e6).astype(np.int64)
    sent = np.unique(raw)
    duplicates = int(len(raw) - len(sent))
    got = np.unique(np.round(np.asarray(recorded, dtype=float) * 1e6).astype(np.int64))
    if not len(sent):
        return {"sent": 0, "before_recording": 0, "lost": 0, "gaps": 0, "longest_gap_s": 0.0,
                "duplicate_stamps": 0}
    first = got[0] if len(got) else sent[-1] + 1
    before = int(np.sum(sent < first))
    after = sent[sent >= first]
    missing = ~np.isin(after, got)
    # a gap: a run of consecutive missing samples
    starts = np.flatnonzero(missing & ~np.concatenate([[False], missing[:-1]]))
    ends = np.flatnonzero(missing & ~np.concatenate([missing[1:], [False]]))
    spans = [(after[e] - after[s]) * 1e-6 for s, e in zip(starts, ends)]
    where = [after[s] * 1e-6 - after[0] * 1e-6 for s in starts]
    longest = int(np.argmax([e - s for s, e in zip(starts, ends)])) if len(starts) else None
    return {"sent": int(len(sent)), "duplicate_stamps": duplicates, "before_recording": before,
            "lost": int(missing.sum()),
            "gaps": int(len(starts)), "longest_gap_s": float(max(spans)) if spans else 0.0,
            "longest_gap_at_s": float(where[longest]) if longest is not None else None}


def read_stats(log_dir):
    """``{node: dict}`` of the stats files present (unreadable ones are left out)."""
    out = {}
    for node in NODES:
        try:
            with open(stats_path(log_dir, node)) as f:
                out[node] = json.load(f)
        except (OSError, ValueError):
            continue
        try:
            out[node]["stamps"] = np.fromfile(stamps_path(stats_path(log_dir, node)), dtype=np.float64)
        except (OSError, ValueError):
            pass
    return out


def _lost(label, sent, got):
    if sent is None or got is None:
        return None
    lost = sent - got
    if lost <= 0:
        return f"{label}: all {sent} arrived"
    return f"{label}: {lost} of {sent} lost ({100.0 * lost / sent:.1f} %)"


def delivery_report(stats, wall_s=None, sim_s=None, recorded_stamps=None):
    """``(text, facts)``: the run's speed and every counted loss, in one paragraph.

    Parameters
    ----------
    stats : dict
        :func:`read_stats` of the run.
    wall_s, sim_s : float, optional
        Wall time the run took and the sample time it covered [s], as the
        bringup's own monitor saw them (used when the plant reports nothing).
    recorded_stamps : sequence of float, optional
        Stamps of the JointStates in the bag [s], compared with the stamps
        the source (plant or bridge) wrote of every JointState it published.
    """
    facts, parts = {}, []
    plant, emu, bridge = stats.get("plant"), stats.get("emulator"), stats.get("bridge")
    recorded = (stats.get("recorder") or {}).get("topics")
    factor, basis = math.nan, ""
    for name, source in (("plant's sim clock", plant), ("emulated firmware clock", emu)):
        if source and source.get("realtime_factor") is not None:
            factor, basis = float(source["realtime_factor"]), f" (the {name})"
    if not math.isfinite(factor) and wall_s and sim_s is not None:
        factor, basis = sim_s / wall_s, f" ({sim_s:.2f} s of sample time in {wall_s:.2f} s)"
    if math.isfinite(factor):
        facts["realtime_factor"] = factor
        parts.append(f"Ran at {factor:.2f}x real time{basis}.")
    if plant:
        facts["plant"] = plant
        parts.append(f"Plant: {plant.get('samples_published')} samples published, "
                     f"{plant.get('late_samples', 0)} left late, clock slipped "
                     f"{plant.get('slips', 0)} times ({plant.get('slipped_wall_s', 0.0):.2f} s); "
                     f"{plant.get('commands_received')} commands received, "
                     f"{plant.get('stale_command_samples', 0)} samples got 0 V for a command older "
                     f"than the timeout" + (f", {plant['lockstep_timeouts']} lockstep samples unanswered"
                                             if plant.get("lockstep_timeouts") else "") + ".")
    if emu:
        facts["emulator"] = emu
        parts.append(f"Emulator: {emu.get('sent')} frames sent ({emu.get('slips', 0)} stalls, "
                     f"{emu.get('slipped_s', 0.0):.2f} s slipped, none skipped), "
                     f"{emu.get('commands')} commands received, {emu.get('dropped_bytes', 0)} bytes "
                     f"it could not write.")
    if bridge:
        facts["bridge"] = bridge
        link = None
        if emu and emu.get("sent") is not None:
            outside = emu["sent"] - bridge.get("frames_ok", 0) - bridge.get("frames_lost", 0)
            link = (f"serial link: {bridge.get('frames_lost', 0)} frames lost in the sequence, "
                    f"{max(0, outside)} sent while the bridge had the port closed (before it "
                    f"opened it or after it stopped)")
        parts.append(f"Bridge: {bridge.get('joint_states_published')} JointStates published "
                     f"({bridge.get('frames_lost', 0)} frames missing in the sequence), "
                     f"{bridge.get('commands_received')} commands received, "
                     f"firmware watchdog tripped while commanding in "
                     f"{bridge.get('watchdog_trips_while_commanding', 0)} reports"
                     + (f"; {link}" if link else "") + ".")
    if recorded is not None:
        source, src = ("plant", plant) if plant else ("bridge", bridge) if bridge else (None, None)
        hops = []
        if src and src.get("stamps") is not None and recorded_stamps is not None:
            c = compare_stamps(src["stamps"], recorded_stamps)
            facts["joint_states"] = c
            text = (f"{source} -> recorder (JointStates): {c['lost']} of "
                    f"{c['sent'] - c['before_recording']} lost")
            if c["lost"]:
                text += (f" in {c['gaps']} gaps (longest {c['longest_gap_s'] * 1e3:.0f} ms, "
                         f"{c['longest_gap_at_s']:.3f} s after the first recorded one)")
            if c["before_recording"]:
                text += f", {c['before_recording']} published before the recorder subscribed"
            if c["duplicate_stamps"]:  # the bag cannot tell these apart: not counted above
                text += f", {c['duplicate_stamps']} published with a stamp an earlier one had"
            hops.append(text)
        elif src:
            sent = src.get("samples_published", src.get("joint_states_published"))
            hops.append(_lost(f"{source} -> recorder (JointStates)", sent,
                              recorded.get(contract.JOINT_STATES, 0)))
        if plant and plant.get("commands_received") is not None:
            # the recorder records the voltage itself; the plant counts what reached it
            hops.append(f"commands recorded {recorded.get(contract.MOTOR_VOLTAGE, 0)}, taken by the "
                        f"plant {plant['commands_received']} (its queue holds one: a newer command "
                        f"replaces one not yet taken)")
        facts["recorded"] = recorded
        hops = [h for h in hops if h]
        if hops:
            parts.append("Delivery: " + "; ".join(hops) + ".")
    return " ".join(parts), facts
