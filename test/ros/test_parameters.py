# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Parameter schemas: config YAML equals the schema, declaration validates, docs are current."""
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter
import yaml

from remem_vla_ros.cli.docs import readme_is_current
from remem_vla_ros.ros import mock_arm_node, policy_node, sim_scene_node
from remem_vla_ros.ros.parameters import declare_parameters, defaults_yaml, ParameterError

ROOT = Path(__file__).resolve().parents[2]
NODES = [mock_arm_node, policy_node, sim_scene_node]


@pytest.mark.parametrize('module', NODES, ids=lambda m: m.NODE_NAME)
def test_config_yaml_equals_the_schema_defaults(module):
    path = ROOT / 'config' / f'{module.NODE_NAME}.yaml'
    assert yaml.safe_load(path.read_text()) == defaults_yaml(module.NODE_NAME, module.PARAMETERS)


@pytest.mark.parametrize('module', NODES, ids=lambda m: m.NODE_NAME)
def test_help_lists_every_parameter(module):
    for spec in module.PARAMETERS:
        assert spec.name in module.HELP and spec.description in module.HELP


def test_readme_parameter_tables_are_current():
    assert readme_is_current(ROOT / 'README.md'), 'run `make docs`'


@pytest.fixture
def context():
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    context.try_shutdown()


def declare(context, overrides):
    node = rclpy.create_node('mock_arm_node', context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in overrides.items()])
    try:
        return declare_parameters(node, mock_arm_node.PARAMETERS)
    finally:
        node.destroy_node()


def test_defaults_declare_and_adapt_to_the_core_config(context):
    values = declare(context, {})
    config = mock_arm_node.mock_arm_config(values)
    assert config.rate_hz == 125.0 and config.interpolate_from_desired_state


@pytest.mark.parametrize('overrides,message', [
    ({'control.rate_hz': 0.5}, "'control.rate_hz' is outside its range"),
    ({'control.rate_hz': 'fast'}, "'control.rate_hz' must be of type double"),
    ({'control.servo_delay_cycles': -1}, "'control.servo_delay_cycles' is outside"),
    ({'home_positions_rad': [0.0] * 5}, "'home_positions_rad' needs 6 values"),
    ({'home_positions_rad': [0.0, 0.0, 0.0, 0.0, 0.0, 7.0]}, "'home_positions_rad' = "),
    ({'limits.velocity_scale': 1.5}, "'limits.velocity_scale' is outside"),
])
def test_invalid_values_name_the_parameter(context, overrides, message):
    with pytest.raises(ParameterError, match=message.replace('[', r'\[')):
        declare(context, overrides)


def test_policy_node_reads_the_gripper_as_bag2dataset_does():
    """The model's gripper state input at deployment is binarised with the threshold and
    hysteresis the training data was (bag2dataset's default profile)."""
    from remem_vla_ros.bag.profile import load_profile
    defaults = {spec.name: spec.default for spec in policy_node.PARAMETERS}
    gripper = load_profile().gripper
    assert defaults['gripper.joint_name'] == gripper.joint
    assert defaults['gripper.closed_threshold_rad'] == gripper.threshold
    assert defaults['gripper.state_hysteresis_rad'] == gripper.hysteresis


def test_policy_node_runs_the_controller_fast_mode_evaluates():
    """Fast mode builds its controller from the config dataclasses' defaults; the node's
    defaults are the same values, so a fast-mode result speaks for the node as configured.
    (Fast mode smoothed at 50 points a second while the node published 25, and the
    committed checkpoint's fast-mode success depends on it: BENCHMARKS.md, fourteenth
    attempt.)"""
    import inspect

    from remem_vla_ros.control.controller import ControllerConfig
    from remem_vla_ros.sim.evaluation import trajectory_command
    defaults = {spec.name: spec.default for spec in policy_node.PARAMETERS}
    control = ControllerConfig()
    safety, smoothing = control.safety, control.smoothing
    assert {name: defaults[name] for name in (
        'gripper.command_threshold', 'gripper.command_hysteresis', 'gripper.command_min_hold_s',
        'execute_ticks', 'rebase_relative_chunks', 'smoothing.compensate_latency')} == {
        'gripper.command_threshold': control.gripper_threshold,
        'gripper.command_hysteresis': control.gripper_hysteresis,
        'gripper.command_min_hold_s': control.gripper_min_hold_s,
        'execute_ticks': control.execute_ticks,
        'rebase_relative_chunks': control.rebase_relative,
        'smoothing.compensate_latency': control.compensate_latency}
    assert (defaults['smoothing.rate_hz'], defaults['smoothing.lookahead_s'],
            defaults['limits.max_velocity_rad_s'], defaults['limits.max_acceleration_rad_s2'],
            defaults['limits.max_jerk_rad_s3']) == (
        smoothing.rate_hz, smoothing.lookahead_s, smoothing.max_velocity,
        smoothing.max_acceleration, smoothing.max_jerk) == (50.0, 0.1, 1.0, 5.0, 100.0)
    assert (defaults['staleness.camera_max_age_s'], defaults['staleness.joint_states_max_age_s'],
            defaults['limits.max_start_deviation_rad'],
            defaults['limits.max_tracking_error_rad']) == (
        safety.camera_max_age_s, safety.joint_states_max_age_s,
        safety.max_start_deviation_rad, safety.max_tracking_error_rad)
    first_point = inspect.signature(trajectory_command).parameters['first_point_s'].default
    assert defaults['smoothing.first_point_s'] == first_point
