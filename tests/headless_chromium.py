"""Headless Chromium driven over the DevTools protocol on a pipe (`--remote-debugging-pipe`).

The protocol's messages are JSON separated by NUL bytes on file descriptors 3 (to the browser) and 4
(from it), so no websocket client is needed. `Chromium` opens one page, records every event, and answers
`network_bytes(url_part)` (bytes received by requests whose URL contains it), `console()` and
`exceptions()`; `screenshot(path)` writes a PNG.

Flags: `--headless` (Chromium's new headless mode), `--no-sandbox` (CI runs as root),
`--enable-unsafe-swiftshader` (software WebGL, which the rerun web viewer needs without a GPU; without it
Chromium 150 still falls back to it but warns that the fallback is deprecated), no `--disable-gpu` (not
needed: with no GPU the software path is taken), and the usual quiet flags so that nothing else talks to
the network.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-extensions",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--mute-audio",
    "--window-size=1600,1000",
)


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


class Chromium:
    """One headless browser with one page; use as a context manager."""

    def __init__(self, executable: str) -> None:
        self.executable = executable
        self.events: list[dict] = []
        self._replies: dict[int, dict] = {}
        self._next_id = 0
        self._lock = threading.Lock()
        self._session: str | None = None

    def __enter__(self) -> Chromium:
        self._profile = tempfile.TemporaryDirectory(prefix="chromium-profile-", ignore_cleanup_errors=True)
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def wire_fds() -> None:  # dup2 onto the same number keeps close-on-exec, hence set_inheritable
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self._process = subprocess.Popen(
            [self.executable, *FLAGS, "--remote-debugging-pipe", f"--user-data-dir={self._profile.name}",
             "about:blank"],
            preexec_fn=wire_fds, close_fds=False, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True)
        os.close(to_browser_r)
        os.close(from_browser_w)
        threading.Thread(target=self._read, daemon=True).start()
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t["targetId"] for t in targets if t["type"] == "page")
        self._session = self.call("Target.attachToTarget", {"targetId": page, "flatten": True})["sessionId"]
        for domain in ("Network", "Runtime", "Log", "Page"):
            self.call(f"{domain}.enable")
        return self

    def __exit__(self, *exc) -> None:
        """Close the browser, then end its whole process group before the profile is removed.

        Chromium's helper processes (renderer, GPU, crash handler) can outlive the main one and still write
        into the profile, which made its removal fail with "Directory not empty"."""
        try:
            self.call("Browser.close", timeout_s=10.0)
        except (OSError, TimeoutError):
            pass
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        self._end_group()
        os.close(self._to_browser)
        self._profile.cleanup()

    def _end_group(self, timeout_s: float = 10.0) -> None:
        """SIGKILL what is left of the browser's process group and wait (bounded) until it is gone."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                os.killpg(self._process.pid, signal.SIGKILL)
            except ProcessLookupError:
                return
            time.sleep(0.1)

    def _read(self) -> None:
        buffer = b""
        with os.fdopen(self._from_browser, "rb", buffering=0) as pipe:
            while chunk := pipe.read(1 << 16):
                buffer += chunk
                *messages, buffer = buffer.split(b"\0")
                for raw in messages:
                    message = json.loads(raw)
                    with self._lock:
                        if "id" in message:
                            self._replies[message["id"]] = message
                        else:
                            self.events.append(message)

    def call(self, method: str, params: dict | None = None, timeout_s: float = 30.0) -> dict:
        """Send one protocol command (to the page once attached) and return its result."""
        with self._lock:
            self._next_id += 1
            ident = self._next_id
        message = {"id": ident, "method": method, "params": params or {}}
        if self._session and not method.startswith("Target."):
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                reply = self._replies.pop(ident, None)
            if reply is not None:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            time.sleep(0.02)
        raise TimeoutError(f"{method}: no reply in {timeout_s} s")

    def open(self, url: str) -> None:
        self.call("Page.navigate", {"url": url})

    def _of(self, method: str) -> list[dict]:
        with self._lock:
            return [e["params"] for e in self.events if e.get("method") == method]

    def network_bytes(self, url_part: str) -> int:
        """Bytes received so far by the page's requests whose URL contains `url_part`."""
        ids = {p["requestId"] for p in self._of("Network.requestWillBeSent") if url_part in p["request"]["url"]}
        return sum(p["dataLength"] for p in self._of("Network.dataReceived") if p["requestId"] in ids)

    def console(self) -> list[str]:
        """The page's console messages, as text."""
        return [" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
                for p in self._of("Runtime.consoleAPICalled")]

    def exceptions(self) -> list[str]:
        return [p["exceptionDetails"].get("text", "") + " " + str(p["exceptionDetails"].get("exception", {})
                                                                   .get("description", ""))
                for p in self._of("Runtime.exceptionThrown")]

    def wait_until(self, predicate, timeout_s: float, poll_s: float = 0.25) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(poll_s)
        return predicate()

    def screenshot(self, path: Path) -> None:
        import base64

        path.write_bytes(base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"]))
