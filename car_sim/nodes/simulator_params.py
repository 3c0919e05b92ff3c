"""The simulator's parameters and the vehicle they describe (pure, no ROS).

Declared as :class:`car_common.parameters.Spec` (the node declares them with
:func:`car_common.ros.params.declare`; every one is read-only: set at start-up). ``--help`` and the
refusal messages come from the same declarations.
"""
from __future__ import annotations

import math

from car_common.bounds import bound_specs
from car_common.parameters import FLOAT, FLOAT_LIST, STR_LIST, Spec
from car_sim.models import MODELS
from car_sim.stepper import LOCKSTEP, MODES
from car_sim.vehicle import REALISTIC_ACTUATORS, REALISTIC_NOISE, ActuatorOptions, NoiseOptions, VehicleConfig

PARAMETERS = [
    Spec("wheelbase", 1.0, "Distance l between rear and front axle.", "m", minimum=0.0, exclusive_minimum=True),
    Spec("initial_state", [0.0, 0.0, 0.0, 0.0], "Start [x m, y m, theta rad, phi rad] of the rear-axle midpoint.",
         length=4),
    Spec("model", "rear_drive", "Kinematic model.", choices=tuple(MODELS)),
    Spec("trailers", [], "Lengths d_1..d_N of the towed on-axle trailers, hitch to axle (at most 5, model "
         "rear_drive; empty: none). Their hitch angles are published as hitch_1..hitch_N on joint_states.", "m",
         type=FLOAT_LIST, minimum=0.0, exclusive_minimum=True, maximum=100.0),
    Spec("initial_trailer_headings", [], "Start headings theta_1..theta_N of the trailers, absolute (empty: "
         "aligned with the car).", "rad", type=FLOAT_LIST),
    Spec("mode", LOCKSTEP, "Stepping: lockstep (deterministic) or realtime (wall clock).", choices=tuple(MODES)),
    Spec("control_period", 0.001, "Control period: one state published per period.", "s", minimum=1e-5,
         maximum=1.0),
    Spec("substeps", 4, "RK4 integration substeps per control period.", minimum=1, maximum=1000),
    Spec("cmd_timeout", 0.5, "A command older than this (sim time) stops the car (realtime).", "s", minimum=0.0,
         exclusive_minimum=True),
    Spec("duration", 0.0, "Exit after this much sim time (0: run until stopped).", "s", minimum=0.0),
    Spec("real_time_factor", 1.0, "Realtime mode: sim seconds per wall second.", minimum=0.0,
         exclusive_minimum=True, maximum=100.0),
    Spec("cmd_vel_stamped", False, "cmd_vel type: false = geometry_msgs/Twist (Nav2, teleop_twist_keyboard), "
         "true = geometry_msgs/TwistStamped."),
    Spec("republish_period", 0.2, "Lockstep: re-publish the state while waiting for a command, wall s.", "s",
         minimum=0.0, exclusive_minimum=True),
    Spec("wait_for_subscribers", 0, "Before t=0, wait until odom, joint_states and /clock have this many "
         "subscribers each, drive_cmd a publisher, and drive_cmd this many subscribers counting the simulator "
         "itself (so a recorder is listening to the commands too).", minimum=0),
    Spec("wait_for_nodes", None, "Before t=0 also wait until each of these nodes subscribes to /clock (car run --live: "
         "the live bridge, so it has found the simulator before a short lockstep run ends).", type=STR_LIST,
         optional=True),
    Spec("wheel_radius", 0.3, "Rear wheel radius, for joint_states.", "m", minimum=0.0, exclusive_minimum=True),
    Spec("profile", "ideal", "Actuator and sensing profile: ideal (the chapter) or realistic (all on).",
         choices=("ideal", "realistic")),
    Spec("steering_angle_limit", 0.0, "|phi| limit (0: profile default, ideal = none).", "rad", minimum=0.0,
         exclusive_minimum=True, maximum=math.pi / 2, exclusive_maximum=True, also=(0.0,)),
    Spec("steering_rate_limit", 0.0, "|phi'| limit (0: profile default).", "rad/s", minimum=0.0),
    Spec("speed_limit", 0.0, "|v1| limit (0: profile default).", "m/s", minimum=0.0),
    Spec("steering_time_constant", -1.0, "First-order steering lag (-1: profile default, 0: none).", "s",
         minimum=0.0, also=(-1.0,)),
    Spec("command_delay", -1.0, "Drive command transport delay (-1: profile default, 0: none).", "s", minimum=0.0,
         also=(-1.0,)),
    Spec("position_noise_std", -1.0, "Odometry position noise std (-1: profile default).", "m", minimum=0.0,
         also=(-1.0,)),
    Spec("heading_noise_std", -1.0, "Odometry heading noise std (-1: profile default).", "rad", minimum=0.0,
         also=(-1.0,)),
    Spec("steering_noise_std", -1.0, "Steering angle noise std (-1: profile default).", "rad", minimum=0.0,
         also=(-1.0,)),
    Spec("steering_backlash", -1.0, "Steering play band width b: a reversal loses b (-1: profile default, 0: "
         "none).", "rad", minimum=0.0, maximum=0.5, also=(-1.0,)),
    Spec("steering_dead_zone", -1.0, "Steering-rate commands |v2| below this do nothing (-1: profile default, 0: "
         "none).", "rad/s", minimum=0.0, also=(-1.0,)),
    Spec("drive_dead_zone", -1.0, "Drive commands |v1| below this do nothing (-1: profile default, 0: none).",
         "m/s", minimum=0.0, also=(-1.0,)),
    Spec("understeer_gradient", -1.0, "Understeer gradient K_us: curvature tan(phi) / (l + K_us v1^2 / g) "
         "(-1: profile default, 0: kinematic).", "rad", minimum=0.0, maximum=1.0, also=(-1.0,)),
    Spec("x_bias", None, "Constant offset of the measured x (unset: profile default).", "m", type=FLOAT,
         minimum=-10.0, maximum=10.0, optional=True),
    Spec("y_bias", None, "Constant offset of the measured y (unset: profile default).", "m", type=FLOAT,
         minimum=-10.0, maximum=10.0, optional=True),
    Spec("heading_bias", None, "Constant offset of the measured theta (unset: profile default).", "rad",
         type=FLOAT, minimum=-1.0, maximum=1.0, optional=True),
    Spec("steering_bias", None, "Constant offset of the measured phi (unset: profile default).", "rad",
         type=FLOAT, minimum=-0.5, maximum=0.5, optional=True),
    Spec("position_resolution", -1.0, "Quantisation step of measured x, y (-1: profile default, 0: none).", "m",
         minimum=0.0, maximum=1.0, also=(-1.0,)),
    Spec("heading_resolution", -1.0, "Quantisation step of measured theta (-1: profile default, 0: none).",
         "rad", minimum=0.0, maximum=0.5, also=(-1.0,)),
    Spec("steering_resolution", -1.0, "Quantisation step of measured phi (-1: profile default, 0: none).",
         "rad", minimum=0.0, maximum=0.5, also=(-1.0,)),
    Spec("noise_seed", 1, "Seed of the odometry noise."),
    Spec("odom_frame", "odom", "Frame of the odometry pose.", nonempty=True),
    Spec("base_frame", "base_link", "Child frame of the odometry.", nonempty=True),
    *bound_specs(),
]


