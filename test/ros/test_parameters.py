"""The parameter registry: declaration from dataclasses, range checks, live updates."""

import ast
from dataclasses import dataclass
import os
import signal

from a_star_mpc_planner.common.param_fields import (apply_params, field_value, group,
                                                    node_sections, param, param_specs,
                                                    params_files_in_args,
                                                    unknown_parameter_warnings,
                                                    unmatched_section_warnings, yaml_mismatches)
from a_star_mpc_planner.ros.parameter_registry import (PACKAGE_NODE_NAMES, ParameterError,
                                                       ParameterRegistry)
from a_star_mpc_planner.control.mpc.backends.interface import SOLVER_BACKENDS
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from machine_speed import scaled
from ros_test_utils import (DEFAULT_PARAMS, node_process, PACKAGE_DIR, ros_context,
                            spin_until)
import yaml

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

START_UP_S = 60.0            # mpc_node builds both controllers, then DDS discovery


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


@dataclass(frozen=True)
class _Stage:
    enabled: bool = param(True, 'stage on', name='stage')
    gain: float = param(1.5, 'gain', min=0.0)


@dataclass
class _Node:
    rate_hz: float = param(10.0, 'rate', min=1.0)
    stage: _Stage = group(_Stage, 'stage_')
    inner: _Child = group(_Child, 'in_')


def test_groups_are_flattened_with_their_prefixes_and_set_by_their_paths():
    specs = param_specs(_Node, 'n_')
    assert [(s.name, s.field_name) for s in specs] == [
        ('n_rate_hz', 'rate_hz'), ('n_stage', 'stage.enabled'), ('n_stage_gain', 'stage.gain'),
        ('n_in_N', 'inner.N'), ('n_in_vx_max', 'inner.vx_max'),
        ('n_in_w_contour', 'inner.w_contour'), ('n_in_mode', 'inner.mode')]
    assert [s.name for s in param_specs(_Stage, 'stage_')] == ['stage', 'stage_gain']
    config = _Node(stage=_Stage(gain=2.0))
    new = apply_params(config, specs, {'n_stage': False, 'n_in_vx_max': 1, 'n_rate_hz': 5.0})
    assert new == _Node(5.0, _Stage(False, 2.0), _Child(vx_max=1.0))
    assert isinstance(new.inner.vx_max, float) and field_value(new, 'stage.enabled') is False
    assert config == _Node(stage=_Stage(gain=2.0))            # the original is untouched
    assert apply_params(config, specs, {'other': 1}) is config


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


def test_int_for_a_float_is_taken_as_that_float_at_start_up_and_live():
    with ros_context() as (context, _):
        from rclpy.node import Node
        node = Node('reg_int', context=context, parameter_overrides=[
            Parameter('mpc_vx_max', value=1)])
        reg = ParameterRegistry(node, _groups())
        assert node.get_parameter('mpc_vx_max').type_ == Parameter.Type.DOUBLE
        assert reg.config('base').vx_max == 1.0 and isinstance(reg.config('base').vx_max, float)
        res = node.set_parameters([Parameter('mpc_vx_max', value=2)])[0]
        assert res.successful, res.reason
        assert node.get_parameter('mpc_vx_max').value == 2.0
        assert isinstance(reg.config('child').vx_max, float)
        res = node.set_parameters([Parameter('mpc_vx_max', value=7)])[0]   # still range-checked
        assert not res.successful and reg.config('child').vx_max == 2.0
        node.destroy_node()


def test_wrong_type_at_start_up_fails_with_one_line_naming_the_key():
    with ros_context() as (context, _):
        from rclpy.node import Node
        node = Node('reg_type', context=context, parameter_overrides=[
            Parameter('mpc_N', value=20.5), Parameter('mpcc_mode', value=3)])
        with pytest.raises(ParameterError) as err:
            ParameterRegistry(node, _groups())
        message = str(err.value)
        assert '\n' not in message
        assert 'mpc_N must be an integer, got 20.5' in message
        assert 'mpcc_mode must be a string, got 3' in message
        node.destroy_node()


def test_descriptor_shows_two_sided_ranges_and_states_choices_and_one_sided_bounds():
    with ros_context() as (context, _):
        from rclpy.node import Node
        node = Node('reg_describe', context=context)
        ParameterRegistry(node, _groups())
        two_sided, one_sided, choice, steps = node.describe_parameters(
            ['mpc_vx_max', 'mpcc_w_contour', 'mpcc_mode', 'mpc_N'])
        assert [(r.from_value, r.to_value) for r in two_sided.floating_point_range] == [(0, 3)]
        assert two_sided.additional_constraints == ''
        assert not one_sided.floating_point_range       # no fake +-1e300 bound
        assert one_sided.additional_constraints == '>= 0.0'
        assert choice.additional_constraints == 'one of: a, b'
        assert choice.description == 'mode'
        assert [(r.from_value, r.to_value) for r in steps.integer_range] == [(2, 200)]
        node.destroy_node()


