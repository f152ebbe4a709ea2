# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Closed-loop evaluation in ``fast`` mode: the same core classes as the ROS graph, in-process,
on a simulated clock, faster than real time.

    MockArm (the JTC emulation, 125 Hz) <- trajectories / gripper commands <- policy at 10 Hz
    Scene (world + cameras) <- the arm's joint states; success judged at the end

Policies: ``expert`` (the scripted expert streaming 1 s trajectories, as gen-demos does),
``memoryless-oracle`` (the expert, but where memory must decide it guesses as well as the
current frame allows: chance), ``expert-chunks`` (the expert's plan as the action chunks a demo
records, through PolicyController as a checkpoint's are: the best any checkpoint can score with
these control settings), a checkpoint through PolicyRunner + PolicyController, exactly as
policy_node runs them, or ``takeover``: a checkpoint until the expert takes over (takeover demos,
sim/takeover.py). A checkpoint's episode lasts as long as the expert's demo of it (its plan
plus TAIL_S) and the task's ``overshoot_s`` (room to do more than instructed), unless
``max_duration_s`` says otherwise; the expert policies' episodes, their own plan's.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

import numpy as np

from remem_vla_ros.bag.profile import GripperSource
from remem_vla_ros.control.gripper import Hysteresis
from remem_vla_ros.sim.mock_arm import MockArm, MockArmConfig
from remem_vla_ros.sim.perturbation import Perturbations
from remem_vla_ros.sim.scene import Scene
from remem_vla_ros.sim.tasks import Expert, answer_label, expert_command, make_episode
from remem_vla_ros.sim.timeline import Timeline
from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics, UR_JOINT_NAMES

CONTROL_HZ = 125.0
POLICY_HZ = 10.0
TAIL_S = 1.0           # after the expert's last waypoint, as gen-demos records
SCHEDULE_PHASES = ('locked', 'random')      # run_episode's schedule_phase
EXPERT_POLICIES = ('expert', 'memoryless-oracle')    # scripted: no controller, no schedule


def check_schedule_phase(schedule_phase: str) -> None:
    if schedule_phase not in SCHEDULE_PHASES:
        raise ValueError(f'schedule_phase must be one of {SCHEDULE_PHASES}, got '
                         f'{schedule_phase!r}')


@dataclass
class Outcome:
    seed: int
    success: bool
    cause: str                 # '' on success, else what was wrong at the end
    duration_s: float
    state: dict[str, Any]
    policy_chunks: int | None = None    # ros mode: action chunks policy_node published
    taken_over_s: float | None = None   # takeover demos: when the expert took the arm


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def episode_duration(task: str, seed: int, options: dict[str, Any] | None,
                     kinematics: UR5Kinematics) -> float:
    """Seconds a policy's episode lasts: the expert's demo of it (what a policy trained on it
    saw) and the task's ``overshoot_s``, so a count is not ended for the policy."""
    episode = make_episode(task, seed, **(options or {}))
    return Expert(episode, kinematics, POLICY_HZ).duration + TAIL_S + episode.spec.overshoot_s


class _Actor:
    """What run_episode asks every actor besides its ticks."""

    taken_at: float | None = None     # when an expert took the arm (TakeoverPolicy only)

    def finished(self, t: float) -> bool:
        """Whether the episode may end before ``duration`` (TakeoverPolicy: the expert's plan
        is done); the others run the whole episode."""
        return False


class _ExpertPolicy(_Actor):
    """The expert's (or the memoryless oracle's) plan of the scene's episode."""

    def __init__(self, scene: Scene, kinematics: UR5Kinematics, memoryless: bool,
                 options: dict[str, Any] | None,
                 perturbations: Perturbations | None = None) -> None:
        plan = make_episode(scene.episode.task, scene.episode.seed, memoryless,
                            **(options or {}))
        self.expert = Expert(plan, kinematics, POLICY_HZ)
        self.closed = False
        self.duration = self.expert.duration + TAIL_S
        self.perturbations = perturbations

    def act(self, t: float, arm: MockArm) -> None:
        offset = None
        if self.perturbations is not None:
            self.perturbations.tick(t, 1.0 / POLICY_HZ)
            offset = self.perturbations.offset
        command, want = expert_command(self.expert, t, hz=POLICY_HZ, offset=offset)
        arm.set_trajectory(command, t)
        if want != self.closed:
            arm.command_gripper([1.0 if want else 0.0])
            self.closed = want


