"""The speed-swing trade-off of the paper's search space (its Fig. 9), mapped on this fish.

The search space is the paper's: amplitudes non-decreasing head to tail, every amplitude and
lag in [0, 60] deg, 1 Hz. Each gait is swum from rest as the env's reset does (5 s, then two
periods measured) and read under every swing definition of :data:`DEFINITIONS` (head or world
frame; centre of mass, joint 1, nose, 8 cm behind the centre of mass). The script

* samples ``--samples`` uniform gaits of the space, then ``--rounds`` rounds of ``--refine``
  Gaussian mutations (3 deg) of the Pareto fronts and of the best gaits of every reward, to sharpen
  the front and the optima;
* runs random search, CMA-ES and Powell (rl.baseline's searches; amplitudes sorted into the
  space) for ``--budget`` simulated seconds each under the default reading: head-frame V_range
  at the centre of mass, the paper's a and b at the paper's scale, the speed floor
  (rl.reward.GaitReward.at_paper_scale); then CMA-ES under every other definition, raw and at the
  paper's scale, and on each changed fish under the default reading and the world-frame one.
  Every gait a search swam joins that fish's measured gaits: a table's "best gait" of a reward
  is the best of all of them;
* writes docs/figures/fig9-pareto.png (both frames at the centre of mass: the sampled gaits, the
  front, the initial gait, the paper's relative claim, the reward's iso-lines, where the
  searches and any ``--gait LABEL=best_parameters.json`` ended, e.g. the DQN seeds);
* prints the table of every swing definition, raw and at the paper's scale, and the robustness
  table (head width and mass +-10 %, fin area +-20 %: each fish measured with its own initial
  gait), and writes them into docs/fig9.md between its markers.

Measurements are kept in ``--data`` (an .npz): a rerun with the same settings only measures the
``--gait`` files. Command (26 minutes measured on 2 shared cores with the defaults, 11.6 CPU-minutes;
with the venv active, ``. .venv/bin/activate``):

    python benchmarks/fig9_landscape.py [--samples 5000] [--rounds 2] [--refine 1000]
        [--variant-samples 2000] [--variant-refine 500] [--budget 7620] [--workers 2]
        [--gait "DQN seed 0=runs/seed-0/best_parameters.json" ...]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.sweep.run import pareto_front
from nacpg_cosim.rl.baseline import METHODS, SEARCHES, BudgetSpent, GaitObjective, nominal_training_budget
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.landscape import Fish, ScoredGaits, fish_values, measure_gaits, measure_on_engine
from nacpg_cosim.rl.prior import AMPLITUDES, project_to_prior, sample_prior_gaits
from nacpg_cosim.rl.reward import PAPER_SPEED_GAIN, PAPER_SWING_CHANGE, GaitReward
from nacpg_cosim.rl.swim import GAIT_VARIABLES, PAPER_INITIAL_GAIT, SwingDefinition

REPO = Path(__file__).resolve().parents[1]

DEFINITIONS = tuple(SwingDefinition(frame, point) for frame in ("head", "world")
                    for point in ("centre_of_mass", "joint_1", "nose", -0.08))
"""Every reading of V_range; the first is the default (head frame, centre of mass)."""
DEFAULT, WORLD = 0, 4
"""Their indices: head and world frame at the centre of mass."""
LOW, HIGH = 0.0, math.radians(60.0)
MUTATION = math.radians(3.0)
INITIAL = np.array(PAPER_INITIAL_GAIT)
HEAD_WIDTH, HEAD_MASS, FIN_AREA = 0.09, 1.41, 0.0065
"""The default fish's (components/fish_fmu/README.md)."""
VARIANTS = {"head width -10 %": {"head.width": 0.9 * HEAD_WIDTH},
            "head width +10 %": {"head.width": 1.1 * HEAD_WIDTH},
            "head mass -10 %": {"head.mass": 0.9 * HEAD_MASS},
            "head mass +10 %": {"head.mass": 1.1 * HEAD_MASS},
            "fin area -20 %": {"fin.area": 0.8 * FIN_AREA},
            "fin area +20 %": {"fin.area": 1.2 * FIN_AREA}}