def vehicle_config(p: dict) -> VehicleConfig:
    """The VehicleConfig a parameter set describes (profile defaults, then explicit overrides)."""
    realistic = p["profile"] == "realistic"
    base_act = REALISTIC_ACTUATORS if realistic else ActuatorOptions()
    base_noise = REALISTIC_NOISE if realistic else NoiseOptions()

    def pick(value, default, unset):
        return default if value is None or value == unset else value

    act = ActuatorOptions(
        steering_angle_limit=pick(p["steering_angle_limit"], base_act.steering_angle_limit, 0.0),
        steering_rate_limit=pick(p["steering_rate_limit"], base_act.steering_rate_limit, 0.0),
        speed_limit=pick(p["speed_limit"], base_act.speed_limit, 0.0),
        steering_time_constant=pick(p["steering_time_constant"], base_act.steering_time_constant, -1.0),
        command_delay=pick(p["command_delay"], base_act.command_delay, -1.0),
        steering_backlash=pick(p["steering_backlash"], base_act.steering_backlash, -1.0),
        steering_dead_zone=pick(p["steering_dead_zone"], base_act.steering_dead_zone, -1.0),
        drive_dead_zone=pick(p["drive_dead_zone"], base_act.drive_dead_zone, -1.0),
        understeer_gradient=pick(p["understeer_gradient"], base_act.understeer_gradient, -1.0))
    noise = NoiseOptions(
        position_std=pick(p["position_noise_std"], base_noise.position_std, -1.0),
        heading_std=pick(p["heading_noise_std"], base_noise.heading_std, -1.0),
        steering_std=pick(p["steering_noise_std"], base_noise.steering_std, -1.0),
        seed=p["noise_seed"],
        x_bias=pick(p["x_bias"], base_noise.x_bias, None),
        y_bias=pick(p["y_bias"], base_noise.y_bias, None),
        heading_bias=pick(p["heading_bias"], base_noise.heading_bias, None),
        steering_bias=pick(p["steering_bias"], base_noise.steering_bias, None),
        position_resolution=pick(p["position_resolution"], base_noise.position_resolution, -1.0),
        heading_resolution=pick(p["heading_resolution"], base_noise.heading_resolution, -1.0),
        steering_resolution=pick(p["steering_resolution"], base_noise.steering_resolution, -1.0))
    return VehicleConfig(wheelbase=p["wheelbase"], model=p["model"], wheel_radius=p["wheel_radius"],
                         substeps=p["substeps"], actuators=act, noise=noise,
                         trailers=tuple(float(d) for d in p.get("trailers", ())))


def initial_state(p: dict) -> tuple[float, ...]:
    """The start of the parameters: ``initial_state`` and, towing, ``initial_trailer_headings``
    (empty: the trailers aligned with the car). ValueError names the parameter."""
    headings = list(p.get("initial_trailer_headings", ()))
    n = len(p.get("trailers", ()))
    if headings and len(headings) != n:
        raise ValueError(f"parameter 'initial_trailer_headings' must be empty or {n} headings (one per trailer), "
                         f"got {len(headings)}")
    return tuple(p["initial_state"]) + tuple(float(h) for h in headings)
