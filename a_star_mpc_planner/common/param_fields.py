"""
Parameter metadata carried by the config dataclasses (no ROS import).

Every tunable lives once, as a dataclass field declared with :func:`param`:
its default, a one-line description and its valid range. The ROS layer
(:mod:`a_star_mpc_planner.ros.parameter_registry`) declares ROS parameters from these
fields, so names, defaults and ranges are never repeated elsewhere.

A stage's config is a dataclass beside its stage; a node's config holds it as a field
declared with :func:`group`, with the stage's ROS prefix. The ROS name of a nested
field is the prefixes down to it plus its field name (or its explicit ``name=``);
:attr:`ParamSpec.field_name` is its dotted path (``collision_monitor.time_s``).
"""

from dataclasses import dataclass, field, fields, is_dataclass, MISSING, replace
import difflib
import fnmatch
import math
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple


def param(default: Any, description: str, *, min: Optional[float] = None,
          max: Optional[float] = None, choices: Optional[Sequence[Any]] = None,
          read_only: bool = False, name: Optional[str] = None):
    """
    Declare a dataclass field that is also a ROS parameter.

    ``name``: its ROS name, in place of its group's prefix plus the field name (a stage's
    on/off flag named by the bare prefix, e.g. ``collision_monitor``).
    """
    return field(default=default, metadata={
        'description': description,
        'min': min, 'max': max,
        'choices': tuple(choices) if choices is not None else None,
        'read_only': read_only,
        'name': name,
    })


def group(config_cls, prefix: str = ''):
    """Declare a dataclass field holding a stage's config (its ROS names: ``prefix`` + field)."""
    if not is_dataclass(config_cls):
        raise TypeError(f'{config_cls!r} is not a dataclass')
    return field(default_factory=config_cls, metadata={'group': config_cls, 'prefix': prefix})


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter bound to one dataclass field."""

    name: str            # ROS parameter name, e.g. 'mpcc_w_contour'
    field_name: str      # dataclass field, e.g. 'w_contour'; nested: 'collision_monitor.time_s'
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

    def constraint_text(self) -> str:
        """Describe the choices and one-sided bounds a ROS range field cannot express."""
        if self.choices is not None:
            return 'one of: ' + ', '.join(map(str, self.choices))
        if self.min is not None and self.max is None:
            return f'>= {self.min}'
        if self.max is not None and self.min is None:
            return f'<= {self.max}'
        return ''


def diagnostics_aggregator_period_param():
    """Declare the period of a node's latest status on ``/diagnostics`` (0 = off)."""
    return param(1.0, 'period of the latest status on /diagnostics, for diagnostic_aggregator '
                 'and rqt_robot_monitor (0 = off) [s]', min=0.0, max=60.0, read_only=True)


def param_specs(config_cls, prefix: str = '', exclude=None) -> Tuple[ParamSpec, ...]:
    """
    Build the specs of the :func:`param` fields of ``config_cls``, its groups' flattened.

    ``prefix`` is prepended to each field name to form the ROS name; a :func:`group`
    field's parameters are named ``prefix`` + its prefix + their field names (or
    ``prefix`` + their explicit ``name``), in the order of the fields. Fields that also
    exist on the dataclass ``exclude`` (typically a shared base class declared under
    another prefix) are skipped.
    """
    if not is_dataclass(config_cls):
        raise TypeError(f'{config_cls!r} is not a dataclass')
    skip = {f.name for f in fields(exclude)} if exclude is not None else set()
    return tuple(_specs(config_cls, '', prefix, '', skip))


def _specs(config_cls, outer: str, prefix: str, path: str, skip=frozenset()) -> list:
    """Specs of ``config_cls`` under the enclosing prefixes ``outer`` and its own ``prefix``."""
    specs = []
    for f in fields(config_cls):
        m = f.metadata
        if f.name in skip:
            continue
        if 'group' in m:
            specs += _specs(m['group'], outer + prefix, m['prefix'], path + f.name + '.')
            continue
        if 'description' not in m:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()
        name = outer + (m['name'] if m.get('name') else prefix + f.name)
        specs.append(ParamSpec(name, path + f.name, default, m['description'],
                               m['min'], m['max'], m['choices'], m['read_only']))
    return specs


