"""Tracking of the last trailer by Proposition 1 on the N-trailer chained form, closed loop with the
model's RK4 (car_sim/trailers.py) at a control period of 0.01 s."""
import copy
import math

import pytest

from car_common.trailer_geometry import hitch_angles
from car_control.curves import make_curve
from car_control.reference.kinds import build_reference
from car_control.reference.trailer_flat import trailer_reference
from car_control.strategies import make_strategy, strategy_class
from car_control.strategies._hitch import RECOVERY_SPEED, RECOVERY_STEERING_GAIN
from trailer_loop_helpers import first_time_within, trailer_closed_loop

NAME = "trailer_dynamic_feedback_linearization"
ELL = 0.1   # wheelbase (m), as the car's scenarios fig12/fig16


def closed_loop(lengths, reference, curve, q0, duration, gains=None, dt=0.01):
    """Run the law with the RK4 model (:func:`trailer_loop_helpers.trailer_closed_loop`): errors of the
    last axle at every state, final state, strategy, stats."""
    s = make_strategy(NAME, ELL, gains or {}, lengths)
    run = trailer_closed_loop(s, ELL, lengths, q0, reference, duration, dt)
    last = s.safe_command(float(run.t[-1]), run.final, reference)   # the law answers the final state too
    errors = [math.hypot(xs[0] - xn, ys[0] - yn)
              for ti, (xn, yn, _) in zip(run.t, run.last_axle_poses(lengths))
              for xs, ys in [curve.derivatives_upto(float(ti), 0)]]
    converged = first_time_within(run.t, errors, 0.01)
    stats = {"converged_s": None if math.isnan(converged) else converged,
             "peak_v1": max(float(max(abs(run.v1))), abs(last.drive_velocity)),
             "peak_v2": max(float(max(abs(run.v2))), abs(last.steering_rate)),
             "peak_beta": float(run.max_hitch(lengths)), "final_error": errors[-1], "switches": s.frame_switches,
             "guards": sorted(set(run.guard_counts()) | set(last.guard.split()))}
    print(f"N={len(lengths)} {stats}")
    return errors, run.final, s, stats


def start_state(curve, lengths, dx, dy):
    """The flatness reference state at t = 0, moved by (dx, dy) m."""
    xs, ys = curve.derivatives_upto(0.0, len(lengths) + 3)
    q = list(trailer_reference(xs, ys, 1, ELL, lengths).state)
    q[0] += dx
    q[1] += dy
    return q


def test_one_trailer_tracks_the_figure_eight():
    lengths = (0.15,)
    curve = make_curve("eight", {"size": 1.0, "angular_frequency": 0.5})
    reference = build_reference("trajectory", "eight", {"size": 1.0, "angular_frequency": 0.5},
                                wheelbase=ELL, sample_period=0.01, duration=30.0)
    errors, q, s, stats = closed_loop(lengths, reference, curve, start_state(curve, lengths, -0.2, -0.2), 30.0)
    assert errors[0] > 0.2
    assert stats["final_error"] < 0.01 and max(errors[-500:]) < 0.01
    assert stats["peak_beta"] < 0.5 * math.pi
    assert stats["switches"] > 5          # the last axle turns round the eight: the frame has to follow
    assert stats["converged_s"] is not None and stats["converged_s"] < 10.0


def test_two_trailers_track_a_circle():
    lengths = (0.15, 0.15)
    curve = make_curve("circle", {"radius": 1.0, "angular_velocity": 0.5})
    errors, q, s, stats = closed_loop(lengths, curve, curve, start_state(curve, lengths, 0.0, -0.3), 20.0)
    assert errors[0] > 0.29
    assert stats["final_error"] < 0.01 and max(errors[-500:]) < 0.01
    assert stats["peak_beta"] < 0.5 * math.pi
    assert stats["guards"] == []
    # on the circle the trailers settle at the steady hitch angles of the flatness reference
    xs, ys = curve.derivatives_upto(20.0, 5)
    ref = trailer_reference(xs, ys, 1, ELL, lengths).state
    assert hitch_angles(q[2], q[4:]) == pytest.approx(hitch_angles(ref[2], ref[4:]), abs=1e-3)


def test_frame_switch_leaves_the_command_and_the_loop_alone():
    lengths = (0.15, 0.15)
    curve = make_curve("circle", {"radius": 1.0, "angular_velocity": 0.5})
    q0 = start_state(curve, lengths, 0.0, -0.3)
    _, q, s, _ = closed_loop(lengths, curve, curve, q0, 2.0)
    for turn in (0.4, -0.6):                  # the same call with the compensator converted to another frame
        plain, switched = copy.deepcopy(s), copy.deepcopy(s)
        switched.switch_frame(q, s.frame_heading + turn)
        assert switched.frame_switches == s.frame_switches + 1
        a, b = plain.command(2.0, q, curve), switched.command(2.0, q, curve)   # -0.6: switches back too
        assert (b.drive_velocity, b.steering_rate) == pytest.approx((a.drive_velocity, a.steering_rate), abs=1e-12)
        assert a.drive_velocity != 0.0
    # closed loop: switching every 0.05 rad instead of every pi/4 changes the error only through the
    # zero-order hold of u1_bar (held in the frame it was computed in): O(dt)
    gaps = []
    for dt in (0.01, 0.005):
        few, _, s_few, _ = closed_loop(lengths, curve, curve, q0, 5.0, {"frame_switch": 0.78}, dt)
        many, _, s_many, _ = closed_loop(lengths, curve, curve, q0, 5.0, {"frame_switch": 0.05}, dt)
        assert s_many.frame_switches > 5 * s_few.frame_switches
        gaps.append(max(abs(a - b) for a, b in zip(few, many)))
    assert gaps[0] < 1e-3
    assert gaps[1] < 0.6 * gaps[0]


def test_guards_and_refusals():
    cls = strategy_class(NAME)
    assert cls.uses_trailers and cls.steered_point == "last_trailer_axle"
    with pytest.raises(ValueError, match="trailers"):
        make_strategy(NAME, ELL, {}, ())
    with pytest.raises(ValueError, match="hitch_limit"):
        make_strategy(NAME, ELL, {"hitch_limit": 1.6}, (0.15,))
    s = make_strategy(NAME, ELL, {}, (0.15,))
    with pytest.raises(ValueError, match="no derivatives"):
        s.command(0.0, (0.0, 0.0, 0.0, 0.0, 0.0), make_curve("cusp"))
    # a hitch angle within chained_margin of pi/2: the hitch recovery (forward, steering straightened)
    out = make_strategy(NAME, ELL, {}, (0.15,)).command(0.0, (0.0, 0.0, 1.55, 0.1, 0.0),
                                                        make_curve("line", {"heading": 0.0}))
    assert (out.drive_velocity, out.steering_rate, out.guard) == \
        (RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * 0.1, "chained_domain hitch_limit")
    assert out.diagnostics["chained_problem"] == "hitch_1"
    # the hitch limit below the eight's own peak hitch angle (0.63 rad): reached, reported, recovered
    # from (forward, steering straightened), never exceeded by much, and the tracking resumes (a plain
    # stop would freeze the train at the limit for good: 0.8 m off at the end)
    lengths = (0.15,)
    curve = make_curve("eight", {"size": 1.0, "angular_frequency": 0.5})
    _, _, _, stats = closed_loop(lengths, curve, curve, start_state(curve, lengths, 0.0, 0.0), 20.0,
                                 {"hitch_limit": 0.5})
    assert "hitch_limit" in stats["guards"]
    assert stats["peak_beta"] < 0.6
    assert stats["final_error"] < 0.01
