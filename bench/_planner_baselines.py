"""Baseline for the planner benchmark: the thesis' route planning, one
networkx node per free pixel of the inflated grid and networkx's A* on that
graph. Benchmark (and test) code only; plan_route uses
:mod:`reparto.skills.lib.grid_planner`, which searches the grid array
itself under the same 8-connected, no-corner-cutting rule, so both find the
same optimal cost."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

SQRT2 = math.sqrt(2.0)


def networkx_pixel_graph(blocked: np.ndarray) -> nx.Graph:
    """One node per free cell, 8-connected edges (a diagonal only where
    neither side cell is blocked: the planner's corner rule), weights in
    cells."""
    g = nx.Graph()
    rows, cols = blocked.shape
    free = ~blocked
    for r, c in zip(*np.nonzero(free)):
        r, c = int(r), int(c)
        for dr, dc, w in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, SQRT2), (1, -1, SQRT2)):
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols and free[nr, nc]:
                if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                    continue
                g.add_edge((r, c), (nr, nc), weight=w)
    return g


def networkx_pixel_graph_plan(graph: nx.Graph, start_rc, goal_rc) -> tuple[list, float]:
    """networkx A* with the Euclidean heuristic on the pixel graph."""
    h = lambda a, b: math.hypot(a[0] - b[0], a[1] - b[1])  # noqa: E731
    path = nx.astar_path(graph, tuple(start_rc), tuple(goal_rc), heuristic=h, weight="weight")
    cost = sum(graph[a][b]["weight"] for a, b in zip(path, path[1:]))
    return path, cost
