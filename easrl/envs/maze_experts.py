"""A scripted expert for the PointMaze tasks: a grid planner and a PD controller.

The way D4RL generated its ``maze2d`` data: plan a shortest path over the maze's grid of
cells (breadth-first search from the goal cell over ``env.unwrapped.maze.maze_map``), then
steer the ball to the path's waypoints (cell centres from the maze's
``cell_rowcol_to_xy``) with a proportional-derivative controller,
``action = clip(kp * (waypoint - position) - kd * velocity, -1, 1)``.

The waypoint is the end of the path's current *straight corridor run* (the cell where the
path next turns); on the last run it is the goal itself. Among equally short paths the
planner keeps the ball's heading (the axis of its velocity) where it can, so paths through
open 2x2 areas do not zigzag. The expert is *stateless*: everything is a function of the
current observation (plans are precomputed per goal cell as tables), so it behaves the same
under ``env.rollout``, collectors and partial resets, and any batch shape works.

``"expert_phase"`` (int64) is the index of the current corridor run, counted back from the
goal: ``0`` on the run that ends at the goal, ``1`` on the one before, ... It changes
exactly where the heading changes (a turn of the path), the ground truth that segmentation
is scored against.

Examples:
    >>> from easrl.envs.point_maze import make_point_maze_env, point_maze_is_success
    >>> from easrl.envs.maze_experts import make_point_maze_expert
    >>> env = make_point_maze_env("PointMaze-Medium", seed=0)
    >>> expert = make_point_maze_expert("PointMaze-Medium", env=env)
    >>> td = env.rollout(600, policy=expert)
    >>> bool(td["next", "terminated"][-1])  # reached the goal (episodes end at success)
    True
    >>> phases = td["expert_phase"].unique_consecutive()
    >>> int(phases[-1]), bool((phases.diff() < 0).all())  # runs counted down to the goal
    (0, True)
"""

from __future__ import annotations

import functools
import math
from collections import deque
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase

from easrl.envs.noise import SeededGaussianNoise
from easrl.envs.point_maze import POINT_MAZE_IDS, canonical_point_maze_name
from easrl.errors import SpecMismatchError

KP = 10.0
"""Proportional gain (D4RL's waypoint controller uses 10)."""

KD = 1.5
"""Derivative gain on the velocity (D4RL: 1; a little more damping brakes before turns)."""

# grid moves (row, col): up (+y), right (+x), down (-y), left (-x)
_MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (0, 1), (1, 0), (0, -1))
_NO_HEADING = 4


class MazeGeometry:
    """A maze's grid and its cell <-> position conversions (from a gymnasium-robotics ``Maze``).

    Args:
        maze_map: rows of cells, ``1`` a wall, anything else free (gymnasium-robotics'
            ``maze.maze_map``).
        cell_xy: ``cell_rowcol_to_xy`` of the maze: ``(row, col) -> (x, y)`` of the centre.
        x_map_center, y_map_center, scaling: the maze's offsets and cell size (``x = (col +
            0.5) * scaling - x_map_center``, ``y = y_map_center - (row + 0.5) * scaling``).

    Examples:
        >>> geo = MazeGeometry.for_task("PointMaze-Medium")
        >>> geo.shape, geo.free[1][1], geo.center(1, 1)
        ((8, 8), True, (-2.5, 2.5))
    """

    def __init__(
        self,
        maze_map: list[list[Any]],
        cell_xy: Any,
        x_map_center: float,
        y_map_center: float,
        scaling: float = 1.0,
    ) -> None:
        self.free = [[cell != 1 for cell in row] for row in maze_map]
        self.shape = (len(maze_map), len(maze_map[0]))
        self.x_map_center = float(x_map_center)
        self.y_map_center = float(y_map_center)
        self.scaling = float(scaling)
        self._centers = {
            (i, j): tuple(float(v) for v in cell_xy(np.array([i, j])))
            for i in range(self.shape[0])
            for j in range(self.shape[1])
        }

    @classmethod
    def from_maze(cls, maze: Any) -> MazeGeometry:
        """The geometry of a gymnasium-robotics ``Maze`` (``env.unwrapped.maze``)."""
        return cls(
            maze.maze_map,
            maze.cell_rowcol_to_xy,
            maze.x_map_center,
            maze.y_map_center,
            maze.maze_size_scaling,
        )

    @classmethod
    def for_task(cls, name: str) -> MazeGeometry:
        """The geometry of a PointMaze task's maze (built once per task name)."""
        return _geometry_for(canonical_point_maze_name(name))

    def center(self, i: int, j: int) -> tuple[float, float]:
        """``(x, y)`` of the centre of cell ``(i, j)``."""
        return self._centers[(i, j)]

    def cells(self) -> list[tuple[int, int]]:
        """The free cells, row by row."""
        return [
            (i, j) for i in range(self.shape[0]) for j in range(self.shape[1]) if self.free[i][j]
        ]


