"""The parameter registry: declaration from dataclasses, range checks, live updates."""

from dataclasses import dataclass

from a_star_mpc_planner.config_fields import (apply_params, param, param_specs,
                                              yaml_mismatches)
from a_star_mpc_planner.ros_params import ParameterError, ParameterRegistry
import pytest
from rclpy.parameter import Parameter
from ros_test_utils import ros_context


@dataclass(frozen=True)
class _Base:
    N: int = param(20, 'horizon steps', min=2, max=200)
    vx_max: float = param(0.45, 'max forward speed [m/s]', min=0.0, max=3.0)


@dataclass(frozen=True)
class _Child(_Base):
    w_contour: float = param(300.0, 'contour weight', min=0.0)
    mode: str = param('a', 'mode', choices=('a', 'b'))

    def validate(self):
        return ['w_contour must exceed N'] if self.w_contour < self.N else []


def _groups():
    shared = param_specs(_Base, 'mpc_')
    return {'child': (_Child(), param_specs(_Child, 'mpcc_', exclude=_Base) + shared),
            'base': (_Base(), shared)}


def test_specs_use_prefixes_and_skip_base_fields():
    names = [s.name for s in _groups()['child'][1]]
    assert names == ['mpcc_w_contour', 'mpcc_mode', 'mpc_N', 'mpc_vx_max']


def test_spec_validation_reasons():
    spec = {s.name: s for s in param_specs(_Child, 'x_')}
    assert spec['x_N'].validate(1) is not None
    assert spec['x_N'].validate(2.0) is not None      # wrong type
    assert spec['x_vx_max'].validate(float('nan')) is not None
    assert spec['x_mode'].validate('c') is not None
    assert spec['x_vx_max'].validate(3) is None       # int accepted for a float
    assert apply_params(_Child(), spec.values(), {'x_vx_max': 1}).vx_max == 1.0


def test_yaml_mismatches_reports_every_kind():
    specs = param_specs(_Base, 'mpc_')
    assert yaml_mismatches({'mpc_N': 20, 'mpc_vx_max': 0.45}, specs) == []
    problems = yaml_mismatches({'mpc_N': 21, 'extra': 1}, specs)
    assert len(problems) == 3  # vx_max missing, extra undeclared, N differs


def test_registry_declares_reads_overrides_and_refuses_bad_values():
    with ros_context() as (context, _):
        from rclpy.node import Node
        node = Node('reg_test', context=context, parameter_overrides=[
            Parameter('mpc_vx_max', value=0.3)])
        reg = ParameterRegistry(node, _groups())
        assert reg.config('child').vx_max == 0.3 and reg.config('base').vx_max == 0.3
        assert node.describe_parameter('mpc_N').description == 'horizon steps'

        changed = []
        reg.on_change(changed.append)
        ok = node.set_parameters([Parameter('mpc_vx_max', value=0.2)])[0]
        assert ok.successful and reg.config('child').vx_max == 0.2
        assert changed == [{'child', 'base'}]

        for bad in (Parameter('mpc_vx_max', value=5.0), Parameter('mpcc_mode', value='z'),
                    Parameter('mpcc_w_contour', value=1.0)):   # last: cross-field check
            res = node.set_parameters([bad])[0]
            assert not res.successful and res.reason
        assert reg.config('child').vx_max == 0.2 and reg.config('child').mode == 'a'
        node.destroy_node()


def test_registry_rejects_bad_startup_value_with_reason():
    with ros_context() as (context, _):
        from rclpy.node import Node
        node = Node('reg_bad', context=context, parameter_overrides=[
            Parameter('mpcc_mode', value='nope')])
        with pytest.raises(ParameterError, match='mpcc_mode'):
            ParameterRegistry(node, _groups())
        node.destroy_node()
