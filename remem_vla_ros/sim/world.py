# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated tabletop: pads, blocks and buttons the UR5's gripper acts on by simple rules.

Frame: base_link (the UR5 base sits on the table; the table top is z = 0), metres. The gripper
fingertips are TIP_OFFSET below tool0 along its z axis. Rules, checked every step:
- grasp: the gripper closes (rising edge) with the tip within GRASP_RADIUS of a block's centre
  in the plane and below GRASP_HEIGHT; the block then follows the tip;
- release: the gripper opens; a held block drops to the table under the tip;
- press: a button is pressed while the tip is within its radius and below PRESS_HEIGHT.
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


@dataclass
class Block:
    name: str
    color: tuple[int, int, int]           # RGB
    xy: np.ndarray
    held: bool = False
    z: float = 0.0                        # bottom face height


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


@dataclass
class World:
    blocks: list[Block] = field(default_factory=list)
    pads: list[Pad] = field(default_factory=list)
    buttons: list[Button] = field(default_factory=list)
    gripper_closed: bool = False
    tip: np.ndarray = field(default_factory=lambda: np.zeros(3))
    time: float = 0.0

    def block(self, name: str) -> Block:
        return next(b for b in self.blocks if b.name == name)

    def step(self, tool_rotation: np.ndarray, tool_position: np.ndarray, gripper_closed: bool,
             dt: float) -> None:
        """Advance by ``dt`` with the arm's tool0 pose and the gripper's binary state."""
        self.time += dt
        self.tip = tool_position + tool_rotation[:, 2] * TIP_OFFSET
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
        for button in self.buttons:
            down = (np.linalg.norm(button.xy - self.tip[:2]) < button.radius
                    and self.tip[2] < PRESS_HEIGHT)
            if down and not button.pressed:
                button.presses += 1
            button.pressed = down

    def on_pad(self, block: Block, pad: Pad) -> bool:
        return not block.held and bool(np.all(np.abs(block.xy - pad.xy) < pad.size / 2))
