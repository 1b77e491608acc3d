"""Headless Chromium driven over the DevTools protocol, for the viz tests.

Only loopback: Chromium's debugging port is bound to 127.0.0.1, the pages
are files or the genfuzz server on 127.0.0.1, and background networking is
off. Every request a page makes is recorded (``requests``).
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-default-apps",
    "--disable-extensions",
    "--remote-debugging-address=127.0.0.1",
    "--remote-debugging-port=0",
]


def chromium_path() -> str | None:
    """The Chromium binary, or None when it is not installed (the browser tests skip).

    Installing it is the set-up's job (README, ``.ci/run``), never a test's.
    """
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Browser:
    """One headless Chromium with one page.

    Args:
        binary: Chromium executable.
        size: Window size (width, height) [px].

    """

    def __init__(self, binary: str, size: tuple[int, int] = (1280, 720)) -> None:
        self._dir = tempfile.mkdtemp(prefix="genfuzz-chromium-")
        self.proc = subprocess.Popen(
            [binary, *FLAGS, f"--user-data-dir={self._dir}", f"--window-size={size[0]},{size[1]}"]
            + ["about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.loop = asyncio.new_event_loop()
        asyncio.set_event_loop(self.loop)
        self.requests: list[str] = []
        self.console: list[str] = []
        self._id = 0
        self._pending: dict[int, asyncio.Future[Any]] = {}
        port_file = Path(self._dir) / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not port_file.exists() or not port_file.read_text().strip():
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not start")
            time.sleep(0.05)
        self.port = int(port_file.read_text().split()[0])
        pages: list[dict[str, Any]] = []
        while not pages and time.monotonic() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/list") as r:
                pages = [p for p in json.load(r) if p.get("type") == "page"]
            time.sleep(0.05)
        self.loop.run_until_complete(self._connect(pages[0]["webSocketDebuggerUrl"]))
        self.send("Network.enable")
        self.send("Page.enable")
        self.send("Runtime.enable")

    async def _connect(self, url: str) -> None:
        from tornado.websocket import websocket_connect

        self._ws = await websocket_connect(url, max_message_size=256 * 2**20)
        self._reader = self.loop.create_task(self._read())

    async def _read(self) -> None:
        while True:
            message = await self._ws.read_message()
            if message is None:
                return
            data = json.loads(message)
            if "id" in data:
                future = self._pending.pop(data["id"], None)
                if future is not None and not future.done():
                    future.set_result(data)
            elif data.get("method") == "Network.requestWillBeSent":
                self.requests.append(data["params"]["request"]["url"])
            elif data.get("method") == "Runtime.consoleAPICalled":
                args = data["params"].get("args", [])
                self.console.append(
                    " ".join(str(a.get("value", a.get("description"))) for a in args)
                )

    def send(self, method: str, timeout: float = 60.0, **params: Any) -> dict[str, Any]:
        """Call a DevTools method; return its result."""
        self._id += 1
        future: asyncio.Future[Any] = self.loop.create_future()
        self._pending[self._id] = future
        message = json.dumps({"id": self._id, "method": method, "params": params})
        data = self.loop.run_until_complete(self._call(message, future, timeout))
        if "error" in data:
            raise RuntimeError(f"{method}: {data['error']}")
        return data.get("result", {})

    async def _call(self, message: str, future: asyncio.Future[Any], timeout: float) -> Any:
        await self._ws.write_message(message)
        return await asyncio.wait_for(future, timeout)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        result = self.send("Runtime.evaluate", expression=expression, returnByValue=True)
        return result.get("result", {}).get("value")

    def navigate(self, url: str) -> None:
        self.send("Page.navigate", url=url)

    def wait_for(self, expression: str, timeout: float = 30.0) -> Any:
        """Poll ``expression`` until it is truthy; return its value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
            except RuntimeError:
                value = None
            if value:
                return value
            self.loop.run_until_complete(asyncio.sleep(0.1))
        raise TimeoutError(f"page never made {expression!r} true")

    def screenshot(self, path: str | Path | None = None) -> np.ndarray:
        """The page as an RGB array (H, W, 3); also written to ``path`` as PNG."""
        from PIL import Image

        data = base64.b64decode(self.send("Page.captureScreenshot", format="png")["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def close(self) -> None:
        try:
            if hasattr(self, "_ws"):
                self._ws.close()
                self.loop.run_until_complete(asyncio.sleep(0.05))
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.loop.close()
            shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def remote_requests(urls: list[str]) -> list[str]:
    """The URLs that would leave the machine.

    That is any scheme but file, data, blob, about and chrome, and any host
    but loopback.
    """
    out = []
    for url in urls:
        scheme, _, rest = url.partition(":")
        if scheme in ("file", "data", "blob", "about", "chrome", "devtools"):
            continue
        host = rest.lstrip("/").split("/")[0].rsplit(":", 1)[0]
        if scheme in ("http", "https", "ws", "wss") and host in ("127.0.0.1", "localhost", "[::1]"):
            continue
        out.append(url)
    return out


def drawn_fraction(image: np.ndarray, background: np.ndarray | None = None) -> float:
    """Share of pixels that differ from the page background (meshcat's sky gradient).

    The background of each row is taken as that row's median colour, so the
    vertical gradient counts as empty and the robot, ghost, lines and labels
    count as drawn.
    """
    img = image.astype(float)
    rows = np.median(img, axis=1, keepdims=True) if background is None else background
    return float(np.mean(np.max(np.abs(img - rows), axis=2) > 40))
