"""QoS profiles as rosbag2 (metadata version 9) writes them, and the choice of a recording QoS.

A profile is a dict with the keys rosbag2 uses: ``history``, ``depth``, ``reliability``,
``durability``, ``deadline``, ``lifespan``, ``liveliness``, ``liveliness_lease_duration`` (both
``{sec, nsec}``) and ``avoid_ros_namespace_conventions``; policies are the lower-case rmw names
(``keep_last``, ``reliable``, ``transient_local``, ...). In ``metadata.yaml`` the list of offered
profiles is a YAML list; in the MCAP channel metadata it is the same list dumped as a YAML string.
"""
from __future__ import annotations

from typing import Any, Iterable

import yaml

INFINITE_NS = 9223372036854775807  # RMW_DURATION_INFINITE
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "_deprecated_manual_by_node", "manual_by_topic",
              "unknown", "best_available")


def _duration(ns: int) -> dict[str, int]:
    ns = INFINITE_NS if ns < 0 else int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _duration_ns(value: dict[str, int]) -> int:
    return int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))


def _policy_name(value: Any, names: tuple[str, ...]) -> str:
    if isinstance(value, str):
        return value.lower()
    number = int(value)
    return names[number] if 0 <= number < len(names) else "unknown"


def profile_to_dict(profile) -> dict[str, Any]:
    """An rclpy ``QoSProfile`` (e.g. a publisher's offer) as a rosbag2 v9 profile dict."""
    return {
        "history": _policy_name(profile.history, HISTORY),
        "depth": int(profile.depth),
        "reliability": _policy_name(profile.reliability, RELIABILITY),
        "durability": _policy_name(profile.durability, DURABILITY),
        "deadline": _duration(profile.deadline.nanoseconds),
        "lifespan": _duration(profile.lifespan.nanoseconds),
        "liveliness": _policy_name(profile.liveliness, LIVELINESS),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def dump_profiles(profiles: Iterable[dict[str, Any]]) -> str:
    """The channel-metadata string: the profile list as YAML."""
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False)


def load_profiles(text: str | list | None) -> list[dict[str, Any]]:
    """Parse ``offered_qos_profiles`` (a YAML string or an already parsed list)."""
    if not text:
        return []
    data = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(data, list):
        return []
    out = []
    for item in data:
        if not isinstance(item, dict):
            continue
        out.append({
            "history": _policy_name(item.get("history", "unknown"), HISTORY),
            "depth": int(item.get("depth", 0)),
            "reliability": _policy_name(item.get("reliability", "reliable"), RELIABILITY),
            "durability": _policy_name(item.get("durability", "volatile"), DURABILITY),
            "deadline": dict(item.get("deadline", _duration(INFINITE_NS))),
            "lifespan": dict(item.get("lifespan", _duration(INFINITE_NS))),
            "liveliness": _policy_name(item.get("liveliness", "automatic"), LIVELINESS),
            "liveliness_lease_duration": dict(item.get("liveliness_lease_duration",
                                                       _duration(INFINITE_NS))),
            "avoid_ros_namespace_conventions": bool(item.get("avoid_ros_namespace_conventions",
                                                             False)),
        })
    return out


def recording_qos(offers: list[dict[str, Any]], depth: int):
    """The subscription QoS that receives from every offer (rosbag2's adapt_request_to_offers).

    Reliable only if every publisher is reliable; transient-local only if every publisher is
    (then latched messages sent before we joined arrive too). History is KEEP_LAST ``depth``.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = bool(offers) and all(o["reliability"] == "reliable" for o in offers)
    latched = bool(offers) and all(o["durability"] == "transient_local" for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def playback_qos(offers: list[dict[str, Any]], depth: int = 100):
    """The publisher QoS for replaying a topic: the recorded offer's reliability and durability
    (rosbag2 adapt_offer_to_recorded_offers); mixed offers fall back to reliable/volatile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable, latched = True, False
    if offers:
        first = offers[0]
        same = all(o["reliability"] == first["reliability"] and o["durability"] == first["durability"]
                   for o in offers)
        if same:
            reliable = first["reliability"] != "best_effort"
            latched = first["durability"] == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
