"""A local review server for the QA page: Keep / Reject per pair, written to ``qa/rejects.csv``.

``autograsp review`` serves the folder ``reports/qa`` (the page :func:`autograsp.report.viz.write_qa_page`
writes, with its thumbnails) and adds to each card a reason field and Keep / Reject buttons. A click
updates ``qa/rejects.csv`` at once (:func:`autograsp.io.rejects.write_rejects`, atomic); ``dvc repro``
then reruns the ``qa`` stage, whose dependency the file is.

Safety, as in Jupyter:

- every request needs the random token, as ``?token=...`` (the URL printed at start) or the cookie the
  first such visit sets; without it the answer is 403
- only regular files inside the report folder are served: a path that resolves outside it (``..``,
  ``%2e%2e``, a symlink leading out) or that is not a file gives 404; there is no directory listing
- the server binds to 127.0.0.1 unless the caller names another host, which is logged as a warning
- writes take JSON only (``Content-Type: application/json``), so a form on another site cannot post,
  and the cookie is ``SameSite=Strict``

API (all JSON, token required):

- ``GET /api/rejects`` -> ``{"rejects": [{"pair_id", "reason"}, ...]}`` sorted by pair id
- ``POST /api/reject`` ``{"pair_id", "reason"}`` -> the list after the change; an empty reason stores
  :data:`autograsp.io.rejects.DEFAULT_REASON`
- ``POST /api/keep`` ``{"pair_id"}`` -> the list after removing the pair (a no-op when not listed)
- 400 for an unknown pair id, a reason spanning lines, holding control characters or too long, or a
  body that is not a JSON object; 500 when the CSV on disk cannot be read (the message names it)
"""

from __future__ import annotations

import ipaddress
import json
import logging
import mimetypes
import re
import secrets
import socket
import threading
import webbrowser
from collections.abc import Iterable
from http import HTTPStatus
from http.cookies import SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

from autograsp.io.rejects import DEFAULT_REASON, MAX_REASON_CHARS, read_rejects, validate_reason, write_rejects

log = logging.getLogger("autograsp.report.review")

COOKIE = "autograsp_review_token"
MAX_BODY_BYTES = 64 * 1024
ASSET_PREFIX = "/_review/"
_TOKEN_RE = re.compile(r"(token=)[^&\s]*")

REVIEW_CSS = """
#review-bar{position:sticky;top:0;z-index:9;background:#ffd;border:1px solid #cc9;padding:6px;margin:0 0 8px}
.review{margin-top:4px} .review input{width:100%;box-sizing:border-box;font-size:12px}
.review button{margin:2px 4px 0 0;font-size:12px} .review .state{display:block;font-weight:bold}
figure.manual-reject{outline:3px solid #c00} .review .error{color:#c00}
"""

