"""Tests of ipb_sim.diagnose.guards: the could-not-fit verdict and zero-size effects."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from ipb_sim.diagnose import guards
from ipb_sim.diagnose.model import FreeParam

NOISE = np.array([1e-6, 1.8e-4])


class _Model:
    def __init__(self, free, terms=()):
        self.free = free
        self.terms = list(terms)

    def signals(self):
        return (0, 1)

    def term_index(self, name):
        return [t.name for t in self.terms].index(name)


def _score(resid_rms, values=None, free=None, n=1000, cut=700):
    rng = np.random.default_rng(0)
    r = rng.normal(0.0, 1.0, (n, 2)) * np.asarray(resid_rms)
    free = free or {"pendulum.viscous_friction": FreeParam("pendulum.viscous_friction", "N m s/rad",
                                                           ("param", 0), 8e-4, 2e-4, 0.0)}
    values = values or {k: p.nominal for k, p in free.items()}
    return SimpleNamespace(model=_Model(free), values=values, stderr={k: 1e-5 for k in free},
                           train_residual=r[:cut], holdout_residual=r)


def _motion(n=1000):
    t = np.linspace(0, 10, n)
    return np.stack([0.05 * np.sin(t), math.pi + 0.02 * np.sin(3 * t)], axis=1)


def test_a_refit_at_the_noise_level_passes():
    assert guards.refit_failure(_score(NOISE * 1.1), NOISE, 700, _motion()) is None


def test_a_strong_effect_is_not_a_failed_refit():
    # 450x the noise but 1 % of the motion: what the search is for.
    assert guards.refit_failure(_score([450 * NOISE[0], NOISE[1]]), NOISE, 700, _motion()) is None


@pytest.mark.parametrize("signal, words", [(0, "x residual"), (1, "theta residual")])
def test_a_refit_that_misses_the_motion_fails_naming_the_signal(signal, words):
    rms = NOISE.copy()
    rms[signal] = 3 * np.std(_motion()[:, signal])  # more than the motion itself, > 100x the noise
    why = guards.refit_failure(_score(rms), NOISE, 700, _motion())
    assert why and words in why and "encoder noise" in why


def test_a_parameter_on_its_bound_fails_naming_it():
    score = _score(NOISE, values={"pendulum.viscous_friction": 0.0})
    why = guards.refit_failure(score, NOISE, 700, _motion())
    assert "pendulum.viscous_friction sits on its lower bound" in why
    text = guards.failed_verdict(why)
    assert text.startswith("the nominal model could not be fitted") and "no effect is reported" in text


def test_an_effect_fitted_to_zero_is_at_its_lower_bound():
    free = {"cart_coulomb_friction.force": FreeParam("cart_coulomb_friction.force", "N", ("param", 0),
                                                     0.0, 0.01, 0.0)}
    term = SimpleNamespace(name="cart_coulomb_friction", param_names=("force",))
    score = SimpleNamespace(model=_Model(free, [term]), values={"cart_coulomb_friction.force": 0.0},
                            stderr={"cart_coulomb_friction.force": 0.0035})
    assert guards.params_at_lower_bound(score, ["cart_coulomb_friction"]) == ["cart_coulomb_friction.force"]
    score.values["cart_coulomb_friction.force"] = 0.02
    assert guards.params_at_lower_bound(score, ["cart_coulomb_friction"]) == []
