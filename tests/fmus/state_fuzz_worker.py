"""The child process of test_state_fuzz.py: one native FMU instance that is handed FMU states.

Run as ``python state_fuzz_worker.py FMU VERSION``. It steps an instance 40 times with its inputs
changed on the way, then writes one JSON line with the serialized state (hex). Each line it then
reads is a state (hex) to hand to the instance: deserialize, set, read every output, step, read
again, and go back to the first state. It answers one JSON line per state: what the FMU accepted,
whether the outputs were finite after the step, and ``problem`` when a promise broke (a refusal
that changed the instance, an accepted state with an output not finite). A crash or a hang is for
the parent to see.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # fmi_host

from fmi_host import FMICallException, Instance, Instance3  # noqa: E402

DRIVEN = {"NACPG": "A_2", "HopfCPG": "A_1", "RoboticFish": "theta_cmd_2", "HeadingController": "psi"}


def answer(instance: Instance, base, data: bytes, outputs: list[str]) -> dict:
    """What the instance makes of the state `data`; it is back at `base` afterwards."""
    get, _, deserialize, restore, free = (getattr(instance.slave, call) for call in instance.STATE_CALLS)
    before = instance.get(*outputs)
    reply = {"accepted": False, "stepped": False, "finite_after_step": True}
    try:
        state = deserialize(data)
    except FMICallException:
        if instance.get(*outputs) != before:
            reply["problem"] = "a refused state changed the outputs"
        return reply
    try:
        restore(state)
    except FMICallException:
        if instance.get(*outputs) != before:
            reply["problem"] = "a refused setFMUstate changed the outputs"
        free(state)
        return reply
    free(state)
    reply["accepted"] = True
    if not all(math.isfinite(value) for value in instance.get(*outputs)):
        reply["problem"] = f"an accepted state has outputs {instance.get(*outputs)}"
    try:
        instance.slave.doStep(instance.time, 0.01)
        reply["stepped"] = True
    except FMICallException:
        pass
    reply["finite_after_step"] = all(math.isfinite(value) for value in instance.get(*outputs))
    restore(base)
    return reply


def main(fmu: str, version: str) -> None:
    kind = Instance3 if version == "3.0" else Instance
    instance = kind(Path(fmu), logging_on=False)
    name = instance.description.coSimulation.modelIdentifier
    for k in range(40):
        if k % 10 == 0:
            instance.set(DRIVEN[name], 0.05 + 0.03 * (k // 10))
        instance.step()
    get, serialize = (getattr(instance.slave, call) for call in instance.STATE_CALLS[:2])
    base = get()
    outputs = [v.name for v in instance.description.modelVariables if v.causality == "output"]
    print(json.dumps({"base": bytes(serialize(base)).hex()}), flush=True)
    for line in sys.stdin:
        print(json.dumps(answer(instance, base, bytes.fromhex(line.strip()), outputs)), flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:3])