REVIEW_JS = r"""
"use strict";
(function () {
  var maxLen = @MAX_LEN@;
  var bar = document.createElement("div");
  bar.id = "review-bar";
  document.body.insertBefore(bar, document.body.firstChild);
  var state = {};
  function setBar(msg, isError) {
    var n = Object.keys(state).length;
    bar.textContent = (msg ? msg + " | " : "") + n + " pair(s) rejected by hand in qa/rejects.csv. " +
      "Close the server when done, then run `dvc repro` to apply.";
    bar.className = isError ? "error" : "";
  }
  function call(path, body) {
    var opts = {credentials: "same-origin"};
    if (body !== undefined) {
      opts.method = "POST";
      opts.headers = {"Content-Type": "application/json"};
      opts.body = JSON.stringify(body);
    }
    return fetch(path, opts).then(function (r) {
      return r.json().then(function (j) {
        if (!r.ok) { throw new Error(j.error || ("HTTP " + r.status)); }
        return j;
      });
    });
  }
  var cards = [];
  function refresh(list) {
    state = {};
    list.forEach(function (x) { state[x.pair_id] = x.reason; });
    cards.forEach(function (c) {
      var r = state[c.id];
      c.fig.classList.toggle("manual-reject", r !== undefined);
      c.stateEl.textContent = r !== undefined ? "rejected by hand: " + r : "";
      c.stateEl.className = "state";
      if (r !== undefined && document.activeElement !== c.input) { c.input.value = r; }
    });
  }
  function cardId(fig) {
    if (fig.dataset.pairId) { return fig.dataset.pairId; }
    var b = fig.querySelector("figcaption b");
    return b ? b.textContent.trim() : "";
  }
  document.querySelectorAll("figure").forEach(function (fig) {
    var id = cardId(fig);
    if (!id) { return; }
    var box = document.createElement("div");
    box.className = "review";
    var input = document.createElement("input");
    input.type = "text"; input.maxLength = maxLen; input.placeholder = "reason (optional)";
    input.className = "reason"; input.dataset.pairId = id;
    var rej = document.createElement("button");
    rej.type = "button"; rej.textContent = "Reject"; rej.className = "reject"; rej.dataset.pairId = id;
    var keep = document.createElement("button");
    keep.type = "button"; keep.textContent = "Keep"; keep.className = "keep"; keep.dataset.pairId = id;
    var st = document.createElement("span");
    st.className = "state"; st.dataset.pairId = id;
    box.appendChild(input); box.appendChild(rej); box.appendChild(keep); box.appendChild(st);
    (fig.querySelector("figcaption") || fig).appendChild(box);
    var c = {id: id, fig: fig, input: input, stateEl: st};
    cards.push(c);
    function fail(e) { st.textContent = "error: " + e.message; st.className = "state error"; }
    rej.addEventListener("click", function () {
      call("/api/reject", {pair_id: id, reason: input.value})
        .then(function (j) { refresh(j.rejects); setBar("rejected " + id); }, fail);
    });
    keep.addEventListener("click", function () {
      call("/api/keep", {pair_id: id})
        .then(function (j) { input.value = ""; refresh(j.rejects); setBar("kept " + id); }, fail);
    });
  });
  call("/api/rejects").then(function (j) { refresh(j.rejects); setBar(""); },
                            function (e) { setBar("error: " + e.message, true); });
})();
""".replace("@MAX_LEN@", str(MAX_REASON_CHARS))


def is_loopback(host: str) -> bool:
    """True when ``host`` is ``localhost`` or a loopback address (127.0.0.0/8, ::1)."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def safe_path(root: Path, url_path: str) -> Path | None:
    """The regular file inside ``root`` that the URL path names, or None.

    Parameters
    ----------
    root : Path
        The served folder, already resolved (absolute, no symlinks).
    url_path : str
        The path part of the request target, percent-encoded as sent (``/thumbs/a.png``).

    Returns
    -------
    Path or None
        The resolved file, or None when the decoded path holds a ``..`` segment, a NUL or a backslash,
        when it resolves (symlinks followed) outside ``root``, or when it is not a regular file.
        ``/`` names ``index.html``.
    """
    decoded = unquote(url_path, errors="strict") if "%" in url_path else url_path
    if "\x00" in decoded or "\\" in decoded:
        return None
    parts = [p for p in decoded.split("/") if p not in ("", ".")]
    if any(p == ".." for p in parts):
        return None
    if not parts:
        parts = ["index.html"]
    try:
        target = root.joinpath(*parts).resolve(strict=True)
    except (OSError, RuntimeError, ValueError):
        return None
    if not target.is_relative_to(root) or not target.is_file():
        return None
    return target


def inject_review_ui(page: str) -> str:
    """The QA page with the review stylesheet and script added (before ``</body>``, else at the end)."""
    extra = f'<style>{REVIEW_CSS}</style>\n<script src="{ASSET_PREFIX}review.js" defer></script>\n'
    i = page.lower().rfind("</body>")
    return page[:i] + extra + page[i:] if i >= 0 else page + extra


class ReviewServer(ThreadingHTTPServer):
    """A :class:`ThreadingHTTPServer` holding the review state; build it with :func:`make_server`."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(
        self, address, report_dir: Path, rejects_csv: Path, known_pair_ids: frozenset[str], token: str, family: int
    ):
        self.address_family = family
        self.report_dir = report_dir
        self.rejects_csv = rejects_csv
        self.known_pair_ids = known_pair_ids
        self.token = token
        self.lock = threading.Lock()
        super().__init__(address, ReviewHandler)