@functools.cache
def _geometry_for(name: str) -> MazeGeometry:
    from easrl.envs.fetch import _gym

    raw = _gym().make(POINT_MAZE_IDS[name])
    try:
        return MazeGeometry.from_maze(raw.unwrapped.maze)
    finally:
        raw.close()


class MazePlanner:
    """Shortest grid paths to every goal cell, as lookup tables (built once per maze).

    For goal cell ``g``, cell ``(i, j)`` and heading ``h`` (a move index, 4: none) the tables
    hold the centre of the end of the path's first straight run (:attr:`waypoint`
    ``[G, H, W, 5, 2]``), whether that run ends at the goal cell (:attr:`last_run`) and how
    many runs the path has (:attr:`runs`, 0 in the goal cell).

    Examples:
        >>> planner = MazePlanner(MazeGeometry.for_task("PointMaze-Medium"))
        >>> g = planner.goal_index[6][6]
        >>> int(planner.runs[g, 1, 1, 4]), bool(planner.last_run[g, 6, 5, 4])
        (6, True)
    """

    def __init__(self, geometry: MazeGeometry) -> None:
        self.geometry = geometry
        rows, cols = geometry.shape
        cells = geometry.cells()
        self.goal_index = [[-1] * cols for _ in range(rows)]
        for g, (i, j) in enumerate(cells):
            self.goal_index[i][j] = g
        n = len(cells)
        waypoint = np.zeros((n, rows, cols, 5, 2), dtype=np.float32)
        runs = np.zeros((n, rows, cols, 5), dtype=np.int64)
        for g, goal in enumerate(cells):
            dist = self._distances(goal)
            for cell in cells:
                for h in range(5):
                    end, n_runs = self._first_run(cell, goal, dist, h)
                    waypoint[g, cell[0], cell[1], h] = geometry.center(*end)
                    runs[g, cell[0], cell[1], h] = n_runs
        self.waypoint = torch.from_numpy(waypoint)
        self.runs = torch.from_numpy(runs)
        self.last_run = self.runs <= 1

    def _distances(self, goal: tuple[int, int]) -> dict[tuple[int, int], int]:
        """Breadth-first search: grid steps from every reachable cell to ``goal``."""
        dist = {goal: 0}
        queue = deque([goal])
        free = self.geometry.free
        rows, cols = self.geometry.shape
        while queue:
            i, j = queue.popleft()
            for di, dj in _MOVES:
                k, m = i + di, j + dj
                if 0 <= k < rows and 0 <= m < cols and free[k][m] and (k, m) not in dist:
                    dist[(k, m)] = dist[(i, j)] + 1
                    queue.append((k, m))
        return dist

    def _first_run(
        self,
        cell: tuple[int, int],
        goal: tuple[int, int],
        dist: dict[tuple[int, int], int],
        heading: int,
    ) -> tuple[tuple[int, int], int]:
        """``(end of the first straight run, number of runs)`` of the path from ``cell``."""
        if cell not in dist:  # unreachable (not in these mazes): aim at the goal cell
            return goal, 1
        cur, prev, n_runs, end = cell, heading, 0, cell
        while cur != goal:
            options = [
                m
                for m, (di, dj) in enumerate(_MOVES)
                if dist.get((cur[0] + di, cur[1] + dj), -1) == dist[cur] - 1
            ]
            move = prev if prev in options else options[0]
            if n_runs == 0 or move != prev:
                n_runs += 1
            cur = (cur[0] + _MOVES[move][0], cur[1] + _MOVES[move][1])
            prev = move
            if n_runs == 1:
                end = cur
        return end, n_runs


