"""Term discovery (issue 14): library, sparse fit on closed-form data, words, and the whole CLI path."""
import argparse
import json

import numpy as np
import pytest

from ipb_sim.diagnose.discover import force_estimate, library, sparse_fit, words
from ipb_sim.expression import ExpressionError


def _fake_estimate(seed=0, n=6000, dt=0.002):
    """A ForceEstimate-like object with smooth swinging states and no nominal features in the target."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    th = 0.9 * np.exp(-t / 20) * np.sin(4.8 * t) + 0.05 * np.sin(0.7 * t)
    thd = np.gradient(th, dt)
    thdd = np.gradient(thd, dt)
    x = 0.05 * np.sin(0.9 * t) + 0.02 * np.sin(2.3 * t + 1)
    xd = np.gradient(x, dt)
    xdd = np.gradient(xd, dt)
    u = 3 * np.sign(np.sin(0.5 * t))
    states = np.column_stack([x, th, xd, thd, xdd, thdd])
    win = force_estimate.window_samples(dt)
    sigma = np.full(n, 1e-4)
    valid = np.ones(n, dtype=bool)
    valid[:win] = valid[-win:] = False
    est = force_estimate.ForceEstimate(t, np.zeros(n), np.zeros(n), sigma * 100, sigma, states, u, valid, 0, win,
                                       np.column_stack([xdd, thdd]), states[:, :4].copy(),
                                       force_estimate.smooth(u, win))
    return est, rng


@pytest.mark.parametrize("expression,coef", [("theta", -0.02), ("cos(theta)*theta_dot", -0.003),
                                              ("cos(theta)*tanh(theta_dot/0.01)", -4e-4)])
def test_stlsq_picks_the_hidden_pivot_term(expression, coef):
    est, rng = _fake_estimate()
    s = est.states
    f = library.LibraryTerm("pivot", expression, "", "", "").function()
    est.tau = force_estimate.smooth(coef * f(s[:, 0], s[:, 1], s[:, 2], s[:, 3], est.u), est.window) \
        + rng.normal(0, 1e-4, s.shape[0])
    # Plus nominal features the projection must remove (an inertia and a viscous-friction error).
    est.tau += 1e-3 * s[:, 5] - 2e-4 * s[:, 3]
    sel = sparse_fit.fit(est, "pivot", np.arange(4000))
    assert sel.support[0] == expression
    assert sel.coef[expression] == pytest.approx(coef, rel=0.1)
    assert [p[0].expression for p in sel.proposals()][0] == expression


def test_pure_noise_proposes_nothing():
    est, rng = _fake_estimate(seed=3)
    est.tau = rng.normal(0, 1e-4, est.t.size)
    est.tau = force_estimate.smooth(est.tau, est.window) * 10
    sel = sparse_fit.fit(est, "pivot", np.arange(4000))
    assert sel.proposals() == []


def test_acceleration_kernel_reproduces_the_filter():
    dt, win = 0.002, force_estimate.window_samples(0.002)
    t = np.arange(2000) * dt
    x = np.sin(3 * t) + 0.3 * np.sin(11 * t)
    from scipy.signal import savgol_filter
    acc_sg = savgol_filter(x, win, 3, deriv=2, delta=dt)
    acc_true = -9 * np.sin(3 * t) - 0.3 * 121 * np.sin(11 * t)
    mid = slice(win, -win)
    assert np.allclose(force_estimate.smooth(acc_true, win)[mid], acc_sg[mid], atol=2e-3 * np.ptp(acc_true))
    assert force_estimate.acceleration_kernel(win).sum() == pytest.approx(1.0)


def test_library_is_extensible_and_checked():
    term = library.LibraryTerm("pivot", "sin(2*theta)", "double_angle", "a torque periodic twice per turn",
                               "N m", sign=1)
    try:
        library.add(term)
        assert term in library.terms("pivot")
        with pytest.raises(library.LibraryError):
            library.add(term)
    finally:
        library.remove(term)
    assert term not in library.terms()
    with pytest.raises(ExpressionError):
        library.add(library.LibraryTerm("cart", "x.__class__", "bad", "", ""))
    with pytest.raises(library.LibraryError):
        library.add(library.LibraryTerm("wheel", "x", "bad", "", ""))


def test_words_follow_the_sign():
    spring = library.terms("pivot")[0]
    assert spring.expression == "theta"
    text = words.describe(spring, -6.1e-3, 3e-4, 0.4)
    assert text.startswith("A restoring torque proportional to the pendulum angle, k = 0.0061 ± 0.0003 N m/rad")
    assert "encoder cable" in text and "40 %" in text
    assert "opposite sign" in words.describe(spring, 6.1e-3, 3e-4, 0.4)
    assert "plots" in words.nothing_passed([], [])


@pytest.mark.parametrize("tried,unstable,has,lacks", [
    (["theta**3"], [("theta**3", 1.1e-3, 8.1e-4)], ["theta**3 predicts the held-out part", "0.0011", "0.00081"],
     ["did not pass the held-out test", "no term of the library"]),
    (["theta**3", "theta"], [("theta**3", 1.1e-3, 8.1e-4)], ["candidates (theta) did not pass", "not constant"], []),
    (["x", "x"], [], ["candidates (x) did not pass"], ["not constant"]),
    (["x"], [("x", -1.0, None)], ["-1 on the fit part, no value (the refit failed) on the held-out"], []),
])
def test_words_name_a_term_whose_coefficient_is_not_constant(tried, unstable, has, lacks):
    text = words.nothing_passed(tried, [], unstable)
    assert all(h in text for h in has) and not any(x in text for x in lacks)


@pytest.mark.slow
def test_cli_discovers_a_pivot_spring_and_the_rig_simulates(tmp_path, capsys):
    from ipb_control import cli_diagnose as cli, cli_simulate
    from ipb_sim.diagnose import suite
    from ipb_msgs.rig import load_rig
    case = suite.Case("spring", [{"name": "term", "on": "pivot", "expression": "theta", "coefficient": -0.02}],
                      "steps_swing", 7, duration=16.0)
    suite.write_case(case, tmp_path)
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    out = tmp_path / "out.json"
    args = parser.parse_args([str(tmp_path / "spring.mcap"), "--json", str(out), "--report", str(tmp_path / "rep"),
                              "--effects", "pendulum_coulomb_friction", "--discover", "--quiet"])
    assert cli.main(args) == 0
    assert "outside the catalogue" in capsys.readouterr().out
    res = json.loads(out.read_text())
    (d,) = res["discovered"]
    assert d["family"] == "pivot_spring" and d["on"] == "pivot"
    assert d["coefficient"] == pytest.approx(-0.02, rel=0.25)
    assert res["fit"]["discovery"]["ran"] and "restoring torque" in res["fit"]["verdict"]
    html = (tmp_path / "rep" / "index.html").read_text()
    assert "term search" in html and html.count("data:image/png;base64,") == 6
    improved = load_rig(str(tmp_path / "rep" / "improved.yaml"))
    assert improved.effects[-1]["name"] == "term" and improved.effects[-1]["expression"] == "theta"
    sim = argparse.ArgumentParser()
    cli_simulate.add_arguments(sim)
    assert cli_simulate.main(sim.parse_args(["--rig", str(tmp_path / "rep" / "improved.yaml"), "--input",
                                             str(tmp_path / "spring.mcap"), "--out", str(tmp_path / "sim.mcap")])) == 0
    assert (tmp_path / "sim.mcap").stat().st_size > 0


@pytest.mark.parametrize("findings,discovered,ran,expect", [
    ([], [{"summary": "A spring."}], True, "outside the catalogue: A spring."),
    ([{"summary": "Friction."}], [{"summary": "A spring."}], True, "cat; outside the catalogue: A spring."),
    ([], [], True, "cat; term search: nothing passed"),
    ([], [], False, "cat"),
])
def test_attach_extends_the_verdict(findings, discovered, ran, expect):
    from ipb_sim.diagnose.discover import Discovery, attach
    disc = Discovery(ran, "requested", None, discovered=discovered, text="nothing passed" if not discovered
                     else "A spring.")
    result = {"findings": findings, "fit": {"verdict": "cat"}}
    attach(result, disc)
    assert result["fit"]["verdict"] == expect
    assert result["discovered"] == discovered and result["fit"]["discovery"]["ran"] == ran


def _prune_by_lstsq(X, y, support, max_vif=sparse_fit.MAX_VIF):
    """The pruning rule written out on the samples (what the Gram-matrix version must reproduce)."""
    supp = list(support)
    while len(supp) >= 2:
        vif = np.diag(np.linalg.inv(np.corrcoef(X[:, supp].T)))
        high = [j for j in range(len(supp)) if vif[j] > max_vif]
        if not high:
            break
        rss = []
        for j in high:
            keep = [k for i, k in enumerate(supp) if i != j]
            c = np.linalg.lstsq(X[:, keep], y, rcond=None)[0]
            rss.append(float(np.sum((y - X[:, keep] @ c) ** 2)))
        del supp[high[int(np.argmin(rss))]]
    return tuple(supp)


@pytest.mark.parametrize("seed", range(4))
def test_collinear_pruning_on_the_gram_matrix_matches_the_sample_rule(seed):
    rng = np.random.default_rng(seed)
    th = rng.uniform(-0.4, 0.4, 3000)
    X = np.column_stack([th, th ** 3 * 10, np.sin(th), rng.normal(size=3000), th + 0.01 * rng.normal(size=3000)])
    y = -0.02 * th + 0.1 * X[:, 3] + rng.normal(0, 1e-3, 3000)
    support = (0, 1, 2, 3, 4)
    assert sparse_fit.prune_collinear(X, y, support) == _prune_by_lstsq(X, y, support)
    assert len(sparse_fit.prune_collinear(X, y, support)) < len(support)


@pytest.mark.slow
def test_the_search_goes_on_after_the_first_term(monkeypatch):
    """Two hidden terms, one candidate fitted alone: the second is found stepwise, on top of the first."""
    from ipb_sim.diagnose import discover, suite
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    monkeypatch.setattr(discover, "MAX_TRIALS", 1)
    case = suite.Case("two_terms", [{"name": "term", "on": "pivot", "expression": "theta", "coefficient": -0.02},
                                    {"name": "term", "on": "cart", "expression": "x", "coefficient": -8.0}],
                      "steps_swing", 7, duration=12.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    res = diagnose(uniform_recording(stamps, q, t_u, u, name="two_terms"), load_rig("thesis"),
                   effects=["pendulum_coulomb_friction"], discover=True).result
    found = {d["family"]: d["coefficient"] for d in res["discovered"]}
    assert found == {"cart_spring": pytest.approx(-8.0, rel=0.1), "pivot_spring": pytest.approx(-0.02, rel=0.1)}
    stages = {(t["expression"], t["stage"]) for t in res["fit"]["discovery"]["tried"] if t["finding"]}
    assert ("theta", "stepwise") in stages