class ReviewHandler(BaseHTTPRequestHandler):
    """Requests of the review server; every one needs the token (403 otherwise)."""

    server: ReviewServer
    server_version = "autograsp-review"
    sys_version = ""

    # --- helpers -------------------------------------------------------------------------------------
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        log.debug("%s %s", self.address_string(), _TOKEN_RE.sub(r"\1<redacted>", format % args))

    def _send(self, status: int, body: bytes, ctype: str, extra: dict[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.send_header("X-Frame-Options", "DENY")
        self.send_header(
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self' data:; "
            "style-src 'self' 'unsafe-inline'; script-src 'self'; frame-ancestors 'none'",
        )
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj, extra: dict[str, str] | None = None) -> None:
        self._send(status, json.dumps(obj, sort_keys=True).encode(), "application/json", extra)

    def _error(self, status: int, message: str) -> None:
        self._json(status, {"error": message})

    def _authorised(self) -> tuple[bool, bool]:
        """(token ok, token came in the query so the cookie should be set)."""
        want = self.server.token.encode()
        q = parse_qs(urlsplit(self.path).query).get("token", [])
        if q and secrets.compare_digest(q[0].encode(), want):
            return True, True
        cookie = SimpleCookie()
        try:
            cookie.load(self.headers.get("Cookie", ""))
        except Exception:  # noqa: BLE001 - a malformed cookie header is just no token
            return False, False
        c = cookie.get(COOKIE)
        return bool(c is not None and secrets.compare_digest(c.value.encode(), want)), False

    def _cookie_header(self) -> dict[str, str]:
        return {"Set-Cookie": f"{COOKIE}={self.server.token}; Path=/; HttpOnly; SameSite=Strict"}

    def _rejects_list(self) -> list[dict[str, str]]:
        rejects = read_rejects(self.server.rejects_csv)
        return [dict(pair_id=p, reason=rejects[p]) for p in sorted(rejects)]

    # --- GET -----------------------------------------------------------------------------------------
    def do_HEAD(self):  # noqa: N802 - http.server's name
        self.do_GET()

    def do_GET(self):  # noqa: N802 - http.server's name
        ok, from_query = self._authorised()
        if not ok:
            return self._error(HTTPStatus.FORBIDDEN, "token required: open the URL printed by `autograsp review`")
        extra = self._cookie_header() if from_query else {}
        path = urlsplit(self.path).path
        if path == "/api/rejects":
            try:
                return self._json(HTTPStatus.OK, {"rejects": self._rejects_list()}, extra)
            except ValueError as e:
                return self._error(HTTPStatus.INTERNAL_SERVER_ERROR, str(e))
        if path == "/favicon.ico":  # browsers ask for it; there is none
            return self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon", extra)
        if path == ASSET_PREFIX + "review.js":
            return self._send(HTTPStatus.OK, REVIEW_JS.encode(), "text/javascript; charset=utf-8", extra)
        try:
            target = safe_path(self.server.report_dir, path)
        except UnicodeDecodeError:
            target = None
        if target is None:
            return self._error(HTTPStatus.NOT_FOUND, "not found")
        if target == self.server.report_dir / "index.html":
            page = inject_review_ui(target.read_text(encoding="utf-8"))
            return self._send(HTTPStatus.OK, page.encode(), "text/html; charset=utf-8", extra)
        ctype = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        return self._send(HTTPStatus.OK, target.read_bytes(), ctype, extra)

    # --- POST ----------------------------------------------------------------------------------------
    def _body(self) -> dict:
        ctype = self.headers.get("Content-Type", "").split(";")[0].strip().lower()
        if ctype != "application/json":
            raise _HTTPError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "send JSON (Content-Type: application/json)")
        try:
            n = int(self.headers.get("Content-Length", ""))
        except ValueError:
            raise _HTTPError(HTTPStatus.LENGTH_REQUIRED, "Content-Length required") from None
        if n < 0 or n > MAX_BODY_BYTES:
            raise _HTTPError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"body over {MAX_BODY_BYTES} bytes")
        try:
            body = json.loads(self.rfile.read(n).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise _HTTPError(HTTPStatus.BAD_REQUEST, f"body is not JSON: {e}") from None
        if not isinstance(body, dict):
            raise _HTTPError(HTTPStatus.BAD_REQUEST, "body must be a JSON object")
        pid = body.get("pair_id")
        if not isinstance(pid, str) or pid not in self.server.known_pair_ids:
            raise _HTTPError(HTTPStatus.BAD_REQUEST, f"unknown pair_id {pid!r}")
        return body

    def do_POST(self):  # noqa: N802 - http.server's name
        ok, _ = self._authorised()
        if not ok:
            return self._error(HTTPStatus.FORBIDDEN, "token required: open the URL printed by `autograsp review`")
        path = urlsplit(self.path).path
        if path not in ("/api/reject", "/api/keep"):
            return self._error(HTTPStatus.NOT_FOUND, "not found")
        try:
            body = self._body()
            pid = body["pair_id"]
            if path == "/api/reject":
                raw = body.get("reason", "")
                try:
                    reason = validate_reason(raw) or DEFAULT_REASON
                except ValueError as e:
                    raise _HTTPError(HTTPStatus.BAD_REQUEST, str(e)) from None
            with self.server.lock:
                try:
                    rejects = read_rejects(self.server.rejects_csv)
                except ValueError as e:
                    raise _HTTPError(HTTPStatus.INTERNAL_SERVER_ERROR, str(e)) from None
                if path == "/api/reject":
                    rejects[pid] = reason
                    log.info("rejected %s: %s", pid, reason)
                else:
                    rejects.pop(pid, None)
                    log.info("kept %s", pid)
                write_rejects(self.server.rejects_csv, rejects)
                listing = self._rejects_list()
        except _HTTPError as e:
            return self._error(e.status, e.message)
        return self._json(HTTPStatus.OK, {"rejects": listing})


class _HTTPError(Exception):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status, self.message = status, message


def make_server(
    report_dir,
    rejects_csv,
    known_pair_ids: Iterable[str],
    host: str = "127.0.0.1",
    port: int = 0,
    token: str | None = None,
) -> tuple[ReviewServer, str]:
    """Build the review server, bound but not serving yet (call ``serve_forever`` in a thread).

    Parameters
    ----------
    report_dir : str or Path
        Folder holding ``index.html`` (from :func:`autograsp.report.viz.write_qa_page`) and its thumbnails;
        nothing outside it is served.
    rejects_csv : str or Path
        ``qa/rejects.csv``, read and rewritten on every change (created on the first reject).
    known_pair_ids : iterable of str
        The pair ids that may be rejected or kept (the ``pair_id`` column of ``data/qa.parquet``).
    host : str
        Address to bind. Anything but a loopback address lets other machines reach the page (still
        behind the token) and is logged as a warning.
    port : int
        TCP port; 0 picks a free one.
    token : str or None
        The access token; None draws one with :func:`secrets.token_urlsafe` (32 bytes).

    Returns
    -------
    (ReviewServer, str)
        The server and the URL to open, token included.

    Raises
    ------
    FileNotFoundError
        When ``report_dir`` holds no ``index.html``.
    OSError
        When the address cannot be bound (port in use, unknown host).
    """
    root = Path(report_dir).resolve()
    if not (root / "index.html").is_file():
        raise FileNotFoundError(f"{root / 'index.html'}: no QA page to review (run `dvc repro qa` first)")
    token = token or secrets.token_urlsafe(32)
    if not is_loopback(host):
        log.warning("binding the review server to %s: other machines can reach it (the token still guards it)", host)
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    srv = ReviewServer((host, port), root, Path(rejects_csv).resolve(), frozenset(known_pair_ids), token, family)
    bound_port = srv.server_address[1]
    url_host = f"[{host}]" if ":" in host else host
    return srv, f"http://{url_host}:{bound_port}/?token={token}"


def serve(
    report_dir,
    rejects_csv,
    known_pair_ids: Iterable[str],
    host: str = "127.0.0.1",
    port: int = 0,
    token: str | None = None,
    open_browser: bool = False,
    echo=print,
) -> None:
    """Serve the review page until interrupted (Ctrl-C); see :func:`make_server` for the arguments.

    ``echo`` prints the URL (with the token) and the closing hint; ``open_browser`` opens the URL in the
    default browser.
    """
    srv, url = make_server(report_dir, rejects_csv, known_pair_ids, host, port, token)
    echo("QA review server running; open this URL (it holds the access token):")
    echo(f"    {url}")
    echo("Press Ctrl-C to stop.")
    if open_browser:
        webbrowser.open(url)
    try:
        srv.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        srv.server_close()
    echo(f"stopped; rejects are in {rejects_csv}: run `dvc repro` to apply")


__all__ = ["make_server", "serve", "safe_path", "inject_review_ui", "is_loopback", "ReviewServer"]