class _ExpertChunks:
    """The expert's plan served where a checkpoint's PolicyRunner would be. Tick n's chunk
    holds the expert's targets at (n + 1 + k) / fps, k < K: as a demo's actions are recorded
    (the target one frame ahead), so this is what a policy that fits its demos exactly would
    output. Ticks come every 1 / POLICY_HZ; a rolled-back tick does not advance the clock."""

    def __init__(self, plan, kinematics: UR5Kinematics, chunk_size: int = 30) -> None:
        """:param plan: the Episode whose waypoints it serves."""
        self.expert = Expert(plan, kinematics, POLICY_HZ)
        self.info = SimpleNamespace(fps=POLICY_HZ)       # what the controller reads
        self.chunk_size = chunk_size
        self.relative_joints = 0                 # absolute chunks
        self.tick = 0

    def reset(self, instruction: str | None = None, noise_seed: int | None = None) -> None:
        self.tick = 0

    def infer(self, images, state=None, want_pop: bool = False):
        from remem_vla_ros.inference.runner import Inference     # torch only when used
        rows = []
        for k in range(self.chunk_size):
            q, closed = self.expert.at((self.tick + 1 + k) / POLICY_HZ)
            rows.append([*q, 1.0 if closed else 0.0])
        self.tick += 1
        return Inference(np.array(rows), None, 0.0, 0.0)

    def rollback(self) -> None:
        self.tick -= 1


def gripper_reading() -> Hysteresis:
    """The finger joint -> the state's binary gripper, read as bag2dataset's default profile
    reads it (what the policies were trained on)."""
    defaults = GripperSource()
    return Hysteresis(defaults.threshold, defaults.hysteresis, closed=None)


def trajectory_command(trajectory, first_point_s: float = 0.1) -> TrajectoryCommand:
    """A control.smoothing.Trajectory as policy_node publishes it (its smoothing.first_point_s
    default 0.1 s), for the mock arm."""
    points = [TrajectoryPoint(float(t), list(q), list(qd), list(qdd))
              for t, q, qd, qdd in zip(*trajectory.published(first_point_s))]
    return TrajectoryCommand(list(UR_JOINT_NAMES), points)


