"""Scripted experts for ContinuousWorld: the demonstrators of the paper's four datasets.

Each expert is a stateless function of the observation (so it needs no reset), batched
over any leading dims, and plays piecewise-constant "bang-bang" actions whose switches are
sharp. Per axis it predicts where the point mass would stop if it braked now (by running
the env's own discrete dynamics a few steps ahead) and switches from "go" to "brake" when
that stop reaches the target. It writes ``"action"`` and ``"expert_phase"`` (int64, the
ground-truth index into :attr:`ContinuousWorldExpert.phase_names`; it changes exactly
where the action changes).

Action patterns (``sx``/``sy``: +-1, the horizontal/vertical direction of the goal):

* ``DownAndUp``: ``vertical_go (0, sy)``, ``vertical_brake (0, -sy)``,
  ``horizontal_go (sx, 0)``, ``horizontal_coast (0, 0)``, ``horizontal_brake (-sx, 0)``,
  ``wait (0, 0)``: every demo uses both up and down accelerations (go + brake); the goal
  is usually reached while coasting: 3 changes per demo.
* ``DownOnly``: ``vertical_go (0, -1)``, ``vertical_coast (0, 0)``, ``horizontal_go``,
  ``horizontal_brake``, ``wait``: never accelerates upward (``y_acc <= 0``); the vertical
  motion is stopped by damping alone; 2-3 changes per demo.
* ``PushedDownAndUp`` / ``PushedDownOnly``: ``push (0, sy)``, ``push_go (sx, sy)``,
  ``push_brake (-sx, sy)``, ``push_hold (0, sy)``: ``y_acc = +-1`` at every step (``-1``
  always in ``PushedDownOnly``), diagonal combinations; the agent ends pressed against
  the goal's wall, which the goal disc reaches; 2 changes per demo (the vertical push
  never stops, so there is one pattern fewer than in the plain datasets).
* ``WallGap``: down to the gap's height, across the gap, up to the goal (go + brake per
  leg): ``down_go``, ``down_brake``, ``across_go``, ``across_brake``, ``up_go``,
  ``up_brake``, ``wait``.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from easrl.envs.continuous_world import (
    ContinuousWorldEnv,
    ContinuousWorldPhysics,
    check_variant,
)
from easrl.envs.noise import SeededGaussianNoise

_PHASES: dict[str, tuple[tuple[str, int, int], ...]] = {
    # name, x coefficient (times sx), y coefficient (times sy)
    "DownAndUp": (
        ("vertical_go", 0, 1),
        ("vertical_brake", 0, -1),
        ("horizontal_go", 1, 0),
        ("horizontal_coast", 0, 0),
        ("horizontal_brake", -1, 0),
        ("wait", 0, 0),
    ),
    "DownOnly": (
        ("vertical_go", 0, 1),
        ("vertical_coast", 0, 0),
        ("horizontal_go", 1, 0),
        ("horizontal_brake", -1, 0),
        ("wait", 0, 0),
    ),
    "Pushed": (
        ("push", 0, 1),
        ("push_go", 1, 1),
        ("push_brake", -1, 1),
        ("push_hold", 0, 1),
    ),
    "WallGap": (
        ("down_go", 0, 1),
        ("down_brake", 0, -1),
        ("across_go", 1, 0),
        ("across_brake", -1, 0),
        ("up_go", 0, -1),
        ("up_brake", 0, 1),
        ("wait", 0, 0),
    ),
}
_PATTERN = {
    "DownAndUp": "DownAndUp",
    "DownOnly": "DownOnly",
    "PushedDownAndUp": "Pushed",
    "PushedDownOnly": "Pushed",
    "WallGap": "WallGap",
}


class ContinuousWorldExpert(TensorDictModuleBase):
    """Batched scripted expert for a ContinuousWorld variant.

    Args:
        variant: one of :data:`easrl.envs.continuous_world.VARIANTS`.
        physics: the env's :class:`ContinuousWorldPhysics` (the expert predicts with it).
        pushed_lead: Pushed variants: vertical distance to the goal below which the
            horizontal motion starts (before it, the expert only pushes vertically).
        coast_margin: DownAndUp: horizontal "go" lasts until coasting would overshoot the
            goal by this much; then the expert coasts (and brakes if still short).
        coast_speed: DownOnly: after the downward push the expert coasts until its vertical
            speed falls below this (default half the max speed), then moves horizontally.
        noise: standard deviation of Gaussian noise added to both action channels (then
            clipped to ``[-1, 1]``); 0 keeps the clean bang-bang actions. The phases stay the
            noise-free ground truth.
        seed: seeds the noise generator (identical seeds give identical noise).
        observation_key: where the ``[*B, 6]`` observation is read.

    Examples:
        >>> from easrl.envs.continuous_world import ContinuousWorldEnv
        >>> env = ContinuousWorldEnv("DownOnly", batch_size=[8])
        >>> _ = env.set_seed(0)
        >>> expert = ContinuousWorldExpert("DownOnly", env.physics)
        >>> td = env.rollout(400, expert, break_when_all_done=True)
        >>> bool(td["next", "terminated"].any(1).all())
        True
        >>> expert.phase_names
        ['vertical_go', 'vertical_coast', 'horizontal_go', 'horizontal_brake', 'wait']
    """

    def __init__(
        self,
        variant: str,
        physics: ContinuousWorldPhysics | None = None,
        pushed_lead: float = 1.2,
        coast_margin: float = 0.3,
        coast_speed: float | None = None,
        noise: float = 0.0,
        seed: int | None = None,
        observation_key: str = "observation",
    ) -> None:
        super().__init__()
        if noise < 0:
            raise ValueError(f"noise must be >= 0 (a standard deviation), got {noise}")
        self.noise = float(noise)
        self.seed = seed
        self._noise = SeededGaussianNoise(self.noise, seed)
        self.variant = check_variant(variant)
        self.physics = physics if physics is not None else ContinuousWorldPhysics()
        self.pushed_lead = float(pushed_lead)
        self.coast_margin = float(coast_margin)
        self.coast_speed = (
            0.5 * self.physics.max_speed if coast_speed is None else float(coast_speed)
        )
        self.observation_key = observation_key
        self.in_keys = [observation_key]
        self.out_keys = ["action", "expert_phase"]
        table = _PHASES[_PATTERN[self.variant]]
        self.phase_names: list[str] = [name for name, _, _ in table]
        self.register_buffer("_cx", torch.tensor([c for _, c, _ in table], dtype=torch.float32))
        self.register_buffer("_cy", torch.tensor([c for _, _, c in table], dtype=torch.float32))
        ph = self.physics
        self._decay = ph.decay
        self._dv = ph.accel * ph.dt
        self._tol = ph.cruise_step / 2  # target tolerance (position)
        self._thr = self._dv / 2  # "still moving" threshold (velocity)
        # enough look-ahead steps to brake from max speed
        self._brake_steps = int(ph.max_speed / max(self._dv, 1e-9)) + 3

    # ----------------------------------------------------------------- predictions
    def _consts(self, device: torch.device) -> dict[str, Any]:
        """0-d tensor constants on ``device`` (a Python scalar costs a conversion per op)."""
        cache = self.__dict__.setdefault("_const_cache", {})
        if device not in cache:
            ph = self.physics
            d = self._decay
            values = {
                "decay": d,
                "dv": self._dv,
                "dt": ph.dt,
                "thr": self._thr,
                "-tol": -self._tol,
                "coast": ph.dt * (d / (1 - d)) if d < 1 else float("inf"),
                "margin": self.coast_margin,
                "coast_speed": self.coast_speed,
                "lead": self.pushed_lead,
                "gap_y": (ph.gap_low + ph.gap_high) / 2,
                "0": 0.0,
                "1": 1.0,
                "-1": -1.0,
            }
            consts: dict[str, Any] = {
                k: torch.tensor(v, dtype=torch.float32, device=device) for k, v in values.items()
            }
            consts["phase"] = [
                torch.tensor(k, dtype=torch.int64, device=device)
                for k in range(len(self.phase_names))
            ]
            cache[device] = consts
        return cache[device]

    def _coast_stop(self, p: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        """Where the mass stops coasting (zero action) from position ``p``, velocity ``v``."""
        if self._decay <= 0:
            return p
        return p + v * self._consts(p.device)["coast"]

    def _brake_stop(self, p: torch.Tensor, v: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        """Where the mass stops when braking (action ``-s``) until its speed along ``s`` is
        below the threshold, then coasting.

        Runs the env's own discrete dynamics in the frame of ``s`` (``w = s * v``; flipping
        signs is exact in floating point and the speed clamp never binds while braking), so
        the prediction does not change while the expert brakes.
        """
        c = self._consts(p.device)
        q, w = s * p, s * v
        for _ in range(self._brake_steps):
            braking = w > c["thr"]
            if not bool(braking.any()):
                break
            w_new = w * c["decay"] - c["dv"]
            q = torch.where(braking, q + w_new * c["dt"], q)
            w = torch.where(braking, w_new, w)
        return s * self._coast_stop(q, w)

    def _axis(
        self, p: torch.Tensor, v: torch.Tensor, target: torch.Tensor, s: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(go, brake) masks for reaching ``target`` along direction ``s``."""
        c = self._consts(p.device)
        go = s * (self._brake_stop(p, v, s) - target) < c["-tol"]
        brake = ~go & (s * v > c["thr"])
        return go, brake

    def _axis_coast(
        self, p: torch.Tensor, v: torch.Tensor, target: torch.Tensor, s: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(go, coast, brake) masks: accelerate until coasting would overshoot the target
        by ``coast_margin``, coast until braking now stops at the target, then brake.
        Each switch condition is invariant under the actions that follow it."""
        c = self._consts(p.device)
        near = s * (self._brake_stop(p, v, s) - target) >= c["-tol"]
        brake = near & (s * v > c["thr"])
        go = ~near & (s * (self._coast_stop(p, v) - target) < c["margin"])
        coast = ~near & ~go
        return go, coast, brake

    # ----------------------------------------------------------------- policy
    def act(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Actions ``[*B, 2]`` and phases ``[*B]`` (int64) for observations ``[*B, 6]``."""
        if observation.shape[-1] < 6:
            raise ValueError(
                f"ContinuousWorldExpert: observation must end with 6 entries (pos, vel, goal), "
                f"got shape {list(observation.shape)}"
            )
        batch = observation.shape[:-1]
        obs = observation.reshape(-1, observation.shape[-1]).to(torch.float32)
        c = self._consts(obs.device)
        i = c["phase"]  # 0-d int64 phase indices

        def sign(t: torch.Tensor) -> torch.Tensor:
            return torch.where(t < c["0"], c["-1"], c["1"])

        def chain(*pairs: tuple[torch.Tensor, torch.Tensor], last: torch.Tensor) -> torch.Tensor:
            """``where(cond_0, val_0, where(cond_1, val_1, ... last))``."""
            out = last
            for cond, val in reversed(pairs):
                out = torch.where(cond, val, out)
            return out

        x, y, vx, vy, gx, gy = obs[:, :6].unbind(-1)
        sx, sy = sign(gx), sign(gy)
        pattern = _PATTERN[self.variant]
        if pattern == "DownAndUp":
            v_go, v_brake = self._axis(y, vy, gy, sy)
            h_go, h_coast, h_brake = self._axis_coast(x, vx, gx, sx)
            phase = chain(
                (v_go, i[0]),
                (v_brake, i[1]),
                (h_go, i[2]),
                (h_coast, i[3]),
                (h_brake, i[4]),
                last=i[5],
            )
        elif pattern == "DownOnly":
            v_go = sy * (self._coast_stop(y, vy) - gy) < c["-tol"]
            v_coast = sy * vy > c["coast_speed"]
            h_go, h_brake = self._axis(x, vx, gx, sx)
            phase = chain((v_go, i[0]), (v_coast, i[1]), (h_go, i[2]), (h_brake, i[3]), last=i[4])
        elif pattern == "Pushed":
            straight = sy * (gy - y) > c["lead"]
            h_go, h_brake = self._axis(x, vx, gx, sx)
            phase = chain((straight, i[0]), (h_go, i[1]), (h_brake, i[2]), last=i[3])
        else:  # WallGap
            gap_y = c["gap_y"].expand_as(y)
            s_down = sign(gap_y - gy)  # first leg: from the goal's height to the gap's
            h_go, h_brake = self._axis(x, vx, gx, sx)
            d_go, d_brake = self._axis(y, vy, gap_y, s_down)
            u_go, u_brake = self._axis(y, vy, gy, -s_down)
            h_done = ~h_go & ~h_brake
            leg1 = chain((d_go, i[0]), (d_brake, i[1]), (h_go, i[2]), last=i[3])
            leg3 = chain((u_go, i[4]), (u_brake, i[5]), last=i[6])
            phase = torch.where(h_done, leg3, leg1)
            sy = s_down
        phase = phase.expand_as(x)
        # "+ 0" turns -0.0 into 0.0
        action = torch.stack((self._cx[phase] * sx + c["0"], self._cy[phase] * sy + c["0"]), -1)
        return action.reshape(*batch, 2), phase.reshape(batch)

    def _add_noise(self, action: torch.Tensor) -> torch.Tensor:
        return (action + self._noise(action)).clamp(-1.0, 1.0)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get(self.observation_key, None)
        if obs is None:
            raise KeyError(
                f"ContinuousWorldExpert needs {self.observation_key!r} in the tensordict, got "
                f"keys {list(tensordict.keys())}"
            )
        action, phase = self.act(obs)
        if self.noise > 0:
            action = self._add_noise(action)
        tensordict.set("action", action)
        tensordict.set("expert_phase", phase)
        return tensordict


def _find_continuous_world(env: Any) -> ContinuousWorldEnv | None:
    seen = 0
    while env is not None and seen < 16:
        if isinstance(env, ContinuousWorldEnv):
            return env
        env = getattr(env, "base_env", None)
        seen += 1
    return None


def make_continuous_world_expert(
    variant: str, env: Any | None = None, **kwargs: Any
) -> ContinuousWorldExpert:
    """Build the scripted expert of a ContinuousWorld ``variant``.

    Args:
        variant: one of :data:`easrl.envs.continuous_world.VARIANTS`.
        env: the env it will act in (a :class:`ContinuousWorldEnv`, possibly wrapped in a
            ``TransformedEnv``); its physics are used. ``None``: default physics.
        **kwargs: ``physics`` (overrides the env's) and the other arguments of
            :class:`ContinuousWorldExpert`.

    Examples:
        >>> expert = make_continuous_world_expert("PushedDownOnly")
        >>> action, phase = expert.act(torch.tensor([[-0.8, 0.8, 0.0, 0.0, 0.8, -0.9]]))
        >>> action.tolist(), phase.tolist()
        ([[0.0, -1.0]], [0])
    """
    variant = check_variant(variant)
    physics = kwargs.pop("physics", None)
    if physics is None and env is not None:
        cw = _find_continuous_world(env)
        if cw is None:
            raise TypeError(
                f"make_continuous_world_expert: env must be (or wrap) a ContinuousWorldEnv, "
                f"got {type(env).__name__}; pass env=None to use the default physics"
            )
        physics = cw.physics
    return ContinuousWorldExpert(variant, physics=physics, **kwargs)


def evaluate_continuous_world_expert(
    variant: str, n_episodes: int = 100, seed: int = 0, **env_kwargs: Any
) -> dict[str, float]:
    """Run ``n_episodes`` expert episodes at once (one batched env) and summarise them.

    Returns ``success_rate``, ``mean_length``, ``max_length``, ``mean_phase_changes``
    (action switches per episode), ``min_y_acc``/``max_y_acc`` and ``min_abs_y_acc``.

    Examples:
        >>> stats = evaluate_continuous_world_expert("DownOnly", n_episodes=4)
        >>> stats["success_rate"], stats["max_y_acc"] <= 0
        (1.0, True)
    """
    variant = check_variant(variant)
    max_steps = int(env_kwargs.pop("max_episode_steps", 400))
    env = ContinuousWorldEnv(
        variant, batch_size=[n_episodes], max_episode_steps=max_steps, **env_kwargs
    )
    env.set_seed(seed)
    expert = make_continuous_world_expert(variant, env)
    td = env.rollout(max_steps, expert, break_when_any_done=False, break_when_all_done=True)
    done = td["next", "done"].squeeze(-1)
    horizon = torch.full((n_episodes,), td.shape[1], dtype=torch.int64)
    lengths = torch.where(done.any(1), done.float().argmax(1) + 1, horizon)
    valid = torch.arange(td.shape[1]) < lengths[:, None]
    phase = td["expert_phase"]
    changes = ((phase[:, 1:] != phase[:, :-1]) & valid[:, 1:]).sum(1).float()
    y_acc = td["action"][..., 1][valid]
    return {
        "success_rate": td["next", "terminated"].squeeze(-1).any(1).float().mean().item(),
        "mean_length": lengths.float().mean().item(),
        "max_length": float(lengths.max()),
        "mean_phase_changes": changes.mean().item(),
        "min_y_acc": y_acc.min().item(),
        "max_y_acc": y_acc.max().item(),
        "min_abs_y_acc": y_acc.abs().min().item(),
    }
