"""A Ctrl-C while the ``streamreen`` command is still importing its libraries."""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any


def _leave(signum: int, frame: Any) -> None:
    sys.stderr.write("interrupted\n")
    sys.stderr.flush()
    os._exit(130)  # nothing is open or running yet


def quiet_interrupt_while_starting() -> None:
    """When this process is the ``streamreen`` command starting up (``python -m
    streamreen``, or the console script), make a Ctrl-C end it at once with exit 130 and
    no traceback, until :func:`restore_interrupt` (``streamreen._cli.main``) takes over.
    That holds also where the process was started ignoring SIGINT (a background job of a
    script, ``nohup``), as the run's own handler does: a signal sent while it starts must not
    be lost, leaving a run that nothing asked to stop. A program that imports streamreen
    keeps its own handling."""
    argv0 = sys.argv[0] if sys.argv else ""
    if argv0 != "-m" and os.path.basename(argv0) != "streamreen":  # "-m": while runpy finds the module
        return
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) in (signal.default_int_handler, signal.SIG_IGN):
        signal.signal(signal.SIGINT, _leave)


def restore_interrupt() -> None:
    """Ctrl-C raises KeyboardInterrupt again."""
    if signal.getsignal(signal.SIGINT) is _leave:
        signal.signal(signal.SIGINT, signal.default_int_handler)
