"""Vectorised helpers for the chapter laws' batch paths (pure, numpy; not a strategy).

Elementwise twins of :func:`car_control.chained.guarded_chained_state` and
:func:`car_control.chained.chained_inputs_to_car` (eqs. (8)-(9)), with the same operations in the
same order, and the per-run bookkeeping the batch laws share: the distinct references of a batch
(sampled once each) and a ``pow`` that rounds as libm's does.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from car_control.chained import STEERING_MARGIN


def distinct_references(owner: Any, references: Sequence[Any]) -> tuple[list[Any], np.ndarray]:
    """The distinct objects of ``references`` and, per run, the index of its object among them.

    Cached on ``owner`` while the same sequence object is passed again (the batch runner passes
    one list for the whole run), so the search costs once per batch.
    """
    cached = getattr(owner, "_batch_refs", None)
    if cached is None or cached[0] is not references:
        unique: dict[int, int] = {}
        objects: list[Any] = []
        index = np.empty(len(references), dtype=np.int64)
        for i, reference in enumerate(references):
            j = unique.setdefault(id(reference), len(objects))
            if j == len(objects):
                objects.append(reference)
            index[i] = j
        cached = owner._batch_refs = (references, objects, index)
    return cached[1], cached[2]


def per_run(rows: list[tuple[float, ...]], index: np.ndarray) -> np.ndarray:
    """``rows`` (one tuple per distinct reference) as an array [N, len(tuple)], one row per run."""
    return np.array(rows, dtype=float)[index]


def _power_matches_libm(samples: int = 2048) -> bool:
    """Whether numpy's general ``power`` loop equals libm's ``pow`` on a fixed probe (it does under
    :data:`car_tools.batch_run.EXACT_NUMPY_ENV`; numpy's AVX-512 ``power`` differs in the last bit for
    a few percent of arguments)."""
    x = np.cos(np.random.default_rng(0).uniform(-4.0, 4.0, samples))
    return np.array_equal(np.power(x, np.full(x.shape, 2.0)), np.array([v ** 2.0 for v in x]))


_POWER_EXACT = _power_matches_libm()


def libm_pow(base: np.ndarray, exponent: float) -> np.ndarray:
    """``base ** exponent`` elementwise as Python's float ``**`` (libm ``pow``) rounds it, or as near as
    this numpy can.

    ``pow(x, 1) = x`` exactly. For other exponents numpy's general loop (an exponent array; a
    scalar 2 would square, ``x * x``, which differs from ``pow(x, 2)`` in the last bit for ~0.1% of
    x) is libm's ``pow`` where numpy's power matches it (:data:`car_tools.batch_run.EXACT_NUMPY_ENV`);
    where it does not (AVX-512), ``x * x`` is the closer for exponent 2 and is used.
    """
    base = np.asarray(base, dtype=float)
    if exponent == 1:
        return base.copy()
    if exponent == 2 and not _POWER_EXACT:
        return base * base
    return np.power(base, np.full(base.shape, float(exponent)))


def guarded_chained_states(states: np.ndarray, wheelbase: float, heading_margin: float
                           ) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`car_control.chained.guarded_chained_state` for states [N, 4]: eq. (8) with both guards.

    Returns ``((x1, x2, x3, x4), theta_used, phi_used, chained_singularity, steering_singularity)``,
    the last two boolean arrays [N] (rows whose heading / steering angle was moved).
    """
    x, y, theta, phi = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
    m = heading_margin
    c = np.cos(theta)
    moved = ~(np.abs(c) >= m)                       # clamp_heading_for_chained
    if moved.any():
        sgn = np.where(np.sin(theta) >= 0, 1.0, -1.0)
        theta_m = np.arctan2(sgn * math.sqrt(1.0 - m * m), np.where(c >= 0, m, -m))
        theta = np.where(moved, theta_m, theta)
    phi, limited = clamp_steerings(phi)
    c = np.cos(theta)                               # to_chained (8)
    chained = (x, np.tan(phi) / (wheelbase * c * c * c), np.tan(theta), y)
    return chained, theta, phi, moved, limited


def chained_inputs_to_cars(u1: np.ndarray, u2: np.ndarray, theta: np.ndarray, phi: np.ndarray,
                           wheelbase: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`car_control.chained.chained_inputs_to_car` elementwise, eq. (9)."""
    c = np.cos(theta)
    sp, cp = np.sin(phi), np.cos(phi)
    v1 = u1 / c
    v2 = -3.0 * np.sin(theta) * sp * sp * u1 / (wheelbase * c * c) + wheelbase * c * c * c * cp * cp * u2
    return v1, v2


def clamp_steerings(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`car_control.chained.clamp_steering` with ``STEERING_MARGIN``, elementwise: (phi, limited)."""
    limit = 0.5 * math.pi - STEERING_MARGIN
    limited = ~(np.abs(phi) <= limit)
    return np.where(limited, np.copysign(limit, phi), phi), limited
