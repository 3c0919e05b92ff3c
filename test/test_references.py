"""Sect. 3.1 reference generation: (21)-(24), chained references, timing law, sampled table."""
import math

import numpy as np
import pytest

from car_common.types import DriveCommand
from car_control.chained import to_chained
from car_control.curves import make_curve
from car_control.reference.flat_output import (
    RestToRestTiming,
    TimedCurve,
    car_reference,
    chained_reference,
    heading_rates,
)
from car_control.reference.trajectory import SampledTrajectory
from car_sim.vehicle import Vehicle, VehicleConfig


def _open_loop(curve, wheelbase, duration, dt=0.001):
    """Drive the simulated car with v_d1, v_d2 from the reference initial state."""
    ref0 = car_reference(curve.sample(0.0), wheelbase)
    veh = Vehicle(VehicleConfig(wheelbase=wheelbase), (ref0.x, ref0.y, ref0.theta, ref0.phi))
    worst = 0.0
    for k in range(int(round(duration / dt))):
        mid = car_reference(curve.sample(k * dt + dt / 2), wheelbase)  # midpoint hold: second-order accurate
        veh.step(DriveCommand(mid.v1, mid.v2), dt)
        ref = car_reference(curve.sample((k + 1) * dt), wheelbase)
        q = veh.state
        worst = max(worst, abs(q[0] - ref.x), abs(q[1] - ref.y),
                    abs(math.remainder(q[2] - ref.theta, 2 * math.pi)), abs(q[3] - ref.phi))
    return worst


@pytest.mark.parametrize("name,params,direction,wheelbase", [
    ("sinusoid", {}, "forward", 1.0), ("circle", {}, "forward", 0.1), ("circle", {}, "backward", 0.1),
    ("eight", {}, "forward", 0.1), ("eight", {}, "backward", 0.5), ("line", {"heading": 2.0}, "backward", 1.0)])
def test_reference_inputs_reproduce_the_reference(name, params, direction, wheelbase):
    assert _open_loop(make_curve(name, params, direction), wheelbase, 4.0) < 1e-4


def test_circle_values_of_the_chapter():
    ell, R, w = 0.1, 2.0, 0.5
    ref = car_reference(make_curve("circle", {"radius": R, "angular_velocity": w}).sample(0.0), ell)
    assert ref[:6] == pytest.approx((0.0, 0.0, 0.0, math.atan(ell / R), R * w, 0.0)) and ref.guard == ""
    back = car_reference(make_curve("circle", {"radius": R, "angular_velocity": w}, "backward").sample(0.0), ell)
    assert abs(back.theta) == pytest.approx(math.pi) and back.phi == pytest.approx(-math.atan(ell / R))
    assert back.v1 == pytest.approx(-R * w)


def test_phi_and_v2_against_finite_differences():
    ell = 0.4
    curve = make_curve("eight", {"size": 1.5, "angular_frequency": 0.8})
    h = 1e-5
    for t in (0.2, 1.7, 3.3):
        ref = car_reference(curve.sample(t), ell)
        p, m = car_reference(curve.sample(t + h), ell), car_reference(curve.sample(t - h), ell)
        assert (p.phi - m.phi) / (2 * h) == pytest.approx(ref.v2, rel=1e-6)                   # (20), (24)
        assert (p.theta - m.theta) / (2 * h) == pytest.approx(math.tan(ref.phi) / ell * ref.v1, rel=1e-6)  # (19)
        th, dth, ddth = heading_rates(curve.sample(t))
        thp, dthp, _ = heading_rates(curve.sample(t + h))
        thm, dthm, _ = heading_rates(curve.sample(t - h))
        assert th == pytest.approx(ref.theta)
        assert (thp - thm) / (2 * h) == pytest.approx(dth, rel=1e-6)
        assert (dthp - dthm) / (2 * h) == pytest.approx(ddth, rel=1e-6)


def test_chained_reference_matches_transform_of_car_reference():
    wheelbase = 1.0
    for t in (0.0, 0.3, 0.77):
        s = make_curve("sinusoid").sample(t)
        ref = car_reference(s, wheelbase)
        c = chained_reference(s, wheelbase)
        assert c[:4] == pytest.approx(to_chained(ref.x, ref.y, ref.theta, ref.phi, wheelbase))
        assert c.u1 == pytest.approx(1.0)
        assert c.u2 == pytest.approx(-math.pi ** 3 * math.cos(math.pi * t))  # (27)
    assert chained_reference(make_curve("sinusoid").sample(0.0), wheelbase)[:4] == pytest.approx((0, 0, math.pi, 0))
    singular = chained_reference(make_curve("circle").sample(math.pi / 2), wheelbase)
    assert singular.guard == "chained_singularity" and all(math.isfinite(v) for v in singular[:6])