class CheckpointPolicy(_Actor):
    """PolicyRunner + PolicyController as policy_node runs them, on the simulated clock.

    ``latency_s`` > 0 plays policy_node's forward pass in real time: the tick's trajectory and
    gripper command reach the arm that long after its observation, and the controller's clock
    (read after the model) says so, as policy_node's does. ``capture`` before a tick plays its
    cameras: that tick's frames are the ones captured then, and with ``pair_by_stamp``
    (policy_node's observation.pair_by_stamp) the model gets the arm's state of the capture
    and the chunk keeps the capture's clock; without it, the newest state at the tick."""

    def __init__(self, runner, scene: Scene, duration_s: float,
                 on_tick: Callable[..., None] | None = None,
                 execute_ticks: int | None = None, latency_s: float = 0.0,
                 pair_by_stamp: bool = True, schedule_phase: str = 'locked',
                 timeline: Timeline | None = None) -> None:
        from remem_vla_ros.control.controller import (ControllerConfig, PolicyController,
                                                      drawn_schedule_shift)
        self.runner = runner
        self.scene = scene
        # The episode's seed draws its noise too: spatial scenes differ only by the start pad,
        # so with one noise stream all episodes of a pad were one and the same rollout.
        runner.reset(scene.episode.instruction, noise_seed=scene.episode.seed)
        given = {} if execute_ticks is None else {'execute_ticks': execute_ticks}
        config = ControllerConfig(fps=runner.info.fps,
                                  relative_joints=runner.relative_joints, **given)
        self.latency_s = latency_s
        self.observed = 0.0
        self.controller = PolicyController(
            config, runner.infer, runner.rollback,
            clock=(lambda: self.observed + latency_s) if latency_s > 0 else None)
        self.controller.enabled = True
        check_schedule_phase(schedule_phase)
        if schedule_phase == 'random':
            self.controller.shift_schedule(
                drawn_schedule_shift(scene.episode.seed, config.execute_ticks))
        self.duration = duration_s
        self.on_tick = on_tick
        self.gripper_state = gripper_reading()
        self.in_flight: list[tuple[float, str, Any]] = []    # (due, kind, command)
        self.pair_by_stamp = pair_by_stamp
        self.captured: tuple[float, dict[str, np.ndarray], Any] | None = None
        self.timeline = timeline        # each executed chunk goes in (Timeline.add_chunk)

    def capture(self, t: float, state) -> None:
        """The next tick's frames, taken now, with the arm's ``state`` they show."""
        self.captured = (t, self.scene.frames(), state)

    def deliver(self, t: float, arm: MockArm) -> None:
        """Hand the arm the commands due by ``t`` (all of them at once without latency)."""
        while self.in_flight and self.in_flight[0][0] <= t + 1e-9:    # in order of due time
            when, kind, command = self.in_flight.pop(0)
            if kind == 'trajectory':
                arm.set_trajectory(command, when)
            else:
                arm.command_gripper(command)

    def act(self, t: float, state) -> None:
        """One tick on the arm's ``state``; its commands go in flight (see ``deliver``)."""
        from remem_vla_ros.control.controller import TickInputs
        self.observed = t
        captured_t, frames, shown = self.captured if self.captured is not None else \
            (t, self.scene.frames(), state)
        self.captured = None
        paired = self.pair_by_stamp and captured_t < t
        seen = shown if paired else state
        gripper = self.gripper_state(float(seen.positions[6]))
        executed = self.controller.counters['executed']
        result = self.controller.tick(TickInputs(
            now=t, images=frames,
            ages_s={**{n: t - captured_t for n in frames}, 'joint_states': 0.0},
            joint_positions=state.positions[:6], state=np.append(seen.positions[:6], gripper),
            observed_at=captured_t if paired else None,
            observed_positions=shown.positions[:6] if paired else None),
            want_pop=self.on_tick is not None)
        if self.on_tick is not None:
            self.on_tick(t, frames, result, self.runner)
        if self.timeline is not None and self.controller.counters['executed'] > executed:
            # From the state's gripper it was planned on.
            self.timeline.add_chunk(t, result.chunk, self.scene.kinematics,
                                    self.controller.config.gripper_threshold, gripper > 0.5)
        due = t + self.latency_s
        if result.trajectory is not None:
            self.in_flight.append((due, 'trajectory', trajectory_command(result.trajectory)))
        if result.gripper is not None:
            self.in_flight.append((due, 'gripper', [result.gripper]))


