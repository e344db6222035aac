"""Triangle meshes for the scene, built with numpy: prisms from 2D outlines,
wall slabs from segments, and the robot body with a nose that shows heading."""

from __future__ import annotations

import math

import numpy as np

Mesh = tuple[np.ndarray, np.ndarray]  # vertices (V, 3) float32, faces (F, 3) uint32


def prism(outline: np.ndarray, z0: float, z1: float) -> Mesh:
    """A convex 2D outline (K, 2), counter-clockwise, extruded from z0 to z1."""
    k = len(outline)
    low = np.column_stack([outline, np.full(k, z0)])
    high = np.column_stack([outline, np.full(k, z1)])
    verts = np.vstack([low, high])
    i = np.arange(k)
    j = (i + 1) % k
    sides = np.vstack([np.column_stack([i, j, j + k]), np.column_stack([i, j + k, i + k])])
    fan = np.arange(1, k - 1)
    top = np.column_stack([np.full(k - 2, k), fan + k, fan + 1 + k])
    bottom = np.column_stack([np.zeros(k - 2, dtype=int), fan + 1, fan])
    return verts.astype(np.float32), np.vstack([sides, top, bottom]).astype(np.uint32)


def merge(meshes: list[Mesh]) -> Mesh:
    if not meshes:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    verts, faces, offset = [], [], 0
    for v, f in meshes:
        verts.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.vstack(verts).astype(np.float32), np.vstack(faces).astype(np.uint32)


def slabs(segments: np.ndarray, thickness: float, height: float) -> Mesh:
    """Each segment (x0, y0, x1, y1) as a wall slab ``thickness`` wide."""
    parts = []
    for x0, y0, x1, y1 in np.asarray(segments, dtype=float):
        d = np.array([x1 - x0, y1 - y0])
        length = math.hypot(*d)
        if length == 0:
            continue
        n = np.array([-d[1], d[0]]) / length * thickness / 2
        a, b = np.array([x0, y0]), np.array([x1, y1])
        parts.append(prism(np.array([a - n, b - n, b + n, a + n]), 0.0, height))
    return merge(parts)


def disc(radius: float, z0: float, z1: float, sides: int = 24) -> Mesh:
    t = np.linspace(0, 2 * math.pi, sides, endpoint=False)
    return prism(np.column_stack([radius * np.cos(t), radius * np.sin(t)]), z0, z1)


def robot(radius: float, height: float) -> Mesh:
    """A round body with a pointed nose along +x on top, so heading shows from above."""
    body = disc(radius, 0.0, height, 20)
    nose = prism(np.array([[radius * 1.25, 0.0], [radius * 0.1, radius * 0.45], [radius * 0.1, -radius * 0.45]]),
                 height, height * 1.35)
    return merge([body, nose])


def unit_box() -> Mesh:
    return prism(np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]), 0.0, 1.0)


def heading_quaternions(heading: np.ndarray) -> np.ndarray:
    """(N, 4) wxyz rotations about +z."""
    h = np.asarray(heading, dtype=np.float32) / 2
    q = np.zeros((len(h), 4), dtype=np.float32)
    q[:, 0] = np.cos(h)
    q[:, 3] = np.sin(h)
    return q
