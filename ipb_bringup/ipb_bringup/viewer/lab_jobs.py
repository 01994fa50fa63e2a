"""The lab panel's background work: a named recording and ``ipb diagnose`` of it (no ROS here).

A recording is the project's recorder node (``ipb_bringup.nodes.recorder_node``) run as a child
process with this process's environment (the same ROS domain and loopback DDS profile), writing
``DIR/NAME.mcap``; stopping it sends SIGINT (the recorder finishes the bag's index) and reads the
per-topic counts it writes at exit; while it runs the recorder rewrites them every
:data:`LIVE_STATS_S`, so the panel shows the bag's size and messages per topic as it grows.  A diagnosis is ``ipb diagnose DIR/NAME.mcap --report
DIR/reports/NAME --json ...`` as a child process: its progress lines are shown as they come, and
the finished report (``index.html``) carries the verdict.  One recording and one diagnosis at a
time; children are stopped with the viewer.
"""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from ipb_msgs.errors import IpbError


#: How often the recorder rewrites its per-topic counts while it runs [s] (the panel polls at 2 Hz).
LIVE_STATS_S = 0.5


def read_counts(stats):
    """Per-topic message counts from a recorder's stats file (``{}`` if none yet or unreadable)."""
    try:
        return dict(json.loads(stats.read_text())["topics"])
    except (OSError, ValueError, KeyError, TypeError):
        return {}


class LabJobError(IpbError, ValueError):
    """A recording or diagnosis cannot be started or stopped now (HTTP 409)."""


def _stop(proc, timeout=20.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


class Recording:
    """One recorder child process writing ``folder/name.mcap``."""

    def __init__(self, folder, name):
        self.name, self.path = name, Path(folder) / f"{name}.mcap"
        self.stats = Path(folder) / f".{name}.stats.json"
        self.t_start, self.t_stop, self.counts = time.monotonic(), None, None
        cmd = [sys.executable, "-m", "ipb_bringup.nodes.recorder_node", "--ros-args",
               "-r", "__node:=lab_recorder", "-p", f"output:={self.path}", "-p", f"stats_file:={self.stats}",
               "-p", f"stats_period:={LIVE_STATS_S}",
               "-p", "exclude:=[/ipb/camera/image_raw]"]
        self.log = open(Path(folder) / f".{name}.recorder.log", "w")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    @property
    def running(self):
        return self.t_stop is None

    def stop(self):
        _stop(self.proc)
        self.log.close()
        self.t_stop = time.monotonic()
        self.counts = read_counts(self.stats)

    def state(self):
        size = self.path.stat().st_size if self.path.exists() else 0
        end = self.t_stop if self.t_stop is not None else time.monotonic()
        return {"name": self.name, "running": self.running, "path": str(self.path), "size_bytes": size,
                "duration_s": end - self.t_start,
                "messages": self.counts if self.counts is not None else read_counts(self.stats),
                "failed": self.running and self.proc.poll() is not None}


class Diagnosis:
    """``ipb diagnose`` of one recording, in a child process; progress read line by line."""

    def __init__(self, folder, name, rig, effects=()):
        self.name = name
        self.bag = Path(folder) / f"{name}.mcap"
        self.report = Path(folder) / "reports" / name
        self.report.mkdir(parents=True, exist_ok=True)
        self.json = self.report / "result.json"
        cmd = [sys.executable, "-m", "ipb_bringup.cli", "diagnose", str(self.bag), "--rig", rig,
               "--report", str(self.report), "--json", str(self.json)]
        if effects:
            cmd += ["--effects", *effects]
        self.lines, self.t_start, self.t_stop = [], time.monotonic(), None
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     env=dict(os.environ, PYTHONUNBUFFERED="1"), start_new_session=True)
        self._reader = threading.Thread(target=self._read, name="lab-diagnose", daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip()
            if line:
                self.lines.append(line[:300])
        self.proc.wait()
        self.t_stop = time.monotonic()

    def result(self):
        """The finished diagnosis: verdict and findings in words (None while it runs)."""
        if self.t_stop is None:
            return None
        if self.proc.returncode != 0:
            return {"ok": False, "verdict": (self.lines or ["ipb diagnose failed"])[-1]}
        res = json.loads(self.json.read_text())
        findings = [f.get("effect", "?") for f in res.get("findings", [])]
        return {"ok": True, "verdict": res["fit"]["verdict"], "findings": findings,
                "report": f"/lab/reports/{self.name}/index.html"}

    def state(self):
        end = self.t_stop if self.t_stop is not None else time.monotonic()
        return {"name": self.name, "running": self.t_stop is None, "elapsed_s": end - self.t_start,
                "progress": self.lines[-1] if self.lines else "starting", "lines": len(self.lines),
                "result": self.result()}

    def stop(self):
        _stop(self.proc, timeout=5.0)


class LabJobs:
    """The recording and the diagnosis of the panel (one of each at a time) under ``folder``."""

    def __init__(self, folder, rig):
        self.folder, self.rig = Path(folder), rig
        self.recording = self.diagnosis = None
        self.lock = threading.Lock()

    def start_recording(self, name):
        with self.lock:
            if self.recording is not None and self.recording.running:
                raise LabJobError(f"recording {self.recording.name!r} is still running: stop it first")
            self.folder.mkdir(parents=True, exist_ok=True)
            if (self.folder / f"{name}.mcap").exists():
                raise LabJobError(f"a recording named {name!r} exists already: choose another name")
            self.recording = Recording(self.folder, name)
            return f"recording {name} to {self.recording.path}"

    def stop_recording(self):
        with self.lock:
            if self.recording is None or not self.recording.running:
                raise LabJobError("no recording is running")
            self.recording.stop()
            total = sum(self.recording.counts.values())
            return f"recording {self.recording.name} stopped: {total} messages"

    def diagnose(self, name, effects=()):
        with self.lock:
            if self.diagnosis is not None and self.diagnosis.t_stop is None:
                raise LabJobError(f"the diagnosis of {self.diagnosis.name!r} is still running")
            if self.recording is not None and self.recording.running and self.recording.name == name:
                raise LabJobError(f"recording {name!r} is still running: stop it first")
            if not (self.folder / f"{name}.mcap").is_file():
                raise LabJobError(f"no recording named {name!r} in {self.folder}")
            self.diagnosis = Diagnosis(self.folder, name, self.rig, effects)
            return f"diagnosing {name}"

    def report_file(self, name, filename):
        """Path of a finished report's file (None if the names are not plain or it does not exist)."""
        if "/" in name or "/" in filename or name.startswith(".") or filename.startswith("."):
            return None
        path = self.folder / "reports" / name / filename
        return path if path.is_file() else None

    def state(self):
        return {"folder": str(self.folder),
                "recording": self.recording.state() if self.recording else None,
                "diagnosis": self.diagnosis.state() if self.diagnosis else None}

    def close(self):
        for job in (self.recording, self.diagnosis):
            if job is not None and (not isinstance(job, Recording) or job.running):
                job.stop()
