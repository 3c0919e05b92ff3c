"""The hitch angles of a car towing N trailers as they travel on ``joint_states`` (pure, no ROS).

The simulator publishes beta_i = theta_{i-1} - theta_i (rad) as the position of joint ``hitch_i``
(:func:`car_common.contract.hitch_joint_names`), its rate as the velocity; the controller, the
visualizer and the bag export read them back with :func:`hitch_positions`.
"""
from __future__ import annotations

import math
from typing import Sequence

from car_common.contract import hitch_joint_names

#: Why a towing car's joint state is no state (the controller's drop counters ``dropped_<key>``).
MISSING, NON_FINITE, EXTRA = "joint_states_without_hitches", "non_finite_hitch", "extra_hitch_joints"


def hitch_positions(joint_names: Sequence[str], joint_positions: Sequence[float], trailers: int
                    ) -> tuple[tuple[float, ...] | None, str]:
    """``(beta_1..beta_N, "")``: the ``hitch_1..hitch_N`` positions of a joint state (rad), or
    ``(None, reason)`` when one is missing or non-finite."""
    betas, _, reason = hitch_problem(joint_names, joint_positions, trailers, strict=False)
    return betas, reason


def hitch_problem(joint_names: Sequence[str], joint_positions: Sequence[float], trailers: int,
                  strict: bool = True) -> tuple[tuple[float, ...] | None, str, str]:
    """``(beta_1..beta_N, "", "")``, or ``(None, key, message)`` with ``key`` one of :data:`MISSING`,
    :data:`NON_FINITE` and (``strict``, towing) :data:`EXTRA`: a ``hitch_{N+1}`` joint, i.e. the car
    tows more trailers than the N configured, so a trailer law would steer the wrong axle."""
    names = list(joint_names)
    out = []
    for name in hitch_joint_names(trailers):
        i = (names.index(name) if name in names else None)
        if i is None or i >= len(joint_positions):
            return None, MISSING, f"joint_states has no {name!r} position ({trailers} trailers configured)"
        beta = float(joint_positions[i])
        if not math.isfinite(beta):
            return None, NON_FINITE, f"non-finite {name}"
        out.append(beta)
    if strict and trailers:
        extra = hitch_joint_names(trailers + 1)[-1]
        if extra in names:
            return None, EXTRA, f"joint_states has {extra!r}: more trailers than the {trailers} configured"
    return tuple(out), "", ""
