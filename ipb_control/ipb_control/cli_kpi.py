"""Closed-loop KPIs of a recording: rise and settling time, overshoot, cart excursion, voltage, chatter.

``ipb kpi REC.mcap [--json OUT]`` evaluates the recovery of the pendulum
from its initial deviation (definitions in :mod:`ipb_control.kpi`, after
thesis section 5.2.1.1), checks the thesis's section 2.6.2 targets, and
reports the command's chatter and effort after settling (RMS voltage, total
variation and sign changes per second, copper loss V^2/R_a with R_a from the
recorded law's rig or ``--rig``).
"""
import json

from ipb_msgs.arguments import number
from ipb_msgs.outputs import Outputs


def add_arguments(parser):
    parser.add_argument("bag", help="MCAP recording (ipb bringup --record / ipb record)")
    parser.add_argument("--topic", help="JointState topic (default /ipb/joint_states; "
                                        "/ipb/sim/true_joint_states for the simulator's truth)")
    parser.add_argument("--start", type=number(0),
                        help="start [s after the first sample] (default: the last sample of the held initial state)")
    parser.add_argument("--rig", help="rig (preset or YAML) whose armature resistance gives the copper loss "
                                      "(default: the rig in the recording's law record)")
    parser.add_argument("--json", metavar="OUT", help="also write the KPIs as JSON")


def format_kpis(k):
    """Human-readable lines of :func:`ipb_control.kpi.recovery_kpis` output."""
    def fmt(value, unit, digits=3):
        return "n/a" if value is None else f"{value:.{digits}f} {unit}"
    lines = [f"initial deviation   {k['initial_deviation_deg']:+.3f} deg",
             f"rise time 10-90 %   {fmt(k['rise_time_s'], 's')}",
             f"settling time 5 %   {fmt(k['settling_time_s'], 's')}",
             f"max overshoot       {k['overshoot_deg']:.3f} deg",
             f"peak deviation      {k['peak_deviation_deg']:.3f} deg",
             f"peak cart excursion {k['peak_cart_excursion_m']:.4f} m",
             f"peak voltage        {fmt(k['peak_voltage_v'], 'V', 2)}",
             f"duration            {k['duration_s']:.2f} s"]
    if k.get("effort_window_start_s") is not None:
        lines += [f"after settling (from {k['effort_window_start_s']:.2f} s, {k['window_s']:.2f} s long):",
                  f"  RMS voltage       {k['rms_voltage_v']:.3f} V",
                  f"  total variation   {fmt(k['voltage_tv_per_s'], 'V/s', 1)}",
                  f"  sign changes      {fmt(k['sign_changes_per_s'], '/s', 1)}",
                  f"  copper loss       " + (fmt(k['copper_loss_w'], 'W', 4) if k["copper_loss_w"] is not None
                                             else "n/a (no rig: give --rig)")]
    elif "effort_window_start_s" in k:
        lines.append("chatter after settling: n/a (not settled, or no voltage recorded)")
    if k["fallen"]:
        lines.append("the pendulum FELL (beyond 30 deg)")
    return lines


def main(args):
    from .kpi import kpis_from_bag, meets_targets

    resistance = None
    if args.rig:
        from ipb_msgs.rig import load_rig

        actuator = load_rig(args.rig).actuator or {}
        resistance = actuator.get("resistance")
    with Outputs(inputs=[args.bag] + ([args.rig] if args.rig else []), json=args.json) as outs:
        k = kpis_from_bag(args.bag, args.topic, args.start, resistance)
        ok, reasons = meets_targets(k)
        k["targets_met"], k["target_failures"] = ok, reasons
        if outs.json:
            with open(outs.json, "w") as fh:
                json.dump(k, fh, indent=2)
    print(f"{args.bag}: {k['samples']} samples on {k['topic']}")
    print("\n".join(format_kpis(k)))
    print("thesis targets (section 2.6.2): " + ("met" if ok else "NOT met: " + "; ".join(reasons)))
    return 0
