"""RoboticFish: the fish plant as an FMI 2.0 co-simulation slave, a thin adapter over :mod:`fish`."""

from __future__ import annotations

from fmu_support import CheckedSlave
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Variability
from pythonfmu.enums import Fmi2Status

from fish.model import OUTPUT_NAMES
from fish.parameters import (FishParameters, ParameterError, get_scalar, scalar_parameters,
                             with_scalar)
from fish.servo import limit_command
from fish.swimmer import CompiledSwimmer, make_swimmer

SUBSTEPS = 4
"""RK4 sub-steps per 10 ms base step."""

OUTPUTS = {**{name: name for name in OUTPUT_NAMES[:OUTPUT_NAMES.index("power") + 1]},
           "energy": "shaft_energy"}
"""FMU output name -> swimmer output name: x .. power keep theirs."""


class RoboticFish(CheckedSlave):
    """Planar robotic fish: free head, four servo-driven tail links and a caudal fin (FISH_MODEL.md).

    Each 10 ms base step integrates the multi-body hydrodynamics with 4 RK4 sub-steps, the
    commands held. Commands beyond the servo limits (``servo.angle_limit`` per joint, then
    ``servo.summed_angle_limit`` on their sum, by scaling all four) are clamped, and the first
    clamping is logged as a warning; NaN or infinite commands are refused. tau and power are
    those at the end of the step under the command held during it. Parameters are ``fixed``:
    set them before initialisation; an invalid value is refused with a logged message.

    | Name | Causality | Variability | Unit | Start | Description |
    |---|---|---|---|---|---|
    | theta_cmd_1..theta_cmd_4 | input | continuous | rad | 0 | Commanded joint angles, head to tail |
    | x, y | output | continuous | m | | Head centre of mass, world frame |
    | psi | output | continuous | rad | | Heading of the head |
    | vx, vy | output | continuous | m/s | | Velocity of the head centre of mass, world frame |
    | r | output | continuous | rad/s | | Yaw rate |
    | u, v | output | continuous | m/s | | Surge and sway of the head centre of mass, head frame |
    | theta_1..theta_4 | output | continuous | rad | | Actual joint angles |
    | tau_1..tau_4 | output | continuous | N m | | Servo torques on the distal part |
    | power | output | continuous | W | | Shaft power sum tau_k theta_dot_k |
    | energy | output | continuous | J | | Shaft work since the start (integral of power) |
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

        for k in range(4):
            self.register_real(f"theta_cmd_{k + 1}", Fmi2Causality.input,
                               getter=lambda k=k: self._commands[k],
                               setter=lambda value, k=k: self._commands.__setitem__(k, value),
                               start=0.0)
        for name, source in OUTPUTS.items():
            index = OUTPUT_NAMES.index(source)
            self.register_real(name, Fmi2Causality.output,
                               getter=lambda index=index: self._swimmer.output[index])
        for spec in scalar_parameters():
            self.register_real(spec.name, Fmi2Causality.parameter,
                               getter=lambda name=spec.name: get_scalar(self._params, name),
                               setter=lambda value, name=spec.name: self._set_parameter(name, value),
                               check=lambda value, name=spec.name: self._parameter_problem(name, value),
                               variability=Fmi2Variability.fixed)

    def _parameter_problem(self, name: str, value: float) -> str | None:
        if self._initialized:
            return "cannot change after initialisation (fixed parameter)"
        try:
            with_scalar(self._params, name, value)
        except ParameterError as error:
            return error.reason if error.name == name else f"is inconsistent: {error}"
        return None

    def _set_parameter(self, name: str, value: float) -> None:
        self._params = with_scalar(self._params, name, value)
        self._swimmer.set_parameters(self._params)

    def exit_initialization_mode(self):
        self._initialized = True
        self._apply_commands()
        self._swimmer.refresh()

    def _apply_commands(self) -> None:
        """Hand the limited commands to the swimmer, logging the first clamping."""
        params = self._params
        limited, clamped = limit_command(self._commands, params.servo_angle_limit,
                                         params.servo_summed_angle_limit)
        if clamped and not self._clamping_logged:
            self._clamping_logged = True
            self.log(f"theta_cmd = {self._commands!r} rad exceeds the servo limits; clamped to "
                     f"{limited!r} (logged once)", status=Fmi2Status.warning)
        command = self._swimmer.command
        command[0], command[1], command[2], command[3] = limited

    def advance(self, count: int) -> bool:
        self._apply_commands()
        self._swimmer.advance(count)
        return True

