"""The map around where an evaluated episode ended, as text: surface codes, the episode's route
and the robot's trajectory, to see why it left the road.

Reads a ``drlth eval --out DIR`` folder (``episodes.csv`` and ``trajectories/``), rebuilds
each chosen episode's route from its seed, and prints a square of the town's surface raster
around the episode's last pose, one character per cell of ``--step`` metres (north up):

    .  VOID (off-road)   =  driving lane   -  shoulder   s  sidewalk   P  parking
    J  junction          o  route          #  trajectory X  the last pose

    python tools/episode_map.py /tmp/ev-t03 --seeds 990004 990013 --radius 24
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

SURFACE_CHARS = ".=-sPJ"


def render(town, route_xy, traj_xy, radius: float, step: float) -> str:
    """Text map of ``radius`` metres around ``traj_xy[-1]``."""
    end = traj_xy[-1]
    xs = np.arange(end[0] - radius, end[0] + radius, step)
    ys = np.arange(end[1] + radius, end[1] - radius, -step)
    X, Y = np.meshgrid(xs, ys)
    surf = town.surface_at(np.stack([X, Y], -1))
    grid = np.array(
        [[SURFACE_CHARS[v] if v < len(SURFACE_CHARS) else "?" for v in row] for row in surf]
    )

    def mark(pts, ch):
        for x, y in pts:
            j, i = int((x - xs[0]) / step), int((ys[0] - y) / step)
            if 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]:
                grid[i, j] = ch

    mark(route_xy, "o")
    mark(traj_xy, "#")
    mark(traj_xy[-1:], "X")
    return "\n".join("".join(r) for r in grid)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("eval_dir", help="a drlth eval --out folder")
    p.add_argument("--seeds", type=int, nargs="*", help="episodes to draw (default: every failure)")
    p.add_argument("--radius", type=float, default=24.0, help="half side of the square [m]")
    p.add_argument("--step", type=float, default=1.0, help="metres per character")
    a = p.parse_args(argv)

    import drlth.envs as de

    root = Path(a.eval_dir)
    rows = list(csv.DictReader(open(root / "episodes.csv", newline="")))
    if a.seeds:
        rows = [r for r in rows if int(r["seed"]) in set(a.seeds)]
    else:
        rows = [r for r in rows if r["outcome"] != "success"]
    envs = {}
    for r in rows:
        key = (r["town"], r["task"])
        if key not in envs:
            envs[key] = de.make_vec(f"DRLTH/{r['town']}-Task{r['task']}-v0", 1)
        env = envs[key]
        env.reset(seed=[int(r["seed"])])
        world = env.core.world
        with open(root / r["trajectory"], newline="") as f:
            traj = np.array([[float(t["x"]), float(t["y"])] for t in csv.DictReader(f)])
        end = traj[-1]
        code = int(world.town.surface_at(end[None])[0])
        print(
            f"{r['town']} Task {r['task']} seed {r['seed']}: {r['outcome']} {r['collision']}, "
            f"ended at ({end[0]:.1f}, {end[1]:.1f}) on surface {code}"
        )
        print(render(world.town, world.routes[0].points, traj, a.radius, a.step))
        print()
    for env in envs.values():
        env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
