"""Who else is on the ROS domain (``car run`` over ROS): another run's nodes, or a publisher of a
simulator's topics, found through a node's graph queries before and during a run.

``car run`` refuses to start beside another simulator (the bag would mix two cars) and ends a run
that one joins. Pure by its imports: it only calls the graph methods of the node it is given.
"""
from __future__ import annotations

import time
from typing import Any, Mapping, Sequence

from car_common import contract

#: Node names of this package: one of them already on the domain means another run is there.
OWN_NODES = ("simulator", "controller", "planner", "recorder", "visualizer")
#: Topics only a running simulator (or a bag being played) publishes.
SIMULATOR_TOPICS = (contract.ODOM, contract.CLOCK, contract.DRIVE_CMD)
#: How long ``car run`` listens to the domain before it starts any node, s.
GRAPH_CHECK_S = 1.0
#: How long, in all, it listens before it starts its simulator, s: a new DDS participant can take
#: up to Fast DDS's announcement period (3 s) to discover one already running (measured 0-1.7 s
#: on the loaded 2-core machine, issue 9). The recorder, planner and controller start meanwhile
#: (none of them publishes odom or /clock), so this costs little beyond their own start-up.
DISCOVERY_S = 3.0
_UNKNOWN = "_NODE_NAME_UNKNOWN_"


def other_simulator(node: Any, seconds: float = GRAPH_CHECK_S, names: Sequence[str] = OWN_NODES,
                    topics: Sequence[str] = SIMULATOR_TOPICS, exclude: Sequence[str] = ()) -> str | None:
    """What of another run is on ``node``'s domain (a node called one of ``names``, or a publisher
    of one of ``topics``; nodes in ``exclude`` are ours), listening up to ``seconds`` for
    discovery; None if nothing. A publisher found before its node's name is known is waited on
    (up to 1 s) to name it."""
    deadline = time.monotonic() + seconds
    found = None
    while True:
        found = _graph_intruders(node, names, topics, exclude) or found
        if found and _UNKNOWN not in found:
            return found
        if time.monotonic() >= deadline + (1.0 if found else 0.0):
            return found
        time.sleep(0.1)


def _graph_intruders(node: Any, names: Sequence[str], topics: Sequence[str], exclude: Sequence[str]) -> str | None:
    ours = {node.get_fully_qualified_name(), *exclude}
    nodes = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()
                   if n in names and f"{ns.rstrip('/')}/{n}" not in ours)
    publishers: dict[str, set[str]] = {}
    for topic, _ in node.get_topic_names_and_types():
        if not any(topic == t or topic.endswith("/" + t.lstrip("/")) for t in topics):
            continue
        for info in node.get_publishers_info_by_topic(topic):
            who = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            if who not in ours:
                publishers.setdefault(who, set()).add(topic)
    if not nodes and not publishers:
        return None
    parts = [f"node {who} publishes {', '.join(sorted(publishers[who]))}" for who in sorted(publishers)]
    parts += [f"node {who} is running" for who in nodes if who not in publishers]
    return "; ".join(parts)


def second_simulator(node: Any) -> str | None:
    """The nodes named simulator when there is more than ours (one started during the run), else None."""
    found = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces() if n == "simulator")
    return ", ".join(found) if len(found) > 1 else None


def refusal(env: Mapping[str, str], intruder: str) -> ValueError:
    return ValueError(f"another simulator is on ROS_DOMAIN_ID {env.get('ROS_DOMAIN_ID', '0')} ({intruder}): "
                      "stop it, or run on a free domain with --domain-id N")