PAPER_EPISODES = 60
"""The paper's training, the searches' budget (the default DQN now trains longer: rl/config.py)."""
BEGIN, END = "<!-- fig9_landscape.py: begin -->", "<!-- fig9_landscape.py: end -->"


def project(gait: np.ndarray) -> np.ndarray:
    """Into the paper's search space: the box, amplitudes sorted head to tail."""
    return project_to_prior(gait, LOW, HIGH)


def rewards(initial: np.ndarray) -> list[tuple[GaitReward, GaitReward]]:
    """(raw, paper-scale) reward of every definition, from this fish's initial row."""
    return [(GaitReward(), GaitReward.at_paper_scale(initial[0], initial[1 + j]))
            for j in range(len(DEFINITIONS))]


class Landscape:
    """The gaits of one fish measured, with its initial gait's row."""

    def __init__(self, engine: Engine, fish: Fish, rng: np.random.Generator, samples: int,
                 rounds: int, refine: int) -> None:
        self.initial = measure_on_engine(engine, fish, [INITIAL])[0]
        self.uniform = samples
        self.gaits = sample_prior_gaits(rng, samples, LOW, HIGH)
        self.rows = measure_on_engine(engine, fish, self.gaits)
        for _ in range(rounds):
            parents = self.parents()
            children = np.array([project(gait) for gait in parents[rng.integers(len(parents), size=refine)]
                                 + rng.normal(0.0, MUTATION, size=(refine, len(GAIT_VARIABLES)))])
            self.gaits = np.concatenate([self.gaits, children])
            self.rows = np.concatenate([self.rows, measure_on_engine(engine, fish, children)])

    def add(self, gaits: np.ndarray, rows: np.ndarray) -> None:
        """More measured gaits (not uniform samples: a search's)."""
        self.gaits, self.rows = np.concatenate([self.gaits, gaits]), np.concatenate([self.rows, rows])

    @classmethod
    def from_arrays(cls, initial, gaits, rows, uniform) -> Landscape:
        landscape = cls.__new__(cls)
        landscape.initial, landscape.gaits, landscape.rows, landscape.uniform = initial, gaits, rows, int(uniform)
        return landscape

    def reward_values(self, reward: GaitReward, column: int) -> np.ndarray:
        values = reward(self.rows[:, 0], self.rows[:, column])
        return np.where(np.isfinite(values), values, -np.inf)

    def parents(self) -> np.ndarray:
        chosen = set()
        for column in (1 + DEFAULT, 1 + WORLD):
            chosen.update(np.flatnonzero(pareto_front(self.rows[:, 0], self.rows[:, column])))
        for j, pair in enumerate(rewards(self.initial)):
            for reward in pair:
                chosen.update(np.argsort(self.reward_values(reward, 1 + j))[-8:])
        return self.gaits[sorted(chosen)]

    def best(self, reward: GaitReward, column: int) -> int:
        return int(np.argmax(self.reward_values(reward, column)))

    def change(self, index: int, column: int) -> float:
        """Relative change of a row's column against the initial gait's [1]."""
        return self.rows[index, column] / self.initial[column] - 1.0


def percent(value: float) -> str:
    return f"{100 * value:+.1f} %"


def direction(landscape: Landscape, index: int, column: int) -> str:
    faster, steadier = landscape.change(index, 0) > 0, landscape.change(index, column) < 0
    return "**yes**" if faster and steadier else "no"