def field_value(config, path: str) -> Any:
    """Return the field of ``config`` at the dotted ``path`` (a :attr:`ParamSpec.field_name`)."""
    for part in path.split('.'):
        config = getattr(config, part)
    return config


def replace_fields(config, changes: Dict[str, Any]):
    """Return a copy of ``config`` with the fields at the dotted paths of ``changes`` set."""
    own, nested = {}, {}
    for path, value in changes.items():
        head, _, rest = path.partition('.')
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            own[head] = value
    for head, inner in nested.items():
        own[head] = replace_fields(getattr(config, head), inner)
    return replace(config, **own) if own else config


def apply_params(config, specs: Sequence[ParamSpec], values: dict):
    """
    Return a copy of ``config`` with the fields named by ``specs`` set from ``values``.

    ``values`` maps ROS names to values; names not in ``values`` keep their
    current value. Ints given for float fields are converted. A nested field (a
    dotted ``field_name``) is set by replacing each level down to it.
    """
    changes = {}
    for spec in specs:
        if spec.name in values:
            value = values[spec.name]
            if isinstance(spec.default, float) and isinstance(value, int):
                value = float(value)
            changes[spec.field_name] = value
    return replace_fields(config, changes) if changes else config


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
        if isinstance(spec.default, float):  # the defaults file writes floats as floats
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


def params_files_in_args(argv: Sequence[str]) -> List[str]:
    """Return the ``--params-file`` paths given inside the ``--ros-args`` blocks of ``argv``."""
    files, in_ros_args = [], False
    args = iter(argv)
    for arg in args:
        if arg == '--ros-args':
            in_ros_args = True
        elif arg == '--':
            in_ros_args = False
        elif in_ros_args and arg == '--params-file':
            path = next(args, None)
            if path is not None:
                files.append(path)
    return files


def node_sections(data: Any) -> Dict[str, dict]:
    """
    Map each node section of a parsed params file to its ``ros__parameters``.

    Section names are the joined keys, e.g. ``/**/mpc_node`` or, for the nested
    form ``robot1: {mpc_node: {ros__parameters: ...}}``, ``robot1/mpc_node``.
    """
    sections = {}

    def walk(prefix, value):
        if not isinstance(value, dict):
            return
        if 'ros__parameters' in value:
            sections[prefix] = value['ros__parameters'] or {}
            return
        for key, child in value.items():
            walk(f'{prefix}/{key}' if prefix else str(key), child)

    walk('', data)
    return sections


def _did_you_mean(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1)
    return f'; did you mean {close[0]}?' if close else ''


def unmatched_section_warnings(path: str, data: Any, node_names: Sequence[str]) -> List[str]:
    """
    Warn about the sections of params file ``path`` that configure none of ``node_names``.

    A section matches when its last name component (``mpc_node`` in ``/**/mpc_node``)
    equals a node name or is a wildcard (``*``, ``**``) that matches one.
    """
    warnings = []
    for section in node_sections(data):
        parts = [p for p in section.split('/') if p]
        node_part = parts[-1] if parts else section
        if any(fnmatch.fnmatchcase(name, node_part) for name in node_names):
            continue
        warnings.append(f"params file {path}: section '{section}' matches no node "
                        f"({', '.join(node_names)}); its parameters are ignored"
                        + _did_you_mean(node_part, node_names))
    return warnings


def unknown_parameter_warnings(given: Iterable[str], declared: Sequence[str],
                               node_name: str) -> List[str]:
    """Warn about each name in ``given`` that ``node_name`` does not declare, with the nearest."""
    return [f"'{name}' is not a parameter of {node_name}; it is ignored"
            + _did_you_mean(name, declared)
            for name in sorted(set(given) - set(declared))]
