"""``python -m genfuzz`` (and the ``genfuzz`` command) runs the command line."""

import gc

from .cli import main


def entry() -> int:
    """The command line as a process: :func:`genfuzz.cli.main`, then a quick exit.

    The interpreter's last full garbage collection walks every object the run
    left (numba's and Pinocchio's among them: 0.2–0.5 s); freezing them first
    skips that walk. Only the process's own exit is affected: ``main`` called
    from Python collects as usual.
    """
    code = main()
    gc.freeze()
    return code


if __name__ == "__main__":
    raise SystemExit(entry())
