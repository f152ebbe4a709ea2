# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated tabletop: pads, blocks and buttons the UR5's gripper acts on by simple rules.

Frame: base_link (the UR5 base sits on the table; the table top is z = 0), metres. The gripper
fingertips are TIP_OFFSET below tool0 along its z axis. Rules, checked every step:
- grasp: the gripper closes (rising edge) with the tip within GRASP_RADIUS of a block's centre
  in the plane and below GRASP_HEIGHT; the block then follows the tip;
- release: the gripper opens; a held block drops to the table under the tip;
- press: a button is pressed while the tip is within its radius and below PRESS_HEIGHT; each
  press is logged in order, with how long it was held;
- push: a closed gripper moving low against a block (no block held) shoves it ahead, along
  the direction of motion, to stay PUSH_RADIUS in front;
- touch: an open gripper's tip just above a block (no grasp) touches it; touches are logged;
- settle: a block on detents (a slider's notches) that nothing holds or pushes this step and
  that lies within DETENT_RADIUS of one sits exactly on it;
- a light shows its colour from ``on_at_s`` until ``off_at_s``, and is dark otherwise (a cue
  light from the start, long_horizon's go light from the moment the arm may leave).
Pure numpy; no ROS, no rendering (render.py draws this state).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TIP_OFFSET = 0.15        # m, tool0 to the 2F-85 fingertips
GRASP_RADIUS = 0.03      # m
GRASP_HEIGHT = 0.05      # m above the table
PRESS_HEIGHT = 0.03      # m
BLOCK_SIZE = 0.04        # m, cube side
PUSH_RADIUS = BLOCK_SIZE / 2 + 0.015     # m, how far ahead of the tip a pushed block stays
TOUCH_RADIUS = 0.025     # m
TOUCH_HEIGHT = 0.02      # m above a block's top face
DETENT_RADIUS = 0.03     # m, how far off a detent a released block still settles onto it


def fingertip(tool_rotation: np.ndarray, tool_position: np.ndarray) -> np.ndarray:
    """The fingertips' position from tool0's pose (rotation matrix, position), base frame."""
    return tool_position + tool_rotation[:, 2] * TIP_OFFSET


def tool_position_for(fingertip_position: np.ndarray, tool_rotation: np.ndarray) -> np.ndarray:
    """Where tool0 must be for the fingertips to reach ``fingertip_position`` (fingertip's
    inverse)."""
    return np.asarray(fingertip_position) - tool_rotation[:, 2] * TIP_OFFSET


@dataclass
class Block:
    name: str
    color: tuple[int, int, int]           # RGB
    xy: np.ndarray
    held: bool = False
    z: float = 0.0                        # bottom face height
    # Where it settles when let go near one (xy each; none: it stays wherever it is left).
    detents: tuple[tuple[float, float], ...] = ()


def _settle(block: Block) -> None:
    detents = np.asarray(block.detents, dtype=float)
    distances = np.linalg.norm(detents - block.xy, axis=1)
    nearest = int(np.argmin(distances))
    if distances[nearest] < DETENT_RADIUS:
        block.xy = detents[nearest].copy()


@dataclass
class Pad:
    name: str
    xy: np.ndarray
    size: float = 0.07
    color: tuple[int, int, int] = (150, 150, 150)


@dataclass
class Button:
    name: str
    xy: np.ndarray
    radius: float = 0.03
    color: tuple[int, int, int] = (200, 40, 40)
    pressed: bool = False
    presses: int = 0                      # rising edges
    holds: list[float] = field(default_factory=list)    # s, of every completed press
    pressed_at: float = 0.0


@dataclass
class Light:
    """A light: a disc on the table showing ``color`` from ``on_at_s`` until ``off_at_s``."""

    name: str
    xy: np.ndarray
    color: tuple[int, int, int]
    off_at_s: float
    radius: float = 0.035
    off_color: tuple[int, int, int] = (60, 60, 60)
    on_at_s: float = 0.0


@dataclass
class Stripe:
    """A painted line on the table from ``start`` to ``end`` (xy)."""

    start: np.ndarray
    end: np.ndarray
    width: float = 0.01
    color: tuple[int, int, int] = (250, 250, 250)


@dataclass
class World:
    blocks: list[Block] = field(default_factory=list)
    pads: list[Pad] = field(default_factory=list)
    buttons: list[Button] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    stripes: list[Stripe] = field(default_factory=list)
    gripper_closed: bool = False
    tip: np.ndarray | None = None
    time: float = 0.0
    press_log: list[str] = field(default_factory=list)    # button names, in press order
    touch_log: list[str] = field(default_factory=list)    # block names, in touch order
    touching: set[str] = field(default_factory=set)

    def block(self, name: str) -> Block:
        return next(b for b in self.blocks if b.name == name)

    def light_color(self, light: Light) -> tuple[int, int, int]:
        return light.color if light.on_at_s <= self.time < light.off_at_s else light.off_color

    def step(self, tool_rotation: np.ndarray, tool_position: np.ndarray, gripper_closed: bool,
             dt: float) -> None:
        """Advance by ``dt`` with the arm's tool0 pose and the gripper's binary state."""
        self.time += dt
        previous = self.tip
        self.tip = fingertip(tool_rotation, tool_position)
        closing = gripper_closed and not self.gripper_closed
        opening = self.gripper_closed and not gripper_closed
        self.gripper_closed = gripper_closed
        if closing and self.tip[2] < GRASP_HEIGHT:
            candidates = [b for b in self.blocks
                          if np.linalg.norm(b.xy - self.tip[:2]) < GRASP_RADIUS]
            if candidates:
                candidates[0].held = True
        for block in self.blocks:
            if block.held:
                if opening:
                    block.held = False
                    block.z = 0.0
                else:
                    block.xy = self.tip[:2].copy()
                    block.z = max(self.tip[2] - BLOCK_SIZE / 2, 0.0)
        held = any(b.held for b in self.blocks)
        pushed: set[str] = set()
        moved = self.tip[:2] - previous[:2] if previous is not None else np.zeros(2)
        step = float(np.linalg.norm(moved))
        if gripper_closed and not held and self.tip[2] < BLOCK_SIZE and step > 1e-9:
            # The closed fingers are a flat face across the direction of motion: a block in
            # front of it, within the face's width, is shoved along that direction only, to
            # stay PUSH_RADIUS ahead (a point pusher would shove it sideways at any offset).
            direction = moved / step
            for block in self.blocks:
                offset = block.xy - self.tip[:2]
                along = float(offset @ direction)
                across = float(np.linalg.norm(offset - along * direction))
                if -step < along < PUSH_RADIUS and across < BLOCK_SIZE / 2 + 0.01:
                    block.xy = block.xy + (PUSH_RADIUS - along) * direction
                    pushed.add(block.name)
        for block in self.blocks:
            if block.detents and not block.held and block.name not in pushed:
                _settle(block)
        for block in self.blocks:
            touching = (not gripper_closed and not block.held
                        and np.linalg.norm(block.xy - self.tip[:2]) < TOUCH_RADIUS
                        and self.tip[2] < block.z + BLOCK_SIZE + TOUCH_HEIGHT)
            if touching and block.name not in self.touching:
                self.touch_log.append(block.name)
            (self.touching.add if touching else self.touching.discard)(block.name)
        for button in self.buttons:
            down = (np.linalg.norm(button.xy - self.tip[:2]) < button.radius
                    and self.tip[2] < PRESS_HEIGHT)
            if down and not button.pressed:
                button.presses += 1
                button.pressed_at = self.time
                self.press_log.append(button.name)
            if button.pressed and not down:
                button.holds.append(self.time - button.pressed_at)
            button.pressed = down

    def button(self, name: str) -> Button:
        return next(b for b in self.buttons if b.name == name)

    def on_pad(self, block: Block, pad: Pad) -> bool:
        return not block.held and bool(np.all(np.abs(block.xy - pad.xy) < pad.size / 2))
