"""The keys of ``car teleop`` and what they command (pure, no ROS, no terminal).

The layout of teleop_twist_keyboard, plus the arrow keys and space::

    u  i  o        i / up arrow: forward          , / down arrow: backward
    j  k  l        u o: forward turning left / right (left / right arrow too)
    m  ,  .        m .: backward turning          j l: turn on the spot (a car holds its steering)
                   k or space: stop

    q / z: all speeds x1.1 / x0.9    w / x: linear speed only    e / c: yaw rate only

A key sets the command (linear.x = speed * a, angular.z = turn * b for the key's (a, b)); the command
is held for ``key_timeout`` seconds after the last key (holding a key repeats it), then zero. A
key_timeout of 0 holds it until the next key.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

#: key -> (linear factor, angular factor), teleop_twist_keyboard's moveBindings (holonomic keys left out)
MOVES: dict[str, tuple[float, float]] = {
    "i": (1.0, 0.0), "o": (1.0, -1.0), "j": (0.0, 1.0), "l": (0.0, -1.0), "u": (1.0, 1.0),
    ",": (-1.0, 0.0), ".": (-1.0, 1.0), "m": (-1.0, -1.0),
    "up": (1.0, 0.0), "down": (-1.0, 0.0), "left": (1.0, 1.0), "right": (1.0, -1.0),
    "k": (0.0, 0.0), "space": (0.0, 0.0),
}
#: key -> (speed factor, turn factor), teleop_twist_keyboard's speedBindings
SPEEDS: dict[str, tuple[float, float]] = {
    "q": (1.1, 1.1), "z": (0.9, 0.9), "w": (1.1, 1.0), "x": (0.9, 1.0), "e": (1.0, 1.1), "c": (1.0, 0.9),
}
#: escape sequences of the arrow keys (xterm, normal and application cursor mode)
ARROWS = {b"\x1b[A": "up", b"\x1b[B": "down", b"\x1b[C": "right", b"\x1b[D": "left",
          b"\x1bOA": "up", b"\x1bOB": "down", b"\x1bOC": "right", b"\x1bOD": "left"}
#: keys that end an interactive session (Ctrl-C also does, as a signal)
QUIT = {"\x03", "\x04"}

HELP = __doc__.split("::", 1)[1].split("A key sets", 1)[0].rstrip() + (
    "\n\n    Ctrl-C: quit (publishes a stop first)")

_TOKEN = re.compile(r"^(?P<key>space|up|down|left|right|.)(?:\*(?P<count>\d+))?$")


def key_names(data: bytes) -> list[str]:
    """The keys in bytes read from a terminal: single characters, arrow escapes as names, a space
    as ``space``; other escape sequences are skipped."""
    keys: list[str] = []
    i = 0
    while i < len(data):
        if data[i:i + 1] == b"\x1b":
            seq = data[i:i + 3]
            if seq in ARROWS:
                keys.append(ARROWS[seq])
                i += 3
                continue
            i += 1           # a lone Esc or an unknown sequence: skip its introducer
            continue
        ch = chr(data[i])
        keys.append("space" if ch == " " else ch)
        i += 1
    return keys


def parse_script(text: str) -> list[str]:
    """A ``--script`` as one key per publish period: whitespace-separated tokens ``KEY`` or
    ``KEY*N`` (N periods), KEY one character or ``space``, ``up``, ``down``, ``left``, ``right``.
    ValueError names a bad token."""
    keys: list[str] = []
    for token in text.split():
        m = _TOKEN.match(token)
        if m is None:
            raise ValueError(f"--script: bad token {token!r}: use KEY or KEY*N (e.g. 'i*20 u*10 space')")
        key, count = m["key"], int(m["count"] or 1)
        if key not in MOVES and key not in SPEEDS:
            raise ValueError(f"--script: unknown key {key!r} in {token!r}; keys: "
                             f"{' '.join(sorted(set(MOVES) | set(SPEEDS)))}")
        if count > 100_000:
            raise ValueError(f"--script: {token!r} repeats more than 100000 times")
        keys.extend([key] * count)
    return keys


@dataclass
class Teleop:
    """The command state: speeds (m/s, rad/s), the current move and when it was set (s)."""

    speed: float
    turn: float
    key_timeout: float
    max_speed: float
    max_turn: float
    move: tuple[float, float] = (0.0, 0.0)
    set_at: float = -math.inf

    def press(self, key: str, now: float) -> bool:
        """Apply a key at ``now`` (s); False for a key that means nothing."""
        if key in MOVES:
            self.move, self.set_at = MOVES[key], now
            return True
        if key in SPEEDS:
            a, b = SPEEDS[key]
            self.speed = min(self.speed * a, self.max_speed)
            self.turn = min(self.turn * b, self.max_turn)
            return True
        return False

    def command(self, now: float) -> tuple[float, float]:
        """(linear.x m/s, angular.z rad/s) to publish at ``now``: zero once the key timed out."""
        if self.key_timeout > 0 and now - self.set_at > self.key_timeout:
            return 0.0, 0.0
        v, w = self.speed * self.move[0], self.turn * self.move[1]
        return (v if math.isfinite(v) else 0.0) + 0.0, (w if math.isfinite(w) else 0.0) + 0.0

    def status(self) -> str:
        return f"speed {self.speed:.3g} m/s, turn {self.turn:.3g} rad/s"
