"""car_common.ros.startup.stop_on_signals: SIGINT and SIGTERM only ask to stop."""
from __future__ import annotations

import os
import signal

import pytest

pytest.importorskip("rclpy")

from car_common.ros.startup import stop_on_signals  # noqa: E402


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_asks_to_stop_instead_of_raising(sig):
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        stop_requested = stop_on_signals()
        assert not stop_requested()
        os.kill(os.getpid(), sig)   # no KeyboardInterrupt, no exit: a flag
        assert stop_requested()
        assert stop_requested()     # and it stays set
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
