# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""OpenCV rendering of the world: a fixed third-person camera and a wrist camera at tool0.

Pinhole cameras, 256x256 RGB, 60 degree horizontal field of view: fx = fy = 128 / tan(30 deg)
= 221.7 px, principal point (128, 128). Every object is a set of flat polygons, drawn far to
near in three layers: the table, then what lies flat on it (pads, buttons), then blocks, arm
and fingers by mean depth (painter's order). A big floor polygon sorted by depth would paint
over everything beyond its centre; the layers avoid that, which is enough for a tabletop.
The arm is drawn in the third-person view as thick segments between its link origins.
Deterministic: the same state gives the same pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from remem_vla_ros.sim.world import BLOCK_SIZE, World

SIZE = 256
FOCAL = SIZE / 2 / np.tan(np.radians(30))
TABLE = np.array([[0.15, -0.5, 0.0], [0.85, -0.5, 0.0], [0.85, 0.5, 0.0], [0.15, 0.5, 0.0]])
BACKGROUND = (40, 44, 52)
TABLE_COLOR = (205, 190, 160)


@dataclass(frozen=True)
class Camera:
    """World -> pixels: x_c = R (x - c), u = f x_c / z_c + c_u (OpenCV axes: z forward)."""

    rotation: np.ndarray      # (3, 3) world-to-camera
    center: np.ndarray        # (3,) position in the world

    @staticmethod
    def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> Camera:
        eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
        forward = target - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, up)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return Camera(np.stack([right, down, forward]), eye)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) world points -> pixel coordinates (N, 2) and depths (N,)."""
        local = (np.asarray(points) - self.center) @ self.rotation.T
        depth = local[:, 2]
        pixels = FOCAL * local[:, :2] / np.maximum(depth, 1e-6)[:, None] + SIZE / 2
        return pixels, depth


THIRD_PERSON = Camera.look_at(eye=(1.0, 0.0, 0.8), target=(0.35, 0.0, 0.05))


def wrist_camera(tool_rotation: np.ndarray, tool_position: np.ndarray) -> Camera:
    """Mounted on tool0, 5 cm behind the flange's side, looking along tool0's z (down at the
    table when the tool points down)."""
    eye = tool_position - tool_rotation[:, 1] * 0.05
    forward = tool_rotation[:, 2]
    return Camera(np.stack([tool_rotation[:, 0], tool_rotation[:, 1], forward]), eye)


def _square(xy: np.ndarray, half: float, z: float) -> np.ndarray:
    x, y = xy
    return np.array([[x - half, y - half, z], [x + half, y - half, z], [x + half, y + half, z],
                     [x - half, y + half, z]])


def _disc(xy: np.ndarray, radius: float, z: float, n: int = 16) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([xy[0] + radius * np.cos(a), xy[1] + radius * np.sin(a), np.full(n, z)], 1)


def scene_polygons(world: World) -> list[tuple[int, np.ndarray, tuple[int, int, int]]]:
    """Polygons (layer, world points, RGB) of everything on the table."""
    polygons = [(0, TABLE, TABLE_COLOR)]
    for stripe in world.stripes:
        along = (stripe.end - stripe.start) / np.linalg.norm(stripe.end - stripe.start)
        side = np.array([-along[1], along[0]]) * stripe.width / 2
        corners = [stripe.start - side, stripe.end - side, stripe.end + side, stripe.start + side]
        polygons.append((1, np.array([[x, y, 0.0005] for x, y in corners]), stripe.color))
    for light in world.lights:
        polygons.append((1, _disc(light.xy, light.radius, 0.002), world.light_color(light)))
    for pad in world.pads:
        polygons.append((1, _square(pad.xy, pad.size / 2, 0.001), pad.color))
    for button in world.buttons:
        color = tuple(int(c * 0.6) for c in button.color) if button.pressed else button.color
        polygons.append((1, _disc(button.xy, button.radius, 0.01), color))
    for block in world.blocks:
        half = BLOCK_SIZE / 2
        top = _square(block.xy, half, block.z + BLOCK_SIZE)
        bottom = _square(block.xy, half, block.z)
        shade = tuple(int(c * 0.7) for c in block.color)
        for i in range(4):       # the four sides, then the top
            j = (i + 1) % 4
            polygons.append((2, np.array([bottom[i], bottom[j], top[j], top[i]]), shade))
        polygons.append((2, top, block.color))
    return polygons


def render(world: World, camera: Camera, arm_points: np.ndarray | None = None) -> np.ndarray:
    """One RGB frame (SIZE, SIZE, 3) uint8."""
    image = np.full((SIZE, SIZE, 3), BACKGROUND, np.uint8)
    items = []
    for layer, points, color in scene_polygons(world):
        pixels, depth = camera.project(points)
        if np.all(depth > 0.01):
            items.append((layer, float(depth.mean()), 'poly', pixels, color))
    if arm_points is not None and world.tip is not None:
        pixels, depth = camera.project(arm_points)
        for i in range(len(arm_points) - 1):
            if depth[i] > 0.01 and depth[i + 1] > 0.01:
                items.append((2, float((depth[i] + depth[i + 1]) / 2), 'line',
                              pixels[i:i + 2], (90, 95, 105)))
        tip = world.tip
        spread = 0.01 if world.gripper_closed else 0.04
        fingers = np.array([tip + [0, -spread, 0.02], tip + [0, -spread, 0],
                            tip + [0, spread, 0.02], tip + [0, spread, 0]])
        pixels, depth = camera.project(fingers)
        if np.all(depth > 0.01):
            for k in (0, 2):
                items.append((2, float(depth[k:k + 2].mean()) - 1e-3, 'finger',
                              pixels[k:k + 2], (30, 30, 30)))
    # Layer first, then far to near.
    for _, _, kind, pixels, color in sorted(items, key=lambda item: (item[0], -item[1])):
        points = np.round(pixels).astype(np.int32)
        if kind == 'poly':
            cv2.fillPoly(image, [points], color, lineType=cv2.LINE_AA)
        else:
            cv2.line(image, tuple(points[0]), tuple(points[1]), color,
                     9 if kind == 'line' else 3, lineType=cv2.LINE_AA)
    return image
