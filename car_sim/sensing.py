"""Pure sensing non-idealities (no ROS): quantisation of a measured quantity."""
from __future__ import annotations

import math


def quantise(value: float, resolution: float) -> float:
    """``value`` rounded to the nearest multiple of ``resolution`` (halves away from zero; 0: no
    quantisation). A sensor of resolution q reads with an error in [-q/2, q/2] (the uniform
    quantiser; Widrow & Kollar, "Quantization Noise", Cambridge 2008, ch. 4)."""
    if resolution <= 0.0:
        return value
    steps = math.floor(abs(value) / resolution + 0.5)
    return math.copysign(steps * resolution, value) if steps else 0.0
