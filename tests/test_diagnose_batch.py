"""Tests of ipb_sim.diagnose.batch (the folder form of ``ipb diagnose``) on Dask distributed."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ipb_msgs.errors import UsageError
from ipb_sim.diagnose import batch, batch_table, suite

#: Small diagnoses (4 s swings, one effect tried, no term search): the tests are about the orchestration.
SETTINGS = batch.Settings(0.7, ("pendulum_coulomb_friction",), False)
CASES = [suite.Case("swing_a", [{"name": "pendulum_coulomb_friction", "torque": 5e-4}], "swing", 3, duration=4.0),
         suite.Case("swing_b", [], "swing", 4, duration=4.0),
         suite.Case("swing_c", [{"name": "pendulum_coulomb_friction", "torque": 3e-4}], "swing", 5, duration=4.0)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    for case in CASES:
        suite.write_case(case, folder)
    return folder


@pytest.fixture(scope="module")
def rig():
    from ipb_msgs.rig import load_rig
    return load_rig("thesis")


def test_expand_folder_glob_and_file(runs):
    names = [p.name for p in batch.expand([str(runs)])]
    assert names == ["swing_a.mcap", "swing_b.mcap", "swing_c.mcap"]
    assert [p.name for p in batch.expand([str(runs / "swing_[ab].mcap")])] == names[:2]
    assert [p.name for p in batch.expand([str(runs / "swing_c.mcap"), str(runs)])] == ["swing_c.mcap"] + names[:2]


@pytest.mark.parametrize("pattern", ["nothing_*.mcap", "missing.mcap"])
def test_expand_rejects_what_names_no_recording(runs, pattern):
    with pytest.raises(UsageError):
        batch.expand([str(runs / pattern)])


def test_output_names_keep_parents_when_names_repeat(tmp_path):
    paths = [tmp_path / "mon" / "run.mcap", tmp_path / "tue" / "run.mcap"]
    assert batch.output_names(paths) == ["mon__run", "tue__run"]
    assert batch.output_names(paths[:1]) == ["run"]


def test_marker_detects_a_changed_result_or_recording(tmp_path, runs, rig):
    rec = runs / "swing_a.mcap"
    ident = batch._identity(rec, rig, SETTINGS)
    row = batch_table.failed_row("swing_a", "a row of any kind")
    folder = tmp_path / "swing_a"
    batch._save(folder, {batch.RESULT: b'{"a": 1}', "summary.txt": b"x"}, row, ident)
    assert batch.done_row(folder, ident) == row
    assert batch.done_row(folder, batch._identity(rec, rig, batch.Settings(0.6))) is None  # other settings
    (folder / batch.RESULT).write_text('{"a": 2}')  # a result file is not a completed result
    assert batch.done_row(folder, ident) is None
    (folder / batch.MARKER).unlink()
    assert batch.done_row(folder, ident) is None


def test_local_cluster_equals_one_by_one_and_resumes(tmp_path, runs, rig):
    paths = batch.expand([str(runs)])
    lines = []
    rows = batch.run_folder(paths, tmp_path / "out", rig, SETTINGS, workers=2, say=lines.append)
    assert [r["status"] for r in rows] == ["done"] * 3
    for path, row in zip(paths, rows):
        alone = batch.diagnose_file(path, rig, SETTINGS).result
        saved = json.loads((tmp_path / "out" / row["recording"] / batch.RESULT).read_text())
        assert batch.without_timings(saved) == batch.without_timings(json.loads(json.dumps(alone)))
    assert rows[0]["top_finding"] == "pendulum_coulomb_friction"
    assert any(line.startswith("[3/3]") for line in lines)
    table = (tmp_path / "out" / "summary.md").read_text()
    assert all(c.name in table for c in CASES)
    # again: every recording is done and none is diagnosed; a removed marker brings one back
    (tmp_path / "out" / "swing_b" / batch.MARKER).unlink()
    lines.clear()
    again = batch.run_folder(paths, tmp_path / "out", rig, SETTINGS, workers=1, say=lines.append)
    assert [r["status"] for r in again] == ["done before", "done", "done before"]
    assert "2 already done" in lines[0]


def test_bad_recording_costs_only_itself(tmp_path, runs, capsys):
    from ipb_bringup.cli import main as ipb_main
    folder = tmp_path / "runs"
    folder.mkdir()
    (folder / "broken.mcap").write_bytes(b"not a bag" * 50)
    os.symlink(runs / "swing_a.mcap", folder / "swing_a.mcap")
    code = ipb_main(["diagnose", str(folder), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet",
                     "--effects", "pendulum_coulomb_friction", "--no-discover"])
    captured = capsys.readouterr()
    assert code == 2
    assert "1 of 2 recordings could not be diagnosed" in captured.err.strip().splitlines()[-1]
    assert "| swing_a | done |" in captured.out and "| broken | failed:" in captured.out
    assert (tmp_path / "out" / "swing_a" / batch.MARKER).is_file()
    assert not (tmp_path / "out" / "broken" / batch.MARKER).exists()


@pytest.mark.parametrize("argv, words", [
    (["a.mcap", "b.mcap"], "need --out"),
    (["a.mcap", "--out", "o", "--json", "x.json"], "--json is for one recording"),
])
def test_folder_form_usage_errors(tmp_path, capsys, argv, words):
    from ipb_bringup.cli import main as ipb_main
    for name in ("a.mcap", "b.mcap"):
        (tmp_path / name).write_bytes(b"")
    os.chdir(tmp_path)
    assert ipb_main(["diagnose", *argv, "--quiet"]) == 2
    assert words in capsys.readouterr().err


def _dask(*args, log):
    return subprocess.Popen([str(Path(sys.executable).with_name("dask")), *args], stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)


@pytest.fixture
def dask_cluster(tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; its scheduler file."""
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "wb")
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                   "--scheduler-file", str(sched_file), log=log)]
    try:
        for _ in range(200):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        for _ in range(2):
            procs.append(_dask("worker", "--scheduler-file", str(sched_file), "--nthreads", "1", "--no-nanny",
                               "--no-dashboard", "--host", "127.0.0.1", log=log))
        yield json.loads(sched_file.read_text())["address"]
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)
        log.close()


def test_scheduler_with_two_workers_survives_a_killed_worker(tmp_path, runs, rig, dask_cluster):
    from distributed import Client
    with Client(dask_cluster, timeout="30s") as watch:
        watch.wait_for_workers(2, timeout=60)
        paths = batch.expand([str(runs)])
        done = {}
        runner = threading.Thread(target=lambda: done.update(rows=batch.run_folder(
            paths, tmp_path / "out", rig, SETTINGS, scheduler=dask_cluster)))
        runner.start()
        killed = None
        for _ in range(1200):  # a worker busy with a recording is killed (bounded wait: 120 s)
            busy = [w for w, keys in watch.processing().items() if keys]
            if busy:
                pid = watch.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed = busy[0]
                break
            time.sleep(0.1)
        runner.join(timeout=600)
    assert killed is not None and not runner.is_alive()
    assert [r["status"] for r in done["rows"]] == ["done"] * 3
    for row in done["rows"]:
        assert (tmp_path / "out" / row["recording"] / batch.MARKER).is_file()



def test_without_timings_drops_every_seconds_entry():
    value = {"seconds": 1.0, "fit": {"seconds": 2.0, "gain": 0.5, "rows": [{"seconds": 3, "x": 1}]}}
    assert batch.without_timings(value) == {"fit": {"gain": 0.5, "rows": [{"x": 1}]}}
