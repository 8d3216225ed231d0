"""NACPG.fmu: the normalized asymmetric CPG driving 4 joints (FMI 2.0 co-simulation)."""

from __future__ import annotations

from cpg_slave import JOINTS, CpgSlave
from nacpg.graph import Graph, chain, fully_connected, phases_from_lags
from nacpg.model import INTEGRATION_SCHEMES, NacpgSettings
from nacpg.model import NACPG as NacpgModel

TOPOLOGIES = {"chain": chain, "fully_connected": fully_connected}


class NACPG(CpgSlave):
    """NA-CPG over a chain of 4 oscillators, one per tail joint, stepped every 10 ms.

    A communication step of k x 10 ms runs k updates; any other step is refused (fmi2Discard).
    A refused value (NaN, out of range) gives a non-OK status, an fmi2Error log line naming the
    variable and the value, and leaves the state unchanged.

    Its variables, with units, ranges and start values, are tabled in
    components/nacpg_fmu/README.md, generated from the model description (docs/tables.py).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_rhythm_inputs()
        for k in range(JOINTS):
            self.add_input(f"b_{k + 1}", "offset", 0.0,
                           lambda v, k=k: self.model.set_offset(k, v), f"offset ratio of joint {k + 1}")
        for k in range(JOINTS):
            self.add_input(f"h_a_{k + 1}", "asymmetry", 0.0,
                           lambda v, k=k: self.model.set_asymmetry(k, v), f"asymmetry of joint {k + 1}")
        self.add_lag_inputs()
        defaults = NacpgSettings()
        self.add_oscillator_parameters(defaults.alpha)
        self.add_parameter("cf_gain", defaults.cf_gain, "scale of the constraint function")
        self.add_parameter("amplitude_rate", defaults.amplitude_rate, "peak A' of a transition per omega A")
        self.add_parameter("offset_rate", defaults.offset_rate, "peak b' of a transition per omega")
        self.add_parameter("phase_rate", defaults.phase_rate, "peak set-phase speed per omega")
        self.add_string_parameter("scheme", defaults.scheme, INTEGRATION_SCHEMES, '"precise" or "paper"')
        self.add_boolean_parameter("start_from_rest", True,
                                   "precise scheme: the amplitudes rise from 0, so every theta starts at 0 "
                                   "(the paper scheme starts on its cycle)")
        self.add_string_parameter("topology", "chain", tuple(TOPOLOGIES),
                                  '"chain" (Fig. 3) or "fully_connected" (Fig. 4), every edge weighing h')
        self.rebuild()
        self.add_outputs("normalized")

    def graph(self) -> Graph:
        return TOPOLOGIES[self.topology](JOINTS, self.values["h"])

    def make_model(self) -> NacpgModel:
        v = self.values
        settings = NacpgSettings(
            alpha=v["alpha"], dt=self.base_step, scheme=self.scheme, cf_gain=v["cf_gain"],
            amplitude_rate=v["amplitude_rate"], offset_rate=v["offset_rate"], phase_rate=v["phase_rate"],
        )
        model = NacpgModel(
            self.graph(), settings, omega=v["omega"],
            amplitude=[v[f"A_{k + 1}"] for k in range(JOINTS)],
            offset=[v[f"b_{k + 1}"] for k in range(JOINTS)],
            asymmetry=[v[f"h_a_{k + 1}"] for k in range(JOINTS)],
            phase=phases_from_lags(self.lags()),
        )
        if self.start_from_rest and settings.scheme == "precise":
            model.reset(from_rest=True)
        return model