@functools.cache
def _planner_for(name: str) -> MazePlanner:
    return MazePlanner(MazeGeometry.for_task(name))


class PointMazeExpert(TensorDictModuleBase):
    """Plan over the maze's grid, steer to the waypoints with PD control (stateless, batched).

    Reads ``"observation"`` (``x, y, vx, vy``) and ``"desired_goal"``; writes ``"action"``
    ``[..., 2]`` (float32 in [-1, 1]) and ``"expert_phase"`` (int64, the corridor run's
    index counted back from the goal, see the module docstring).

    Args:
        name: ``"PointMaze-Medium"`` or ``"PointMaze-Large"``.
        noise: std of Gaussian noise added to the action before clipping (demo diversity).
        seed: seeds the noise.
        kp, kd: the PD gains.
        heading_speed: the ball keeps its heading in the plan (ties between equally short
            paths) once faster than this (m/s).
        planner: a :class:`MazePlanner` to use (default: the task's, built once).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> expert = PointMazeExpert("PointMaze-Medium")
        >>> td = TensorDict({"observation": torch.tensor([-2.5, 2.5, 0.0, 0.0]),
        ...                  "desired_goal": torch.tensor([-1.5, 2.5])}, [])
        >>> expert(td)["action"].tolist(), int(td["expert_phase"])
        ([1.0, 0.0], 0)
    """

    phase_names: list[str] = []

    def __init__(
        self,
        name: str = "PointMaze-Medium",
        noise: float = 0.0,
        seed: int | None = None,
        kp: float = KP,
        kd: float = KD,
        heading_speed: float = 0.5,
        planner: MazePlanner | None = None,
    ) -> None:
        super().__init__()
        self.name = canonical_point_maze_name(name)
        if noise < 0:
            raise ValueError(f"noise must be >= 0 (a standard deviation), got {noise}")
        self.noise = float(noise)
        self.seed = seed
        self.kp, self.kd, self.heading_speed = float(kp), float(kd), float(heading_speed)
        self.planner = planner or _planner_for(self.name)
        geo = self.planner.geometry
        self._goal_index = torch.tensor(self.planner.goal_index, dtype=torch.int64)
        self._shape = geo.shape
        self._offsets = (geo.x_map_center, geo.y_map_center, geo.scaling)
        self.in_keys = ["observation", "desired_goal"]
        self.out_keys = ["action", "expert_phase"]
        self._noise = SeededGaussianNoise(self.noise, seed)

    def _cell(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(row, col)`` of positions ``[..., 2]`` (the maze's ``cell_xy_to_rowcol``)."""
        x_c, y_c, s = self._offsets
        row = torch.floor((y_c - xy[..., 1]) / s).long().clamp(0, self._shape[0] - 1)
        col = torch.floor((xy[..., 0] + x_c) / s).long().clamp(0, self._shape[1] - 1)
        return row, col

    def _heading(self, vel: torch.Tensor) -> torch.Tensor:
        """The move index of the velocity's main axis (4 when slower than ``heading_speed``)."""
        vx, vy = vel[..., 0], vel[..., 1]
        horizontal = vx.abs() >= vy.abs()
        h = torch.where(
            horizontal,
            torch.where(vx > 0, 1, 3),
            torch.where(vy > 0, 0, 2),
        )
        slow = torch.linalg.vector_norm(vel, dim=-1) < self.heading_speed
        return torch.where(slow, torch.full_like(h, _NO_HEADING), h)

    def act(self, obs: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Return ``(action [..., 2], phase [...])`` for observations ``[..., 4]``."""
        pos, vel = obs[..., :2], obs[..., 2:4]
        g_row, g_col = self._cell(goal)
        g = self._goal_index[g_row, g_col].clamp_min(0)
        row, col = self._cell(pos)
        h = self._heading(vel)
        plan = self.planner
        waypoint = plan.waypoint[g, row, col, h].to(obs.dtype)
        last = plan.last_run[g, row, col, h]
        target = torch.where(last.unsqueeze(-1), goal, waypoint)
        action = (self.kp * (target - pos) - self.kd * vel).clamp(-1.0, 1.0)
        phase = (plan.runs[g, row, col, h] - 1).clamp_min(0)
        return action, phase

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get("observation")
        goal = tensordict.get("desired_goal")
        if obs is None or goal is None:
            raise KeyError(
                f"{type(self).__name__} needs 'observation' and 'desired_goal' in the "
                f"tensordict, got keys {list(tensordict.keys())}; pass the PointMaze env's "
                "observations (make_env('PointMaze-Medium'))"
            )
        action, phase = self.act(obs.to(torch.float32).cpu(), goal.to(torch.float32).cpu())
        if self.noise > 0:
            action = action + self._noise(action)
        tensordict.set("action", action.clamp(-1.0, 1.0).to(obs.device))
        tensordict.set("expert_phase", phase.to(obs.device))
        return tensordict


def make_point_maze_expert(
    name: str,
    env: EnvBase | None = None,
    noise: float = 0.0,
    seed: int | None = None,
    **kwargs: Any,
) -> PointMazeExpert:
    """Build the scripted expert of a PointMaze task.

    Args:
        name: ``"PointMaze-Medium"`` or ``"PointMaze-Large"`` (or the gym id).
        env: optional env to check the expert against (2-dim action, 4-dim observation);
            a bare ``GymWrapper``'s own maze is planned over.
        noise: std of Gaussian action noise (diversity); 0 = none.
        seed: seeds the noise.
        **kwargs: :class:`PointMazeExpert` parameters (``kp``, ``kd``, ``heading_speed``).

    Raises:
        UnknownEnvError: unknown task. SpecMismatchError: ``env`` does not fit.

    Examples:
        >>> make_point_maze_expert("PointMaze-Large").out_keys
        ['action', 'expert_phase']
    """
    name = canonical_point_maze_name(name)
    planner = None
    if env is not None:
        obs_spec = env.observation_spec.get("observation", None)
        if env.action_spec.shape[-1] != 2 or obs_spec is None or obs_spec.shape[-1] != 4:
            got = None if obs_spec is None else tuple(obs_spec.shape)
            raise SpecMismatchError(
                f"the {name} expert needs a 2-dim action and a 4-dim 'observation'; the env "
                f"has action shape {tuple(env.action_spec.shape)} and observation shape "
                f"{got}. Build the env with make_env({name!r})."
            )
        maze = getattr(getattr(getattr(env, "_env", None), "unwrapped", None), "maze", None)
        if maze is not None and not _same_maze(maze, _planner_for(name).geometry):
            planner = MazePlanner(MazeGeometry.from_maze(maze))
    return PointMazeExpert(name, noise=noise, seed=seed, planner=planner, **kwargs)


def _same_maze(maze: Any, geometry: MazeGeometry) -> bool:
    free = [[cell != 1 for cell in row] for row in maze.maze_map]
    return free == geometry.free and math.isclose(maze.maze_size_scaling, geometry.scaling)


def point_maze_expert_stats(
    name: str, n_episodes: int = 100, seed: int = 0, **expert_kwargs: Any
) -> dict[str, float]:
    """Run the expert on ``n_episodes`` random start/goal pairs and summarise.

    Each episode is a fresh reset of one seeded env (a random goal cell and a different
    random start cell, both with position noise). Returns ``success_rate`` (terminated at
    the goal before the time limit), ``mean_length``, ``max_length`` (steps) and
    ``mean_phase_changes`` (turns of the path per episode).

    Examples:
        >>> stats = point_maze_expert_stats("PointMaze-Medium", n_episodes=2, seed=0)
        >>> stats["success_rate"]
        1.0
    """
    from easrl.envs.point_maze import make_point_maze_env

    env = make_point_maze_env(name, seed=seed)
    expert = make_point_maze_expert(name, env=env, seed=seed, **expert_kwargs)
    limit = env._env.spec.max_episode_steps
    success, lengths, changes = [], [], []
    with torch.no_grad():
        for _ in range(int(n_episodes)):
            td = env.rollout(limit, expert, break_when_any_done=True)
            success.append(bool(td["next", "terminated"][-1]))
            lengths.append(td.shape[0])
            changes.append(int((td["expert_phase"].diff() != 0).sum()))
    env.close()
    return {
        "success_rate": sum(success) / len(success),
        "mean_length": sum(lengths) / len(lengths),
        "max_length": float(max(lengths)),
        "mean_phase_changes": sum(changes) / len(changes),
    }