def test_zero_velocity_is_guarded():
    cusp = make_curve("cusp")
    ref = car_reference(cusp.sample(2.0), 1.0)
    assert ref.guard == "zero_velocity" and ref.v1 == 0.0 and ref.theta == pytest.approx(0.0)
    near = car_reference(cusp.sample(2.0 - 1e-4), 1.0)
    assert near.theta == pytest.approx(0.0, abs=1e-6) and abs(near.phi) < 1e-3  # continuous through the cusp


def test_timed_curve_rest_to_rest():
    wheelbase = 0.5
    geometry = make_curve("eight", {"angular_frequency": 1.0})
    timed = TimedCurve(geometry, RestToRestTiming(length=math.pi, duration=5.0))
    start = timed.sample(0.0)
    assert (start.dx, start.dy) == (0.0, 0.0)
    ref = car_reference(start, wheelbase)
    geo = car_reference(geometry.sample(0.0), wheelbase)
    assert ref.guard == "" and ref.theta == pytest.approx(geo.theta) and ref.phi == pytest.approx(geo.phi)
    assert ref.v1 == 0.0 and ref.v2 == 0.0
    # Derivatives by the chain rule agree with finite differences, and the inputs reproduce it.
    h = 1e-5
    for t in (0.7, 2.5, 4.1):
        s, p, m = timed.sample(t), timed.sample(t + h), timed.sample(t - h)
        assert [(p.x - m.x) / (2 * h), (p.ddx - m.ddx) / (2 * h), (p.ddy - m.ddy) / (2 * h)] == pytest.approx(
            [s.dx, s.dddx, s.dddy], rel=1e-5, abs=1e-6)
    assert _open_loop(timed, wheelbase, 5.0) < 1e-4
    with pytest.raises(ValueError):
        RestToRestTiming(0.0, 1.0)


def test_sampled_trajectory_exact_at_nodes_and_interpolates():
    wheelbase = 0.1
    curve = make_curve("circle")
    table = SampledTrajectory.from_curve(curve, start_time=2.0, duration=3.0, sample_period=0.01, wheelbase=wheelbase)
    assert len(table) == 301 and table.start_time == pytest.approx(2.0) and table.duration == pytest.approx(3.0)
    for i in (0, 1, 150, 300):
        s = table.sample(2.0 + i * 0.01)
        c = curve.sample(i * 0.01)
        assert (s.x, s.y, s.dx, s.dy, s.ddx, s.ddy) == (table.x[i], table.y[i], table.dx[i], table.dy[i],
                                                        table.ddx[i], table.ddy[i])
        assert (s.x, s.y, s.dx, s.ddy) == pytest.approx((c.x, c.y, c.dx, c.ddy), abs=1e-12)
    mid = table.sample(2.0 + 1.005)
    c = curve.sample(1.005)
    assert (mid.x, mid.y) == pytest.approx((c.x, c.y), abs=2e-5)
    assert (mid.dddx, mid.dddy) == pytest.approx((c.dddx, c.dddy), abs=1e-3)
    assert table.sample(0.0).x == table.x[0] and table.sample(100.0).x == table.x[-1]  # holds the ends
    # theta interpolates along the shorter arc (the circle's heading wraps at pi).
    k = int(np.argmax(np.abs(np.diff(table.theta))))
    between = table.sample(2.0 + (k + 0.5) * 0.01)
    assert abs(math.remainder(between.theta - table.theta[k], 2 * math.pi)) < 0.02
    assert between.direction == 1
    back = SampledTrajectory.from_curve(make_curve("circle", None, "backward"), 0.0, 1.0, 0.01, wheelbase)
    assert back.direction == -1 and back.sample(0.505).direction == -1
    assert car_reference(back.sample(0.5), wheelbase).v1 == pytest.approx(-1.0)


def test_sampled_trajectory_validation():
    t = np.array([0, 10, 20], dtype=np.int64)
    ones = np.ones(3)
    SampledTrajectory(t, *[ones] * 9)
    with pytest.raises(ValueError, match="increasing"):
        SampledTrajectory(np.array([0, 20, 10]), *[ones] * 9)
    with pytest.raises(ValueError, match="column y"):
        SampledTrajectory(t, ones, np.ones(2), *[ones] * 7)
    with pytest.raises(ValueError, match="finite"):
        SampledTrajectory(t, ones, np.array([1.0, np.nan, 1.0]), *[ones] * 7)
    with pytest.raises(ValueError, match="sample_period"):
        SampledTrajectory.from_curve(make_curve("line"), 0.0, 1.0, 0.0, 1.0)


