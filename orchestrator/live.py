"""A live view of a running simulation: a small web page on 127.0.0.1, and a Stop button.

``LiveView`` is an observer: after each base step, at most ``interval`` apart in wall time, it reads the
endpoints the page shows and swaps in a snapshot (time, step, values, the pacer's lateness). A server thread
answers, on 127.0.0.1 only:

    GET  /?token=T  the page (the application's LivePage, or a plain table of every value)
    GET  /state     the latest snapshot, JSON                      (header X-Live-Token: T)
    POST /stop      ends the run as Ctrl-C does (exit 130, results kept)  (header X-Live-Token: T)

Security: another web page open in the operator's browser can send requests to 127.0.0.1 (a text/plain
POST needs no CORS preflight), and a DNS-rebinding page can read the answers under its own host name. So
every request whose Host header is not this server's own address and port (127.0.0.1:PORT or
localhost:PORT) is refused (403), and every request needs the run's secret token T (random, made for the
run, printed in the URL at start): the page in its URL's query, the others in the X-Live-Token header, a
custom header a foreign origin cannot send without a CORS preflight, which this server never grants. A
request whose Origin header names another origin is refused too. Refusals are counted (``refused``, in metadata.json).

The simulation never waits for the server: the observer only swaps a dictionary under a lock, and the server
(one thread per request, a listen backlog of ``BACKLOG``) copies it out, so a slow, absent or crowded browser
cannot slow the paced loop.
"""

from __future__ import annotations

import hmac
import json
import math
import secrets
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from .interrupts import InterruptFlag
from .observation import Observable
from .scenario import Endpoint

HOST = "127.0.0.1"
BACKLOG = 128
TOKEN_HEADER = "X-Live-Token"

#: The pages' way to talk to the server: ``liveFetch(path, options)`` is fetch() with the run's token (taken
#: from the page's own URL) in the X-Live-Token header. Every page includes it before its own script.
LIVE_FETCH_SCRIPT = """<script>
const LIVE_TOKEN = new URLSearchParams(location.search).get('token') || '';
function liveFetch(path, options = {}) {
  return fetch(path, {...options, cache: 'no-store', headers: {'X-Live-Token': LIVE_TOKEN}});
}
</script>"""


def _server(address: tuple[str, int], handler: type) -> Any:
    """A ThreadingHTTPServer (one thread per request) with a listen backlog that holds many polling pages.
    (http.server is imported here, by a run with a live view only: it costs every other run's start-up.)"""
    from http.server import ThreadingHTTPServer

    class Server(ThreadingHTTPServer):
        request_queue_size = BACKLOG
        daemon_threads = True

    return Server(address, handler)


@dataclass(frozen=True)
class LivePage:
    """What an application shows live: its page (HTML, reading /state and posting /stop) and the values it needs.

    ``endpoints``: 'component.variable' names; those absent from a run are left out of /state.
    """

    html: str
    endpoints: tuple[str, ...] = ()


@dataclass
class Snapshot:
    """The state the page sees, kept also as its JSON text (made by the simulation's thread, so that the
    server's thread only copies bytes out while the paced loop may be waiting for the interpreter)."""

    data: dict[str, Any] = field(default_factory=lambda: {"status": "starting"})
    text: bytes = b'{"status": "starting"}'
    lock: threading.Lock = field(default_factory=threading.Lock)

    def set(self, data: dict[str, Any]) -> None:
        """Replace the state."""
        text = json.dumps(data).encode()
        with self.lock:
            self.data, self.text = data, text

    def get(self) -> dict[str, Any]:
        """A copy of the state."""
        with self.lock:
            return dict(self.data)

    def json(self) -> bytes:
        """The state as JSON."""
        with self.lock:
            return self.text


