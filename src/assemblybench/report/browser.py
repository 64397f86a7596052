"""Headless Chromium driven over the DevTools protocol, to check pages as a browser draws them.

Chromium runs with ``--remote-debugging-pipe``: protocol messages are JSON, each ended by
a NUL byte, on file descriptors 3 (to the browser) and 4 (from it), so nothing listens on
a port and no websocket client is needed. WebGL comes from SwiftShader, Chromium's
software renderer, so no GPU or display is needed. ``Browser.open`` loads a page and
waits for a JavaScript condition; ``console`` collects every console message, uncaught
exception and browser log entry of the page; ``screenshot`` returns PNG bytes.

Chromium is Debian's ``chromium`` package (``make system-deps`` installs it).
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = (
    "--headless=new", "--no-sandbox", "--disable-gpu-sandbox", "--no-first-run", "--no-default-browser-check",
    "--disable-extensions", "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--mute-audio", "--hide-scrollbars",
    # software WebGL: SwiftShader through ANGLE (no GPU here)
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
)


class BrowserError(RuntimeError):
    """Chromium is missing, did not start, or a page did not get ready."""


def find_chromium() -> str:
    """The Chromium executable (``$CHROMIUM`` first); BrowserError naming the fix when there is none."""
    for name in (os.environ.get("CHROMIUM"), *CANDIDATES):
        if name and (path := shutil.which(name)):
            return path
    raise BrowserError("no Chromium found (tried $CHROMIUM, " + ", ".join(CANDIDATES) + "); "
                       "install Debian's chromium package: `make system-deps` or `apt-get install chromium`")


@dataclass
class ConsoleEntry:
    level: str  # "log", "info", "warning", "error", ... ("error" for an uncaught exception)
    text: str
    source: str  # "console", "exception" or the browser log's source ("network", "rendering", ...)


@dataclass
class Browser:
    """One headless Chromium with one page; use as a context manager."""

    width: int = 1280
    height: int = 800
    timeout_s: float = 60.0
    console: list[ConsoleEntry] = field(default_factory=list)

    def __enter__(self) -> Browser:
        self._profile = tempfile.TemporaryDirectory(prefix="assemblybench-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def fds():  # the protocol's pipes on the descriptors Chromium expects (copies first: a pipe may be 3 or 4)
            read_end, write_end = os.dup(to_browser_r), os.dup(from_browser_w)
            os.dup2(read_end, 3)
            os.dup2(write_end, 4)

        # Chromium's own log goes to a file: an unread pipe would fill and stall it
        self._stderr = open(os.path.join(self._profile.name, "chromium.log"), "wb")
        self._proc = subprocess.Popen(
            [find_chromium(), *FLAGS, "--remote-debugging-pipe", f"--user-data-dir={self._profile.name}",
             f"--window-size={self.width},{self.height}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self._stderr,
            preexec_fn=fds, pass_fds=(3, 4),  # the child keeps 3 and 4 (closing happens after preexec_fn)
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict] = []
        try:
            target = self.send("Target.createTarget", url="about:blank")["targetId"]
            self._session = self.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
            for domain in ("Page", "Runtime", "Log"):
                self.send(f"{domain}.enable", session=True)
            self.send("Emulation.setDeviceMetricsOverride", session=True, width=self.width, height=self.height,
                      deviceScaleFactor=1, mobile=False)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self._proc.poll() is None:
                try:
                    self._write({"id": -1, "method": "Browser.close"})
                    self._proc.wait(timeout=10)
                except (OSError, subprocess.TimeoutExpired):
                    self._proc.kill()
                    self._proc.wait()
        finally:
            for fd in (self._to_browser, self._from_browser):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._stderr.close()
            self._profile.cleanup()

    # ---------------------------------------------------------------- the protocol

    def _write(self, message: dict) -> None:
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")

    def _read(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"Chromium did not answer within {self.timeout_s:.0f} s")
            ready, _, _ = select.select([self._from_browser], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    self._proc.wait(timeout=10)
                    with open(self._stderr.name, "rb") as f:
                        err = f.read().decode(errors="replace")[-2000:]
                    raise BrowserError(f"Chromium exited (code {self._proc.returncode}): {err}")
                self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def send(self, method: str, session: bool = False, **params) -> dict:
        """Call a protocol method (on the page's session with `session`) and return its result."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params}
        if session:
            message["sessionId"] = self._session
        self._write(message)
        deadline = time.monotonic() + self.timeout_s
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error'].get('message')}")
                return reply.get("result", {})
            self._event(reply)

    def _event(self, message: dict) -> None:
        method, params = message.get("method"), message.get("params", {})
        if method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            self.console.append(ConsoleEntry(params.get("type", "log"), text, "console"))
        elif method == "Runtime.exceptionThrown":
            d = params.get("exceptionDetails", {})
            text = d.get("exception", {}).get("description") or d.get("text", "")
            self.console.append(ConsoleEntry("error", f"{text} (line {d.get('lineNumber')})", "exception"))
        elif method == "Log.entryAdded":
            e = params.get("entry", {})
            self.console.append(ConsoleEntry(e.get("level", "info"), f"{e.get('text', '')} {e.get('url', '')}".strip(),
                                             e.get("source", "log")))
        elif method:
            self._events.append(message)

    def _pump(self, seconds: float) -> None:
        """Take in the events Chromium sends for `seconds` (console messages arrive this way)."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            ready, _, _ = select.select([self._from_browser], [], [], left)
            if not ready:
                break
            self._buffer += os.read(self._from_browser, 1 << 20)
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                self._event(json.loads(raw))

    # ---------------------------------------------------------------- pages

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (JSON-able values)."""
        result = self.send("Runtime.evaluate", session=True, expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise BrowserError(f"{expression}: {result['exceptionDetails'].get('text')}")
        return result.get("result", {}).get("value")

    def open(self, url: str, ready: str = "true", settle_s: float = 0.3) -> None:
        """Load `url` and wait until the expression `ready` is true, then `settle_s` more."""
        self._events.clear()
        self.send("Page.navigate", session=True, url=url)
        self.wait_for(ready)
        self._pump(settle_s)

    def wait_for(self, expression: str) -> None:
        deadline = time.monotonic() + self.timeout_s
        while not self.evaluate(f"Boolean({expression})"):
            if time.monotonic() > deadline:
                raise BrowserError(f"the page did not get ready ({expression}) within {self.timeout_s:.0f} s")
            self._pump(0.1)

    def screenshot(self, clip: dict | None = None) -> bytes:
        """PNG of the viewport, or of `clip` ({x, y, width, height} in CSS pixels)."""
        params = {"format": "png"}
        if clip:
            params["clip"] = {**clip, "scale": 1}
        return base64.b64decode(self.send("Page.captureScreenshot", session=True, **params)["data"])

    def errors(self) -> list[ConsoleEntry]:
        return [e for e in self.console if e.level == "error"]
