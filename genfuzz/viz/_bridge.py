"""The loopback meshcat server process (run as a script by :mod:`.server`).

meshcat's ``ZMQWebSocketBridge`` starts its web server with tornado's
``Application.listen(port)``, which binds every interface; here the
application listens on the bridge's host only. Prints ``zmq_url=…`` and
``web_url=…``, then serves until SIGTERM or until its parent (the genfuzz
process, whose pid is the second argument) ends, however it ends. Imports
nothing of genfuzz but the standard-library module ``genfuzz/_process.py``
(loaded by path, without the package).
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


def _die_with_parent(parent: int) -> None:
    """genfuzz._process.die_with_parent, loaded without importing genfuzz."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "_process.py"
    spec = importlib.util.spec_from_file_location("_genfuzz_process", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.die_with_parent(parent, ignore_sigint=True)


def main(argv: list[str]) -> None:
    """Serve on ``argv[0]`` (127.0.0.1 by default) until stopped or orphaned (``argv[1]``)."""
    host = argv[0] if argv else "127.0.0.1"
    if not host.startswith("127."):
        raise SystemExit(f"loopback only, not {host!r}")
    if len(argv) > 1:
        _die_with_parent(int(argv[1]))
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
