# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""What every task shares: the table layout, waypoints and moves, options, and the Task shape.

A task builds a world and an instruction from a seed and options, plans the expert's tip
waypoints (x, y, z, gripper closed, seconds to reach) from the episode's truth, and judges the
end state. ``plan`` takes the memory-dependent decisions as an argument: the expert passes the
truth, the memoryless oracle passes what it can guess from the current frame (``guess``), so
the two move identically wherever the frame alone decides.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from remem_vla_ros.sim.world import BLOCK_SIZE, World

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
CLEAR_Z = 0.15           # m, tip height when moving between places
CLEARANCE_TOLERANCE = 0.02    # m, a tip this close below CLEAR_Z is at clearance
GRASP_Z = 0.02
READY = (0.40, 0.0, CLEAR_Z)      # where the arm waits between steps: the frame looks the same
PAUSE_S = 0.5            # the arm rests at READY this long before a memory decision
# A plain press rests this long at the bottom. Without it the button was down for 0.3 s: one
# to three frames of a 10 Hz demo, a dip the policies' chunks smoothed away (a trained policy,
# fed its own demos, dipped to 2.2-3.9 cm against the demos' 1.4 cm).
PRESS_DWELL_S = 0.4
COLORS = {'red': (220, 50, 40), 'green': (40, 170, 60), 'yellow': (230, 200, 40)}


@dataclass(frozen=True)
class Waypoint:
    tip: tuple[float, float, float]
    closed: bool
    seconds: float


@dataclass(frozen=True)
class Option:
    """A task parameter: drawn from the seed unless given (``--task-option name=value``)."""

    name: str
    doc: str
    kind: type = str                    # str, int or float
    choices: tuple = ()                 # allowed values, drawn uniformly when not given
    bounds: tuple[float, float] | None = None    # numbers: the allowed range
    default: Any = None                 # when not given and there is nothing to draw from

    def value(self, given: dict[str, Any], rng: np.random.Generator) -> Any:
        if self.name not in given:
            if self.choices:
                return self.choices[int(rng.integers(len(self.choices)))]
            return self.default
        raw = given[self.name]
        try:
            value = self.kind(raw) if self.kind is not int else int(str(raw))
        except ValueError:
            raise ValueError(f'task option {self.name} must be {self.kind.__name__}, '
                             f'got {raw!r}') from None
        if self.bounds is not None and not self.bounds[0] <= value <= self.bounds[1]:
            raise ValueError(f'task option {self.name} must be in [{self.bounds[0]:g}, '
                             f'{self.bounds[1]:g}], got {value!r}')
        if self.bounds is None and self.choices and value not in self.choices:
            raise ValueError(f'task option {self.name} must be one of {list(self.choices)}, '
                             f'got {value!r}')
        return value


@dataclass
class Episode:
    """A task instance: the world, its instruction, the truth memory must keep, and a plan."""

    task: str
    seed: int
    world: World
    instruction: str
    info: dict = field(default_factory=dict)
    waypoints: list[Waypoint] = field(default_factory=list)
    spec: Task | None = None

    def observe(self) -> None:
        """Update privileged task state after each world step."""
        self.spec.observe(self)

    def failure(self) -> str:
        """'' if the episode is solved, else what is wrong (for reports)."""
        return self.spec.failure(self)

    def success(self) -> bool:
        return not self.failure()

    def progress(self) -> str | None:
        """How far it has got, as a label for counting (``Task.progress``)."""
        return self.spec.progress(self)

    def chance(self) -> float:
        """The best a memoryless policy can score on this instance."""
        return self.spec.chance(self.info)


