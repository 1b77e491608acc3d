"""The loopback meshcat server process (run as a script by :mod:`.server`).

meshcat's ``ZMQWebSocketBridge`` starts its web server with tornado's
``Application.listen(port)``, which binds every interface; here the
application listens on the bridge's host only. Prints ``zmq_url=…`` and
``web_url=…``, then serves until SIGTERM. Imports nothing of genfuzz.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any


def loopback_bridge(host: str) -> Any:
    """The meshcat bridge with its web server bound to ``host`` only."""
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> Any:
            app = super().make_app()
            listen_all = app.listen

            def listen(port: int, address: str = "", **kwargs: Any) -> Any:
                return listen_all(port, address=self.host, **kwargs)

            app.listen = listen
            return app

    return LoopbackBridge(host=host)


def main(argv: list[str]) -> None:
    """Serve on ``argv[0]`` (127.0.0.1 by default) until stopped."""
    host = argv[0] if argv else "127.0.0.1"
    if not host.startswith("127."):
        raise SystemExit(f"loopback only, not {host!r}")
    bridge = loopback_bridge(host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    devnull = open(os.devnull, "w")  # noqa: SIM115 - for the life of the process
    sys.stdout = sys.stderr = devnull
    loop = bridge.ioloop
    signal.signal(signal.SIGTERM, lambda *_: loop.add_callback_from_signal(loop.stop))
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main(sys.argv[1:])