def test_sampled_trajectory_rebuilt_from_columns_gives_same_samples():
    table = SampledTrajectory.from_curve(make_curve("sinusoid"), 0.5, 2.0, 0.02, 1.0)
    cols = table.columns()
    rebuilt = SampledTrajectory(cols["times_ns"], *[cols[k] for k in ("x", "y", "theta", "dx", "dy", "dtheta",
                                                                      "ddx", "ddy", "ddtheta")],
                                start_time_ns=table.start_time_ns, direction=table.direction)
    for t in (0.5, 0.5137, 1.9, 2.5):
        assert rebuilt.sample(t) == table.sample(t)


def _old_eager_table(curve, start_time, duration, sample_period):
    """The table as SampledTrajectory.from_curve built it before the lazy table (a Python loop
    over every node), kept here as the reference the lazy table must equal bit for bit."""
    from car_control.reference.flat_output import heading_rates

    period_ns = int(round(sample_period * 1e9))
    duration_ns = int(round(duration * 1e9))
    times = list(range(0, duration_ns, period_ns))
    if not times or times[-1] != duration_ns:
        times.append(duration_ns)
    rows = []
    for k in times:
        s = curve.sample(k * 1e-9)
        theta, dtheta, ddtheta = heading_rates(s)
        rows.append((s.x, s.y, theta, s.dx, s.dy, dtheta, s.ddx, s.ddy, ddtheta))
    data = np.array(rows, dtype=np.float64).T
    return SampledTrajectory(np.array(times, dtype=np.int64), *data, start_time_ns=int(round(start_time * 1e9)),
                             direction=int(getattr(curve, "direction", 1)))


@pytest.mark.parametrize("name, direction, start, duration, period", [
    ("circle", "forward", 2.0, 3.0, 0.01),
    ("sinusoid", "backward", 0.25, 10.0, 0.001),
    ("cusp", "forward", 0.0, 5.0037, 0.0013),      # last node off the regular grid
    ("eight", "forward", 0.0, 0.0005, 0.001),      # two nodes
    ("line", "forward", 0.3, 3.0, 0.001),
])
def test_lazy_table_equals_the_eager_table_bit_for_bit(name, direction, start, duration, period):
    from car_control.reference.curve_trajectory import CurveTrajectory

    curve = make_curve(name, None, direction)
    old = _old_eager_table(curve, start, duration, period)
    rng = np.random.default_rng(7)
    times = [float(t) for t in rng.uniform(start - 1.0, start + duration + 1.0, 1500)]
    times += [start + i * period for i in range(0, int(duration / period) + 2, 5)] + [start, start + duration]
    expected = [old.sample(t) for t in times]
    for chunk in (2, 3, 7, 2048):     # chunk boundaries everywhere, and the default
        lazy = CurveTrajectory(curve, start, duration, period, 1.0, chunk_nodes=chunk)
        assert len(lazy) == len(old) and lazy.end_time_ns == old.end_time_ns
        assert [lazy.sample(t) for t in times] == expected
        assert lazy.nodes_held <= lazy.cached_chunks * (chunk + 2)
    eager = SampledTrajectory.from_curve(curve, start, duration, period, 1.0)
    for key, column in old.columns().items():
        assert np.array_equal(eager.columns()[key], column)
        assert np.array_equal(lazy.columns()[key], column)
    head = lazy.window(0, 3)
    assert np.array_equal(head.x, old.x[:3]) and head.start_time_ns == old.start_time_ns


def test_lazy_table_sampled_in_time_order_evaluates_a_few_nodes_per_call():
    """After the first chunk, a loop sampling every node in order never pays for a whole chunk in
    one call (a realtime period): the next chunk is evaluated ahead, ``prefetch`` nodes a call."""
    from car_control.reference.curve_trajectory import CurveTrajectory

    class Counting:
        def __init__(self, curve):
            self.curve, self.calls = curve, 0
            self.direction = curve.direction

        def sample(self, t):
            self.calls += 1
            return self.curve.sample(t)

    curve = Counting(make_curve("sinusoid"))
    lazy = CurveTrajectory(curve, 0.0, 20.0, 0.001, 1.0, chunk_nodes=512, prefetch=2)
    lazy.sample(0.0)
    assert curve.calls == 513 + 2                   # the first chunk, its right neighbour, 2 ahead
    worst = 0
    for k in range(1, len(lazy)):
        before = curve.calls
        lazy.sample(k * 0.001)
        worst = max(worst, curve.calls - before)
    assert worst <= 2
    assert lazy.nodes_held <= lazy.cached_chunks * (512 + 2)
