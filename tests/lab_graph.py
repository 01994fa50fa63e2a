"""A real graph for the lab panel's tests: plant, controller and viewer as child processes.

Lockstep by default (the plant waits for each answer, the controller runs on each state in sim
time), so the balance holds on a loaded machine; ``lockstep=False`` paces the plant by the wall
clock (more samples per wall second for a recording).  The viewer's lab token is fixed through
``IPB_LAB_TOKEN``; its HTTP port and WebSocket port are free ones.
"""
import json
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request

from chromium_cdp import free_port

TOKEN = "test-token-0123456789"


def _run(env, log, *args):
    return subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "run", *args], env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)


class LabGraph:
    """Plant + controller + viewer; :meth:`act` and :meth:`state` talk to the panel's HTTP routes."""

    def __init__(self, env, tmp_path, plant_rig="upgraded", controller="lqr", initial="[0.0, 3.19, 0.0, 0.0]",
                 viewer_rig="upgraded", extra_controller=(), lockstep=True):
        self.env = dict(env, IPB_LAB_TOKEN=TOKEN)
        self.tmp = tmp_path
        self.port, self.http_port = free_port(), free_port()
        self.logs, self.procs = [], []
        for name, args in (
                ("plant", ["ipb_sim", "plant", "--ros-args", "-p", f"rig:={plant_rig}",
                           "-p", f"lockstep:={str(lockstep).lower()}",
                           "-p", f"initial_state:={initial}", "-p", "wait_for_command:=true"]),
                ("controller", ["ipb_control", "controller", "--ros-args", "-p", f"rig:={plant_rig}",
                                "-p", f"controller:={controller}",
                                *(["-p", "trigger:=state", "-p", "use_sim_time:=true"] if lockstep else []),
                                *extra_controller]),
                ("viewer", ["ipb_bringup", "viewer", "--ros-args", "-p", f"port:={self.port}",
                            "-p", f"http_port:={self.http_port}", "-p", f"rig:={viewer_rig}",
                            "-p", f"lab_dir:={tmp_path / 'lab'}"])):
            log = open(tmp_path / f"{name}.log", "w")
            self.logs.append(log)
            self.procs.append(_run(self.env, log, *args))
        self.url = f"http://127.0.0.1:{self.http_port}/"

    def pids(self):
        return [p.pid for p in self.procs]

    def log(self, name):
        return (self.tmp / f"{name}.log").read_text()

    def state(self):
        with urllib.request.urlopen(self.url + "lab/state", timeout=10) as r:
            return json.loads(r.read())

    def wait(self, predicate, timeout=60.0):
        """Poll /lab/state until ``predicate(state)``; returns the last state (or raises)."""
        end, last = time.monotonic() + timeout, None
        while time.monotonic() < end:
            try:
                last = self.state()
                if predicate(last):
                    return last
            except OSError:
                pass
            time.sleep(0.2)
        raise AssertionError(f"lab state never satisfied the predicate: {json.dumps(last)[:2000]}")

    def post(self, body, token=TOKEN, origin=None, raw=None):
        """``(HTTP code, answer)`` of a POST to /lab/act."""
        data = raw if raw is not None else json.dumps(body).encode()
        headers = {"Content-Type": "application/json"}
        if token is not None:
            headers["X-IPB-Token"] = token
        if origin is not None:
            headers["Origin"] = origin
        req = urllib.request.Request(self.url + "lab/act", data=data, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=20) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read() or b"{}")

    def act(self, action, client="tester", **args):
        return self.post({"action": action, "client": client, "name": client, **args})

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, 2)
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, 9)
                p.wait(timeout=5)
        for log in self.logs:
            log.close()
