# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Starting our nodes as processes, in an isolated ROS graph: a small stand-in for ``launch``.

launch is not on PyPI, and tests, the demo and benchmarks all need the same three things: an
environment whose DDS discovery stays on loopback in a domain of its own, node processes whose
logs are kept, and a teardown that always stops them (SIGINT, then SIGTERM, then SIGKILL).
"""
from __future__ import annotations

import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time
from typing import IO, Sequence

# Fast DDS maps a domain to UDP ports 7400 + 250 * id; ids up to 232 fit, keep well inside.
_DOMAIN_RANGE = (1, 100)


def isolate_ros_graph(domain_id: int | None = None) -> int:
    """Keep every rclpy process started from here on loopback, in its own domain.

    Sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID in os.environ, which this
    process and its children inherit. Call before rclpy.init.

    :param domain_id: the domain to use; None picks one from the process id.
    :return: the domain id in force.
    """
    if domain_id is None:
        domain_id = random.Random(os.getpid()).randint(*_DOMAIN_RANGE)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    return domain_id


def find_executable(name: str) -> Path:
    """An installed executable of ours: next to this Python (pip install) or on PATH."""
    beside = Path(sys.executable).parent / name
    if beside.is_file():
        return beside
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(
            f'executable {name!r} is not installed: run `make venv` (or pip install -e .)')
    return Path(found)


class NodeProcess:
    """One node process with its output in a log file."""

    def __init__(self, executable: str, args: Sequence[str] = (), log_dir: Path | None = None,
                 env: dict[str, str] | None = None) -> None:
        """Start it.

        :param executable: the executable's name, e.g. ``mock_arm_node``.
        :param args: its arguments, e.g. ``['--ros-args', '-p', 'control.rate_hz:=500.0']``.
        :param log_dir: where ``<executable>.log`` goes (a temporary name if None).
        :param env: extra environment variables on top of os.environ.
        """
        if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
            raise RuntimeError('call isolate_ros_graph() before starting nodes')
        self.name = executable
        log_dir = Path(log_dir) if log_dir is not None else Path(os.environ.get('TMPDIR', '/tmp'))
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / f'{executable}-{os.getpid()}-{time.monotonic_ns()}.log'
        self._log: IO[bytes] = open(self.log_path, 'wb')
        self.process = subprocess.Popen(
            [str(find_executable(executable)), *args],
            stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env={**os.environ, 'PYTHONUNBUFFERED': '1', **(env or {})})

    @property
    def pid(self) -> int:
        return self.process.pid

    def running(self) -> bool:
        return self.process.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def stop(self, timeout_s: float = 5.0) -> int:
        """Stop the process (SIGINT, then SIGTERM, then SIGKILL) and return its exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not self.running():
                break
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                continue
        code = self.process.wait()
        self._log.close()
        return code

    def kill(self) -> None:
        """SIGKILL at once, as a crash would end it."""
        if self.running():
            self.process.kill()
        self.process.wait()
