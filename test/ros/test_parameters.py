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
