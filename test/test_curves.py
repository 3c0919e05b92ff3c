"""Built-in flat outputs: analytic derivatives against finite differences, parameters, direction."""
import math

import pytest

from car_control.curves import curve_names, make_curve

CASES = [("line", {"speed": 2.0, "heading": 0.7, "x0": 1.0}), ("circle", {}), ("circle", {"angular_velocity": -2.0}),
         ("sinusoid", {}), ("sinusoid", {"amplitude": 0.5, "angular_frequency": 2.0, "speed": 1.5}),
         ("eight", {}), ("eight", {"size": 2.0, "angular_frequency": 1.0}), ("cusp", {})]


def _fd(curve, t, h=1e-5):
    p, m = curve.sample(t + h), curve.sample(t - h)
    return [(getattr(p, a) - getattr(m, a)) / (2 * h) for a in ("x", "y", "dx", "dy", "ddx", "ddy")]


@pytest.mark.parametrize("name,params", CASES)
def test_derivatives_match_finite_differences(name, params):
    curve = make_curve(name, params)
    for t in (0.0, 0.37, 1.3, 2.9, 5.1):
        s = curve.sample(t)
        fd = _fd(curve, t)
        assert [s.dx, s.dy, s.ddx, s.ddy, s.dddx, s.dddy] == pytest.approx(fd, rel=1e-6, abs=1e-6)
        assert s.is_finite()


def test_names_and_errors():
    assert curve_names() == ["circle", "cusp", "eight", "line", "reeds_shepp", "sinusoid"]
    with pytest.raises(ValueError, match="known curves"):
        make_curve("spiral")
    with pytest.raises(ValueError, match=r"circle\.radius must be > 0 m"):
        make_curve("circle", {"radius": -1})
    with pytest.raises(ValueError, match=r"circle\.angular_velocity"):
        make_curve("circle", {"angular_velocity": 0})
    with pytest.raises(ValueError, match=r"sinusoid\.speed"):
        make_curve("sinusoid", {"speed": float("nan")})
    with pytest.raises(ValueError, match="unknown parameter"):
        make_curve("line", {"sped": 1})
    with pytest.raises(ValueError, match="direction"):
        make_curve("line", None, "sideways")


def test_chapter_shapes():
    s = make_curve("circle", {"radius": 2.0, "angular_velocity": 0.5}).sample(0.0)
    assert (s.x, s.y, s.dx, s.dy) == pytest.approx((0, 0, 1.0, 0))
    s = make_curve("sinusoid").sample(0.25)
    assert (s.x, s.y) == pytest.approx((0.25, math.sin(math.pi / 4)))
    e = make_curve("eight")
    assert (e.sample(0).x, e.sample(0).y) == pytest.approx((0, 0))
    for t in [0.1 * k for k in range(130)]:
        s = e.sample(t)
        assert math.hypot(s.dx, s.dy) >= math.sqrt(7) / 4 * 0.5 - 1e-9  # never at rest


def test_direction_and_cusp():
    assert make_curve("line", None, "backward").sample(1.0).direction == -1
    c = make_curve("cusp", {"cusp_time": 2.0, "speed": 1.0, "lateral": 0.2})
    assert c.sample(1.0).direction == 1 and c.sample(2.0).direction == -1 and c.sample(3.0).direction == -1
    at = c.sample(2.0)
    assert (at.x, at.y, at.dx, at.dy) == pytest.approx((0, 0, 0, 0))
    start, end = c.sample(0.0), c.sample(4.0)
    assert (start.x, start.y, start.dx) == pytest.approx((-1.0, -0.2, 1.0))
    assert (end.x, end.y, end.dx) == pytest.approx((-1.0, 0.2, -1.0))
    cb = make_curve("cusp", None, "backward")
    assert cb.sample(1.0).direction == -1 and cb.sample(3.0).direction == 1
