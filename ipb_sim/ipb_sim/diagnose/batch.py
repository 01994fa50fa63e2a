"""Many recordings, one command: ``ipb diagnose runs/*.mcap --out DIR`` on Dask distributed.

Each recording is diagnosed as ``ipb diagnose REC`` would (:func:`diagnose_file`),
as one job on a worker (:mod:`.cluster`), and its outputs land in
``DIR/NAME/``: ``diagnosis.json``, ``summary.txt`` (the terminal summary),
``improved.yaml`` and the HTML report (``index.html`` and its plots).  The
worker returns the files' bytes and this process writes them, so workers on
other machines need no shared disk (a recording travels to them as bytes;
on the embedded cluster, as its path).

Resumption: ``DIR/NAME/complete.json`` is written last, after every other
file, and names the recording (size and modification time), the settings and
the SHA-256 of ``diagnosis.json``.  A recording whose marker matches all of
these is skipped; an interrupted one (no marker, or a partial result) is run again.
"""
import glob
import hashlib
import json
import os
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from ipb_msgs.errors import UsageError

from . import batch_table
from .cluster import JobFailed, describe, each_result, open_client
from .numbers import json_text

MARKER = "complete.json"
RESULT = "diagnosis.json"
_GLOB_CHARS = set("*?[")


@dataclass(frozen=True)
class Settings:
    """What a diagnosis depends on besides the recording and the rig (``ipb diagnose``'s options)."""

    fit_fraction: float = 0.7
    effects: tuple = None
    discover: bool = None
    whole: bool = False


def settings_of(args):
    """The :class:`Settings` of parsed ``ipb diagnose`` arguments."""
    return Settings(args.fit_fraction, tuple(args.effects) if args.effects else None, args.discover,
                    bool(getattr(args, "whole", False)))


def without_timings(value):
    """A result (dict/list tree) without its ``seconds`` entries: what must be equal run to run."""
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def _is_rosbag2_dir(path):
    return path.is_dir() and (path / "metadata.yaml").is_file()


def expand(patterns):
    """The recordings named by ``patterns``: files, rosbag2 folders, folders of them, or globs.

    A folder that is not itself a rosbag2 bag stands for its ``*.mcap`` files and its
    rosbag2 sub-folders.  Sorted within each pattern, each recording once.
    """
    found = []
    for pattern in patterns:
        if _GLOB_CHARS & set(pattern) and not Path(pattern).exists():
            hits = sorted(Path(p) for p in glob.glob(pattern))
            if not hits:
                raise UsageError(f"{pattern}: no recording matches")
        else:
            hits = [Path(pattern)]
        for path in hits:
            if path.is_dir() and not _is_rosbag2_dir(path):
                inside = sorted(p for p in path.iterdir() if (p.suffix == ".mcap" and p.is_file())
                                or _is_rosbag2_dir(p))
                if not inside:
                    raise UsageError(f"{path}: no .mcap recording or rosbag2 folder inside")
                found += inside
            elif path.exists():
                found.append(path)
            else:
                raise UsageError(f"{path}: no such recording")
    return list(dict.fromkeys(p.resolve() for p in found))


def output_names(paths):
    """One folder name per recording: its name without ``.mcap``, with its parents when names repeat."""
    stems = [p.stem if p.suffix == ".mcap" else p.name for p in paths]
    if len(set(stems)) == len(stems):
        return stems
    common = Path(os.path.commonpath([str(p.parent) for p in paths]))
    return ["__".join(p.relative_to(common).with_suffix("").parts) for p in paths]


def diagnose_file(path, rig, settings, say=None, replay=None):
    """The :class:`~.pipeline.Diagnosis` of the recording at ``path``: what ``ipb diagnose PATH`` runs.

    ``replay``: the closed-loop replay of :func:`.pipeline.diagnose` (``ipb diagnose`` passes
    ``ipb_control``'s).
    """
    from .data import load_bag_recording
    from .pipeline import diagnose
    needs_input = rig.actuator is not None and not rig.cart_fixed
    rec = load_bag_recording(path, needs_input=needs_input)
    return diagnose(rec, rig, progress=say, fit_fraction=settings.fit_fraction,
                    effects=list(settings.effects) if settings.effects else None, discover=settings.discover,
                    replay=replay, whole=settings.whole)