def definitions_table(landscape: Landscape) -> str:
    lines = ["| V_range | initial [m/s] | scale s | raw: best gait speed / V_range | faster and steadier? "
             "| paper scale: best gait speed / V_range | faster and steadier? | least V_range at +6.7 % speed "
             "| uniform gaits better on both |",
             "|---|---|---|---|---|---|---|---|---|"]
    uniform = landscape.rows[:landscape.uniform]
    fast = landscape.rows[:, 0] >= (1 + PAPER_SPEED_GAIN) * landscape.initial[0]
    for j, (definition, (raw, scaled)) in enumerate(zip(DEFINITIONS, rewards(landscape.initial))):
        column = 1 + j
        cells = [definition.label, f"{landscape.initial[column]:.3f}", f"{scaled.swing_scale:.2f}"]
        for reward in (raw, scaled):
            best = landscape.best(reward, column)
            cells += [f"{percent(landscape.change(best, 0))} / {percent(landscape.change(best, column))}",
                      direction(landscape, best, column)]
        least = np.nanmin(landscape.rows[fast, column]) / landscape.initial[column] - 1.0 if fast.any() else math.nan
        better = np.mean((uniform[:, 0] > landscape.initial[0]) & (uniform[:, column] < landscape.initial[column]))
        cells += [percent(least), f"{100 * better:.1f} %"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def robustness_table(landscapes: dict[str, Landscape]) -> str:
    lines = ["| fish | V0 [m/s] | head-frame V_range0 [m/s] | default reading: best gait speed / head sway "
             "| direction holds? | world frame, paper scale: best gait speed / world swing | direction holds? |",
             "|---|---|---|---|---|---|---|"]
    for name, landscape in landscapes.items():
        pairs = rewards(landscape.initial)
        cells = [name, f"{landscape.initial[0]:.3f}", f"{landscape.initial[1 + DEFAULT]:.3f}"]
        for j in (DEFAULT, WORLD):
            best = landscape.best(pairs[j][1], 1 + j)
            cells += [f"{percent(landscape.change(best, 0))} / {percent(landscape.change(best, 1 + j))}",
                      direction(landscape, best, 1 + j)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def ends_table(landscape: Landscape, ends: dict[str, tuple[np.ndarray, np.ndarray]]) -> str:
    reward = rewards(landscape.initial)[DEFAULT][1]
    lines = ["| where it ended | A [deg] | dphi [deg] | reward | speed | head sway (default) | world swing |",
             "|---|---|---|---|---|---|---|"]
    for name, (gait, row) in {"initial gait": (INITIAL, landscape.initial), **ends}.items():
        degrees = np.round(np.degrees(gait)).astype(int).tolist()
        cells = [name, str(degrees[:AMPLITUDES]), str(degrees[AMPLITUDES:]),
                 f"{reward(row[0], row[1 + DEFAULT]):.2f}",
                 *(f"{row[c]:.3f} m/s ({percent(row[c] / landscape.initial[c] - 1)})"
                   for c in (0, 1 + DEFAULT, 1 + WORLD))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def search(engine: Engine, fish: Fish, landscape: Landscape, method: str, reward: GaitReward,
           definition: int, budget: float, seed: int, label: str) -> np.ndarray:
    """Search with ``method`` for ``budget`` simulated s under ``reward`` of ``definition``; the
    gaits it swam join ``landscape``; returns its best gait. Powell runs in this process."""
    cost = fish.warmup + fish.periods * 1.0  # the period at 1 Hz
    local = fish.swim() if method == "powell" else None
    try:
        measure = ((lambda gaits: measure_gaits(local, fish, gaits)) if local is not None
                   else (lambda gaits: measure_on_engine(engine, fish, gaits)))
        scored = ScoredGaits(measure, reward, cost, project, definition)
        objective = GaitObjective(scored, budget, cost, (LOW, HIGH))
        started = time.perf_counter()
        try:
            SEARCHES[method](objective, np.random.default_rng(seed), INITIAL.copy())
        except BudgetSpent:
            pass
    finally:
        if local is not None:
            local.close()
    landscape.add(np.array([gait for gait, _ in scored.measured]), np.array([row for _, row in scored.measured]))
    print(f"  {method}, {label}: {objective.evaluations} gaits, best reward {objective.best_reward:.2f}, "
          f"{time.perf_counter() - started:.0f} s", flush=True)
    return objective.best_parameters


def read_gait(path: Path) -> np.ndarray:
    """A gait from a best_parameters.json (``parameters_deg`` by name) or a list of 7 degrees."""
    loaded = json.loads(path.read_text())
    degrees = loaded.get("parameters_deg", loaded) if isinstance(loaded, dict) else loaded
    if isinstance(degrees, dict):
        degrees = [degrees[name] for name in GAIT_VARIABLES]
    return np.radians(np.asarray(degrees, dtype=float))


def pareto_figure(path: Path, landscape: Landscape, ends: dict[str, tuple[np.ndarray, np.ndarray]]) -> Path:
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    speed, initial = landscape.rows[:, 0], landscape.initial
    markers = iter("osv^<>ph*Xd" * 3)
    for axis, j, title in ((axes[0], DEFAULT, "head frame (IMU), centre of mass"),
                           (axes[1], WORLD, "world frame, centre of mass")):
        column, reward = 1 + j, rewards(initial)[j][1]
        swing = landscape.rows[:, column]
        axis.scatter(speed, swing, s=3, color="0.75", label=f"{len(speed)} gaits of the search space")
        front = np.flatnonzero(pareto_front(speed, swing))
        front = front[np.argsort(speed[front])]
        axis.plot(speed[front], swing[front], color="k", lw=1.5, label="Pareto front")
        grid = np.linspace(0.0, np.nanmax(speed) * 1.02, 200)
        best = landscape.best(reward, column)
        levels = np.linspace(reward(initial[0], initial[column]), reward(speed[best], swing[best]), 4)
        for level in levels:
            axis.plot(grid, reward.iso_swing(level, grid), color="tab:green", lw=0.8, ls="--")
        axis.plot([], [], color="tab:green", lw=0.8, ls="--",
                  label=f"reward iso-lines {levels[0]:.1f} (initial) to {levels[-1]:.1f} (best), paper scale")
        axis.plot(initial[0], initial[column], "r*", ms=14, label="initial gait")
        axis.plot((1 + PAPER_SPEED_GAIN) * initial[0], (1 + PAPER_SWING_CHANGE) * initial[column], "D",
                  color="tab:purple", ms=9, label="paper's claim (+6.7 %, -41.7 %)")
        for (name, (_, row)), marker in zip(ends.items(), markers):
            axis.plot(row[0], row[column], marker, ms=8, mfc="none", mew=1.5, label=name)
        axis.set(title=title, xlabel="mean speed [m/s]", ylabel="V_range [m/s]",
                 ylim=(0, np.nanpercentile(swing, 99.5) * 1.05), xlim=(0, grid[-1]))
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="upper left")
        markers = iter("osv^<>ph*Xd" * 3)
    figure.suptitle("Fig. 9 on this fish: the speed-swing trade-off, amplitudes non-decreasing, [0, 60] deg, 1 Hz")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def write_tables(path: Path, text: str) -> None:
    old = path.read_text() if path.exists() else ""
    block = f"{BEGIN}\n{text}\n{END}"
    if BEGIN in old and END in old:
        new = old[:old.index(BEGIN)] + block + old[old.index(END) + len(END):]
    else:
        new = old + ("\n" if old else "") + block + "\n"
    path.write_text(new)


def load_or_measure(args, engine: Engine) -> tuple[dict[str, Landscape], dict[str, np.ndarray]]:
    settings = {name: getattr(args, name) for name in ("samples", "rounds", "refine", "variant_samples",
                                                       "variant_refine", "budget", "seed")}
    if args.data.exists():
        stored = np.load(args.data, allow_pickle=False)
        if json.loads(str(stored["settings"])) == settings:
            names = json.loads(str(stored["names"]))
            keys = ("initial", "gaits", "rows", "uniform")
            landscapes = {name: Landscape.from_arrays(*(stored[f"{key}{i}"] for key in keys))
                          for i, name in enumerate(names)}
            print(f"measurements from {args.data}")
            return landscapes, {method: stored[f"end_{method}"] for method in METHODS}
    rng = np.random.default_rng(args.seed)
    fish = Fish(definitions=DEFINITIONS)
    started = time.perf_counter()
    landscapes = {"default fish": Landscape(engine, fish, rng, args.samples, args.rounds, args.refine)}
    print(f"default fish: {len(landscapes['default fish'].rows)} gaits, {time.perf_counter() - started:.0f} s",
          flush=True)
    print(f"searches under the default reading, {args.budget:g} simulated s each:", flush=True)
    nominal = landscapes["default fish"]
    pairs = rewards(nominal.initial)
    ends = {method: search(engine, fish, nominal, method, pairs[DEFAULT][1], DEFAULT, args.budget, args.seed,
                           "default reading") for method in METHODS}
    for j, (definition, pair) in enumerate(zip(DEFINITIONS, pairs)):
        for reward, scale in zip(pair, ("raw", "paper scale")):
            if (j, scale) != (DEFAULT, "paper scale"):
                search(engine, fish, nominal, "cma", reward, j, args.budget, args.seed, f"{definition.label}, {scale}")
    for name, values in VARIANTS.items():
        started = time.perf_counter()
        variant = Fish(fish_values(values), DEFINITIONS)
        landscapes[name] = Landscape(engine, variant, rng, args.variant_samples, 1, args.variant_refine)
        for j in (DEFAULT, WORLD):
            search(engine, variant, landscapes[name], "cma", rewards(landscapes[name].initial)[j][1], j,
                   args.budget, args.seed, f"{name}, {DEFINITIONS[j].label}, paper scale")
        print(f"{name}: {len(landscapes[name].rows)} gaits, {time.perf_counter() - started:.0f} s", flush=True)
    arrays = {"settings": json.dumps(settings), "names": json.dumps(list(landscapes))}
    for i, landscape in enumerate(landscapes.values()):
        arrays.update({f"initial{i}": landscape.initial, f"gaits{i}": landscape.gaits,
                       f"rows{i}": landscape.rows, f"uniform{i}": np.array(landscape.uniform)})
    arrays.update({f"end_{method}": gait for method, gait in ends.items()})
    args.data.parent.mkdir(parents=True, exist_ok=True)
    np.savez(args.data, **arrays)
    return landscapes, ends


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--refine", type=int, default=1000)
    parser.add_argument("--variant-samples", type=int, default=2000)
    parser.add_argument("--variant-refine", type=int, default=500)
    parser.add_argument("--budget", type=float, default=None,
                        help="simulated s per search (default: a DQN training of the paper's 60 episodes)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--gait", action="append", default=[], metavar="LABEL=FILE",
                        help="a gait to mark (best_parameters.json of a training run, or 7 degrees)")
    parser.add_argument("--data", type=Path, default=REPO / "results" / "fig9" / "landscape.npz")
    parser.add_argument("--docs", type=Path, default=REPO / "docs")
    args = parser.parse_args()
    if args.budget is None:
        args.budget = nominal_training_budget(TrainConfig(episodes=PAPER_EPISODES))
    extra = {}
    for item in args.gait:
        label, _, file = item.partition("=")
        extra[label] = read_gait(Path(file))
    with Engine(workers=args.workers) as engine:
        landscapes, search_gaits = load_or_measure(args, engine)
        nominal = landscapes["default fish"]
        marked = {**{f"{method} (default reading)": gait for method, gait in search_gaits.items()}, **extra}
        rows = measure_on_engine(engine, Fish(definitions=DEFINITIONS), list(marked.values()))
    ends = {name: (gait, row) for (name, gait), row in zip(marked.items(), rows)}
    figure = pareto_figure(args.docs / "figures" / "fig9-pareto.png", nominal, ends)
    text = "\n\n".join([
        f"Measured by `python benchmarks/fig9_landscape.py` (samples {args.samples}, rounds {args.rounds} x "
        f"{args.refine}; each fish variant {args.variant_samples} + {args.variant_refine}; searches "
        f"{args.budget:g} simulated s each; seed {args.seed}).",
        "### Where the searches ended (default fish, default reading)\n\n" + ends_table(nominal, ends),
        "### Every swing definition (default fish)\n\n" + definitions_table(nominal),
        "### Robustness (each fish against its own initial gait)\n\n" + robustness_table(landscapes)])
    write_tables(args.docs / "fig9.md", text)
    print(text)
    print(f"-> {figure}, {args.docs / 'fig9.md'}")


if __name__ == "__main__":
    main()
    end_process(0)  # pythonfmu's FMUs can crash an exiting interpreter
