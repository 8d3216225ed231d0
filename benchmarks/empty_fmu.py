"""The FMI floor the benchmarks compare against: FMUs whose doStep does nothing, in both flavours.

``build_empty_fmu`` writes and builds a pythonfmu one with the given input and output names (all
Real, all 0), so each benchmark measures its FMU beside an empty one with the same interface,
built and timed in the same run. ``build_native_empty_fmu`` builds that one and then its native
twin, as ``orchestrate build`` makes the project's native FMUs: the pythonfmu model description
behind the FMI wrapper of ``components/fmu_native``, over the C model ``empty_model.c``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from nacpg_cosim.components.build import DIGEST_ENTRY, Component, build_component
from nacpg_cosim.components.native_build import REALS_ONLY, build_native

EMPTY_MODEL = Path(__file__).resolve().parent / "empty_model.c"

TEMPLATE = '''"""An empty slave: {inputs} inputs, {outputs} outputs, a do_step that does nothing."""

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Real


class {name}(Fmi2Slave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for causality, names in ((Fmi2Causality.input, {input_names!r}), (Fmi2Causality.output, {output_names!r})):
            for variable in names:
                setattr(self, variable, 0.0)
                self.register_variable(Real(variable, causality=causality))

    def do_step(self, current_time, step_size):
        return True
'''


def build_empty_fmu(out_dir: Path, inputs: list[str], outputs: list[str], name: str = "Empty") -> Path:
    """Build the pythonfmu ``out_dir/<name>.fmu`` with these Real inputs and outputs and return its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    script = out_dir / f"{name.lower()}_slave.py"
    script.write_text(TEMPLATE.format(name=name, inputs=len(inputs), outputs=len(outputs),
                                      input_names=tuple(inputs), output_names=tuple(outputs)))
    return build_component(Component(name, script), out_dir)


def build_native_empty_fmu(out_dir: Path, inputs: list[str], outputs: list[str], name: str = "Empty") -> Path:
    """Build the native ``out_dir/<name>.fmu`` with these Real inputs and outputs and return its
    path; the pythonfmu FMU it takes its model description from stays at ``out_dir/python/``."""
    python_fmu = build_empty_fmu(out_dir / "python", inputs, outputs, name)
    digest = hashlib.sha256(EMPTY_MODEL.read_bytes() + Path(__file__).read_bytes())
    digest.update(repr((name, inputs, outputs)).encode())
    return build_native(python_fmu, (EMPTY_MODEL, REALS_ONLY), digest.hexdigest(), out_dir / f"{name}.fmu",
                        DIGEST_ENTRY)
