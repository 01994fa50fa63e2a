"""The lab panel's HTTP routes on the viewer's page server (no ROS here: the backend does that).

``GET /lab/state``: the graph's state for the panel (laws, the active law's parameters with
their descriptors, armed, set point, the step's KPIs, recording, diagnosis, who holds control);
open to anyone who may watch.  ``POST /lab/act``: one control request (:mod:`.lab_requests`),
admitted by :class:`~.lab_access.LabAccess` (Origin, token, budget, control lease) before it is
parsed, so a refused request changes nothing.  ``GET /lab/reports/NAME/FILE``: a finished
diagnosis report.
"""
import json
import mimetypes
import threading
import time

from .lab_access import LabRefusal
from .lab_jobs import LabJobError
from .lab_requests import LabRequestError, parse

JSON = "application/json"


def _json(code, obj):
    return code, json.dumps(obj, allow_nan=False, default=str), JSON


class LabRoutes:
    """Routes of the panel; ``backend`` acts on the graph, ``access`` admits requests."""

    def __init__(self, access, backend, jobs, clock=time.monotonic):
        self.access, self.backend, self.jobs, self.clock = access, backend, jobs, clock
        self.lock = threading.Lock()  # one control request at a time: its effects are ordered
        self.gate = threading.Lock()  # the admission checks (token bucket)
        self.last = None  # the last request's answer, for the panel's log

    def state(self):
        out = self.backend.state()
        out.update(self.jobs.state())
        with self.lock:
            out["holder"] = self.access.holder_info(self.clock())
            out["taken_over"] = dict(self.access.taken_from)
        out["last"] = self.last
        return out

    def get(self, path):
        """``(code, body, content type)`` for a GET under /lab/, or None if not a lab route."""
        if path == "/lab/state":
            return _json(200, _finite(self.state()))
        if path.startswith("/lab/reports/"):
            parts = path[len("/lab/reports/"):].split("/")
            found = self.jobs.report_file(*parts) if len(parts) == 2 else None
            if found is None:
                return 404, "no such report", "text/plain"
            return 200, found.read_bytes(), mimetypes.guess_type(found.name)[0] or "application/octet-stream"
        return None

    def post(self, path, headers, data):
        """``(code, body, content type)`` for ``POST /lab/act`` (None for another path)."""
        if path != "/lab/act":
            return None
        try:
            with self.gate:  # quick: a flood is refused here, not queued behind the graph's answers
                self.access.check_headers(headers, self.clock())
            request = parse(data, self.backend.laws)
            with self.lock:
                self.access.claim(request.client, request.name, self.clock(), request.takeover,
                                  safe=request.action == "arm" and request.args["armed"] is False)
                ok, message = self.backend.act(request)
        except LabRefusal as exc:
            return _json(exc.code, {"ok": False, "error": str(exc)})
        except LabRequestError as exc:
            return _json(exc.code, {"ok": False, "error": str(exc)})
        except LabJobError as exc:
            return _json(409, {"ok": False, "error": str(exc)})
        self.last = {"action": request.action, "by": request.name, "ok": ok, "message": message}
        return _json(200 if ok else 422, {"ok": ok, "message": message} if ok else {"ok": False, "error": message})


def _finite(obj):
    """``obj`` with non-finite floats as None (strict JSON for the page)."""
    if isinstance(obj, float):
        return obj if obj == obj and abs(obj) != float("inf") else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj
