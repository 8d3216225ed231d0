"""Physics checks of the fish on full states, however they were recorded.

The pure model's tests (test_fish_physics.py, states from a swimmer) and the native FMU's
(test_native_fish.py, states from the FMU's serialized state) call the same checks; each states
array has one row per communication point (fish.bodies.STATE_SIZE columns), each commands row
the limited command held over the step that ended there.
"""

from __future__ import annotations

import numpy as np

from nacpg_cosim.fish import model
from nacpg_cosim.fish.bodies import build_layout
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.swimmer import make_swimmer

SHAFT_ENERGY, DISSIPATED_ENERGY = 14, 15
"""State columns of the time integrals of shaft power and dissipation [J]."""


def record_states(params: FishParameters, command, steps: int, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Full states after each 10 ms step of a swimmer (the kernel) under ``command(t)``, and the
    limited commands held over each step (zero before the first)."""
    swimmer = make_swimmer(params, substeps=substeps)
    states, commands = [swimmer.state], [np.zeros(4)]
    for n in range(steps):
        swimmer.set_command(command(n * swimmer.step))
        swimmer.advance()
        states.append(swimmer.state)
        commands.append(np.array(swimmer.command[:]))
    return np.array(states), np.array(commands)


def momenta(params: FishParameters, states: np.ndarray, commands: np.ndarray) -> np.ndarray:
    """Linear (x, y) [kg m/s] and angular [kg m2/s] momentum of body plus fluid at each state."""
    layout = build_layout(params)
    return np.array([model.evaluate(layout, s, c).momentum for s, c in zip(states, commands)])


def assert_momentum_conserved(params: FishParameters, states: np.ndarray, commands: np.ndarray,
                              tolerance: float) -> float:
    """From rest without drag and lift, body plus fluid keep zero momentum while the head moves.

    Returns the largest drift.
    """
    drift = np.abs(momenta(params, states, commands)).max()
    assert drift < tolerance
    # The head itself does move: the conservation is not that of a fish at rest.
    assert np.ptp(states[:, 1]) > 1e-3 and np.ptp(states[:, 2]) > 0.05
    return float(drift)


def assert_work_balances_energy(params: FishParameters, states: np.ndarray, commands: np.ndarray,
                                duration: float, tolerance: float) -> float:
    """Shaft work = change of kinetic energy (body plus fluid) + energy lost to the water.

    ``tolerance`` bounds the mean power error [W] over ``duration`` [s]; returns it.
    """
    layout = build_layout(params)
    kinetic = np.array([model.evaluate(layout, s, c).kinetic_energy for s, c in zip(states, commands)])
    residual = states[:, SHAFT_ENERGY] - states[:, DISSIPATED_ENERGY] - (kinetic - kinetic[0])
    error = float(np.abs(residual).max() / duration)
    assert error < tolerance
    assert states[-1, DISSIPATED_ENERGY] > 0.5  # the fish does lose energy to the water
    return error
