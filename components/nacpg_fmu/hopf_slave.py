"""HopfCPG.fmu: the original Hopf CPG of eq. (1), the baseline (FMI 2.0 co-simulation)."""

from __future__ import annotations

from cpg_slave import JOINTS, CpgSlave
from nacpg.graph import phases_from_lags
from nacpg.hopf import ALPHA
from nacpg.hopf import HopfCPG as HopfModel
from pythonfmu.enums import Fmi2Status


class HopfCPG(CpgSlave):
    """Original Hopf CPG over a chain of 4 oscillators, explicit Euler every 10 ms.

    It is not normalized: theta_k = y_k, and it oscillates, converges slowly or diverges where
    the paper's Fig. 2 says. A step in which its state would stop being finite is refused
    (fmi2Discard) with a logged message, and the state and outputs stay at the last finite ones:
    no inf or NaN ever reaches a connected FMU. Bad values and steps are refused as in NACPG.fmu.

    Its variables, with units, ranges and start values, are tabled in
    components/nacpg_fmu/README.md, generated from the model description (docs/tables.py).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_rhythm_inputs()
        self.add_lag_inputs()
        self.add_oscillator_parameters(ALPHA)
        self.rebuild()
        self.add_outputs("not normalized (theta = y) [rad]")

    def make_model(self) -> HopfModel:
        v = self.values
        return HopfModel(
            self.graph(), alpha=v["alpha"], dt=self.base_step, omega=v["omega"],
            amplitude=[v[f"A_{k + 1}"] for k in range(JOINTS)], phase=phases_from_lags(self.lags()),
        )

    def advance(self, count: int) -> bool:
        if self.model.step_while_finite(count):
            self.theta = self.model.theta
            return True
        self.log(f"the Hopf CPG diverges (its state would not be finite) in the step from t = "
                 f"{self.model.time:g} s; it stays at its last finite state and the step is refused",
                 status=Fmi2Status.error)
        return False