def run_episode(task: str, seed: int, policy: str, options: dict[str, Any] | None = None,
                runner=None, kinematics: UR5Kinematics | None = None,
                max_duration_s: float | None = None,
                observer: Callable[[float, Any, Scene], None] | None = None,
                on_tick: Callable[..., None] | None = None,
                execute_ticks: int | None = None,
                perturbations: Perturbations | None = None,
                command_latency_s: float = 0.0,
                timeline: Timeline | None = None,
                frame_age_s: float = 0.0, pair_by_stamp: bool = True,
                takeover=None, schedule_phase: str = 'locked') -> Outcome:
    """One closed-loop episode in fast mode.

    :param observer: called after every control step with (time, the arm's state, the scene),
        e.g. to record the episode as a bag (sim/fast_demos.py).
    :param on_tick: checkpoint policies: called after every policy tick with (time, frames,
        TickResult with the POP image, PolicyRunner), e.g. to inspect memory.
    :param execute_ticks: checkpoint policies: ControllerConfig.execute_ticks (None: its
        default).
    :param perturbations: the expert policies: knock the arm off its path at random
        (perturbed demos, sim/perturbation.py).
    :param command_latency_s: checkpoint policies: each tick's commands reach the arm this
        long after its observation, as policy_node's do after its forward pass in real time
        (0: at the observation, as if the model took no time).
    :param timeline: record the episode's task states here (sim/timeline.py), and a
        checkpoint policy's executed chunks (``Timeline.add_plan``).
    :param frame_age_s: checkpoint policies: each tick's frames were captured this long before
        it, as a camera's reach policy_node (0: rendered at the tick).
    :param pair_by_stamp: with ``frame_age_s``, give the model the arm's state of the capture
        and keep the chunk on its clock (policy_node's observation.pair_by_stamp); False: the
        newest state.
    :param takeover: policy 'takeover': a sim.takeover.Takeover; the checkpoint (``runner``)
        drives until the expert takes over (takeover demos, sim/takeover.py).
    :param schedule_phase: checkpoint policies: 'locked', every chunk schedule starts at the
        episode's first tick; 'random', the first chunk is followed 0 to execute_ticks - 1
        ticks fewer, drawn from the seed (PolicyController.shift_schedule says why).
    """
    if command_latency_s < 0:
        raise ValueError(f'command_latency_s must be >= 0, got {command_latency_s}')
    if not 0 <= frame_age_s < 1.0 / POLICY_HZ:
        raise ValueError(f'frame_age_s must be in [0, {1.0 / POLICY_HZ}), got {frame_age_s}')
    kinematics = kinematics or UR5Kinematics()
    scene = Scene(kinematics, task, seed, options)
    arm = MockArm(MockArmConfig())
    duration_s = max_duration_s or episode_duration(task, seed, options, kinematics)
    if policy in EXPERT_POLICIES:
        actor = _ExpertPolicy(scene, kinematics, policy == 'memoryless-oracle', options,
                              perturbations)
    elif perturbations is not None:
        raise ValueError('perturbations are for the expert policies (perturbed demos), not '
                         f'{policy!r}')
    elif policy == 'takeover':
        from remem_vla_ros.sim.takeover import TakeoverPolicy     # it builds on this module
        actor = TakeoverPolicy(runner, scene, duration_s, kinematics, takeover, execute_ticks)
    else:
        if policy == 'expert-chunks':
            runner = _ExpertChunks(make_episode(task, seed, **(options or {})), kinematics)
        actor = CheckpointPolicy(runner, scene, duration_s, on_tick, execute_ticks,
                                 command_latency_s, pair_by_stamp, schedule_phase, timeline)
    steps = int(actor.duration * CONTROL_HZ)
    # The policy ticks on the first control step at or after each 1/POLICY_HZ: 10 Hz on
    # average, as the memory clock was trained (every 12th step of 125 Hz would be 10.4 Hz).
    next_tick = 0.0
    state = arm.step(0.0)
    capture_due = isinstance(actor, CheckpointPolicy) and frame_age_s > 0
    for k in range(steps):
        t = k / CONTROL_HZ
        if capture_due and actor.captured is None and t + 1e-9 >= next_tick - frame_age_s:
            actor.capture(t, state)
        if t + 1e-9 >= next_tick:
            next_tick += 1.0 / POLICY_HZ
            if isinstance(actor, _ExpertPolicy):
                actor.act(t, arm)
            else:
                actor.act(t, state)
        if isinstance(actor, CheckpointPolicy):
            actor.deliver(t, arm)
        state = arm.step(t)
        scene.update(state.positions[:6], float(state.positions[6]), 1.0 / CONTROL_HZ)
        if observer is not None:
            observer(t, state, scene)
        if timeline is not None:
            timeline.add(scene.state())
        if actor.finished(t):     # a takeover's expert plan is done
            break
    final = scene.state()
    return Outcome(seed, final['success'], final['cause'], (k + 1) / CONTROL_HZ, final,
                   taken_over_s=actor.taken_at)


