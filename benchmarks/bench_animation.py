"""Benchmark the fish's animation: what a 20 s run's swim.gif (and swim.mp4) costs.

Swims the paper's initial gait for 20 s with the pure model (fish.simulation, the C kernel) and
times, as medians of ``--repeats`` runs: drawing the 500 frames (fish.animation.swim_frames: the
outline, the trail, the captions with speed and V_range), writing the GIF frame by frame
(fish.animation.GifWriter), converting it to MP4 (where ffmpeg or imageio-ffmpeg is there), and
the whole of ``write_swim_animation``; then the
side-by-side frames of two gaits (``cpg-rl evaluate``'s gaits.gif); and ``orchestrate run`` of
scenarios/fish-initial-gait.yaml with and without ``--no-animation`` (the fish's summary plug-in
writing swim.gif after the run), in this process. The goal: the whole at most 3 s on the
project's 2-core machine. The 20 s simulation's own time is printed beside it.
A benchmark, not a test; with the venv active (``. .venv/bin/activate``):
``python benchmarks/bench_animation.py [--repeats N] [--seconds S]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

from nacpg_cosim.fish import animation
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, simulate, sinusoidal_gait
from nacpg_cosim.orchestration import cli

GOAL = 3.0
"""Seconds a 20 s run's animation may cost."""
SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "fish-initial-gait.yaml"


def median_time(action, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds of the run")
    args = parser.parse_args()

    params = FishParameters()
    start = time.perf_counter()
    trajectory = simulate(sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, 1.0),
                          args.seconds, params)
    simulation = time.perf_counter() - start
    arrays = {name: trajectory[name] for name in animation.RECORDED_OUTPUTS + animation.VELOCITY_OUTPUTS}
    swim = animation.Swim.from_arrays(trajectory.time, arrays, params)
    optimized = simulate(sinusoidal_gait([math.radians(a) for a in (15, 29, 34, 57)],
                                         [math.radians(a) for a in (55, 59, 60)], 1.0), args.seconds, params)
    other = animation.Swim.from_arrays(optimized.time, {name: optimized[name] for name in arrays}, params)
    encoder = animation.video_encoder()

    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        frames = animation.swim_frames(swim)
        drawing = median_time(lambda: animation.swim_frames(swim), args.repeats)
        gif = median_time(lambda: animation.write_gif(out / "swim.gif", frames), args.repeats)
        mp4 = (median_time(lambda: animation.write_mp4(out / "swim.mp4", out / "swim.gif"), args.repeats)
               if encoder else None)
        whole = median_time(lambda: animation.write_swim_animation(out, trajectory.time, arrays, params),
                            args.repeats)
        side_by_side = median_time(lambda: animation.swim_frames([swim, other], speed_window=1.0), args.repeats)
        sizes = {path.name: path.stat().st_size for path in out.iterdir()}
        runs = {}
        for label, options in (("animated", []), ("still", ["--no-animation"])):
            command = ["run", str(SCENARIO), "--results", str(out / label), "--stop-time", f"{args.seconds:g}",
                       *options]
            runs[label] = median_time(lambda command=command: cli.main(command), args.repeats)

    print(f"{args.seconds:g} s run, {len(trajectory.time)} rows -> {len(frames)} frames of "
          f"{frames[0].size[0]}x{frames[0].size[1]} px at {animation.FPS} fps; medians of {args.repeats}")
    print(f"simulating the run (C kernel)        {simulation:6.3f} s")
    print(f"drawing the frames                   {drawing:6.3f} s  ({1e3 * drawing / len(frames):.2f} ms/frame)")
    print(f"writing the GIF                      {gif:6.3f} s  ({sizes['swim.gif'] / 1e6:.2f} MB)")
    print("GIF -> MP4 (ffmpeg, libx264)         " + (f"{mp4:6.3f} s  ({sizes['swim.mp4'] / 1e6:.2f} MB)"
                                                    if mp4 is not None else "  -     no encoder"))
    print(f"write_swim_animation, all of it      {whole:6.3f} s  (goal <= {GOAL:g} s for 20 s: "
          f"{whole * 20.0 / args.seconds / GOAL:.2f} of it); {whole / simulation:.1f} x the simulation")
    print(f"two gaits side by side, frames only  {side_by_side:6.3f} s")
    print(f"orchestrate run, --no-animation      {runs['still']:6.3f} s")
    extra = runs["animated"] - runs["still"]
    print(f"orchestrate run, with swim.gif       {runs['animated']:6.3f} s  (+{extra:.3f} s)")
    print(f"encoder: {encoder or 'none'}")


if __name__ == "__main__":
    main()
