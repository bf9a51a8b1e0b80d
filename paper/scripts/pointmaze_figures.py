"""PointMaze figures (docs/pointmaze.md): demo paths with their cut points, latent traversals.

Reads a fitted FAVAE decoder checkpoint (its metadata names the demo folder it was fitted on
and records the segmentation's cut points), so the figures show the exact segments the
decoder learned from:

* ``<out>/pointmaze_demos.png``: the first ``--episodes`` demo paths (the ball's x, y) in
  the maze, a dot at every cut point, start (square) and goal (star);
* ``<out>/pointmaze_traversal.png`` and ``<out>/pointmaze_traversal_grid.png``: the decoded
  forces as one latent sweeps ``-2..2`` (``easrl.plots.plot_traversal``, top ladder, unit 0)
  and every latent at once (``plot_traversal_grid``);
* ``<out>/pointmaze_traversal_paths.png``: the same sweep as paths in the maze: the ball's
  positions when each decoded macro action runs from rest at one start cell.

Usage:
    python paper/scripts/pointmaze_figures.py --decoder artifacts/decoders/favae-PointMaze-<h>.pt
    python paper/scripts/pointmaze_figures.py --artifacts artifacts  # newest Medium decoder
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from easrl.decoders.base import load_decoder  # noqa: E402
from easrl.demos.storage import DemoDataset  # noqa: E402
from easrl.envs import make_env  # noqa: E402
from easrl.plots import ladder_slices, plot_traversal, plot_traversal_grid  # noqa: E402


def find_decoder(artifacts: Path, env_name: str) -> Path:
    """The newest FAVAE checkpoint of ``env_name`` under ``artifacts/decoders``."""
    found = sorted(
        (artifacts / "decoders").glob(f"favae-{env_name}-*.pt"), key=lambda p: p.stat().st_mtime
    )
    if not found:
        raise SystemExit(f"no favae-{env_name}-*.pt under {artifacts / 'decoders'}")
    return found[-1]


def draw_maze(ax, maze) -> None:
    """The maze's walls as grey squares (gymnasium-robotics' ``Maze``: 1 is a wall)."""
    size = float(maze.maze_size_scaling)
    for r, row in enumerate(maze.maze_map):
        for c, cell in enumerate(row):
            if cell == 1:
                x, y = maze.cell_rowcol_to_xy(np.array([r, c]))
                ax.add_patch(
                    plt.Rectangle((x - size / 2, y - size / 2), size, size, color="0.75", lw=0)
                )
    ax.set_xlim(-maze.x_map_center, maze.x_map_center)
    ax.set_ylim(-maze.y_map_center, maze.y_map_center)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_demos(decoder, env_name: str, n_episodes: int, path: Path) -> dict:
    meta = decoder.checkpoint_meta or {}
    demos = DemoDataset.load(meta["demos"])
    cuts = meta["cut_points"]
    episodes = demos.episodes()
    env = make_env(env_name, seed=0)
    maze = env._env.unwrapped.maze
    n = min(n_episodes, len(episodes))
    cols = 4
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.2 * rows), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for i in range(rows * cols):
        ax = axes[i // cols, i % cols]
        if i >= n:
            ax.axis("off")
            continue
        draw_maze(ax, maze)
        ep = episodes[i]
        xy = torch.cat([ep.get("achieved_goal")[:1], ep.get(("next", "achieved_goal"))]).numpy()
        bounds = [0, *cuts[i], ep.shape[0]]
        for s, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
            ax.plot(xy[a : b + 1, 0], xy[a : b + 1, 1], color=cmap(s % 10), lw=1.6)
        cut_xy = xy[list(cuts[i])] if cuts[i] else np.zeros((0, 2))
        ax.plot(cut_xy[:, 0], cut_xy[:, 1], "o", color="k", ms=3)
        ax.plot(*xy[0], "s", color="k", ms=5)
        goal = ep.get("desired_goal")[0].numpy()
        ax.plot(*goal, "*", color="crimson", ms=9)
        ax.set_title(f"episode {i}: {ep.shape[0]} steps, {len(cuts[i])} cuts", fontsize=8)
    fig.suptitle(
        f"{env_name}: expert demos, one colour per segment (dots: cut points; square: start, "
        "star: goal)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    env.close()
    n_cuts = [len(c) for c in cuts]
    return {"episodes": len(episodes), "mean_cuts": float(np.mean(n_cuts))}


@torch.no_grad()
def plot_traversal_paths(decoder, env_name: str, path: Path, ladder: int, unit: int) -> None:
    """Each swept latent's decoded macro action run in the maze from rest at one start."""
    env = make_env(env_name, seed=0)
    raw = env._env.unwrapped
    values = torch.linspace(-2, 2, 9)
    index = ladder_slices(decoder.units)[ladder].start + unit
    z = torch.zeros(len(values), decoder.latent_dim)
    z[:, index] = values
    actions, lengths = decoder.decode(z)
    fig, ax = plt.subplots(figsize=(4.2, 3.6))
    draw_maze(ax, raw.maze)
    cmap = plt.get_cmap("coolwarm")
    start, seen = None, []
    for i, v in enumerate(values.tolist()):
        raw.reset(seed=0)
        if start is None:
            start = raw.data.qpos[:2].copy()
        raw.data.qpos[:2] = start  # the same start for every sweep value, at rest
        raw.data.qvel[:] = 0.0
        xy = [start.copy()]
        for t in range(int(lengths[i])):
            obs, *_ = raw.step(actions[i, t].numpy())
            xy.append(obs["achieved_goal"].copy())
        xy = np.asarray(xy)
        seen.append(xy)
        col = cmap(i / (len(values) - 1))
        ax.plot(xy[:, 0], xy[:, 1], color=col, lw=1.5, label=f"{v:+.1f}")
        ax.plot(*xy[-1], "o", color=col, ms=3)
    ax.plot(*start, "s", color="k", ms=5)
    every = np.concatenate(seen)  # zoom on the paths: at least one maze cell around the start
    half = max(float(np.abs(every - start).max()) + 0.3, float(raw.maze.maze_size_scaling))
    ax.set_xlim(start[0] - half, start[0] + half)
    ax.set_ylim(start[1] - half, start[1] + half)
    ax.legend(fontsize=6, frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax.set_title(f"ladder {ladder + 1}, unit {unit} swept: decoded macros from rest", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    env.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decoder", type=Path, help="a FAVAE checkpoint (.pt)")
    parser.add_argument("--artifacts", type=Path, default=Path("artifacts"))
    parser.add_argument("--env", default="PointMaze-Medium")
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--ladder", type=int, default=-1, help="ladder to sweep (-1: the top)")
    parser.add_argument("--unit", type=int, default=0)
    args = parser.parse_args(argv)
    path = args.decoder or find_decoder(args.artifacts, args.env)
    decoder = load_decoder(path)
    decoder.eval()
    args.out.mkdir(parents=True, exist_ok=True)
    stats = plot_demos(decoder, args.env, args.episodes, args.out / "pointmaze_demos.png")
    ladder = args.ladder % len(decoder.units)
    names = ["force x", "force y"]
    plot_traversal(
        decoder,
        ladder=ladder,
        unit=args.unit,
        channel_names=names,
        path=args.out / "pointmaze_traversal.png",
    )
    plot_traversal_grid(
        decoder, channel_names=names, path=args.out / "pointmaze_traversal_grid.png"
    )
    plot_traversal_paths(
        decoder, args.env, args.out / "pointmaze_traversal_paths.png", ladder, args.unit
    )
    print(f"decoder {path.name}: latent {decoder.latent_dim}, units {list(decoder.units)}; {stats}")
    print(f"wrote {args.out}/pointmaze_demos.png, pointmaze_traversal*.png")


if __name__ == "__main__":
    main()