def evaluate(task: str, episodes: int, policy: str, seed: int = 0,
             options: dict[str, Any] | None = None, checkpoint: str | None = None,
             progress: bool = True, max_duration_s: float | None = None,
             execute_ticks: int | None = None,
             ddim_steps: int | None = None,
             command_latency_s: float = 0.0,
             timelines: Path | None = None,
             frame_age_s: float = 0.0, pair_by_stamp: bool = True,
             schedule_phase: str = 'locked', jobs: int = 1) -> dict[str, Any]:
    """Episodes with consecutive seeds in fast mode; see ``summarize`` for the result.

    :param ddim_steps: checkpoint policies: DDIM steps per chunk (None: the checkpoint's), as
        policy_node's ddim_steps sets them.
    :param command_latency_s, frame_age_s, pair_by_stamp, schedule_phase: see
        ``run_episode``.
    :param timelines: write each episode's timeline here (``write_timeline``).
    :param jobs: episodes played side by side in that many processes, each on its share of
        the cores. The outcomes are the same as one after the other: every episode resets the
        memory and draws its noise from its own seed (PolicyRunner.reset)."""
    from tqdm import tqdm

    if jobs < 1:
        raise ValueError(f'jobs must be >= 1, got {jobs}')
    episode = dict(task=task, policy=policy, options=options, checkpoint=checkpoint,
                   ddim_steps=ddim_steps, timelines=timelines, max_duration_s=max_duration_s,
                   execute_ticks=execute_ticks, command_latency_s=command_latency_s,
                   frame_age_s=frame_age_s, pair_by_stamp=pair_by_stamp,
                   schedule_phase=schedule_phase)
    seeds = [seed + e for e in range(episodes)]
    bar = tqdm(total=episodes, desc=f'eval {task}', disable=not progress)
    if jobs > 1 and episodes > 1:
        outcomes = _episodes_side_by_side(min(jobs, episodes), seeds, episode, bar.update)
    else:
        play = _Episodes(**episode)
        outcomes = []
        for s in seeds:
            outcomes.append(play(s))
            bar.update()
    bar.close()
    result = summarize(task, policy if policy != 'checkpoint' else checkpoint, 'fast', outcomes)
    if command_latency_s:
        result['command_latency_s'] = command_latency_s
    if frame_age_s:
        result['frame_age_s'] = frame_age_s
        result['pair_by_stamp'] = pair_by_stamp
    if policy not in EXPERT_POLICIES:
        result['schedule_phase'] = schedule_phase
    return result


class _Episodes:
    """Plays episodes of one evaluation by seed, on one runner (the checkpoint loaded once)."""

    def __init__(self, task: str, policy: str, options: dict[str, Any] | None,
                 checkpoint: str | None, ddim_steps: int | None, timelines: Path | None,
                 **run_options: Any) -> None:
        self.task, self.policy, self.options = task, policy, options
        self.timelines = timelines
        self.run_options = run_options          # run_episode's keywords
        self.kinematics = UR5Kinematics()
        self.runner = None
        if policy == 'checkpoint':
            from remem_vla_ros.inference.runner import PolicyRunner
            self.runner = PolicyRunner(checkpoint, ddim_steps=ddim_steps or 0)

    def __call__(self, seed: int) -> Outcome:
        timeline = Timeline() if self.timelines is not None else None
        outcome = run_episode(self.task, seed, self.policy, self.options, self.runner,
                              self.kinematics, timeline=timeline, **self.run_options)
        if timeline is not None:
            write_timeline(timeline, self.timelines, self.task, outcome, 'fast')
        return outcome


_WORKER: _Episodes | None = None        # a side-by-side evaluation process's episodes


def _start_worker(episode: dict[str, Any]) -> None:
    global _WORKER
    _WORKER = _Episodes(**episode)


def _play_in_worker(seed: int) -> Outcome:
    return _WORKER(seed)


