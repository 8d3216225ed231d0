"""Coupling graphs: who pulls whose phase, and how hard (the h_ij of eqs. (7)-(11))."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Graph:
    """A weighted directed coupling graph over ``size`` oscillators.

    ``edges`` holds ``(i, j, h_ij)``: oscillator ``i`` is pulled towards its set phase relation
    with oscillator ``j`` with weight ``h_ij`` > 0. The chain of the paper's Fig. 3 is
    :func:`chain`; any weighted graph of Fig. 4 comes from :func:`from_matrix`.
    """

    size: int
    """Number of oscillators n."""
    edges: tuple[tuple[int, int, float], ...]
    """Edges ``(i, j, h_ij)`` with ``i != j`` and ``h_ij > 0``, sorted by (i, j)."""

    def __post_init__(self) -> None:
        if self.size < 1:
            raise ValueError(f"a graph needs at least one oscillator, got size={self.size}")
        for i, j, weight in self.edges:
            if not (0 <= i < self.size and 0 <= j < self.size) or i == j:
                raise ValueError(f"edge ({i}, {j}) is not between two distinct oscillators of {self.size}")
            if not (math.isfinite(weight) and weight > 0.0):
                raise ValueError(f"edge ({i}, {j}) has weight {weight!r}; weights must be finite and > 0")

    def matrix(self) -> np.ndarray:
        """The n x n weight matrix h_ij (zero diagonal)."""
        weights = np.zeros((self.size, self.size))
        for i, j, weight in self.edges:
            weights[i, j] = weight
        return weights

    def in_weight(self) -> np.ndarray:
        """Sum of the weights pulling each oscillator, sum_j h_ij.

        Added in edge order, as the native FMUs add them, so that the constraint function built
        on it is the same to the last bit in C and in Python (numpy's pairwise sum is not).
        """
        totals = [0.0] * self.size
        for i, _, weight in self.edges:
            totals[i] += weight
        return np.array(totals)


def from_matrix(weights: np.ndarray | list[list[float]]) -> Graph:
    """A graph from an n x n matrix of weights h_ij; zeros are no edge, the diagonal is ignored."""
    weights = np.asarray(weights, dtype=float)
    if weights.ndim != 2 or weights.shape[0] != weights.shape[1]:
        raise ValueError(f"the weight matrix must be square, got shape {weights.shape}")
    if not np.all(np.isfinite(weights)) or np.any(weights < 0):
        raise ValueError("the weight matrix must be finite and non-negative")
    size = weights.shape[0]
    edges = tuple(
        (i, j, float(weights[i, j]))
        for i in range(size)
        for j in range(size)
        if i != j and weights[i, j] > 0.0
    )
    return Graph(size, edges)


def chain(size: int, weight: float) -> Graph:
    """The single chain of Fig. 3: each oscillator coupled to its neighbours with weight h."""
    if weight == 0.0:
        return Graph(size, ())
    edges = []
    for i in range(size):
        if i > 0:
            edges.append((i, i - 1, float(weight)))
        if i < size - 1:
            edges.append((i, i + 1, float(weight)))
    return Graph(size, tuple(edges))


def fully_connected(size: int, weight: float) -> Graph:
    """Fig. 4: every oscillator coupled to every other with weight h."""
    if weight == 0.0:
        return Graph(size, ())
    return Graph(
        size,
        tuple((i, j, float(weight)) for i in range(size) for j in range(size) if i != j),
    )


def phases_from_lags(lags: list[float] | np.ndarray) -> list[float]:
    """Set phases of a chain from lags: joint k+1 lags joint k by ``lags[k]`` (joint 1 at 0)."""
    phases = [0.0]
    for lag in lags:
        phases.append(phases[-1] - float(lag))
    return phases
