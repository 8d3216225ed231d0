"""The fish's body seen from above, from its head pose and joint angles: what animations draw.

The outline is the simulated body itself: joint origins by the model's own recursion
(O_1 = O_0 - joint_offset e_0, O_{b+1} = O_b - l_b e_b with e_b at heading psi + sum_{k<=b} theta_k,
the fin rigid on link 4), the head the ellipse of its length and width centred half a length behind
the nose, each link the rectangle of its length and width, the caudal fin a plate of its chord.
The fin is a thin vertical plate, so from above it is a line; it is drawn
:data:`FIN_DRAWN_THICKNESS` of its chord thick so that it shows.

Everything is vectorised over samples: pass arrays of n head poses and an (n, 4) array of joint
angles and get (n, ...) arrays of world points [m].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .bodies import JOINT_COUNT
from .parameters import FishParameters, get_scalar

HEAD_POINTS = 32
"""Vertices of the head's ellipse polygon."""
FIN_DRAWN_THICKNESS = 0.2
"""Drawn thickness of the thin caudal fin, as a fraction of its chord [1]."""

GEOMETRY_PARAMETERS = ("head.length", "head.width", "head.joint_offset",
                       *(f"link_{k}.{name}" for k in range(1, JOINT_COUNT + 1) for name in ("length", "width")),
                       "fin.area", "fin.span")
"""The flat parameters (FMU parameter names) the outline reads."""


@dataclass(frozen=True)
class BodyGeometry:
    """Lengths and widths of the fish seen from above [m]."""

    head_length: float
    head_width: float
    head_joint_offset: float
    """From the head's centre of mass back to joint 1."""
    link_length: tuple[float, ...]
    link_width: tuple[float, ...]
    fin_chord: float

    @classmethod
    def from_scalars(cls, value: Callable[[str], float]) -> BodyGeometry:
        """From a function of the flat parameter names of :data:`GEOMETRY_PARAMETERS`: the values
        an FMU reports (``lambda name: fmu.get(name)``) or those of a FishParameters."""
        links = range(1, JOINT_COUNT + 1)
        return cls(value("head.length"), value("head.width"), value("head.joint_offset"),
                   tuple(value(f"link_{k}.length") for k in links),
                   tuple(value(f"link_{k}.width") for k in links),
                   value("fin.area") / value("fin.span"))

    @classmethod
    def from_parameters(cls, params: FishParameters) -> BodyGeometry:
        return cls.from_scalars(lambda name: get_scalar(params, name))

    @property
    def joint_distance(self) -> np.ndarray:
        """Distance from each body's origin to the next (head, links 1-4, fin), as in the model."""
        return np.array([self.head_joint_offset, *self.link_length, self.fin_chord])

    @property
    def body_length(self) -> float:
        """Nose to trailing edge [m]."""
        return self.head_length + sum(self.link_length) + self.fin_chord


def as_geometry(body: BodyGeometry | FishParameters) -> BodyGeometry:
    """``body`` itself, or the geometry of these parameters."""
    return body if isinstance(body, BodyGeometry) else BodyGeometry.from_parameters(body)


@dataclass(frozen=True)
class Outline:
    """World points of n body poses [m]; the last axis is (x, y)."""

    origins: np.ndarray
    """(n, 7, 2): the head's centre of mass, joints 1-4, the fin's leading and trailing edges."""
    nose: np.ndarray
    """(n, 2)."""
    head: np.ndarray
    """(n, HEAD_POINTS, 2): the head's ellipse."""
    links: np.ndarray
    """(n, 4, 4, 2): each link's rectangle."""
    fin: np.ndarray
    """(n, 4, 2): the fin's plate."""

    @property
    def joints(self) -> np.ndarray:
        """(n, 4, 2): joints 1-4."""
        return self.origins[:, 1:1 + JOINT_COUNT]

    @property
    def trailing_edge(self) -> np.ndarray:
        """(n, 2)."""
        return self.origins[:, -1]

    def polygons(self) -> list[np.ndarray]:
        """The closed polygons head, links 1-4, fin, each (n, corners, 2)."""
        return [self.head, *np.moveaxis(self.links, 1, 0), self.fin]


def _rectangle(start: np.ndarray, forward: np.ndarray, length: float | np.ndarray,
               width: float | np.ndarray) -> np.ndarray:
    """(n, 4, 2) corners of the rectangle from ``start`` back ``length`` along ``-forward``."""
    length, width = np.asarray(length)[..., None], np.asarray(width)[..., None]
    side = np.stack([-forward[..., 1], forward[..., 0]], axis=-1) * width / 2
    end = start - length * forward
    return np.stack([start + side, end + side, end - side, start - side], axis=-2)


def body_outline(body: BodyGeometry | FishParameters, x, y, psi, theta) -> Outline:
    """The outline of the fish at head poses (x, y, psi) [m, m, rad] and joint angles theta
    [rad], shape (n, 4) (or one pose: scalars and 4 angles)."""
    geometry = as_geometry(body)
    x, y, psi = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, psi))
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if theta.shape != (len(x), JOINT_COUNT):
        raise ValueError(f"theta has shape {theta.shape}: expected ({len(x)}, {JOINT_COUNT})")
    n = len(x)
    heading = psi[:, None] + np.cumsum(np.column_stack([np.zeros(n), theta, np.zeros(n)]), axis=1)
    forward = np.stack([np.cos(heading), np.sin(heading)], axis=-1)  # (n, 6, 2)
    steps = -geometry.joint_distance[None, :, None] * forward
    origins = np.concatenate([np.stack([x, y], axis=-1)[:, None], steps], axis=1).cumsum(axis=1)

    head_forward = forward[:, 0]
    half_length, half_width = geometry.head_length / 2, geometry.head_width / 2
    centre = origins[:, 0] + (half_length - geometry.head_joint_offset) * head_forward
    angle = np.linspace(0.0, 2 * np.pi, HEAD_POINTS, endpoint=False)
    side = np.stack([-head_forward[:, 1], head_forward[:, 0]], axis=-1)
    head = (centre[:, None] + half_length * np.cos(angle)[None, :, None] * head_forward[:, None]
            + half_width * np.sin(angle)[None, :, None] * side[:, None])
    links = _rectangle(origins[:, 1:5], forward[:, 1:5], np.array(geometry.link_length)[None],
                       np.array(geometry.link_width)[None])
    fin = _rectangle(origins[:, 5], forward[:, 5], geometry.fin_chord,
                     FIN_DRAWN_THICKNESS * geometry.fin_chord)
    return Outline(origins, centre + half_length * head_forward, head, links, fin)
