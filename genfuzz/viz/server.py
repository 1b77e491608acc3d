"""A meshcat server on the loopback interface only, in its own process.

meshcat 0.3.2's ``ZMQWebSocketBridge`` binds its ZMQ socket to the host it
is given (127.0.0.1 by default) but starts its web server with tornado's
``Application.listen(port)``, which binds every interface. Here the bridge's
application is made to listen on the bridge's host, so both sockets are on
127.0.0.1. The server runs in a child process (``_bridge.py``, which imports
nothing of genfuzz) so that serving the page does not slow the simulation.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
from pathlib import Path

from .._network import LOOPBACK, is_loopback
from ..exceptions import VizError
from ._meshcat import require

#: The only interface the server listens on (genfuzz's one loopback rule).
HOST = LOOPBACK

#: Seconds to wait for the server to report its URLs.
START_TIMEOUT_S = 30.0


class MeshcatServer:
    """A loopback meshcat server in a child process.

    Args:
        host: Interface to listen on; loopback addresses only.

    Attributes:
        zmq_url: Where commands are sent (``tcp://127.0.0.1:PORT``).
        web_url: The viewer page (``http://127.0.0.1:PORT/static/``).
        pid: Process id of the server.

    Raises:
        MeshcatNotFound: meshcat is not installed.
        VizError: The server did not start.

    """

    def __init__(self, host: str = HOST) -> None:
        if not is_loopback(host) or ":" in host:  # the bridge takes an IPv4 loopback
            raise VizError(f"the viewer listens on loopback only, not on {host!r}")
        require()
        self._proc = subprocess.Popen(
            [
                sys.executable,
                "-u",
                str(Path(__file__).resolve().parent / "_bridge.py"),
                host,
                str(os.getpid()),  # the bridge ends when this process does
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        self.pid = self._proc.pid
        try:
            urls = self._read_urls()
        except BaseException:
            self.close()
            raise
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]

    def _read_urls(self) -> dict[str, str]:
        assert self._proc.stdout is not None
        urls: dict[str, str] = {}
        deadline = time.monotonic() + START_TIMEOUT_S
        buffer = b""
        while len(urls) < 2:
            left = deadline - time.monotonic()
            if left <= 0:
                raise VizError(f"the meshcat server did not start within {START_TIMEOUT_S:g} s")
            ready, _, _ = select.select([self._proc.stdout], [], [], min(left, 0.2))
            if ready:
                chunk = os.read(self._proc.stdout.fileno(), 4096)
                if not chunk:
                    code = self._proc.wait()
                    raise VizError(f"the meshcat server exited with code {code} before starting")
                buffer += chunk
                *lines, rest = buffer.split(b"\n")
                buffer = rest
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
        return urls

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._proc.poll() is None

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._proc.stdout is not None:
            self._proc.stdout.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
