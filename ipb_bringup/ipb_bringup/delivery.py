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

from ipb_msgs import contract

#: Node names whose ``<name>.stats.json`` files the report reads.
NODES = ("plant", "emulator", "bridge", "recorder")


def stats_path(log_dir, node):
    """Where ``node`` writes its counts in a bringup's log directory."""
    return os.path.join(log_dir, f"{node}.stats.json")


def read_stats(log_dir):
    """``{node: dict}`` of the stats files present (unreadable ones are left out)."""
    out = {}
    for node in NODES:
        try:
            with open(stats_path(log_dir, node)) as f:
                out[node] = json.load(f)
        except (OSError, ValueError):
            continue
    return out


def _lost(label, sent, got):
    if sent is None or got is None:
        return None
    lost = sent - got
    if lost <= 0:
        return f"{label}: all {sent} arrived"
    return f"{label}: {lost} of {sent} lost ({100.0 * lost / sent:.1f} %)"


def _in_interval(stamps, lo, hi):
    """How many distinct stamps lie in [lo, hi] (1 us tolerance)."""
    return len({round(t, 6) for t in stamps if lo - 1e-6 <= t <= hi + 1e-6})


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
        Stamps of the JointStates in the bag [s].  A source counts what it
        published between two stamps (the bridge: from the first command
        on); the bag's JointStates between the same stamps are what arrived.
    """
    facts, parts = {}, []
    plant, emu, bridge = stats.get("plant"), stats.get("emulator"), stats.get("bridge")
    recorded = (stats.get("recorder") or {}).get("topics")
    factor = math.nan
    for source in (plant, emu):
        if source and source.get("realtime_factor") is not None:
            factor = float(source["realtime_factor"])
    if not math.isfinite(factor) and wall_s and sim_s is not None:
        factor = sim_s / wall_s
    if math.isfinite(factor):
        facts["realtime_factor"] = factor
        parts.append(f"Ran at {factor:.2f}x real time" + (
            f" ({sim_s:.2f} s of sample time in {wall_s:.2f} s)." if wall_s and sim_s is not None else "."))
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
        if src and src.get("counted_from_stamp") is not None and recorded_stamps is not None:
            got = _in_interval(recorded_stamps, src["counted_from_stamp"], src["counted_to_stamp"])
            hops.append(_lost(f"{source} -> recorder (JointStates)", src["counted"], got))
            facts["joint_states_lost"] = src["counted"] - got
        elif src:
            sent = src.get("samples_published", src.get("joint_states_published"))
            hops.append(_lost(f"{source} -> recorder (JointStates)", sent,
                              recorded.get(contract.JOINT_STATES, 0)))
        if plant and plant.get("commands_received") is not None:
            # the recorder records the voltage itself; the plant counts what reached it
            hops.append(f"commands recorded {recorded.get(contract.MOTOR_VOLTAGE, 0)}, "
                        f"reached the plant {plant['commands_received']}")
        facts["recorded"] = recorded
        hops = [h for h in hops if h]
        if hops:
            parts.append("Delivery: " + "; ".join(hops) + ".")
    return " ".join(parts), facts
