"""``ipb bag info`` / ``ipb bag play``'s message counts: MCAP summary against decoding every message.

Usage::

    python benchmarks/bag_info_counts.py [--samples 50000] [--repeats 3]

Writes a bag of ``--samples`` contract JointStates (500 Hz) plus a voltage every fifth sample
with :class:`ipb_msgs.bag.BagWriter`, then times (best of ``--repeats``, this machine, same run)
:func:`ipb_msgs.bag.topics` (the summary's statistics) against counting by decoding every
message (what ``topics()`` did before), and reports the ratio.
"""
import argparse
import os
import tempfile
import time

from ipb_msgs import bag, contract


def best(f, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=50000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "counts.mcap")
        with bag.BagWriter(path) as w:
            for k in range(args.samples):
                w.write_joint_state(contract.JOINT_STATES, k * 0.002, [0.001 * k, 3.1])
                if k % 5 == 0:
                    w.write_float64(contract.MOTOR_VOLTAGE, k * 0.002, 0.1)
        summary = best(lambda: bag.topics(path), args.repeats)
        decoded = best(lambda: sum(1 for _ in bag._iter_decoded(path)), args.repeats)
        n = sum(bag.topics(path).values())
        print(f"{n} messages, {os.path.getsize(path) / 1e6:.1f} MB: summary {summary * 1e3:.2f} ms, "
              f"decoding every message {decoded:.2f} s, ratio {decoded / summary:.0f}x")


if __name__ == "__main__":
    main()
