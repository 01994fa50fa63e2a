"""Who may act on the lab panel: the token, the Origin, the control lease, a request budget.

Pure Python (no ROS, no HTTP server): :class:`LabAccess` answers, for one control request,
whether it may go on, and with which HTTP code and sentence it is refused.

* **Token** (as Jupyter's): printed in the terminal when the viewer starts; every control
  request carries it in the ``X-IPB-Token`` header.  Compared in constant time.
* **Origin**: a request a browser sends from another site carries that site's ``Origin``; only
  the page's own origins (``http://127.0.0.1:PORT``, ``http://localhost:PORT``) may act.  A
  request with no Origin (curl, the ros2-side tests) is judged by its token alone.
* **Control lease**: one page acts at a time.  A page claims control with its client id and a
  name; another page that acts is told who holds it.  The lease lapses after :data:`LEASE_S`
  without a request from the holder (a closed page frees it).  **Takeover**: a page may take
  control explicitly (``takeover``); the previous holder's next request is refused with the new
  holder's name, and nothing on the graph changes by the takeover itself.  **Disarm** is always
  allowed to anyone with the token, holder or not: stopping the motor is never blocked.
* **Budget**: at most ``rate`` control requests per second on average, bursts of ``burst``
  (a token bucket); beyond that 429 and nothing is done.
"""
import hmac
import secrets

from ipb_msgs.errors import IpbError

#: A holder silent this long [s] loses control (the page polls every second while open).
LEASE_S = 10.0


class LabRefusal(IpbError, ValueError):
    """A control request refused: :attr:`code` is the HTTP status, ``str(self)`` the reason."""

    def __init__(self, code, reason):
        super().__init__(reason)
        self.code = code


def new_token():
    """A fresh random token (24 bytes, URL-safe)."""
    return secrets.token_urlsafe(24)


class TokenBucket:
    """``rate`` events per second on average, ``burst`` at once; :meth:`take` says if one may go."""

    def __init__(self, rate=20.0, burst=40):
        self.rate, self.burst = float(rate), float(burst)
        self.level, self.t = float(burst), None

    def take(self, now):
        if self.t is not None:
            self.level = min(self.burst, self.level + (now - self.t) * self.rate)
        self.t = now
        if self.level < 1.0:
            return False
        self.level -= 1.0
        return True


class LabAccess:
    """The checks every control request passes (see the module docstring).

    Parameters
    ----------
    token : str
        The secret printed at start.
    origins : iterable of str
        Origins allowed to act (the page's own).
    rate, burst : float
        Request budget (:class:`TokenBucket`).
    """

    def __init__(self, token, origins, rate=20.0, burst=40):
        if not token:
            raise ValueError("the lab token must not be empty")
        self.token = str(token)
        self.origins = set(origins)
        self.bucket = TokenBucket(rate, burst)
        self.holder = None  # (client id, name, last request time)
        self.taken_from = {}  # client id -> name of whoever took control from it

    def check_origin(self, origin):
        """Refuse (403) an ``Origin`` header naming another site; None (no header) passes."""
        if origin is not None and origin not in self.origins:
            raise LabRefusal(403, f"origin {origin!r} may not act on this viewer (only {sorted(self.origins)})")

    def check_token(self, token):
        if token is None or not hmac.compare_digest(str(token).encode(), self.token.encode()):
            raise LabRefusal(403, "missing or wrong lab token (printed in the viewer's terminal at start)")

    def holder_info(self, now):
        """``{"client", "name", "idle_s"}`` of the current holder, or None."""
        if self.holder is None or now - self.holder[2] > LEASE_S:
            return None
        client, name, last = self.holder
        return {"client": client, "name": name, "idle_s": now - last}

    def check_headers(self, headers, now):
        """Origin, token and budget of a control request; raises :class:`LabRefusal` (403, 429).

        ``headers`` maps lower-case header names to values.  Checked before the body is read,
        so a request without the token learns nothing about what it asked.
        """
        self.check_origin(headers.get("origin"))
        self.check_token(headers.get("x-ipb-token"))
        if not self.bucket.take(now):
            raise LabRefusal(429, "too many control requests: slow down (nothing was done)")

    def claim(self, client, name, now, takeover=False, safe=False):
        """The control lease for ``client`` (``name``: what others are told); 409 if another holds it.

        ``takeover`` takes it from the holder; ``safe`` marks a disarm, never blocked by the lease.
        """
        held = self.holder_info(now)
        if held is not None and held["client"] != client and not takeover and not safe:
            taken = self.taken_from.get(client)
            why = f"taken over by {taken}" if taken else f"held by {held['name']}"
            raise LabRefusal(409, f"control is {why} (idle {held['idle_s']:.0f} s); "
                                  "take over to act, or wait until it lapses")
        if held is not None and held["client"] != client and takeover:
            self.taken_from[held["client"]] = name
        if held is None or held["client"] == client or takeover:
            self.holder = (client, name, now)
            self.taken_from.pop(client, None)
