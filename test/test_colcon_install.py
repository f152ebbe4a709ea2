# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The package builds with colcon like any ament_python package, and `ros2 run` finds it all.

ros2cli is not installed here, so the test resolves executables exactly the way `ros2 run`
does: the package prefix through ament_index (AMENT_PREFIX_PATH), then <prefix>/lib/<package>/.
"""
from importlib.metadata import distribution
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'remem_vla_ros'
# Every console script of the package is also a `ros2 run` executable.
EXECUTABLES = sorted(ep.name for ep in distribution(PACKAGE).entry_points
                     if ep.group == 'console_scripts')


def ros2_run_path(package: str, executable: str, prefix_path: str) -> Path:
    """Where `ros2 run package executable` runs from, given AMENT_PREFIX_PATH."""
    from ament_index_python import packages
    previous = os.environ.get('AMENT_PREFIX_PATH')
    os.environ['AMENT_PREFIX_PATH'] = prefix_path
    try:
        prefix = packages.get_package_prefix(package)
    finally:
        if previous is None:
            del os.environ['AMENT_PREFIX_PATH']
        else:
            os.environ['AMENT_PREFIX_PATH'] = previous
    return Path(prefix) / 'lib' / package / executable


@pytest.fixture(scope='module')
def install(tmp_path_factory) -> Path:
    workspace = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(ROOT, workspace / 'src' / PACKAGE, ignore=shutil.ignore_patterns(
        '.git', '.venv', 'build', 'install', 'log', '__pycache__', '*.egg-info',
        '.pytest_cache'))
    colcon = Path(sys.executable).parent / 'colcon'
    result = subprocess.run(
        [str(colcon), 'build', '--base-paths', 'src', '--event-handlers', 'console_direct-'],
        cwd=workspace, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    return workspace / 'install'


def installed_env(install: Path) -> dict:
    """What `source install/setup.bash` gives a Python package: its site-packages on the path."""
    site = next((install / PACKAGE / 'lib').glob('python3*/site-packages'))
    return {**os.environ, 'PYTHONPATH': f'{site}:{os.environ.get("PYTHONPATH", "")}',
            'AMENT_PREFIX_PATH': str(install / PACKAGE)}


def test_the_executables_are_known():
    assert 'mock_arm_node' in EXECUTABLES and 'remem-vla' in EXECUTABLES


def test_the_package_is_in_the_ament_index(install):
    marker = install / PACKAGE / 'share/ament_index/resource_index/packages' / PACKAGE
    assert marker.is_file()
    assert (install / PACKAGE / 'share' / PACKAGE / 'package.xml').is_file()
    assert (install / PACKAGE / 'share' / PACKAGE / 'config' / 'mock_arm_node.yaml').is_file()


@pytest.mark.parametrize('executable', EXECUTABLES)
def test_every_executable_is_where_ros2_run_looks_and_answers_help(install, executable):
    path = ros2_run_path(PACKAGE, executable, str(install / PACKAGE))
    assert path == install / PACKAGE / 'lib' / PACKAGE / executable
    assert path.is_file() and os.access(path, os.X_OK)
    result = subprocess.run([str(path), '--help'], env=installed_env(install),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'usage:' in result.stdout


def test_the_installed_package_is_what_runs(install):
    result = subprocess.run(
        [sys.executable, '-c', 'import remem_vla_ros; print(remem_vla_ros.__file__)'],
        env=installed_env(install), capture_output=True, text=True, timeout=60, cwd=install)
    assert Path(result.stdout.strip()).is_relative_to(install), result.stdout + result.stderr


@pytest.mark.parametrize('executable', EXECUTABLES)
def test_every_executable_is_also_a_console_script(executable):
    path = Path(sys.executable).parent / executable
    result = subprocess.run([str(path), '--help'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and 'usage:' in result.stdout
