"""(2,n) chained form and Proposition 1."""
import math

import pytest

from car_control.chained_general import (
    ChainedOutputMap,
    advance_integrator_chain,
    chained_dynamics,
    integrate_chained,
    repeated_pole_gains,
    tracking_input,
)


def test_dynamics():
    assert chained_dynamics([1, 2, 3, 4, 5], 2.0, -1.0) == [2.0, -1.0, 4.0, 6.0, 8.0]
    with pytest.raises(ValueError):
        chained_dynamics([1.0], 1.0, 1.0)


def test_n4_matches_44_and_40():
    m = ChainedOutputMap(4)
    x, xi = [0.3, -0.7, 1.2, 0.5], [0.9, -0.4]
    z1, z2 = m.output_derivatives(x, xi)
    assert z1 == [0.3, 0.9, -0.4]
    assert z2 == pytest.approx([0.5, 1.2 * 0.9, -0.7 * 0.81 + 1.2 * -0.4])  # (44)
    g, b1, b2 = m.decoupling(x, xi)
    assert (g, b1, b2) == pytest.approx((3 * -0.7 * 0.9 * -0.4, 1.2, 0.81))  # (40)


def test_n5_matches_chapter_derivatives():
    m = ChainedOutputMap(5)
    x, xi = [0.1, 0.2, -0.3, 0.4, 0.5], [1.1, 0.6, -0.2]
    x2, x3, x4 = x[1], x[2], x[3]
    _, z2 = m.output_derivatives(x, xi)
    assert z2[3] == pytest.approx(x2 * 1.1 ** 3 + x4 * -0.2 + 3 * 1.1 * 0.6 * x3)
    g, b1, b2 = m.decoupling(x, xi)
    assert g == pytest.approx(6 * 1.1 ** 2 * 0.6 * x2 + 4 * 1.1 * -0.2 * x3 + 3 * 0.6 ** 2 * x3)
    assert (b1, b2) == pytest.approx((x4, 1.1 ** 3))


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_output_derivatives_are_time_derivatives(n):
    """Each polynomial's Lie derivative agrees with a finite difference along the flow."""
    m = ChainedOutputMap(n)
    x = [0.1 * (i + 1) * (-1) ** i for i in range(n)]
    xi = [0.8 + 0.1 * j for j in range(n - 2)]
    u1bar, u2 = 0.3, -0.5
    h = 1e-6

    def flow(x, xi, dt):
        dx = chained_dynamics(x, xi[0], u2)
        dxi = xi[1:] + [u1bar]
        return [a + dt * b for a, b in zip(x, dx)], [a + dt * b for a, b in zip(xi, dxi)]

    xp, xip = flow(x, xi, h)
    xm, xim = flow(x, xi, -h)
    _, zp = m.output_derivatives(xp, xip)
    _, zm = m.output_derivatives(xm, xim)
    _, z0 = m.output_derivatives(x, xi)
    for k in range(n - 2):
        assert (zp[k] - zm[k]) / (2 * h) == pytest.approx(z0[k + 1], rel=1e-5, abs=1e-7)
    g, b1, b2 = m.decoupling(x, xi)
    assert (zp[-1] - zm[-1]) / (2 * h) == pytest.approx(g + b1 * u1bar + b2 * u2, rel=1e-5, abs=1e-7)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_state_from_outputs_inverts(n):
    m = ChainedOutputMap(n)
    x = [0.2 * (i + 1) * (-1) ** i for i in range(n)]
    xi = [1.3 - 0.2 * j for j in range(n - 2)]
    z1, z2 = m.output_derivatives(x, xi)
    x_back, xi_back = m.state_from_outputs(z1, z2)
    assert x_back == pytest.approx(x) and xi_back == pytest.approx(xi)
    with pytest.raises(ValueError):
        m.state_from_outputs([0.0] * (n - 1), [0.0] * (n - 1))


def test_gains_and_integrator_chain():
    assert repeated_pole_gains(3, 5.0) == [125.0, 75.0, 15.0]
    assert repeated_pole_gains(2, 2.0) == [4.0, 4.0]
    # Exact for a held input: compare with fine RK4-like Euler.
    xi, r, dt = [1.0, -0.5, 0.2], 0.7, 0.3
    exact = advance_integrator_chain(xi, r, dt)
    assert exact[2] == pytest.approx(0.2 + 0.7 * 0.3)
    assert exact[1] == pytest.approx(-0.5 + 0.2 * 0.3 + 0.7 * 0.09 / 2)
    assert exact[0] == pytest.approx(1.0 - 0.5 * 0.3 + 0.2 * 0.09 / 2 + 0.7 * 0.027 / 6)
    assert tracking_input([1.0, 2.0, 3.0], [0.5, 1.0], [4.0, 5.0]) == pytest.approx(3.0 + 4 * 0.5 + 5 * 1.0)


def _flat(t):
    """z1 = t + 0.1 sin t, z2 = 0.5 sin(t): derivatives up to order 6."""
    z1 = [t + 0.1 * math.sin(t), 1 + 0.1 * math.cos(t)]
    z2 = [0.5 * math.sin(t)]
    for k in range(2, 7):
        z1.append(0.1 * math.sin(t + k * math.pi / 2))
    for k in range(1, 7):
        z2.append(0.5 * math.sin(t + k * math.pi / 2))
    return z1, z2


@pytest.mark.parametrize("n", [3, 5])
def test_proposition1_tracks_from_off_trajectory(n):
    """(50) with (43)-type gains on the (2,n) chained form converges to the flat output."""
    m = ChainedOutputMap(n)
    gains = repeated_pole_gains(n - 1, 3.0)
    z1d, z2d = _flat(0.0)
    x, xi = m.state_from_outputs(z1d[:n - 1], z2d[:n - 1])
    x = [x[0] - 0.3] + x[1:-1] + [x[-1] + 0.2]
    dt = 0.002
    for k in range(int(6.0 / dt)):
        t = k * dt
        z1d, z2d = _flat(t)
        z1, z2 = m.output_derivatives(x, xi)
        r1 = tracking_input(z1d, z1, gains)
        r2 = tracking_input(z2d, z2, gains)
        u1, u2, top = m.control(x, xi, r1, r2)
        x = integrate_chained(x, u1, u2, dt, 2)
        xi = advance_integrator_chain(xi, top, dt)
    z1d, z2d = _flat(6.0)
    assert abs(x[0] - z1d[0]) < 2e-3 and abs(x[-1] - z2d[0]) < 2e-3


def test_chained_reference_reproduces():
    """From the reference's initial state, the reference inputs reproduce the flat output (26)."""
    n = 4
    m = ChainedOutputMap(n)
    z1, z2 = _flat(0.0)
    x, _, _ = m.chained_reference(z1[:n], z2[:n])
    dt = 0.001
    for k in range(2000):
        z1, z2 = _flat(k * dt + dt / 2)
        _, u1, u2 = m.chained_reference(z1[:n], z2[:n])
        x = integrate_chained(x, u1, u2, dt, 1)
    z1, z2 = _flat(2.0)
    xd, _, _ = m.chained_reference(z1[:n], z2[:n])
    assert x == pytest.approx(xd, abs=1e-5)


def test_bad_n():
    with pytest.raises(ValueError):
        ChainedOutputMap(2)
