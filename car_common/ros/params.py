"""Declaring :class:`car_common.parameters.Spec` tables as ROS parameters, and changing them at run time.

- :func:`descriptor`: the ``ParameterDescriptor`` of a spec (description and valid range, from the
  spec's fields; the range is checked by :func:`car_common.parameters.validate`, not by rclpy,
  whose own check would refuse with a less helpful message and no way to accept an int for a float).
- :func:`declare`: declare a table on a node; returns the values, validated. At start-up an
  invalid value raises ``ValueError`` naming the parameter and its valid range; nodes log it and
  exit with code 2.
- :class:`ParameterUpdates`: the check/apply pair of ros2/demos' ``set_parameters_callback.py``,
  written once: the on-set callback validates the new values and prepares what they change with
  no side effect (refusing read-only parameters and invalid values with the reason); the post-set
  callback, called only once rclpy has accepted them, applies them.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from car_common.parameters import Spec, sentence, valid_text, validate

#: ``check(candidate, changed) -> prepared``: validate a candidate set of values (``changed``
#: names those set) without side effects, raising ``ValueError`` with the reason to refuse it.
Check = Callable[[dict[str, Any], set[str]], Any]
#: ``apply(values, changed, prepared)``: put accepted values into effect.
Apply = Callable[[dict[str, Any], set[str], Any], None]


def descriptor(spec: Spec) -> ParameterDescriptor:
    """The descriptor of ``spec``: its description and valid range (``ros2 param describe``)."""
    valid = valid_text(spec)
    return ParameterDescriptor(description=f"{sentence(spec)} Valid: {valid}.", additional_constraints=valid,
                               read_only=False, dynamic_typing=True)


def plain(value: Any) -> Any:
    """A parameter value as plain Python (arrays -> lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    try:
        return list(value)
    except TypeError:
        return value


def declare(node, specs: Sequence[Spec]) -> dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node``; returns the values, validated
    (``ValueError`` naming the first invalid one and its valid range)."""
    for s in specs:
        node.declare_parameter(s.name, s.default, descriptor(s))
    return {s.name: validate(s, plain(node.get_parameter(s.name).value)) for s in specs}


class ParameterUpdates:
    """Run-time parameter changes of a node: on-set checks, post-set applies.

    Parameters not in ``specs`` (``use_sim_time``, ...) are left to rclpy. A change to a read-only
    spec is refused (``parameter 'mode' can only be set at start-up``), an invalid value is refused
    with :func:`~car_common.parameters.validate`'s message, then ``check`` sees the whole candidate
    set of values (cross-parameter rules; it returns what ``apply`` needs, e.g. a new strategy);
    once rclpy has set the parameters, ``apply`` is called with them. ``values`` holds the values
    in effect. ``refused``, if given, hears the reason of every refusal (to count or log them).
    """

    def __init__(self, node, specs: Sequence[Spec], values: dict[str, Any], check: Check | None = None,
                 apply: Apply | None = None, refused: Callable[[str], None] | None = None) -> None:
        self.by_name = {s.name: s for s in specs}
        self.values = dict(values)
        self._check, self._apply, self._refused = check, apply, refused
        self._pending: tuple[dict[str, Any], set[str], Any] | None = None
        node.add_on_set_parameters_callback(self.on_set)
        node.add_post_set_parameters_callback(self.post_set)

    def candidate(self, params) -> tuple[dict[str, Any], set[str]]:
        """The values with ``params`` set, and the names changed; ValueError to refuse them."""
        values = dict(self.values)
        changed: set[str] = set()
        for param in params:
            s = self.by_name.get(param.name)
            if s is None:
                continue
            if s.read_only:
                raise ValueError(f"parameter '{s.name}' can only be set at start-up")
            values[s.name] = validate(s, plain(param.value))
            changed.add(s.name)
        return values, changed

    def on_set(self, params) -> SetParametersResult:
        """Validate only (no side effect): rclpy may still refuse the change after this."""
        self._pending = None
        try:
            values, changed = self.candidate(params)
            if not changed:
                return SetParametersResult(successful=True)
            prepared = self._check(values, changed) if self._check is not None else None
        except ValueError as exc:
            return self._refuse(str(exc))
        except Exception as exc:  # noqa: BLE001 - never crash in a callback
            return self._refuse(f"{type(exc).__name__}: {exc}")
        self._pending = (values, changed, prepared)
        return SetParametersResult(successful=True)

    def _refuse(self, reason: str) -> SetParametersResult:
        if self._refused is not None:
            self._refused(reason)
        return SetParametersResult(successful=False, reason=reason)

    def post_set(self, params) -> None:
        """The change was accepted: put it into effect."""
        if self._pending is None:
            return
        values, changed, prepared = self._pending
        self._pending = None
        self.values = values
        if self._apply is not None:
            self._apply(values, changed, prepared)