class LiveView:
    """Observer and server of the module docstring; ``start()`` returns the page's URL (with the token),
    ``close()`` stops it."""

    def __init__(self, page: LivePage | None, interrupt: InterruptFlag, lateness=None, interval: float = 0.1,
                 port: int = 0):
        self.page = page
        self.interrupt = interrupt
        self.lateness = lateness  # callable -> dict of the pacer's lateness so far, or None
        self.interval = interval
        self.snapshot = Snapshot()
        self._reader = None
        self._names: list[str] = []
        self._last = -math.inf
        self._page = (page.html if page is not None else GENERIC_PAGE).encode()
        self.token = secrets.token_urlsafe(24)
        self.refused = 0  # requests refused for their Host, Origin or token
        self._server = _server((HOST, port), self._handler())
        port = self._server.server_address[1]
        self._hosts = {f"{HOST}:{port}", f"localhost:{port}"}
        self._origins = {f"http://{h}" for h in self._hosts}
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 2.0},
                                        name="live-view", daemon=True)

    @property
    def address(self) -> str:
        """http://127.0.0.1:PORT/ (without the token: what metadata.json keeps)."""
        return f"http://{HOST}:{self._server.server_address[1]}/"

    @property
    def url(self) -> str:
        """The page's URL with the run's token: http://127.0.0.1:PORT/?token=T."""
        return f"{self.address}?token={self.token}"

    def start(self) -> str:
        """Serve from now on; the URL."""
        self._thread.start()
        return self.url

    def close(self) -> None:
        """Stop serving (the last snapshot stays readable until then)."""
        self._server.shutdown()
        self._server.server_close()

    # -- observer ---------------------------------------------------------------------------------------
    def simulation_initialized(self, observable: Observable) -> None:
        """Choose the endpoints the page shows (the page's, or every Real output), and take the first snapshot."""
        components = observable.components()
        if self.page is not None and self.page.endpoints:
            wanted = [Endpoint(*name.split(".", 1)) for name in self.page.endpoints]
            chosen = [e for e in wanted if e.component in components and e.variable in observable.variables(e.component)]
        else:
            chosen = [Endpoint(c, v.name) for c in components for v in observable.variables(c).values()
                      if v.causality == "output" and v.type == "Real"]
        self._names = [str(e) for e in chosen]
        self._reader = observable.reader(chosen)
        self._take(observable, "running")

    def step_complete(self, observable: Observable) -> None:
        """A snapshot, at most every ``interval`` of wall time."""
        if time.monotonic() - self._last >= self.interval:
            self._take(observable, "running")

    def finish(self, status: str) -> None:
        """The run ended (completed, failed, interrupted): the page says so."""
        data = self.snapshot.get()
        data["status"] = status
        self.snapshot.set(data)

    def _take(self, observable: Observable, status: str) -> None:
        self._last = time.monotonic()
        values = dict(zip(self._names, (float(v) for v in self._reader.read())))
        self.snapshot.set({"status": status, "time": observable.time_ns / 1e9, "step": observable.step_number,
                           "values": values, "lateness": self.lateness() if self.lateness else None,
                           "stop_requested": self.interrupt.requested})

    # -- server -----------------------------------------------------------------------------------------
    def allowed(self, host: str | None, origin: str | None, token: str | None, needs_token: bool) -> bool:
        """Whether a request may be answered (module docstring); counts the refusals."""
        ok = (host in self._hosts and (origin is None or origin in self._origins)
              and (not needs_token or hmac.compare_digest(token or "", self.token)))
        if not ok:
            self.refused += 1
        return ok

    def _handler(self) -> type:
        from http.server import BaseHTTPRequestHandler

        view = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 - http.server's name
                """The page (token in the query), or the state (token in the header)."""
                path, _, query = self.path.partition("?")
                if path == "/state":
                    if self._allowed(self.headers.get(TOKEN_HEADER)):
                        self._send(200, "application/json", view.snapshot.json())
                elif path in ("/", "/index.html"):
                    token = next((v for k, _, v in (p.partition("=") for p in query.split("&")) if k == "token"), None)
                    if self._allowed(token):
                        self._send(200, "text/html; charset=utf-8", view._page)
                else:
                    self._send(404, "text/plain", b"not found")

            def do_POST(self) -> None:  # noqa: N802
                """Stop: the run ends as on Ctrl-C."""
                if self.path != "/stop":
                    self._send(404, "text/plain", b"not found")
                    return
                if self._allowed(self.headers.get(TOKEN_HEADER)):
                    view.interrupt.request(signal.SIGINT, "the live page's Stop button")
                    self._send(200, "application/json", b'{"stopping": true}')

            def _allowed(self, token: str | None) -> bool:
                if view.allowed(self.headers.get("Host"), self.headers.get("Origin"), token, needs_token=True):
                    return True
                self._send(403, "text/plain", b"forbidden: open the live view's URL the run printed")
                return False

            def _send(self, code: int, kind: str, body: bytes) -> None:
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Cache-Control", "no-store")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - http.server's signature
                """Quiet: the run's terminal is for the run."""

        return Handler


GENERIC_PAGE = """<!DOCTYPE html><html><head><meta charset="utf-8"><title>live</title></head><body>
<h1>Live: <span id="clock">-</span> s <small id="status"></small></h1>
<button id="stop" onclick="liveFetch('/stop', {method: 'POST'})">Stop</button>
<table id="values"></table>
""" + LIVE_FETCH_SCRIPT + """<script>
async function refresh() {
  const s = await (await liveFetch('/state')).json();
  document.getElementById('clock').textContent = (s.time ?? 0).toFixed(2);
  document.getElementById('status').textContent = s.status;
  document.getElementById('values').innerHTML = Object.entries(s.values || {})
    .map(([k, v]) => `<tr><td>${k}</td><td>${v.toPrecision(6)}</td></tr>`).join('');
}
setInterval(refresh, 200); refresh();
</script></body></html>
"""
