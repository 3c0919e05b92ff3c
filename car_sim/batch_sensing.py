"""The sensing of N simulated cars at once (pure, no ROS): the batch twin of
:meth:`car_sim.vehicle.Vehicle.measure` for x, y, theta, phi.

A reading is ``quantise(true + bias + noise)`` (:class:`car_sim.vehicle.NoiseOptions`), per run and
bit for bit as the scalar car computes it:

- the bias is added only on runs with a nonzero bias (the scalar adds all four then, so an exact
  -0.0 survives on the other runs);
- the noise is each run's own ``random.Random(noise.seed).gauss`` stream, in the scalar draw order
  (x, y when ``position_std > 0``, theta when ``heading_std > 0``, phi when ``steering_std > 0``),
  added as ``x + (0.0 + z sigma)`` like ``x += rng.gauss(0.0, sigma)``;
- quantisation rounds halves away from zero (:func:`car_sim.sensing.quantise`).

The Gaussian streams are pre-drawn in blocks of measurements (:class:`GaussStreams`): the uniforms of
each run's Mersenne Twister come from numpy's MT19937 started in the very state
``random.Random(seed).getstate()`` gives (the same 53-bit doubles as ``random()``), and the
Box-Muller map of ``random.gauss`` (pairs: cos first, the sin value cached for the next draw) is
evaluated with :mod:`math`'s log, cos and sin (numpy's may differ from libm in the last bit), so the
numbers are exactly those of the scalar ``gauss`` calls, at well under half their cost.
"""
from __future__ import annotations

import math
import random
from typing import Sequence

import numpy as np

from car_sim.vehicle import NoiseOptions

TWOPI = 2.0 * math.pi   # random.TWOPI


def _generator(seed: int) -> np.random.Generator:
    """A numpy generator whose ``random()`` doubles equal ``random.Random(seed).random()``'s."""
    key = random.Random(seed).getstate()[1]
    bits = np.random.MT19937()
    bits.state = {"bit_generator": "MT19937",
                  "state": {"key": np.array(key[:624], dtype=np.uint32), "pos": key[624]}}
    return np.random.Generator(bits)


class GaussStreams:
    """Per-run streams of standard normals equal to successive ``random.Random(seed).gauss(0, 1)``."""

    def __init__(self, seeds: Sequence[int]):
        self._gens = [_generator(s) for s in seeds]
        self._cached: list[float | None] = [None] * len(seeds)   # random.Random.gauss_next

    def draw(self, counts: Sequence[int]) -> list[np.ndarray]:
        """The next ``counts[i]`` normals of stream i, for every stream (one numpy call per stream
        plus one :mod:`math` map over all of them)."""
        pairs = []
        for i, n in enumerate(counts):
            need = n - (self._cached[i] is not None)
            pairs.append((need + 1) // 2 if need > 0 else 0)
        u = [g.random(2 * p) for g, p in zip(self._gens, pairs)]
        flat = np.concatenate(u) if u else np.zeros(0)
        x2pi = (flat[0::2] * TWOPI).tolist()
        m = len(x2pi)
        g2rad = np.sqrt(-2.0 * np.fromiter(map(math.log, (1.0 - flat[1::2]).tolist()), float, m))
        cos = np.fromiter(map(math.cos, x2pi), float, m) * g2rad
        sin = np.fromiter(map(math.sin, x2pi), float, m) * g2rad
        z = np.empty(2 * len(cos))
        z[0::2], z[1::2] = cos, sin
        out, at = [], 0
        for i, (n, p) in enumerate(zip(counts, pairs)):
            own = z[at:at + 2 * p]
            at += 2 * p
            if self._cached[i] is not None and n > 0:
                own = np.concatenate(([self._cached[i]], own))
                self._cached[i] = None
            if len(own) > n:
                self._cached[i] = float(own[n])
            out.append(own[:n])
        return out


def quantise(values: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """:func:`car_sim.sensing.quantise` elementwise (``resolution`` <= 0: the value unchanged)."""
    on = resolution > 0.0
    res = np.where(on, resolution, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        steps = np.floor(np.abs(values) / res + 0.5)
        q = np.where(steps != 0.0, np.copysign(steps * res, values), 0.0)
    return np.where(on, q, values)


class BatchSensor:
    """The x, y, theta, phi readings of N runs (one :class:`car_sim.vehicle.NoiseOptions` each)."""

    def __init__(self, noises: Sequence[NoiseOptions], block: int = 1024):
        n = len(noises)
        self.std = np.array([(c.position_std, c.position_std, c.heading_std, c.steering_std) for c in noises],
                            dtype=float).reshape(n, 4)
        self.active = self.std > 0.0
        self.bias = np.array([(c.x_bias, c.y_bias, c.heading_bias, c.steering_bias) for c in noises],
                             dtype=float).reshape(n, 4)
        self.has_bias = np.any(self.bias != 0.0, axis=1)
        self.resolution = np.array([(c.position_resolution, c.position_resolution, c.heading_resolution,
                                     c.steering_resolution) for c in noises], dtype=float).reshape(n, 4)
        self.quantised = bool(np.any(self.resolution > 0.0))
        self._noisy = np.flatnonzero(self.active.any(axis=1))
        self._per = self.active.sum(axis=1)
        self._streams = GaussStreams([noises[i].seed for i in self._noisy])
        self._block = max(1, min(block, (1 << 18) // max(1, n)))
        self._buffer = np.zeros((0, n, 4))
        self._next = 0

    def _noise(self) -> np.ndarray:
        """The normals of this measurement, [N, 4] (0 where a component draws none)."""
        if self._next == len(self._buffer):
            b = self._block
            buffer = np.zeros((b, self.std.shape[0], 4))
            drawn = self._streams.draw([b * int(self._per[i]) for i in self._noisy])
            for i, z in zip(self._noisy, drawn):
                cols = np.flatnonzero(self.active[i])
                buffer[:, i, cols] = z.reshape(b, len(cols))
            self._buffer, self._next = buffer, 0
        z = self._buffer[self._next]
        self._next += 1
        return z

    def measure(self, state: np.ndarray) -> np.ndarray:
        """The readings ``[N, 4]`` of the true states ``state`` [N, 4] (a new array)."""
        m = state.copy()
        if self.has_bias.any():
            m = np.where(self.has_bias[:, None], m + self.bias, m)
        if len(self._noisy):
            m = np.where(self.active, m + (0.0 + self._noise() * self.std), m)
        if self.quantised:
            m = quantise(m, self.resolution)
        return m
