"""One headless Chromium for many pages, driven over the DevTools protocol on a pipe (no extra packages).

A Chromium started per page (``--dump-dom``) costs about 2 CPU-s each, most of it in starting the
browser and its helper processes; one browser opening page after page costs a fraction of that.
The browser reads commands on its file descriptor 3 and writes answers and events on 4, each a
JSON message ended by a NUL byte (``--remote-debugging-pipe``).
"""
from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import tempfile
import time
from pathlib import Path

# A page that has not reported within this long is hung, not slow: pages of the test-scale book report
# within a second.
PAGE_TIMEOUT_S = 120.0


class BrowserError(RuntimeError):
    pass


class Browser:
    """``with Browser(args) as b: b.open(uri, ready_js)``: ``args`` is the Chromium command line, flags included."""

    def __init__(self, args: list[str]):
        self._args = list(args) + ["--remote-debugging-pipe", "about:blank"]
        self._next_id = 0
        self._buffer = b""
        self._events: list[dict] = []

    def __enter__(self) -> "Browser":
        to_browser, self._commands = _pipe_above_stdio()
        self._answers, from_browser = _pipe_above_stdio()
        self._stderr = tempfile.TemporaryFile()
        # posix_spawn, not Popen's preexec_fn: the test process may hold threads (JAX's), and only a spawn
        # runs no Python between fork and exec.
        self._pid = os.posix_spawn(self._args[0], self._args, os.environ, file_actions=[
            (os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
            (os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0),
            (os.POSIX_SPAWN_DUP2, self._stderr.fileno(), 2),
            (os.POSIX_SPAWN_DUP2, to_browser, 3),
            (os.POSIX_SPAWN_DUP2, from_browser, 4),
        ])
        os.close(to_browser)
        os.close(from_browser)
        try:
            target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            self._session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Log", "Runtime"):
                self.call(f"{domain}.enable", session=True)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.call("Browser.close", timeout=30)
            deadline = time.monotonic() + 30
            while os.waitpid(self._pid, os.WNOHANG) == (0, 0):
                if time.monotonic() > deadline:
                    raise BrowserError("the browser did not exit")
                time.sleep(0.05)
        except (BrowserError, OSError):
            try:
                os.kill(self._pid, 9)
                os.waitpid(self._pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
        finally:
            os.close(self._commands)
            os.close(self._answers)
            self._stderr.close()

    # ------------------------------------------------------------------ protocol
    def call(self, method: str, params: dict | None = None, session: bool = False, timeout: float = 60.0) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self._session
        os.write(self._commands, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._receive(deadline, method)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self._events.append(reply)

    def _receive(self, deadline: float, waiting_for: str) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._answers], [], [], max(left, 0.0))
            chunk = os.read(self._answers, 1 << 16) if ready else None
            if not chunk:
                self._stderr.seek(0)
                log = self._stderr.read().decode(errors="replace")[-2000:]
                why = "no answer in time" if chunk is None else "the browser closed its pipe"
                raise BrowserError(f"{why} (waiting for {waiting_for}); its log:\n{log}")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=True)
        if "exceptionDetails" in result:
            raise BrowserError(f"{expression[:60]!r} raised: {result['exceptionDetails'].get('text')}")
        return result["result"].get("value")

    # ------------------------------------------------------------------ pages
    def open(self, uri: str, ready: str, timeout: float = PAGE_TIMEOUT_S) -> tuple[str, list[str]]:
        """Open ``uri`` and wait until the JavaScript expression ``ready`` is true.

        Returns the page's DOM (serialised) and its log: one line per message the browser logged (a failed
        request's reads "Failed to load resource: <error>", then its URL) and per uncaught script exception.
        """
        self._events.clear()
        self.call("Page.navigate", {"url": uri}, session=True)
        deadline = time.monotonic() + timeout
        while not self.evaluate(f"!!({ready})"):
            if time.monotonic() > deadline:
                raise BrowserError(f"{uri}: not ready after {timeout:.0f} s ({ready})")
            time.sleep(0.05)
        dom = self.evaluate("document.documentElement.outerHTML")
        return dom, self._page_log()

    def screenshot(self, uri: str, ready: str, out: Path, size: tuple[int, int]) -> Path:
        """Open ``uri``, wait for ``ready``, and save the top ``size`` (width, height) CSS pixels of the page
        as a PNG at ``out``."""
        self.open(uri, ready)
        clip = {"x": 0, "y": 0, "width": size[0], "height": size[1], "scale": 1}
        png = base64.b64decode(self.call("Page.captureScreenshot", {"format": "png", "clip": clip,
                                                                     "captureBeyondViewport": True},
                                         session=True)["data"])
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(png)
        return out

    def _page_log(self) -> list[str]:
        lines = []
        for event in self._events:
            method, params = event.get("method"), event.get("params", {})
            if method == "Log.entryAdded":  # a failed request among them: "Failed to load resource: net::ERR_..."
                entry = params["entry"]
                lines.append(f"{entry.get('level')} {entry.get('source')}: {entry.get('text')} {entry.get('url', '')}")
            elif method == "Runtime.exceptionThrown":
                details = params["exceptionDetails"]
                lines.append(f"uncaught: {details.get('exception', {}).get('description') or details.get('text')}")
        return lines


def _pipe_above_stdio() -> tuple[int, int]:
    """A pipe whose two ends are numbered 10 or more and closed on exec, so that mapping them onto the
    browser's descriptors 3 and 4 can never overwrite one with the other."""
    low = os.pipe()
    ends = tuple(fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in low)
    for fd in low:
        os.close(fd)
    return ends
