"""
Parameter metadata carried by the config dataclasses (no ROS import).

Every tunable lives once, as a dataclass field declared with :func:`param`:
its default, a one-line description and its valid range. The ROS layer
(:mod:`a_star_mpc_planner.ros_params`) declares ROS parameters from these
fields, so names, defaults and ranges are never repeated elsewhere.
"""

from dataclasses import dataclass, field, fields, is_dataclass, MISSING
import math
from typing import Any, Optional, Sequence, Tuple


def param(default: Any, description: str, *, min: Optional[float] = None,
          max: Optional[float] = None, choices: Optional[Sequence[Any]] = None,
          read_only: bool = False):
    """Declare a dataclass field that is also a ROS parameter."""
    return field(default=default, metadata={
        'description': description,
        'min': min, 'max': max,
        'choices': tuple(choices) if choices is not None else None,
        'read_only': read_only,
    })


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter bound to one dataclass field."""

    name: str            # ROS parameter name, e.g. 'mpcc_w_contour'
    field_name: str      # dataclass field, e.g. 'w_contour'
    default: Any
    description: str
    min: Optional[float] = None
    max: Optional[float] = None
    choices: Optional[Tuple[Any, ...]] = None
    read_only: bool = False

    def validate(self, value: Any) -> Optional[str]:
        """Return None when ``value`` is acceptable, else the reason it is not."""
        kind = type(self.default)
        if kind is bool:
            if not isinstance(value, bool):
                return f'{self.name} must be a bool, got {value!r}'
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                return f'{self.name} must be an integer, got {value!r}'
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f'{self.name} must be a number, got {value!r}'
            if not math.isfinite(value):
                return f'{self.name} must be finite, got {value!r}'
        elif kind is str:
            if not isinstance(value, str):
                return f'{self.name} must be a string, got {value!r}'
        if self.choices is not None and value not in self.choices:
            return f'{self.name} must be one of {list(self.choices)}, got {value!r}'
        if self.min is not None and value < self.min:
            return f'{self.name} must be >= {self.min}, got {value!r}'
        if self.max is not None and value > self.max:
            return f'{self.name} must be <= {self.max}, got {value!r}'
        return None


def param_specs(config_cls, prefix: str = '', exclude=None) -> Tuple[ParamSpec, ...]:
    """
    Build the specs of the :func:`param` fields of ``config_cls``.

    ``prefix`` is prepended to each field name to form the ROS name.
    Fields that also exist on the dataclass ``exclude`` (typically a shared
    base class declared under another prefix) are skipped.
    """
    if not is_dataclass(config_cls):
        raise TypeError(f'{config_cls!r} is not a dataclass')
    skip = {f.name for f in fields(exclude)} if exclude is not None else set()
    specs = []
    for f in fields(config_cls):
        if f.name in skip or 'description' not in f.metadata:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()
        m = f.metadata
        specs.append(ParamSpec(prefix + f.name, f.name, default, m['description'],
                               m['min'], m['max'], m['choices'], m['read_only']))
    return tuple(specs)


def apply_params(config, specs: Sequence[ParamSpec], values: dict):
    """
    Return a copy of ``config`` with the fields named by ``specs`` set from ``values``.

    ``values`` maps ROS names to values; names not in ``values`` keep their
    current value. Ints given for float fields are converted.
    """
    from dataclasses import replace
    changes = {}
    for spec in specs:
        if spec.name in values:
            value = values[spec.name]
            if isinstance(spec.default, float) and isinstance(value, int):
                value = float(value)
            changes[spec.field_name] = value
    return replace(config, **changes) if changes else config


def load_node_params(yaml_path: str, node_name: str) -> dict:
    """Read the ``ros__parameters`` of ``node_name`` (key ``/**/name`` or ``name``) in a file."""
    import yaml
    with open(yaml_path) as f:
        data = yaml.safe_load(f) or {}
    for key in (f'/**/{node_name}', node_name, f'/{node_name}'):
        if key in data:
            return dict(data[key].get('ros__parameters', {}) or {})
    raise KeyError(f'{yaml_path} has no section for node {node_name}')


def yaml_mismatches(values: dict, specs: Sequence[ParamSpec]) -> list:
    """
    Where a params-file section disagrees with the dataclass defaults it should mirror.

    Reports keys missing from either side, values different from the defaults, and
    defaults that fail their own range check.
    """
    problems = []
    by_name = {s.name: s for s in specs}
    for name in sorted(set(by_name) - set(values)):
        problems.append(f'{name}: declared but missing from the params file')
    for name in sorted(set(values) - set(by_name)):
        problems.append(f'{name}: in the params file but not declared by the node')
    for name in sorted(set(values) & set(by_name)):
        spec, value = by_name[name], values[name]
        if isinstance(spec.default, float):  # rclpy refuses an int for a double parameter
            same = isinstance(value, float) and math.isclose(value, spec.default, rel_tol=1e-12)
        else:
            same = type(value) is type(spec.default) and value == spec.default
        if not same:
            problems.append(f'{name}: params file has {value!r}, dataclass default is '
                            f'{spec.default!r}')
        reason = spec.validate(spec.default)
        if reason:
            problems.append(f'{name}: default out of range: {reason}')
    return problems
