"""Speed of the arm sandbox (pegtutor.arm), with a baseline measured in the same run.

    python tests/benchmarks/bench_arm.py            # about 15 s
    python tests/benchmarks/bench_arm.py --quick    # fewer repetitions

Prints:

1. control steps per second of ``PegArmEnv.step`` (dt = 0.1 s, 10 substeps, random commands),
   and the time of a whole 50-step trial including ``reset`` (target: under 0.2 s, so that
   collecting data never dominates a PILCO iteration);
2. the baseline: the same pymunk space stepped with the motors' rates left alone (physics
   only), so the ratio is the cost of the controller and the bookkeeping;
3. frames per second of ``PegArmEnv.render`` (the RGB frame of recordings) and of
   ``draw_arm`` (the matplotlib figure of the teleoperation panel).

Times are medians of repeated runs; the machine is shared, so absolute numbers are noisy.
"""

from __future__ import annotations

import argparse
import time

import matplotlib
import numpy as np

from pegtutor.arm import PegArmEnv, draw_arm

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def median_s(fn, repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    repeats = 3 if args.quick else 10
    rng = np.random.default_rng(0)
    commands = rng.uniform(-0.3, 0.3, (50, 2))

    env = PegArmEnv(horizon=50, render_mode="rgb_array")

    def trial():
        env.reset(seed=0)
        for u in commands:
            env.step(u)

    t_trial = median_s(trial, repeats)

    def physics_only():
        env.reset(seed=0)
        space, h = env.sim.space, env.sim.h
        for _ in range(50 * env.substeps):
            space.step(h)

    t_physics = median_s(physics_only, repeats)
    t_reset = median_s(lambda: env.reset(seed=0), repeats)

    env.reset(seed=0)
    t_render = median_s(lambda: [env.render() for _ in range(50)], repeats) / 50

    def figure():
        fig, ax = plt.subplots(figsize=(4.6, 4.6))
        draw_arm(env.sim, ax=ax)
        fig.canvas.draw()
        plt.close(fig)

    t_draw = median_s(figure, max(2, repeats // 2))

    steps_per_s = 50 / (t_trial - t_reset)
    print("pegtutor.arm speed (medians; dt = 0.1 s, 10 substeps)")
    print(f"  PegArmEnv.step              {steps_per_s:8.0f} control steps/s")
    print(f"  50-step trial incl. reset   {t_trial * 1e3:8.1f} ms   (target < 200 ms)")
    print(f"  reset (builds the space)    {t_reset * 1e3:8.1f} ms")
    print(
        f"  baseline, physics only      {t_physics * 1e3:8.1f} ms per 50 steps "
        f"-> step() costs {(t_trial - t_reset) / max(t_physics - t_reset, 1e-9):.1f}x the bare physics"
    )
    print(
        f"  PegArmEnv.render            {1 / t_render:8.0f} frames/s ({env.camera.size[0]} x {env.camera.size[1]})"
    )
    print(f"  draw_arm (matplotlib)       {1 / t_draw:8.1f} figures/s")


if __name__ == "__main__":
    main()
