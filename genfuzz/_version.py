"""genfuzz's version, the one place it is written (pyproject.toml reads it).

A module of its own, importing nothing: the report layer and the CLI take the
version from here without importing the package root (and with it the loop).
"""

__version__ = "0.1.0"
