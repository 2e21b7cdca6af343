"""Random pack moves for tests and benchmarks: a tree, its starts, its paths.

Every generated problem has connected, separated starts and targets (the
planner's guarantee), so a connected timing usually exists. Pass the Generator
in; nothing here keeps random state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.types import Edges, Points2D


@dataclass(frozen=True)
class PackMove:
    """One planning round's input to ``plan_motion``.

    Attributes:
        starts: ``(N, 2)`` start positions [map units].
        paths: N polylines ``(K_i, 2)`` from start to target [map units].
        tree_edges: ``(N - 1, 2)`` parent -> child indices.
    """

    starts: Points2D
    paths: list[Points2D]
    tree_edges: Edges

    @property
    def targets(self) -> Points2D:
        """``(N, 2)`` the paths' last points [map units]."""
        return np.stack([path[-1] for path in self.paths])


def random_tree(robots: int, rng: np.random.Generator) -> Edges:
    """``(N - 1, 2)`` edges of a random recursive tree: robot i's parent is below i."""
    children = np.arange(1, robots)
    parents = np.array([rng.integers(0, child) for child in children], dtype=np.int64)
    return np.stack([parents, children], axis=1).reshape(-1, 2)


def embed_tree(
    tree_edges: Edges, root: Points2D, transit_range: float, min_separation: float, rng: np.random.Generator
) -> Points2D:
    """Place the tree's robots so every edge is in [0.5, 0.9] * transit_range, all pairs 2 * min_separation apart."""
    robots = len(tree_edges) + 1
    positions = np.zeros((robots, 2))
    positions[0] = root
    for parent, child in tree_edges:  # parents come first in a random recursive tree
        for _ in range(1000):  # rejection sampling; rarely more than a few tries
            angle = rng.uniform(0.0, 2.0 * np.pi)
            length = rng.uniform(0.5, 0.9) * transit_range
            candidate = positions[parent] + length * np.array([np.cos(angle), np.sin(angle)])
            if np.all(np.linalg.norm(positions[:child] - candidate, axis=1) >= 2.0 * min_separation):
                break
        positions[child] = candidate
    return positions


def random_move(
    robots: int,
    segments: int,
    rng: np.random.Generator,
    *,
    transit_range: float = 35.0,
    min_separation: float = 2.0,
    drift: float = 1.5,
    detour: float = 0.6,
    jitter: float = 0.02,
) -> PackMove:
    """A random tree moved by up to ``drift * transit_range``, with ``segments``-leg paths.

    The targets are the starts shifted along x, each robot jittered by up to
    ``jitter * transit_range`` (at most min_separation / 2), so targets stay connected
    and separated. With one segment every robot goes straight to its target. With
    more, the pack first detours rigidly, as around an obstacle: every robot follows
    the same ``segments - 1`` legs (sideways by up to ``detour * transit_range``, then
    along), and the last leg goes straight to its target. The rigid legs keep every
    link and the last leg is straight between connected configurations, so a
    connected timing exists by construction.
    """
    edges = random_tree(robots, rng)
    starts = embed_tree(edges, np.zeros(2), transit_range, min_separation, rng)
    shift = rng.uniform(0.5, drift) * transit_range * np.array([1.0, 0.0])
    wobble = min(jitter * transit_range, 0.5 * min_separation) / np.sqrt(2.0)
    targets = starts + shift + rng.uniform(-wobble, wobble, size=starts.shape)
    if segments == 1:
        return PackMove(starts, [np.stack([s, t]) for s, t in zip(starts, targets, strict=True)], edges)
    sideways = rng.uniform(-detour, detour) * transit_range
    legs = np.zeros((segments - 1, 2))
    legs[0] = [0.0, sideways]
    legs[1:, 0] = np.linspace(0.0, shift[0], segments)[1:-1]
    legs[1:, 1] = sideways
    paths = [np.vstack([start, start + legs, target]) for start, target in zip(starts, targets, strict=True)]
    return PackMove(starts, paths, edges)