class Task:
    """One memory task. Subclasses set name, options and implement the methods below."""

    name = ''
    options: tuple[Option, ...] = ()
    memory = ''                          # what must be remembered (documentation)
    # A policy's evaluation episode runs this much past the expert's demo of it: where the
    # task counts actions, the end of the demo would otherwise stop a policy that never
    # stops from doing one too many, and the deadline would count for it.
    overshoot_s = 0.0

    def build(self, rng: np.random.Generator, options: dict[str, Any]
              ) -> tuple[World, str, dict[str, Any]]:
        raise NotImplementedError

    def plan(self, info: dict[str, Any], decisions: dict[str, Any]) -> list[Waypoint]:
        """Waypoints; ``decisions`` are the memory-dependent choices (truth or guesses)."""
        raise NotImplementedError

    def truth(self, info: dict[str, Any]) -> dict[str, Any]:
        raise NotImplementedError

    def guess(self, info: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
        """The memoryless oracle's decisions: what the current frame allows, at best."""
        raise NotImplementedError

    def observe(self, episode: Episode) -> None:
        pass

    # Takeover (gen-demos --takeover, sim/takeover.py): the expert finishes an episode a policy
    # began, so demos show the way on from the histories the policy makes (DAgger).

    def finish(self, episode: Episode, tip: np.ndarray) -> list[Waypoint] | None:
        """The expert's waypoints from the episode's current state (the world says what is
        held), with the fingertip at ``tip``, to success; None while the policy should still
        drive (the steps before the memory decision are not done yet). A task that has a
        takeover plan overrides this."""
        raise NotImplementedError(f'task {self.name} has no takeover plan')

    @property
    def supports_takeover(self) -> bool:
        """Whether the task has a takeover plan: it overrides ``finish``."""
        return type(self).finish is not Task.finish

    def failure(self, episode: Episode) -> str:
        raise NotImplementedError

    def chance(self, info: dict[str, Any]) -> float:
        raise NotImplementedError

    def progress(self, episode: Episode) -> str | None:
        """How far the episode has got, as a short label that repeats across episodes
        (sequential: '2 right, then stopped'); None for a task without labels. Evaluations
        count episodes per label: where the failures stop, which one overall rate hides and
        each episode's cause says too specifically to count."""
        return None

    def read_options(self, given: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
        known = {o.name for o in self.options}
        unknown = sorted(set(given) - known)
        if unknown:
            raise ValueError(f'task {self.name} has no option {", ".join(unknown)}; '
                             f'its options: {", ".join(sorted(known)) or "none"}')
        return {o.name: o.value(given, rng) for o in self.options}


# Moves: lists of waypoints from wherever the tip is.

APPROACH_S = 1.5        # a pick's, place's or touch's first move: to clearance above the target


def pick(xy, seconds: float = APPROACH_S) -> list[Waypoint]:
    x, y = xy
    return [Waypoint((x, y, CLEAR_Z), False, seconds), Waypoint((x, y, GRASP_Z), False, 0.8),
            Waypoint((x, y, GRASP_Z), True, 0.7), Waypoint((x, y, CLEAR_Z), True, 0.8)]


def place(xy, seconds: float = APPROACH_S) -> list[Waypoint]:
    x, y = xy
    return [Waypoint((x, y, CLEAR_Z), True, seconds), Waypoint((x, y, GRASP_Z), True, 0.8),
            Waypoint((x, y, GRASP_Z), False, 0.7), Waypoint((x, y, CLEAR_Z), False, 0.8)]


def press(xy, closed: bool = False, hold_s: float = PRESS_DWELL_S, seconds: float = 1.2
          ) -> list[Waypoint]:
    """Press a button (tip to 1 cm), hold ``hold_s`` there, come back up."""
    x, y = xy
    moves = [Waypoint((x, y, CLEAR_Z), closed, seconds), Waypoint((x, y, 0.045), closed, 0.6),
             Waypoint((x, y, 0.01), closed, 0.2)]
    if hold_s > 0:
        moves.append(Waypoint((x, y, 0.01), closed, hold_s))
    return moves + [Waypoint((x, y, 0.045), closed, 0.2), Waypoint((x, y, CLEAR_Z), closed, 0.6)]


def touch(xy, seconds: float = APPROACH_S) -> list[Waypoint]:
    """Touch the top of a block with the open gripper's tip."""
    x, y = xy
    low = BLOCK_SIZE + 0.008
    return [Waypoint((x, y, CLEAR_Z), False, seconds), Waypoint((x, y, low), False, 0.8),
            Waypoint((x, y, low), False, 0.4), Waypoint((x, y, CLEAR_Z), False, 0.8)]


def wait(tip, closed: bool, seconds: float) -> list[Waypoint]:
    return [Waypoint(tuple(tip), closed, seconds)] if seconds > 0 else []


def ready(closed: bool = False, seconds: float = 1.2) -> list[Waypoint]:
    return [Waypoint(READY, closed, seconds)]


def best_stopping(k: int) -> tuple[float, float]:
    """A memoryless policy that must stop at the k-th (0-based) of identical-looking decision
    points can only stop at each with one probability p; success (1 - p)^k p is largest at
    p = 1 / (k + 1). :return: (p, the success it gives)."""
    p = 1.0 / (k + 1)
    return p, (1 - p) ** k * p
