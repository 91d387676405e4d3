"""
The one place where a node declares its ROS parameters.

A node registers its config dataclasses (see :mod:`config_fields`); the
registry declares each parameter once, with description and range, reads the
values given by ``--params-file`` / ``-p``, refuses bad values with a reason
(at start-up and on a live parameter set), and keeps the dataclasses current.
This mirrors Nav2 MPPI's ``ParametersHandler``.
"""

from typing import Callable, Dict, List, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node

from .config_fields import apply_params, ParamSpec


class ParameterError(ValueError):
    """A parameter value given at start-up is invalid."""


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    text = spec.description
    if spec.choices is not None:
        text += f' (one of: {", ".join(map(str, spec.choices))})'
    d = ParameterDescriptor(description=text, read_only=spec.read_only)
    lo, hi = spec.min, spec.max
    if isinstance(spec.default, float) and (lo is not None or hi is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(lo if lo is not None else -1e300),
            to_value=float(hi if hi is not None else 1e300), step=0.0)]
    elif (isinstance(spec.default, int) and not isinstance(spec.default, bool)
          and (lo is not None or hi is not None)):
        d.integer_range = [IntegerRange(
            from_value=int(lo if lo is not None else -2**62),
            to_value=int(hi if hi is not None else 2**62), step=1)]
    return d


class ParameterRegistry:
    """
    Declares parameters for config groups and keeps the configs in sync.

    ``groups`` maps a group key (e.g. ``'mpcc'``) to ``(config, specs)``. One
    ROS parameter may feed several groups (``mpc_N`` feeds both trackers); it
    is still declared once. A config with a ``validate()`` method returning a
    list of problems gets cross-field checks on every change.
    """

    def __init__(self, node: Node, groups: Dict[str, tuple]):
        self._node = node
        self._configs = {key: cfg for key, (cfg, _) in groups.items()}
        self._specs = {key: tuple(specs) for key, (_, specs) in groups.items()}
        self._listeners: List[Callable[[set], None]] = []
        self._by_name: Dict[str, ParamSpec] = {}
        for specs in self._specs.values():
            for spec in specs:
                seen = self._by_name.get(spec.name)
                if seen is not None and (seen.default, seen.description) != (
                        spec.default, spec.description):
                    raise ParameterError(f'parameter {spec.name} is bound twice with '
                                         'different defaults/descriptions')
                self._by_name[spec.name] = spec
        self._declare()
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._after_set)

    @property
    def specs(self) -> Sequence[ParamSpec]:
        """List all declared parameter specs, one per ROS name."""
        return tuple(self._by_name.values())

    def config(self, key: str):
        """Return the current config dataclass of group ``key``."""
        return self._configs[key]

    def on_change(self, callback: Callable[[set], None]) -> None:
        """Call ``callback(changed_group_keys)`` after a successful live parameter set."""
        self._listeners.append(callback)

    def _declare(self) -> None:
        values = {}
        for spec in self._by_name.values():
            try:
                p = self._node.declare_parameter(spec.name, spec.default, _descriptor(spec))
            except Exception as exc:  # rclpy raises several types for bad overrides
                raise ParameterError(f'parameter {spec.name}: {exc}') from exc
            values[spec.name] = p.value
        problems = self._check(values)
        if problems:
            raise ParameterError('invalid parameters: ' + '; '.join(problems))
        self._apply(values)

    def _check(self, values: dict) -> List[str]:
        problems = []
        for name, value in values.items():
            spec = self._by_name.get(name)
            if spec is not None:
                reason = spec.validate(value)
                if reason:
                    problems.append(reason)
        if problems:
            return problems
        for key, cfg in self._configs.items():
            candidate = apply_params(cfg, self._specs[key], values)
            validate = getattr(candidate, 'validate', None)
            if validate is not None:
                problems.extend(validate())
        return problems

    def _apply(self, values: dict) -> set:
        changed = set()
        for key, cfg in self._configs.items():
            new = apply_params(cfg, self._specs[key], values)
            if new != cfg:
                self._configs[key] = new
                changed.add(key)
        return changed

    def _on_set(self, params) -> SetParametersResult:
        values = {p.name: p.value for p in params if p.name in self._by_name}
        problems = self._check(values)
        if problems:
            reason = '; '.join(problems)
            self._node.get_logger().warning(f'parameter change refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set(self, params) -> None:
        values = {p.name: p.value for p in params if p.name in self._by_name}
        changed = self._apply(values)
        if changed:
            for callback in self._listeners:
                callback(changed)
