"""The bad-input probe table (benchmarks/bad_input_probes.py), run in-process through the one handler.

Each probe must give exit 2 and exactly one ``ipb <tool>: error:`` line on
stderr (file-descriptor level: an FFmpeg line would count), or, for a
recording with a few NaN samples, exit 0 with one warning and no NaN in
the output; ``recover X X`` must leave X untouched.
"""
import importlib.util
from pathlib import Path

import pytest

from ipb_bringup.cli import main as ipb_main

_SPEC = importlib.util.spec_from_file_location(
    "bad_input_probes", Path(__file__).resolve().parents[1] / "benchmarks" / "bad_input_probes.py")
probes = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(probes)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("probes")
    (folder / "suite").mkdir()
    return probes.make_inputs(folder)


@pytest.mark.parametrize("name, argv, expect", probes.PROBES, ids=[p[0] for p in probes.PROBES])
def test_probe_is_kept(inputs, capfd, monkeypatch, name, argv, expect):
    monkeypatch.chdir(inputs["dir"])
    args = [a.format(**inputs) for a in argv]
    watched = Path(args[2]) if args[:2] == ["bag", "recover"] and args[2] == args[3] else None
    before = watched.read_bytes() if watched else None
    code = ipb_main(args)
    out, err = capfd.readouterr()
    kept, why = probes.judge(expect, code, err, out, before, watched.read_bytes() if watched else None)
    assert kept, f"{why}: exit {code}\nstderr: {err}\nstdout: {out[-500:]}"