def test_params_files_are_read_from_the_ros_args_blocks_only():
    argv = ['prog', '--params-file', 'not_ros.yaml', '--ros-args', '-p', 'a:=1',
            '--params-file', 'one.yaml', '--', 'x', '--ros-args', '--params-file', 'two.yaml']
    assert params_files_in_args(argv) == ['one.yaml', 'two.yaml']


def test_sections_that_match_no_node_are_reported_with_the_nearest_name():
    data = yaml.safe_load("""
/**/mpc_nodes: {ros__parameters: {mpc_vx_max: 0.2}}
/**/a_star_node: {ros__parameters: {}}
/**: {ros__parameters: {use_sim_time: true}}
robot1: {sim_node: {ros__parameters: {seed: 1}}, driver: {ros__parameters: {port: 1}}}
/*/mpc_*: {ros__parameters: {}}
""")
    assert set(node_sections(data)) == {'/*/mpc_*', '/**', '/**/a_star_node', '/**/mpc_nodes',
                                        'robot1/driver', 'robot1/sim_node'}
    warnings = unmatched_section_warnings('f.yaml', data, PACKAGE_NODE_NAMES)
    assert len(warnings) == 2
    assert "section '/**/mpc_nodes'" in warnings[0] and 'did you mean mpc_node?' in warnings[0]
    assert "section 'robot1/driver'" in warnings[1] and 'did you mean' not in warnings[1]


def test_the_default_params_file_raises_no_section_warning():
    with open(DEFAULT_PARAMS) as f:
        assert unmatched_section_warnings(DEFAULT_PARAMS, yaml.safe_load(f),
                                          PACKAGE_NODE_NAMES) == []


def test_undeclared_keys_are_reported_with_the_nearest_declared_name():
    declared = ['mpc_vx_max', 'mpc_vy_max', 'mpc_N']
    warnings = unknown_parameter_warnings(['mpc_vxmax', 'mpc_N', 'zzz'], declared, 'mpc_node')
    assert warnings == ["'mpc_vxmax' is not a parameter of mpc_node; it is ignored; "
                        'did you mean mpc_vx_max?',
                        "'zzz' is not a parameter of mpc_node; it is ignored"]


def test_package_node_names_are_the_names_the_nodes_give_themselves():
    names = set()
    for module in ('mpc_node', 'a_star_node', 'sim_node'):
        with open(os.path.join(PACKAGE_DIR, 'a_star_mpc_planner', 'ros', module + '.py')) as f:
            tree = ast.parse(f.read())
        for call in ast.walk(tree):
            if (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                    and call.func.attr == '__init__' and call.args
                    and isinstance(call.args[0], ast.Constant)):
                names.add(call.args[0].value)
    assert names == set(PACKAGE_NODE_NAMES)


def test_mpc_node_takes_an_int_warns_about_typos_and_describes_choices(tmp_path):
    typo_file = tmp_path / 'typo.yaml'
    typo_file.write_text('/**/mpc_nodes:\n  ros__parameters:\n    mpc_vx_max: 0.2\n')
    with ros_context() as (context, executor), node_process(
            'mpc_node', '--params-file', str(typo_file),
            '-p', 'mpc_vx_max:=1', '-p', 'mpc_vxmax:=0.2', '-r', '__ns:=/typo') as proc:
        from rclpy.node import Node
        client_node = Node('param_client', context=context)
        executor.add_node(client_node)
        client = AsyncParameterClient(client_node, '/typo/mpc_node')

        def call(future):
            assert spin_until(executor, future.done, 10.0), 'no answer from mpc_node'
            return future.result()

        assert spin_until(executor, client.services_are_ready, START_UP_S), proc.poll()
        value = call(client.get_parameters(['mpc_vx_max'])).values[0]
        assert (value.type, value.double_value) == (ParameterType.PARAMETER_DOUBLE, 1.0)
        result = call(client.set_parameters([Parameter('mpc_vx_max', value=2)])).results[0]
        assert result.successful, result.reason          # `ros2 param set ... 2` works too
        assert call(client.get_parameters(['mpc_vx_max'])).values[0].double_value == 2.0
        descriptors = call(client.describe_parameters(
            ['mpc_mode', 'mpc_backend', 'mpc_jit'])).descriptors
        assert [d.additional_constraints for d in descriptors] == [
            'one of: contouring, tracking', 'one of: ' + ', '.join(SOLVER_BACKENDS),
            'one of: off, auto, on']
        executor.remove_node(client_node)
        client_node.destroy_node()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=scaled(15))
    assert "'mpc_vxmax' is not a parameter of mpc_node" in proc.output, proc.output
    assert 'did you mean mpc_vx_max?' in proc.output
    assert "section '/**/mpc_nodes' matches no node" in proc.output
    assert 'did you mean mpc_node?' in proc.output
