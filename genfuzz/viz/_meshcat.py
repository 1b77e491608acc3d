"""meshcat, imported only when a viewer or a replay is asked for."""

from __future__ import annotations

import importlib.util
from functools import lru_cache
from pathlib import Path

from ..exceptions import MeshcatNotFound


def require() -> Path:
    """The folder of the installed meshcat package.

    Raises:
        MeshcatNotFound: meshcat is not installed.

    """
    try:
        spec = importlib.util.find_spec("meshcat")
    except (ImportError, ValueError):
        spec = None
    if spec is None or spec.origin is None:
        raise MeshcatNotFound()
    return Path(spec.origin).parent


@lru_cache(maxsize=1)
def viewer_script() -> str:
    """The viewer JavaScript of meshcat (``main.min.js``), to inline in a page."""
    path = require() / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise MeshcatNotFound()
    return path.read_text(encoding="utf-8")