def pack(path):
    """``{relative name: bytes}`` of a recording (one file, or a rosbag2 folder's files)."""
    path = Path(path)
    if path.is_file():
        return {path.name: path.read_bytes()}
    return {f"{path.name}/{p.relative_to(path)}": p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def _unpack(packed, folder):
    for rel, data in packed.items():
        target = Path(folder) / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return Path(folder) / next(iter(packed)).split("/")[0]


def diagnose_job(job):
    """Run on a worker: ``{"files": {name: bytes}, "row": summary row}`` of one recording.

    ``job`` is ``(name, source, rig, settings, replay)``; ``source`` is a path or :func:`pack`'s
    dict, ``replay`` a module-level function (a worker imports it) or None.  Bad input (an unreadable bag) is a failed row, not an exception: it is not retried.
    """
    from ipb_msgs.errors import IpbError
    name, source, rig, settings, replay = job
    with tempfile.TemporaryDirectory(prefix="ipb-diagnose-") as tmp:
        path = source if isinstance(source, str) else _unpack(source, Path(tmp) / "rec")
        t0, cpu0 = time.monotonic(), time.process_time()
        try:
            diag = diagnose_file(path, rig, settings, replay=replay)
        except IpbError as exc:
            reason = str(exc).strip().splitlines()[0].replace(str(path), Path(path).name)
            return {"files": {}, "row": batch_table.failed_row(name, reason, time.monotonic() - t0)}
        files = outputs(diag, Path(tmp) / "out")
        row = batch_table.row_of(name, diag.result)
        # where and at what cost, for throughput measures (benchmarks/diagnose_folder_throughput.py)
        row["cpu_seconds"], row["worker"] = time.process_time() - cpu0, _worker_address()
        return {"files": files, "row": row}


def _worker_address():
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):  # not on a Dask worker
        return None


def outputs(diag, folder):
    """``{file name: bytes}`` of one recording's results, made in the scratch ``folder``."""
    from .summary import summary_lines
    from .report import write_report
    folder = Path(folder)
    folder.mkdir(parents=True)
    rig_out = folder / "improved.yaml"
    diag.improved_rig.save(str(rig_out), header=f"improved by ipb diagnose from {diag.rec.name}\n"
                           f"{diag.result['fit']['verdict']}")
    write_report(diag, folder, "improved.yaml")
    (folder / RESULT).write_text(json_text(diag.result))
    (folder / "summary.txt").write_text("\n".join(summary_lines(diag, "improved.yaml", "index.html")) + "\n")
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _identity(path, rig, settings):
    st = path.stat()
    return {"recording": str(path), "size": st.st_size, "mtime_ns": st.st_mtime_ns,
            "rig": rig.to_dict(), "settings": {k: (list(v) if isinstance(v, tuple) else v)
                                               for k, v in asdict(settings).items()}}


def done_row(folder, identity):
    """The saved summary row when ``folder`` holds a complete result of the same inputs, else ``None``."""
    try:
        marker = json.loads((folder / MARKER).read_text())
        digest = hashlib.sha256((folder / RESULT).read_bytes()).hexdigest()
    except (OSError, ValueError):
        return None
    if marker.get("identity") != json.loads(json.dumps(identity)) or marker.get("sha256") != digest:
        return None
    return marker["row"]


def _save(folder, files, row, identity):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / MARKER).unlink(missing_ok=True)  # no marker while the files change
    for fname, data in files.items():
        (folder / fname).write_bytes(data)
    marker = {"identity": identity, "sha256": hashlib.sha256(files[RESULT]).hexdigest(), "row": row}
    tmp = folder / (MARKER + ".tmp")
    tmp.write_text(json.dumps(marker, indent=2))
    os.replace(tmp, folder / MARKER)


def run_folder(paths, out_dir, rig, settings, workers=None, scheduler=None, say=None, replay=None):
    """Diagnose every recording in ``paths`` into ``out_dir``; returns the summary rows in ``paths`` order.

    Writes ``out_dir/summary.md`` and ``out_dir/summary.json`` as rows finish.
    """
    say = say or (lambda msg: None)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = output_names(paths)
    identities = [_identity(p, rig, settings) for p in paths]
    rows = [None] * len(paths)
    for k, (name, ident) in enumerate(zip(names, identities)):
        row = done_row(out_dir / name, ident)
        if row is not None:
            rows[k] = {**row, "status": "done before"}
    todo = [k for k, r in enumerate(rows) if r is None]
    say(f"{len(paths)} recording(s): {len(paths) - len(todo)} already done in {out_dir} (skipped), "
        f"{len(todo)} to diagnose")
    if todo:
        with open_client(workers, scheduler) as client:
            say(f"running on {'the scheduler' if scheduler else 'a LocalCluster of'} {describe(client)}")
            jobs = [(names[k], str(paths[k]) if not scheduler else pack(paths[k]), rig, settings, replay)
                    for k in todo]
            for finished, (j, out) in enumerate(each_result(client, diagnose_job, jobs), 1):
                k = todo[j]
                if isinstance(out, JobFailed):  # the worker died twice, or the job raised twice
                    rows[k] = batch_table.failed_row(names[k], str(out))
                else:
                    rows[k] = out["row"]
                    if out["files"]:
                        _save(out_dir / names[k], out["files"], out["row"], identities[k])
                say(batch_table.progress_line(finished, len(todo), rows[k]))
                _write_summary(out_dir, rows)
    _write_summary(out_dir, rows)
    return rows


def _write_summary(out_dir, rows):
    shown = [r for r in rows if r is not None]
    (out_dir / "summary.md").write_text("\n".join(batch_table.markdown(shown)) + "\n")
    (out_dir / "summary.json").write_text(json.dumps(shown, indent=2))
