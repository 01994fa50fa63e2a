"""Issue 23: are the identification's residuals correlated (would the 95 % intervals need widening)?

    python benchmarks/bench_identify_residuals.py /tmp/steps   # the --steps-cache of bench_day_one.py

For each cached draw, the fit of ``ipb_sim.identify.fit.MotorFit`` on the
same fitted steps as ``identify`` (two of every three), then per signal the
autocorrelation of the residual at the fit's stride, within each step (mean
removed), averaged over the steps, and the Bartlett (Newey-West) variance
factor ``1 + 2 sum_k (1 - k/(K+1)) rho_k`` with K = 10 lags: the factor by
which correlated residuals would inflate the variance of a mean; 1 for white
residuals.
"""
import argparse
import glob
import os
import pickle

import numpy as np

from ipb_msgs.rig import load_rig
from ipb_sim.identify.fit import MotorFit

LAGS = 10


def autocorrelation(residual, bounds, stride, lags=LAGS):
    """Mean over steps of the autocorrelation at lags 1..``lags`` of ``residual`` (1-D) sampled at ``stride``."""
    out = []
    for a, e in zip(bounds[:-1], bounds[1:]):
        y = residual[a:e:stride]
        y = y - y.mean()
        if y.size > 2 * lags:
            out.append([np.sum(y[:-k] * y[k:]) / np.sum(y * y) for k in range(1, lags + 1)])
    return np.mean(out, axis=0)


def bartlett_factor(rho):
    """Variance inflation ``1 + 2 sum (1 - k/(K+1)) rho_k`` of autocorrelations ``rho`` (lags 1..K)."""
    k = np.arange(1, rho.size + 1)
    return float(1 + 2 * np.sum((1 - k / (rho.size + 1)) * rho))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cache", help="the --steps-cache directory of bench_day_one.py")
    args = ap.parse_args()
    rig = load_rig("upgraded")
    factors = {"x": [], "theta": []}
    lag1 = {"x": [], "theta": []}
    for path in sorted(glob.glob(os.path.join(args.cache, "identify_*.pkl"))):
        with open(path, "rb") as f:
            steps = pickle.load(f)[0]
        est = MotorFit(rig).fit([s for k, s in enumerate(steps) if k % 3 != 2])
        for ch, name in ((0, "x"), (1, "theta")):
            rho = autocorrelation(est.fit_.residual[:, ch], est.bounds_, est.stride)
            factors[name].append(bartlett_factor(rho))
            lag1[name].append(rho[0])
        print(os.path.basename(path), {n: f"lag-1 {lag1[n][-1]:+.3f}, factor {factors[n][-1]:.2f}" for n in factors},
              flush=True)
    for n in factors:
        print(f"{n}: lag-1 autocorrelation {min(lag1[n]):+.3f} .. {max(lag1[n]):+.3f}, Bartlett factor "
              f"{min(factors[n]):.2f} .. {max(factors[n]):.2f} (median {np.median(factors[n]):.2f}) over {len(lag1[n])} draws")


if __name__ == "__main__":
    main()
