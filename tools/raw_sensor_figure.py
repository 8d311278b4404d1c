"""The raw sensors in each weather: ``python tools/raw_sensor_figure.py`` writes
docs/figures/raw_sensors_weather.png.

A Town02 Task 2 world of 4 envs (episode seeds from ``--seed``) is stepped ``--steps``
control steps with gentle forward commands; then one env is rendered in the four weathers
(the same state and episode seed, so the same geometry, look and agents): the RGB image at
``--size`` (the teacher's 168 by default), and once the label image, the semantic image and
the LiDAR cloud seen from above (coloured by label). A second row shows the 84x84 student
images of the same state. ``--out`` overrides the file; ``--colors 0`` keeps full colour.
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--env", type=int, default=0, help="which of the 4 envs to show")
    ap.add_argument("--size", type=int, default=168)
    ap.add_argument("--out", default="docs/figures/raw_sensors_weather.png")
    ap.add_argument("--colors", type=int, default=256, help="palette size (0: full colour)")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drlth.sim.scenario import task_scenario
    from drlth.sim.sensors import WEATHER_NAMES
    from drlth.sim.sensors.raw import (
        SCENE_CLASS_NAMES,
        RawCameraConfig,
        RawSensorConfig,
        RawSensorRig,
        cloud,
    )
    from drlth.sim.world import World

    e_n = 4
    world = World(task_scenario("Town02", 2), e_n)
    for e in range(e_n):
        world.reset_env(e, np.random.default_rng(args.seed * 100 + e))
    act = np.tile(np.array([[1.2, 0.0]], np.float32), (e_n, 1))
    for _ in range(args.steps):
        world.step(act)
    k = args.env
    state = (world.robot_pose[[k] * 4], world.discs[[k] * 4], world.boxes[[k] * 4])
    seeds = world.seed[[k] * 4]
    steps = world.steps[[k] * 4]
    weathers = np.arange(4)
    frames = {}
    for size in (args.size, 84):
        rig = RawSensorRig.from_world(
            world, RawSensorConfig(camera=RawCameraConfig(width=size, height=size))
        )
        frames[size] = rig.render(*state, weathers, seeds, steps)
    big, small = frames[args.size], frames[84]
    palette = plt.get_cmap("tab20")(np.linspace(0, 1, 20))[:, :3]
    colours = np.zeros((len(SCENE_CLASS_NAMES), 3))
    colours[0] = (0.75, 0.85, 1.0)  # sky / no return
    for c in range(1, len(SCENE_CLASS_NAMES)):
        colours[c] = palette[(2 * c) % 20]
    fig, axes = plt.subplots(2, 7, figsize=(14, 4.9), dpi=72)
    for w in range(4):
        axes[0, w].imshow(big.rgb[w])
        axes[0, w].set_title(f"{WEATHER_NAMES[w]} ({args.size}x{args.size})", fontsize=9)
        axes[1, w].imshow(small.rgb[w])
        axes[1, w].set_title(f"{WEATHER_NAMES[w]} (84x84)", fontsize=9)
    axes[0, 4].imshow(big.label[0], cmap="gray", vmin=0, vmax=1)
    axes[0, 4].set_title("label (traversable)", fontsize=9)
    axes[0, 5].imshow(colours[big.semantic[0]])
    axes[0, 5].set_title("semantic image", fontsize=9)
    axes[1, 4].imshow(small.label[0], cmap="gray", vmin=0, vmax=1)
    axes[1, 4].set_title("label 84x84 (= FPV)", fontsize=9)
    axes[1, 5].imshow(colours[small.semantic[0]])
    axes[1, 5].set_title("semantic 84x84", fontsize=9)
    for row, w in ((0, 0), (1, 3)):
        pts, lab = cloud(big, w)
        ax = axes[row, 6]
        ax.scatter(-pts[:, 1], pts[:, 0], s=0.3, c=colours[lab], marker=".", linewidths=0)
        ax.set_xlim(-15, 15)
        ax.set_ylim(-15, 15)
        ax.set_aspect("equal")
        ax.set_facecolor("black")
        ax.set_title(f"LiDAR, {WEATHER_NAMES[w]} (top view)", fontsize=9)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    handles = [
        plt.Line2D([], [], marker="s", ls="", color=colours[c], label=SCENE_CLASS_NAMES[c])
        for c in range(len(SCENE_CLASS_NAMES))
    ]
    fig.legend(handles=handles, loc="lower center", ncol=11, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(args.out)
    from PIL import Image

    if args.colors:  # a palette PNG, dithered so that gradients and small hues survive
        img = Image.open(args.out).convert("RGB")
        pal = img.quantize(args.colors, method=Image.Quantize.MEDIANCUT)
        img.quantize(palette=pal, dither=Image.Dither.FLOYDSTEINBERG).save(args.out, optimize=True)
    print(args.out)


if __name__ == "__main__":
    main()
