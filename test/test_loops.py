"""car_common.ros.loops: the poller (private wait set and its public-executor fallback) and the
lockstep, ticking and answering loops, driven by fakes where no ROS is needed."""
from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from car_common.ros import loops  # noqa: E402

# -- the loops, on fakes --------------------------------------------------------------------------

class Calls:
    """Stands in for the executor and the poller; records what the loop asked for."""

    def __init__(self):
        self.log: list[tuple] = []
        self.service_period = 0.02

    def spin_once(self, timeout_sec=None):
        self.log.append(("spin", timeout_sec))

    def poll(self, timeout_sec, service=True):
        self.log.append(("poll", timeout_sec, service))
        return 0

    def take_pending(self):
        self.log.append(("take",))
        return 0


def countdown(n: int):
    """A ``running()`` that is true ``n`` times."""
    left = [n]

    def running() -> bool:
        left[0] -= 1
        return left[0] >= 0
    return running


class Acker:
    """Stands in for a publisher: acknowledged after ``takes`` s (or never: None); records the
    timeout it was given."""

    def __init__(self, takes: float | None):
        self.takes = takes
        self.timeouts: list[float] = []

    def wait_for_all_acked(self, timeout):
        seconds = timeout.nanoseconds * 1e-9
        self.timeouts.append(seconds)
        return self.takes is not None and self.takes <= seconds


def test_acks_are_waited_for_on_every_publisher_within_one_deadline():
    acked, never, after = Acker(0.0), Acker(None), Acker(0.5)
    assert loops.wait_for_acks([acked, after], timeout_s=2.0)
    assert not loops.wait_for_acks([acked, never, after], timeout_s=2.0)
    assert len(after.timeouts) == 2   # a publisher not acknowledged does not skip the others
    for publisher in (acked, never, after):   # each is given what is left of the one deadline
        assert all(0.0 <= t <= 2.0 for t in publisher.timeouts)


def test_lockstep_polls_while_running_and_only_spins_the_executor_before_the_start():
    fake = Calls()
    loops.spin_lockstep(fake, fake, countdown(3))
    assert fake.log == [("poll", 0.05, True)] * 3
    fake, started = Calls(), iter([False, False, True])
    loops.spin_lockstep(fake, fake, countdown(3), lambda: next(started), timeout_s=0.01, idle_timeout_s=0.2)
    assert fake.log == [("spin", 0.2), ("spin", 0.2), ("poll", 0.01, True)]


class Deadlines:
    """A tick clock whose remaining time is scripted; a wake margin that remembers."""

    def __init__(self, remaining: list[float]):
        self._remaining = list(remaining)
        self.value_s = 0.001
        self.observed: list[float] = []

    def remaining(self, now_s: float) -> float:
        return self._remaining.pop(0)

    def observe(self, overshoot_s: float) -> None:
        self.observed.append(overshoot_s)


def test_ticks_take_every_queued_input_before_each_due_tick_and_wait_between():
    fake, clock, ticks = Calls(), Deadlines([0.5, 0.0005, -0.001, 0.3]), []
    # service first (it is due at once and 0.5 s of slack holds it), a spin on the clock within
    # the margin, the due tick after taking the inputs, then a blocking wait that times out
    # (capped at 0.1 s; the margin learns how late it woke)
    loops.spin_ticks(fake, fake, clock, clock, ticks.append, countdown(4), service_period_s=10.0)
    kinds = [c[0] for c in fake.log]
    assert kinds == ["spin", "take", "poll"], fake.log
    assert fake.log[2][1] == pytest.approx(0.1) and fake.log[2][2] is False  # capped at 0.1 s, no service
    assert len(ticks) == 1 and len(clock.observed) == 1


def test_answering_answers_after_every_poll_and_serves_the_executor_each_period():
    fake, answers, services = Calls(), [], []
    loops.spin_answering(fake, fake, lambda: answers.append(1), lambda: services.append(1), countdown(2),
                         service_period_s=60.0)
    # the first pass serves (nothing served yet), the second is within the period
    assert [c[0] for c in fake.log] == ["poll", "spin", "spin", "poll"]
    assert len(answers) == 3 and len(services) == 1


# -- the poller, in-process on a private context ---------------------------------------------------

@pytest.fixture
def node(ros_domain_id):
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("loops_test", context=context)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=context)


def _exchange(node, poller_factory) -> tuple[list, int]:
    """Publish 3 strings on each of two topics; poll until all 6 have come; (payloads, handled)."""
    import time

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got: list = []
    subs = [node.create_subscription(String, "loops_a", lambda m: got.append(("a", m.data)), qos),
            node.create_subscription(String, "loops_b", lambda m, info: got.append(("b", m.data)), qos)]
    pubs = [node.create_publisher(String, "loops_a", qos), node.create_publisher(String, "loops_b", qos)]
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    poller = poller_factory(node, subs, executor)
    deadline = time.monotonic() + 20
    while any(p.get_subscription_count() == 0 for p in pubs) and time.monotonic() < deadline:
        poller.poll(0.05)
    for i in range(3):
        for p in pubs:
            p.publish(String(data=str(i)))
    handled = 0
    while len(got) < 6 and time.monotonic() < deadline:
        handled += poller.poll(0.05, service=False)  # (an executor pass could take some itself)
    assert poller.take_pending() == 0
    poller.close()
    executor.remove_node(node)
    return got, handled


def test_the_poller_dispatches_every_message_to_its_callback_and_counts_them(node):
    got, handled = _exchange(node, loops.SubscriptionPoller)
    assert sorted(got) == [(t, str(i)) for t in "ab" for i in range(3)] and handled == 6
    # per topic in publishing order
    assert [d for t, d in got if t == "a"] == ["0", "1", "2"] and [d for t, d in got if t == "b"] == ["0", "1", "2"]


def test_on_an_unknown_rclpy_the_poller_falls_back_to_the_executor_with_the_same_result(node, monkeypatch):
    monkeypatch.setattr(loops, "private_api_problem", lambda: "rclpy 99.0.0 is not a known major version")
    made = []

    def factory(*args):
        made.append(loops.SubscriptionPoller(*args))
        return made[-1]
    got, handled = _exchange(node, factory)
    assert isinstance(made[0]._takes, loops._ExecutorTakes)
    assert sorted(got) == [(t, str(i)) for t in "ab" for i in range(3)] and handled == 6
