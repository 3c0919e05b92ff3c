"""Start-up shared by the project's executables: ``--help``, ``rclpy.init`` and building the node,
with a one-line message and exit code 2 for anything the user got wrong (bad ``-p`` values,
refused parameters, a malformed params file) instead of a traceback."""
from __future__ import annotations

import gc
import signal
import sys
from typing import Callable, TypeVar

import rclpy

NodeT = TypeVar("NodeT")


def create_node(executable: str, factory: Callable[[], NodeT], argv: list[str] | None,
                help_text: Callable[[], str], **init_options) -> tuple[NodeT | None, int]:
    """``(node, 0)``, or ``(None, exit_code)`` after printing help (0) or the error (2).
    ``init_options`` go to ``rclpy.init`` (e.g. ``signal_handler_options``). Help is printed
    before ROS starts: nothing is created, nothing is published."""
    argv = sys.argv if argv is None else argv
    if "--help" in argv[1:] or "-h" in argv[1:]:
        print(help_text())
        return None, 0
    try:
        rclpy.init(args=argv, **init_options)
    except Exception as exc:  # noqa: BLE001 - e.g. an unparsable -p value
        print(f"{executable}: error: {exc}", file=sys.stderr)
        return None, 2
    try:
        return factory(), 0
    except ValueError as exc:
        print(f"{executable}: error: {exc}", file=sys.stderr)
    except Exception as exc:  # noqa: BLE001 - e.g. a parameter of the wrong type in a params file
        print(f"{executable}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
    rclpy.try_shutdown()
    return None, 2


def freeze_heap() -> None:
    """Objects made at start-up live for the whole run: keep the cyclic GC from rescanning them
    on the hot path (its pauses would show as loop jitter)."""
    gc.collect()
    gc.freeze()


def stop_on_signals() -> Callable[[], bool]:
    """Make SIGINT and SIGTERM only ask to stop; returns ``stop_requested()``, true once one came.
    For nodes started with ``signal_handler_options=SignalHandlerOptions.NO``: rclpy's own handler
    would invalidate the context at once, before the node could drain or flush what it holds."""
    received: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: received.append(signum))
    return lambda: bool(received)
