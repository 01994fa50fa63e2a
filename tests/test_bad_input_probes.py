"""The bad-input probe table (benchmarks/bad_input_probes.py), run in-process through the one handler.

Each probe must give exit 2 and exactly one ``ipb <tool>: error:`` line on
stderr (file-descriptor level: an FFmpeg line would count) and change no
file of the probe folder (no input touched, no output left behind), or, for
a recording with a few NaN samples, exit 0 with one warning and no NaN in
the output.  The probes that could hang or take the machine's memory when
broken (FIFOs, stamp jumps) and the SIGINT probes run as subprocesses with
a time and memory limit.
"""
import importlib.util
from pathlib import Path

import pytest

from ipb_bringup.cli import main as ipb_main

_SPEC = importlib.util.spec_from_file_location(
    "bad_input_probes", Path(__file__).resolve().parents[1] / "benchmarks" / "bad_input_probes.py")
probes = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(probes)

#: Of each issue 21 class block every 6th case runs in the default suite, the rest with the slow ones.
_SAMPLED = {id(p) for block in (probes.PROBES_TRACEBACKS, probes.PROBES_OUTPUT_IS_INPUT, probes.PROBES_LEFT_BEHIND,
                                probes.PROBES_EXIT0, probes.PROBES_MULTILINE) for p in block[::6]}
IN_PROCESS = [pytest.param(*p, id=p[0], marks=() if p not in probes.PROBES_21 or id(p) in _SAMPLED
                           else pytest.mark.slow)
              for p in probes.PROBES if p not in probes.PROBES_HANGS]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("probes")
    (folder / "suite").mkdir()
    return probes.make_inputs(folder)


@pytest.mark.parametrize("name, argv, expect", IN_PROCESS)
def test_probe_is_kept(inputs, capfd, monkeypatch, name, argv, expect):
    monkeypatch.chdir(inputs["dir"])
    args = [a.format(**inputs) for a in argv]
    before = probes.snapshot(inputs["dir"])
    code = ipb_main(args)
    out, err = capfd.readouterr()
    kept, why = probes.judge(expect, code, err, out, before, probes.snapshot(inputs["dir"]), inputs)
    assert kept, f"{why}: exit {code}\nstderr: {err[-2000:]}\nstdout: {out[-500:]}"


@pytest.mark.parametrize("name, argv, expect", probes.PROBES_HANGS, ids=[p[0] for p in probes.PROBES_HANGS])
def test_hang_probe_is_kept(inputs, name, argv, expect):
    kept, why, code, first, _ = probes.run_probe(argv, expect, inputs, timeout=120.0)
    assert kept, f"{why}: exit {code}: {first}"


@pytest.mark.slow
@pytest.mark.parametrize("name, argv, delay", probes.SIGINT_PROBES, ids=[p[0] for p in probes.SIGINT_PROBES])
def test_sigint_probe_is_kept(inputs, name, argv, delay):
    kept, why, code, first, _ = probes.run_sigint_probe(argv, delay, inputs)
    assert kept, f"{why}: exit {code}: {first}"
