"""numpy against numba for the batch vehicle's step (RK4, 4 substeps, eq. (4)) over N runs.

The measurement behind the choice of numpy for :mod:`car_sim.batch_vehicle` (issue 12, item 2).
numba is NOT a requirement; to repeat it: ``python -m venv /tmp/nb && /tmp/nb/bin/pip install
numba==0.68.1 && /tmp/nb/bin/python benchmarks/bench_numba_step.py``. It prints, per N, the wall
time of one step of all N runs with numpy (as BatchVehicle does it) and with an njit loop, and
whether each equals the scalar :func:`car_sim.integrate.rk4_step` arithmetic (``math``) bit for bit.
"""
from __future__ import annotations

import math
import time

import numba
import numpy as np


def _f(x, y, th, ph, v1, v2, wb):
    return (np.cos(th) * v1, np.sin(th) * v1, np.tan(ph) / wb * v1, v2)


def _rk4_np(x, y, th, ph, v1, v2, wb, h):
    k1 = _f(x, y, th, ph, v1, v2, wb)
    k2 = _f(x + 0.5 * h * k1[0], y + 0.5 * h * k1[1], th + 0.5 * h * k1[2], ph + 0.5 * h * k1[3], v1, v2, wb)
    k3 = _f(x + 0.5 * h * k2[0], y + 0.5 * h * k2[1], th + 0.5 * h * k2[2], ph + 0.5 * h * k2[3], v1, v2, wb)
    k4 = _f(x + h * k3[0], y + h * k3[1], th + h * k3[2], ph + h * k3[3], v1, v2, wb)
    s = h / 6.0
    return (x + s * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]), y + s * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
            th + s * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]), ph + s * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]))


def step_np(q, v1, v2, wb, period, sub=4):
    """The numpy step, as car_sim.batch_vehicle does it."""
    x, y, th, ph = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    h = period / sub
    for _ in range(sub):
        x, y, th, ph = _rk4_np(x, y, th, ph, v1, v2, wb, h)
    return np.column_stack((x, y, th, ph))


def _deriv(th, ph, a, b, w):
    return math.cos(th) * a, math.sin(th) * a, math.tan(ph) / w * a, b


_deriv_nb = numba.njit(_deriv)


def _rk4_scalar(deriv, x, y, th, ph, a, b, w, h):
    k1 = deriv(th, ph, a, b, w)
    k2 = deriv(th + 0.5 * h * k1[2], ph + 0.5 * h * k1[3], a, b, w)
    k3 = deriv(th + 0.5 * h * k2[2], ph + 0.5 * h * k2[3], a, b, w)
    k4 = deriv(th + h * k3[2], ph + h * k3[3], a, b, w)
    s = h / 6.0
    return (x + s * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]), y + s * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
            th + s * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]), ph + s * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]))


@numba.njit
def step_nb(q, v1, v2, wb, period, sub=4):
    """The same step as an njit loop over runs (math.* inside numba)."""
    out = np.empty_like(q)
    h = period / sub
    s = h / 6.0
    for i in range(q.shape[0]):
        x, y, th, ph = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        a, b, w = v1[i], v2[i], wb[i]
        for _ in range(sub):
            k1 = _deriv_nb(th, ph, a, b, w)
            k2 = _deriv_nb(th + 0.5 * h * k1[2], ph + 0.5 * h * k1[3], a, b, w)
            k3 = _deriv_nb(th + 0.5 * h * k2[2], ph + 0.5 * h * k2[3], a, b, w)
            k4 = _deriv_nb(th + h * k3[2], ph + h * k3[3], a, b, w)
            x, y, th, ph = (x + s * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
                            y + s * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
                            th + s * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
                            ph + s * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]))
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = x, y, th, ph
    return out


def step_py(q, v1, v2, wb, period, sub=4):
    """The scalar arithmetic (math, one run after the other): the reference of the bitwise check."""
    h = period / sub
    out = []
    for i in range(len(q)):
        x, y, th, ph = (float(v) for v in q[i])
        for _ in range(sub):
            x, y, th, ph = _rk4_scalar(_deriv, x, y, th, ph, float(v1[i]), float(v2[i]), float(wb[i]), h)
        out.append((x, y, th, ph))
    return np.array(out)


def main() -> int:
    rng = np.random.default_rng(0)
    print(f"numba {numba.__version__}, numpy {np.__version__}")
    for n in (1, 10, 100, 1000):
        q = rng.uniform(-1.4, 1.4, (n, 4))
        v1, v2, wb = rng.uniform(-3, 3, n), rng.uniform(-5, 5, n), np.ones(n)
        step_nb(q, v1, v2, wb, 0.001)   # compile
        ref = step_py(q, v1, v2, wb, 0.001)
        reps = max(20, 20000 // n)
        for name, fn in (("numpy", step_np), ("numba", step_nb)):
            t0 = time.perf_counter()
            for _ in range(reps):
                r = fn(q, v1, v2, wb, 0.001)
            dt = (time.perf_counter() - t0) / reps
            print(f"N={n:5d} {name}: {dt * 1e6:8.1f} us/step {n / dt:12,.0f} run-steps/s "
                  f"bitwise == math: {np.array_equal(r, ref)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
