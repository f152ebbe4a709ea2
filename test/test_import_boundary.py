# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Only remem_vla_ros/ros/ may import rclpy or message packages (DESIGN.md section 2)."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / 'remem_vla_ros'
ROS_ONLY = ('rclpy', 'rosidl_runtime_py', 'ament_index_python', 'builtin_interfaces',
            'rcl_interfaces')
# cli/ and bench/ start nodes, so they may reach into ros/; the pure cores may not.
PURE_CORES = ('model', 'data', 'bag', 'training', 'control', 'inference', 'sim')


def ros_module(name: str) -> bool:
    top = name.split('.')[0]
    return top in ROS_ONLY or top.endswith(('_msgs', '_srvs', '_interfaces'))


def imports(path: Path) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module))
    return found


def violations() -> list[str]:
    bad = []
    for path in sorted(PACKAGE.rglob('*.py')):
        part = path.relative_to(PACKAGE).parts[0]
        if part == 'ros':
            continue
        for line, name in imports(path):
            # The one allowed lookup: finding example-robot-data on an apt ROS install.
            if name == 'ament_index_python.packages' and path.name == 'ur5_kinematics.py':
                continue
            if ros_module(name):
                bad.append(f'{path.relative_to(PACKAGE.parent)}:{line} imports {name}')
            if part in PURE_CORES and name.startswith('remem_vla_ros.ros'):
                bad.append(f'{path.relative_to(PACKAGE.parent)}:{line} imports {name} (ros/)')
    return bad


def test_nothing_outside_ros_imports_rclpy_or_messages():
    assert violations() == []


def test_the_scan_finds_a_violation(tmp_path, monkeypatch):
    core = tmp_path / 'remem_vla_ros' / 'sim'
    core.mkdir(parents=True)
    (core / 'leak.py').write_text('import rclpy\nfrom sensor_msgs.msg import Image\n')
    monkeypatch.setattr(__import__(__name__), 'PACKAGE', tmp_path / 'remem_vla_ros')
    assert len(violations()) == 2
