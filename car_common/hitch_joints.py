"""The hitch angles of a car towing N trailers as they travel on ``joint_states`` (pure, no ROS).

The simulator publishes beta_i = theta_{i-1} - theta_i (rad) as the position of joint ``hitch_i``
(:func:`car_common.contract.hitch_joint_names`), its rate as the velocity; the controller, the
visualizer and the bag export read them back with :func:`hitch_positions`.
"""
from __future__ import annotations

import math
from typing import Sequence

from car_common.contract import hitch_joint_names


def hitch_positions(joint_names: Sequence[str], joint_positions: Sequence[float], trailers: int
                    ) -> tuple[tuple[float, ...] | None, str]:
    """``(beta_1..beta_N, "")``: the ``hitch_1..hitch_N`` positions of a joint state (rad), or
    ``(None, reason)`` when one is missing or non-finite."""
    names = list(joint_names)
    out = []
    for name in hitch_joint_names(trailers):
        i = (names.index(name) if name in names else None)
        if i is None or i >= len(joint_positions):
            return None, f"joint_states has no {name!r} position ({trailers} trailers configured)"
        beta = float(joint_positions[i])
        if not math.isfinite(beta):
            return None, f"non-finite {name}"
        out.append(beta)
    return tuple(out), ""
