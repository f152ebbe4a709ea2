# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated robot as a ROS graph: mock_arm_node and sim_scene_node (and policy_node) as
processes, driven episode by episode through their services, in real time.

gen-demos streams the scripted expert through it and records; ``eval --mode ros`` streams the
expert or lets policy_node drive. Every wait is on something the graph reports (ready services,
matched endpoints, a fresh task state, the policy's first action chunk), never on a sleep.
"""
from __future__ import annotations

from contextlib import ExitStack
import json
from pathlib import Path
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.ros.conversions import trajectory_msg_from_command
from remem_vla_ros.ros.graph import (call_service, GraphTimeout, private_node, spin_until,
                                     wait_for_service, wait_for_subscribers)
from remem_vla_ros.ros.processes import NodeProcess, isolate_ros_graph
from remem_vla_ros.sim.tasks import Expert, expert_command

TRAJECTORY_TOPIC = '/scaled_joint_trajectory_controller/joint_trajectory'
GRIPPER_TOPIC = '/gripper_controller/commands'
STREAM_HZ = 10.0
START_TIMEOUT_S = 60.0          # node processes import torch / pinocchio on a slow machine


def _parameter(name: str, value: Any) -> ParameterMsg:
    if isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, int):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    elif isinstance(value, list):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(value))
    return ParameterMsg(name=name, value=v)


class SimGraph:
    """Use as a context manager; ``node`` is a private client node for extra subscriptions."""

    def __init__(self, task: str, log_dir: Path | None = None, checkpoint: str | None = None,
                 policy_parameters: dict[str, Any] | None = None) -> None:
        self.task = task
        self.log_dir = log_dir
        self.checkpoint = checkpoint
        self.policy_parameters = policy_parameters or {}
        self.states: list[dict] = []            # the current episode's task states
        self.newest_episode = -1                # the highest episode_number seen
        self.episode_floor = 0                  # states of lower numbers are dropped
        self.chunks = 0
        # The current episode's executed chunks: (scene time, chunk K x 7, gripper closed).
        self.executed_chunks: list[tuple[float, np.ndarray, bool]] = []
        self.policy_diagnostics: dict[str, str] = {}    # policy_node's latest /diagnostics
        self.arm_diagnostics: dict[str, str] = {}       # and mock_arm_node's
        self._stack = ExitStack()

    def __enter__(self) -> SimGraph:
        isolate_ros_graph()
        try:
            self._start()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()

    def _process(self, executable: str, parameters: dict[str, Any]) -> NodeProcess:
        args = ['--ros-args'] + [a for k, v in parameters.items() for a in ('-p', f'{k}:={v}')]
        process = NodeProcess(executable, args if parameters else [], log_dir=self.log_dir)
        self._stack.callback(process.stop)
        self.processes[executable] = process
        return process

    def _start(self) -> None:
        self.processes: dict[str, NodeProcess] = {}
        self._process('mock_arm_node', {})
        self._process('sim_scene_node', {'task': self.task})
        if self.checkpoint:
            self._process('policy_node', {'checkpoint': self.checkpoint, 'torch_threads': 1,
                                          **self.policy_parameters})
        self.node, self.executor = self._stack.enter_context(private_node('sim_graph'))
        node = self.node
        node.create_subscription(String, '/sim_scene_node/task_state', self._on_state, 10)
        self.trajectory = node.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, 10)
        self.gripper = node.create_publisher(Float64MultiArray, GRIPPER_TOPIC, 10)
        self.arm_reset = node.create_client(Trigger, '/mock_arm_node/reset')
        self.scene_reset = node.create_client(Trigger, '/sim_scene_node/reset')
        self.scene_parameters = node.create_client(SetParameters,
                                                   '/sim_scene_node/set_parameters')
        clients = [self.arm_reset, self.scene_reset, self.scene_parameters]
        if self.checkpoint:
            self.instruction = node.create_publisher(String, '/policy_node/instruction', 10)
            self.policy_reset = node.create_client(Trigger, '/policy_node/reset_episode')
            self.policy_enable = node.create_client(SetBool, '/policy_node/enable')
            self.policy_set_parameters = node.create_client(SetParameters,
                                                            '/policy_node/set_parameters')
            node.create_subscription(Float64MultiArray, '/policy_node/action_chunk',
                                     self._on_chunk, 10)
            node.create_subscription(Float64MultiArray, '/policy_node/executed_chunk',
                                     self._on_executed_chunk, 10)
            node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
            clients += [self.policy_reset, self.policy_enable,
                        self.policy_set_parameters]
        try:
            for client in clients:
                wait_for_service(self.executor, client, START_TIMEOUT_S)
            wait_for_subscribers(self.executor, self.trajectory, START_TIMEOUT_S)
            wait_for_subscribers(self.executor, self.gripper, START_TIMEOUT_S)
            if self.checkpoint:
                wait_for_subscribers(self.executor, self.instruction, START_TIMEOUT_S)
                self._first_chunk()
        except GraphTimeout as error:
            dead = [f'{p.name} exited ({p.process.returncode}); its log:\n{p.log()[-2000:]}'
                    for p in self.processes.values() if not p.running()]
            raise GraphTimeout(f'{error}' + ''.join(f'\n{d}' for d in dead)) from None

    def _on_state(self, msg: String) -> None:
        state = json.loads(msg.data)
        self.newest_episode = max(self.newest_episode, state['episode_number'])
        # The state topic and the reset service are separate streams: a state the scene
        # published before its reset can arrive after the reply. Taken as the new episode's,
        # its clock (the old episode's end) ended the new episode before it began.
        if state['episode_number'] >= self.episode_floor:
            self.states.append(state)

    def _expect_new_episode(self) -> None:
        """From now on take only states of an episode after every one seen so far (and
        after the scene's own first one, 0, which this graph never starts)."""
        self.episode_floor = max(self.newest_episode + 1, 1)
        self.states.clear()
        self.executed_chunks.clear()

    def _on_chunk(self, msg: Float64MultiArray) -> None:
        self.chunks += 1

    def _on_executed_chunk(self, msg: Float64MultiArray) -> None:
        """A chunk policy_node executed, at the scene's time and gripper of the newest task
        state (the message has no stamp; states come 30 a second): the timeline's plans."""
        if not self.states:               # before this episode's first state: the last one's
            return
        steps, width = (d.size for d in msg.layout.dim)
        state = self.states[-1]
        self.executed_chunks.append((state['time_s'], np.asarray(msg.data).reshape(steps, width),
                                     bool(state['gripper_closed'])))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == 'policy_node: policy':
                self.policy_diagnostics = {kv.key: kv.value for kv in status.values}
            elif status.name == 'mock_arm_node: trajectory controller':
                self.arm_diagnostics = {kv.key: kv.value for kv in status.values}

    def _first_chunk(self) -> None:
        """Enable the policy once and wait for its first chunk: then its cameras and joint
        states are matched and the model runs, so no episode starts on a deaf policy."""
        self.start_episode({})
        self._enable(True)
        spin_until(self.executor, lambda: self.chunks > 0, START_TIMEOUT_S,
                   'policy_node\'s first action chunk')
        self._enable(False)

    def _enable(self, on: bool) -> None:
        call_service(self.executor, self.policy_enable, SetBool.Request(data=on))

    def spin(self, seconds: float = 0.005) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def _set_parameters(self, client, node_name: str, parameters: list[ParameterMsg]) -> None:
        result = call_service(self.executor, client, SetParameters.Request(parameters=parameters))
        failed = [r.reason for r in result.results if not r.successful]
        if failed:
            raise RuntimeError(f'{node_name} refused parameters: {failed}')

    def start_episode(self, options: dict[str, Any], seed: int = 0,
                      instruction: str | None = None) -> dict[str, Any]:
        """Arm home, gripper open, a new scene episode (and a new policy episode told
        ``instruction``); :return: the scene's first task state."""
        if self.checkpoint:
            self._enable(False)
        self._set_parameters(self.scene_parameters, 'sim_scene_node', [
            _parameter('task', self.task), _parameter('seed', seed),
            _parameter('task_options', [f'{k}={v}' for k, v in options.items()] or [''])])
        call_service(self.executor, self.arm_reset, Trigger.Request())
        self.gripper.publish(Float64MultiArray(data=[0.0]))
        self._expect_new_episode()
        response = call_service(self.executor, self.scene_reset, Trigger.Request())
        if not response.success:
            raise ValueError(f'sim_scene_node refused the episode: {response.message}')
        spin_until(self.executor, lambda: bool(self.states), 10, 'the task state after reset')
        if self.checkpoint and instruction is not None:
            self._policy_episode(instruction, seed)
        return self.states[-1]

    def _policy_episode(self, instruction: str, seed: int) -> None:
        """Tell policy_node the instruction and the episode's noise seed and start its episode;
        the reset's reply names the instruction it took, so a message overtaken by the service
        call is sent again."""
        self._set_parameters(self.policy_set_parameters, 'policy_node',
                             [_parameter('seed', seed)])
        for _ in range(20):
            self.instruction.publish(String(data=instruction))
            self.spin(0.05)
            response = call_service(self.executor, self.policy_reset, Trigger.Request())
            # The reply may go on (the schedule's phase drawn); the quotes end the name.
            if response.message.startswith(f'new episode: {instruction!r}'):
                return
        raise GraphTimeout(f'policy_node did not take the instruction {instruction!r}')

    def scene_time(self) -> float:
        return self.states[-1]['time_s'] if self.states else 0.0

    def run_policy(self, duration_s: float, on_spin: Callable[[], None] | None = None
                   ) -> dict[str, Any]:
        """Let policy_node drive until the scene's clock reaches ``duration_s``; hold then.
        :return: the last task state."""
        self._enable(True)

        def finished() -> bool:
            if on_spin is not None:
                on_spin()
            return self.scene_time() >= duration_s
        spin_until(self.executor, finished, duration_s + 30, f'{duration_s:.1f} s of episode')
        self._enable(False)
        return self.states[-1]

    def stream_expert(self, expert: Expert, duration_s: float,
                      on_spin: Callable[[], None] | None = None) -> dict[str, Any]:
        """Stream the expert's path at 10 Hz (1 s of trajectory each time, bridged from the
        controller's own command, as a teleoperation client does) and the gripper on change,
        for ``duration_s`` of wall time. :return: the last task state."""
        start = time.monotonic()
        closed = False
        next_send = start
        while time.monotonic() < start + duration_s:
            self.spin()
            if on_spin is not None:
                on_spin()
            now = time.monotonic()
            if now >= next_send:
                command, want = expert_command(expert, now - start, hz=STREAM_HZ)
                self.trajectory.publish(trajectory_msg_from_command(command))
                if want != closed:
                    self.gripper.publish(Float64MultiArray(data=[1.0 if want else 0.0]))
                    closed = want
                next_send += 1.0 / STREAM_HZ
        return self.states[-1] if self.states else {}