def _episodes_side_by_side(jobs: int, seeds: list[int], episode: dict[str, Any],
                           done: Callable[[], Any]) -> list[Outcome]:
    """``_Episodes`` over ``seeds`` in ``jobs`` processes, each loading the checkpoint once;
    ``done`` after each episode; the outcomes in the seeds' order."""
    from remem_vla_ros.cores import side_by_side
    return side_by_side(jobs, _play_in_worker, seeds, lambda seed, outcome: done(),
                        initializer=_start_worker, initargs=(episode,))


def write_timeline(timeline: Timeline, directory: Path, task: str, outcome: Outcome,
                   mode: str) -> None:
    """``directory/<task>_<seed>.json`` and ``.png``, titled with the outcome."""
    timeline.write(Path(directory) / f'{task}_{outcome.seed}.json',
                   f'{task} seed {outcome.seed} ({mode}): '
                   f'{"success" if outcome.success else outcome.cause}')


def by_answer(task: str, outcomes: list[Outcome]) -> dict[str, dict[str, int]] | None:
    """Episodes and successes per answer memory must give (``answer_label``; spatial: per
    start pad), in the order the answers first appear. A policy that blends or favours one
    answer shows here, where the overall rate hides it. None where no answer repeats among
    these episodes, since one episode per answer says nothing."""
    groups: dict[str, dict[str, int]] = {}
    for o in outcomes:
        group = groups.setdefault(answer_label(task, o.state['info']),
                                  {'episodes': 0, 'successes': 0})
        group['episodes'] += 1
        group['successes'] += int(o.success)
    return groups if len(groups) < len(outcomes) else None


def by_progress(outcomes: list[Outcome]) -> dict[str, int] | None:
    """Episodes per label of how far they got (the final scene state's ``progress``, from the
    task; sequential: '3 right', '2 right, then stopped', ...), most frequent first; None for
    a task without labels."""
    labels = [o.state.get('progress') for o in outcomes]
    if not labels or any(label is None for label in labels):
        return None
    return dict(Counter(labels).most_common())


def summarize(task: str, policy: str, mode: str, outcomes: list[Outcome]) -> dict[str, Any]:
    """success_rate, its 95 % Wilson interval, the chance level (the mean over the episodes'
    instances), successes per answer (``by_answer``), episodes per label of how far they got
    (``by_progress``), and every episode's outcome and failure cause."""
    wins = sum(o.success for o in outcomes)
    low, high = wilson_interval(wins, len(outcomes))
    return {'task': task, 'policy': policy, 'mode': mode, 'episodes': len(outcomes),
            'success_rate': wins / max(len(outcomes), 1),
            'ci95': [round(low, 4), round(high, 4)],
            'chance': round(float(np.mean([o.state['chance'] for o in outcomes])), 4)
            if outcomes else None,
            'by_answer': by_answer(task, outcomes),
            'by_progress': by_progress(outcomes),
            'outcomes': [{'seed': o.seed, 'success': o.success, 'cause': o.cause,
                          'duration_s': round(o.duration_s, 2),
                          **({} if o.policy_chunks is None else
                             {'policy_chunks': o.policy_chunks})} for o in outcomes]}


def plot_outcomes(result: dict[str, Any], path) -> None:
    """Per-episode outcomes and the success rate with its 95 % interval."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    outcomes = result['outcomes']
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3), width_ratios=[3, 1])
    left.bar(range(len(outcomes)), [1 if o['success'] else 0.2 for o in outcomes],
             color=['tab:green' if o['success'] else 'tab:red' for o in outcomes])
    left.set_xlabel('episode')
    left.set_yticks([])
    left.set_title(f'{result["task"]}: {result["policy"]} ({result["mode"]})')
    low, high = result['ci95']
    rate = result['success_rate']
    right.bar([0], [rate], yerr=[[rate - low], [high - rate]], capsize=6, color='tab:blue')
    right.set_ylim(0, 1)
    right.set_xticks([])
    right.set_title(f'success {rate:.0%}')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
