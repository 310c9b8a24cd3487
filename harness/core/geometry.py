"""Path-following outputs of a piecewise-linear path (paper Sec. 2.4, eqs. 3-11).

With the sign fixes of the notes: m_i = (p_{i+1} - p_i) / l_i, the left normal
V_i = (-m_y, m_x), d_i = -V_i^T p_i, n_i = -m_i^T p_i, so that
xi1 = V_i^T y + d_i is the signed distance to the line (positive on the left) and
eta = m_i^T y + n_i = m_i^T (y - p_i) the arc length along it from p_i.
Pure functions of numbers: no I/O, no state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Segment:
    """Segment i of the path, from `start` = p_i to `end` = p_{i+1}."""

    index: int
    start: tuple[float, float]
    end: tuple[float, float]
    length: float
    mx: float  # unit direction m_i
    my: float
    vx: float  # unit left normal V_i
    vy: float
    d: float  # -V_i^T p_i
    n: float  # -m_i^T p_i
    heading: float  # direction of m_i, rad in (-pi, pi]


def wrap_angle(angle: float) -> float:
    """The angle in (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def build_segments(waypoints: Sequence[Sequence[float]]) -> tuple[Segment, ...]:
    """The segments of the path through `waypoints`; ValueError for fewer than 2 or repeated ones."""
    if len(waypoints) < 2:
        raise ValueError(f"a path needs at least 2 waypoints, got {len(waypoints)}")
    segments = []
    for i in range(len(waypoints) - 1):
        x0, y0 = float(waypoints[i][0]), float(waypoints[i][1])
        x1, y1 = float(waypoints[i + 1][0]), float(waypoints[i + 1][1])
        length = math.hypot(x1 - x0, y1 - y0)
        if length == 0.0:
            raise ValueError(f"waypoints {i} and {i + 1} coincide at ({x0}, {y0})")
        mx, my = (x1 - x0) / length, (y1 - y0) / length
        vx, vy = -my, mx
        segments.append(
            Segment(
                index=i,
                start=(x0, y0),
                end=(x1, y1),
                length=length,
                mx=mx,
                my=my,
                vx=vx,
                vy=vy,
                d=-(vx * x0 + vy * y0),
                n=-(mx * x0 + my * y0),
                heading=math.atan2(my, mx),
            )
        )
    return tuple(segments)


def transversal(seg: Segment, x: float, y: float) -> float:
    """xi1 = V_i^T y + d_i: signed distance of (x, y) to the segment's line, positive on the left."""
    return seg.vx * x + seg.vy * y + seg.d


def tangential(seg: Segment, x: float, y: float) -> float:
    """eta = m_i^T y + n_i: position along the segment's line, 0 at p_i and l_i at p_{i+1}."""
    return seg.mx * x + seg.my * y + seg.n


def turn_angle(before: Segment, after: Segment) -> float:
    """Signed change of direction at the waypoint joining two segments, rad in (-pi, pi] (left positive)."""
    return wrap_angle(after.heading - before.heading)
