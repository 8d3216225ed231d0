"""RoboticFish: the fish plant as an FMI 2.0 co-simulation slave, a thin adapter over :mod:`fish`."""

from __future__ import annotations

from fish.model import OUTPUT_NAMES
from fish.parameters import FishParameters, ParameterError, get_scalar, scalar_parameters, with_scalar
from fish.swimmer import CompiledSwimmer, KernelError, make_swimmer
from fmu_support import CheckedSlave
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Variability
from pythonfmu.enums import Fmi2Status

SUBSTEPS = 4
"""RK4 sub-steps per 10 ms base step."""

INPUTS = tuple((f"theta_cmd_{k}", "rad", f"Commanded angle of joint {k}, counted from the head")
               for k in range(1, 5))
"""FMU input name, unit, description."""

OUTPUTS = (
    ("x", "x", "m", "x of the head centre of mass, world frame"),
    ("y", "y", "m", "y of the head centre of mass, world frame"),
    ("psi", "psi", "rad", "Heading of the head, world frame"),
    ("vx", "vx", "m/s", "x velocity of the head centre of mass, world frame"),
    ("vy", "vy", "m/s", "y velocity of the head centre of mass, world frame"),
    ("r", "r", "rad/s", "Yaw rate"),
    ("u", "u", "m/s", "Surge velocity of the head centre of mass, head frame"),
    ("v", "v", "m/s", "Sway velocity of the head centre of mass, head frame"),
    *((f"theta_{k}", f"theta_{k}", "rad", f"Actual angle of joint {k}") for k in range(1, 5)),
    *((f"tau_{k}", f"tau_{k}", "N m", f"Servo torque at joint {k} on the links behind it")
      for k in range(1, 5)),
    ("power", "power", "W", "Shaft power, sum of tau_k theta_dot_k"),
    ("energy", "shaft_energy", "J", "Shaft work since the start (time integral of power)"),
)
"""FMU output name, swimmer output name, unit, description."""


class RoboticFish(CheckedSlave):
    """Planar robotic fish: free head, four servo-driven tail links and a caudal fin (docs/fish-model.md).

    Each 10 ms base step integrates the multi-body hydrodynamics with 4 RK4 sub-steps of 2.5 ms,
    the commands held; a communication step that is not a whole multiple of 10 ms integrates to
    its end in whole 2.5 ms sub-steps and a last, shorter one (:func:`fish.model.integrate`).
    Commands beyond the servo limits (``servo.angle_limit`` per joint, then
    ``servo.summed_angle_limit`` on their sum, by scaling all four) are clamped, and the first
    clamping is logged as a warning; NaN or infinite commands are refused. tau and power are
    those at the end of the step under the command held during it. Parameters are ``fixed``:
    set them before initialisation. A refused value changes nothing, is logged at fmi2Error with
    the variable's name and the value, and the next doStep is discarded (see ``fmu_support``).

    Its variables, with their units and descriptions, are tabled in components/fish_fmu/README.md,
    generated from the model description (docs/tables.py).
    """

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._params = FishParameters()
        self._swimmer = make_swimmer(self._params, self.base_step, SUBSTEPS)
        self._commands = [0.0, 0.0, 0.0, 0.0]
        self._clamping_logged = False
        self._initialized = False
        if isinstance(self._swimmer, CompiledSwimmer):
            kernel = self._swimmer.kernel
            self.log(f"fish kernel: {kernel.origin} {kernel.path}")
        else:
            self.log("no C kernel: the slow numpy reference runs", status=Fmi2Status.warning)

        for k, (name, unit, description) in enumerate(INPUTS):
            self.register_real(name, Fmi2Causality.input, getter=lambda k=k: self._commands[k],
                               setter=lambda value, k=k: self._commands.__setitem__(k, value),
                               unit=unit, start=0.0, description=description)
        for name, source, unit, description in OUTPUTS:
            index = OUTPUT_NAMES.index(source)
            self.register_real(name, Fmi2Causality.output, unit=unit, description=description,
                               getter=lambda index=index: self._swimmer.output[index])
        for spec in scalar_parameters():
            self.register_real(spec.name, Fmi2Causality.parameter, unit=spec.unit, description=spec.description,
                               getter=lambda name=spec.name: get_scalar(self._params, name),
                               setter=lambda value, name=spec.name: self._set_parameter(name, value),
                               variability=Fmi2Variability.fixed)

    def _set_parameter(self, name: str, value: float) -> None:
        """Validate and apply a parameter; raises ValueError (refused) if invalid or too late."""
        if self._initialized:
            raise ValueError("a fixed parameter cannot change after initialisation")
        try:
            params = with_scalar(self._params, name, value)
        except ParameterError as error:
            raise ValueError(error.reason if error.name == name else str(error)) from None
        try:
            self._swimmer.set_parameters(params)
        except KernelError as error:  # the model cannot run with it: back to the parameters in force
            self._swimmer.set_parameters(self._params)
            raise ValueError(str(error)) from None
        self._params = params

    def initialize(self) -> None:
        self._initialized = True
        self._apply_commands()
        self._swimmer.refresh()

    def _apply_commands(self) -> None:
        """Hand the commands to the swimmer, which limits them; log the first clamping."""
        if self._swimmer.set_command(self._commands) and not self._clamping_logged:
            self._clamping_logged = True
            self.log(f"theta_cmd = {self._commands!r} rad exceeds the servo limits; clamped to "
                     f"{self._swimmer.command[:]!r} (logged once)", status=Fmi2Status.warning)

    def advance(self, count: int) -> bool:
        self._apply_commands()
        self._swimmer.advance(count)
        return True

    def advance_partial(self, ticks: int, duration: float) -> bool:
        """The fish is continuous: it integrates ``duration``, whatever ticks fall inside."""
        self._apply_commands()
        self._swimmer.integrate(duration)
        return True

    def snapshot(self) -> dict:
        swimmer = self._swimmer
        return {"params": self._params, "state": swimmer.state.tolist(), "held": list(swimmer.command),
                "commands": list(self._commands), "initialized": self._initialized,
                "clamping_logged": self._clamping_logged, "refusals": list(self.refusals)}

    def restore(self, snapshot: dict) -> None:
        if snapshot["params"] != self._params:
            self._params = snapshot["params"]
            self._swimmer.set_parameters(self._params)
        self._swimmer.reset(snapshot["state"])
        self._swimmer.command[:] = snapshot["held"]
        self._swimmer.refresh()
        self._commands[:] = snapshot["commands"]
        self._initialized, self._clamping_logged = snapshot["initialized"], snapshot["clamping_logged"]
        self.refusals[:] = snapshot["refusals"]

