"""The training loop: build env + agent, collect, update, evaluate, log, checkpoint, resume.

Plain Python over a config object with the fields of :class:`easrl.config.TrainConfig`
(a dataclass or an OmegaConf node); ``scripts/train.py`` only adds Hydra around it.

Every count is kept in two units: *policy steps* (one latent action, i.e. one macro action)
and *env steps* (primitive MuJoCo / ContinuousWorld steps, the sum of
``("next", "chunk_length")``). Budgets, evaluation and checkpoint intervals use env steps.

Examples:
    >>> import tempfile
    >>> from easrl.config import SACConfig, TrainConfig, EnvConfig, ActionSpaceConfig, LoggerConfig
    >>> cfg = TrainConfig(env=EnvConfig(name="FetchReach"), algo=SACConfig(hidden=[16],
    ...     init_random_frames=10, batch_size=16), action_space=ActionSpaceConfig(
    ...     name="primitive", kind="primitive"), logger=LoggerConfig(wandb=False),
    ...     total_env_steps=60, eval_every=0, eval_episodes=1, checkpoint_every=0,
    ...     progress=False, plot=False)
    >>> summary = Trainer(cfg, tempfile.mkdtemp()).train()
    >>> summary["env_steps"] >= 60
    True
"""

from __future__ import annotations

import functools
import os
import random
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs import EnvBase, RewardSum, TransformedEnv
from tqdm.auto import tqdm

from easrl.agents.her import EpisodeSplitter, HindsightRelabeller
from easrl.agents.networks import GOAL_KEYS, observation_sizes
from easrl.agents.ppo import make_ppo
from easrl.agents.sac import make_sac
from easrl.agents.sub_macro import SubMacroRelabeller
from easrl.checkpoint import atomic_save, safe_load
from easrl.config import config_differences, to_plain
from easrl.decoders.base import ActionSequenceDecoder
from easrl.envs import FETCH_IDS, is_fetch, make_env
from easrl.errors import CheckpointError
from easrl.train.evaluation import evaluate, plot_learning_curve, success_fn_for
from easrl.train.loggers import make_loggers
from easrl.train.scalar_logs import trim_scalar_logs

CHECKPOINT_FORMAT = "easrl.train/1"
CHECKPOINT_NAME = "checkpoint.pt"
MIN_UPDATE_BATCH = 32  # SAC updates start once the buffer holds this many transitions


def policy_keys(cfg: Any) -> list[str]:
    """Observation keys the policy reads: the goal too on goal-conditioned tasks."""
    return list(GOAL_KEYS) if cfg.env.goal_conditioned else ["observation"]


def her_enabled(cfg: Any) -> bool:
    """HER is on by default for goal-conditioned (Fetch) tasks, off by ``her=false``."""
    return bool(cfg.env.goal_conditioned) if cfg.her is None else bool(cfg.her)


def critic_input(cfg: Any, decoder: ActionSequenceDecoder | None) -> str:
    """What SAC's critics see of an action: ``"latent"``, ``"latent+macro"`` or ``"macro"``.

    ``algo.critic_input`` resolved: ``"auto"`` is ``"macro"`` on position-controlled tasks
    (``env.position_control``: a macro's summed actions are where it goes) and ``"latent"``
    elsewhere; without a decoder (primitive actions) it is always ``"latent"`` (the action).
    See :class:`easrl.agents.networks.MacroFeatures`.
    """
    choice = str(getattr(cfg.algo, "critic_input", "latent"))
    if decoder is None:
        return "latent"
    if choice == "auto":
        position = getattr(cfg.env, "position_control", None)
        position = is_fetch(cfg.env.name) if position is None else bool(position)
        return "macro" if position else "latent"
    return choice


def goal_reward_fn(cfg: Any):
    """The task's per-step reward ``(achieved, desired) -> reward`` (Fetch), for relabelling."""
    from easrl.envs.fetch import fetch_compute_reward

    return functools.partial(
        fetch_compute_reward,
        FETCH_IDS[cfg.env.name],
        reward_type="sparse" if cfg.env.sparse else "dense",
    )


def value_bounds(cfg: Any) -> tuple[float | None, float | None] | None:
    """The range every discounted return of the task lies in, or None if not known.

    Fetch rewards are never positive, and the sparse ones are -1 or 0 per primitive step, so
    returns lie in ``[-1 / (1 - gamma), 0]`` (``(None, 0)`` for dense); SAC clips its TD
    targets to it (:class:`easrl.agents.sac.BoundedTargetSACLoss`), as the original HER does,
    when ``algo.clip_targets`` is true (default off: the key is read if the config has it).
    """
    if not bool(getattr(cfg.algo, "clip_targets", False)) or not is_fetch(cfg.env.name):
        return None
    if cfg.env.sparse:
        return (-1.0 / (1.0 - float(cfg.algo.gamma)), 0.0)
    return (None, 0.0)


def build_env(
    cfg: Any,
    decoder: ActionSequenceDecoder | None,
    num_envs: int,
    seed: int,
    reward_mode: str | None = None,
    stack_steps: bool = False,
) -> EnvBase:
    """The env the policy acts in: the task, through the latent transform unless primitive.

    A :class:`~torchrl.envs.RewardSum` is appended (``"episode_reward"`` for logs).
    """
    base = make_env(
        cfg.env.name,
        num_envs=num_envs,
        seed=seed,
        device=cfg.device,
        max_episode_steps=cfg.env.max_episode_steps,
        sparse=cfg.env.sparse,
        time_penalty=float(getattr(cfg.env, "time_penalty", 0.0) or 0.0),
    )
    if cfg.action_space.kind == "primitive":
        return TransformedEnv(base, RewardSum())
    if decoder is None:
        raise ValueError(f"action_space.kind={cfg.action_space.kind!r} needs a decoder")
    from easrl.transform import LatentActionTransform

    transform = LatentActionTransform(
        decoder,
        latent_low=cfg.action_space.latent_low,
        latent_high=cfg.action_space.latent_high,
        reward_mode=reward_mode or cfg.action_space.reward_mode,
        gamma=cfg.algo.gamma,
        stack_steps=stack_steps,
        stack_keys=["achieved_goal"] if stack_steps else None,
    )
    env = TransformedEnv(base, transform)
    env.append_transform(RewardSum())
    return env


def _rng_state() -> dict[str, Any]:
    np_state = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        "numpy": [np_state[0], torch.from_numpy(np_state[1].astype(np.int64)), *np_state[2:]],
        "python": random.getstate(),
    }


def _set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    name, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), pos, has_gauss, cached))
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


class Trainer:
    """Builds everything for one run and trains it; checkpoints make it resumable.

    Args:
        cfg: a :class:`~easrl.config.TrainConfig`-shaped config.
        run_dir: the run's folder (logs, ``checkpoint.pt``, ``metrics.json``, plot).
        decoder: the decoder for non-primitive action spaces.
        decoder_info: where it came from (recorded in the summary).

    Examples:
        >>> Trainer.__name__
        'Trainer'
    """

    def __init__(
        self,
        cfg: Any,
        run_dir: str | os.PathLike,
        decoder: ActionSequenceDecoder | None = None,
        decoder_info: dict[str, Any] | None = None,
    ) -> None:
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.decoder = decoder
        self.decoder_info = decoder_info or {}
        torch.set_num_threads(int(cfg.threads))
        seed_everything(int(cfg.seed))
        self.algo = cfg.algo.name
        self.her = her_enabled(cfg) and self.algo == "sac"
        self.num_envs = int(cfg.env.num_envs)
        self.critic_input = critic_input(cfg, decoder) if self.algo == "sac" else "latent"
        self.sub_macro = self._sub_macro_relabeller(cfg, decoder)
        stack = (self.her or self.sub_macro is not None) and decoder is not None
        self.env = build_env(cfg, decoder, self.num_envs, int(cfg.seed), stack_steps=stack)
        self.eval_env = build_env(
            cfg,
            decoder,
            1 if is_fetch(cfg.env.name) else cfg.eval_episodes,
            int(cfg.seed) + 10_000,
            reward_mode="sum",
        )
        sizes = observation_sizes(self.env, policy_keys(cfg))
        action_spec = self.env.action_spec_unbatched
        smdp = bool(cfg.action_space.smdp)
        if self.algo == "sac":
            self.agent = make_sac(
                sizes,
                action_spec,
                cfg.algo,
                smdp=smdp,
                scratch_dir=str(self.run_dir / "buffer"),
                macro_decoder=decoder if self.critic_input != "latent" else None,
                macro_only=self.critic_input == "macro",
                precomputed_features=self.sub_macro is not None,
                value_bounds=value_bounds(cfg),
            )
        else:
            self.agent = make_ppo(sizes, action_spec, cfg.algo, smdp=smdp)
        self.relabeller = None
        if self.her:
            if not is_fetch(cfg.env.name):
                raise ValueError("her=true needs a goal-conditioned Fetch env")
            reward_fn = goal_reward_fn(cfg)
            self.her_generator = torch.Generator().manual_seed(int(cfg.seed) + 1)
            self.relabeller = HindsightRelabeller(
                reward_fn,
                k=int(cfg.her_k),
                reward_mode=cfg.action_space.reward_mode,
                gamma=float(cfg.algo.gamma),
                generator=self.her_generator,
            )
        self.splitter = EpisodeSplitter()
        self.success_fn = success_fn_for(cfg.env.name)
        self.state: dict[str, Any] = {
            "env_steps": 0,
            "policy_steps": 0,
            "updates": 0,
            "episodes": 0,
            "iteration": 0,
            "wall_time": 0.0,
            "resumed": 0,
            "update_carry": 0.0,
        }
        self.history: list[dict[str, float]] = []
        self.wandb_id: str | None = None
        self.checkpoint_path = self.run_dir / CHECKPOINT_NAME

    @classmethod
    def from_checkpoint(
        cls, path: str | os.PathLike, run_dir: str | os.PathLike | None = None
    ) -> Trainer:
        """Rebuild a run (its config, decoder and weights) from a checkpoint or run folder.

        The decoder is loaded from the path recorded in the checkpoint (or rebuilt for the
        non-learned baselines).
        """
        from easrl.config import config_from_dict
        from easrl.decoders.base import load_decoder
        from easrl.decoders.simple import build_simple_decoder

        path = Path(path)
        path = path / CHECKPOINT_NAME if path.is_dir() else path
        ckpt = safe_load(path, expected_format="easrl.train")
        cfg = config_from_dict(ckpt["config"])
        cfg.resume = False
        info = ckpt.get("decoder") or {}
        decoder = None
        if cfg.action_space.kind in ("raw_chunk", "action_repeat"):
            probe = make_env(cfg.env.name)
            spec = probe.action_spec_unbatched
            decoder = build_simple_decoder(
                cfg.action_space.kind,
                int(spec.shape[-1]),
                spec.space.low.tolist(),
                spec.space.high.tolist(),
                int(cfg.action_space.chunk_length),
                int(cfg.action_space.max_repeat),
            )
        elif cfg.action_space.kind != "primitive":
            if not info.get("path"):
                raise CheckpointError(f"checkpoint {str(path)!r} does not record its decoder path")
            decoder = load_decoder(info["path"])
        trainer = cls(cfg, run_dir or path.parent, decoder, info)
        trainer.load(path)
        return trainer

    # -- checkpoints -------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        agent = self.agent
        ckpt: dict[str, Any] = {
            "format": CHECKPOINT_FORMAT,
            "config": to_plain(self.cfg),
            "state": dict(self.state),
            "history": list(self.history),
            "modules": {k: m.state_dict() for k, m in agent.modules().items()},
            "optimizers": {k: o.state_dict() for k, o in agent.optimizers.items()},
            "rng": _rng_state(),
            "wandb_id": self.wandb_id,
            "decoder": dict(self.decoder_info),
        }
        if self.algo == "sac":
            ckpt["buffer"] = agent.buffer.state_dict()
            ckpt["her_rng"] = self.her_generator.get_state() if self.her else None
            if self.sub_macro is not None:
                ckpt["sub_macro_rng"] = self.sub_macro.generator.get_state()
        return ckpt

    def save(self, path: str | os.PathLike | None = None) -> Path:
        """Write a checkpoint atomically (``checkpoint.pt`` in the run folder by default)."""
        return atomic_save(self.state_dict(), path or self.checkpoint_path)

    def load(self, path: str | os.PathLike) -> None:
        """Restore everything :meth:`state_dict` saved (weights_only load)."""
        ckpt = safe_load(path, expected_format="easrl.train")
        changed = config_differences(ckpt.get("config") or {}, to_plain(self.cfg))
        if changed:
            raise CheckpointError(
                f"checkpoint {str(path)!r} does not fit this run's config: it was written "
                f"with other settings ({'; '.join(changed[:6])}"
                f"{f'; and {len(changed) - 6} more' if len(changed) > 6 else ''}). Resume "
                "with the settings it was written with (the values left of '->' as command-"
                "line overrides) or start a new run folder (resume=false overwrites this one)"
            )
        try:
            for k, m in self.agent.modules().items():
                m.load_state_dict(ckpt["modules"][k])
            for k, o in self.agent.optimizers.items():
                o.load_state_dict(ckpt["optimizers"][k])
            if self.algo == "sac":
                self.agent.buffer.load_state_dict(ckpt["buffer"])
                if self.her and ckpt.get("her_rng") is not None:
                    self.her_generator.set_state(ckpt["her_rng"])
                if self.sub_macro is not None and ckpt.get("sub_macro_rng") is not None:
                    self.sub_macro.generator.set_state(ckpt["sub_macro_rng"])
        except (KeyError, RuntimeError, ValueError) as err:
            raise CheckpointError(
                f"checkpoint {str(path)!r} does not fit this run's config ({type(err).__name__}: "
                f"{err}); resume with the config it was written with (its 'config' entry) or "
                "start a new run folder"
            ) from err
        _set_rng_state(ckpt["rng"])
        self.state.update(ckpt["state"])
        self.state["resumed"] = int(self.state.get("resumed", 0)) + 1
        self.history = list(ckpt["history"])
        self.wandb_id = ckpt.get("wandb_id")

    # -- the loop ----------------------------------------------------------------------
    def _collector(self) -> Collector:
        fpb = int(self.cfg.algo.frames_per_batch)
        n = max(1, self.num_envs)
        fpb = max(n, (fpb // n) * n)
        init_random = 0
        if self.algo == "sac":
            init_random = max(0, int(self.cfg.algo.init_random_frames) - self.state["policy_steps"])
            init_random = (init_random + fpb - 1) // fpb * fpb
        # a resumed run starts fresh episodes from a seed that depends on the progress made
        self.env.set_seed(int(self.cfg.seed) + 7919 * int(self.state["iteration"]))
        return Collector(
            self.env,
            self.agent.actor,
            frames_per_batch=fpb,
            total_frames=-1,
            init_random_frames=init_random or None,
            device=self.cfg.device,
            auto_register_policy_transforms=False,
        )

    def _log(self, metrics: dict[str, float], step: int) -> None:
        for logger in self.loggers:
            for k, v in metrics.items():
                logger.log_scalar(k, float(v), step=step)

    def _evaluate(self) -> dict[str, float]:
        cfg = self.cfg
        max_steps = int(cfg.env.max_episode_steps) + 1
        res = evaluate(
            self.eval_env,
            self.agent.actor,
            int(cfg.eval_episodes),
            int(cfg.seed) + 10_000,
            max_steps,
            success_fn=self.success_fn,
        )
        out = {f"eval/{k}": v for k, v in res.items()}
        row = {
            "env_steps": self.state["env_steps"],
            "policy_steps": self.state["policy_steps"],
            **out,
        }
        self.history.append(row)
        self._log(out, self.state["env_steps"])
        return res

    def _train_stats(self, batch: TensorDictBase) -> dict[str, float]:
        done = batch.get(("next", "done")).reshape(-1)
        out: dict[str, float] = {}
        flat = batch.reshape(-1)
        if done.any():
            fin = flat[done]
            out["train/episode_reward"] = float(fin.get(("next", "episode_reward")).mean())
            ok = [self.success_fn(fin[i]) for i in range(fin.shape[0])]
            out["train/success_rate"] = sum(ok) / len(ok)
        lengths = flat.get(("next", "chunk_length"), None)
        if lengths is not None:
            out["train/macro_length"] = float(lengths.float().mean())
        return out

    def _sub_macro_relabeller(self, cfg: Any, decoder: ActionSequenceDecoder | None):
        """The :class:`~easrl.agents.sub_macro.SubMacroRelabeller` of ``algo.sub_macro_samples``."""
        samples = int(getattr(cfg.algo, "sub_macro_samples", 0) or 0)
        # only a critic that sees just the macro action can score a piece (it has no z)
        if samples <= 0 or self.critic_input != "macro":
            return None

        reward_fn = goal_reward_fn(cfg) if is_fetch(cfg.env.name) else None
        return SubMacroRelabeller(
            decoder,
            samples=samples,
            gamma=float(cfg.algo.gamma),
            reward_mode=cfg.action_space.reward_mode,
            reward_fn=reward_fn,
            generator=torch.Generator().manual_seed(int(cfg.seed) + 2),
        )

    def _sac_updates(self, batch: TensorDictBase) -> dict[str, float]:
        agent, cfg = self.agent, self.cfg.algo
        flat = batch.reshape(-1)
        new = [flat.exclude("collector")]
        if self.relabeller is not None:
            for ep in self.splitter.add(batch):
                relabelled = self.relabeller.relabel_episode(ep.exclude("collector"))
                if relabelled.shape[0]:  # (an empty TensorDict's numel() is 1)
                    new.append(relabelled)
        if self.sub_macro is not None:
            # whole macros carry their features, plus their pieces; stacks are not kept
            parts = [self.sub_macro(td) for td in new]
            new = [p[0] for p in parts] + [piece for p in parts for piece in p[1:]]
        for td in new:
            agent.buffer.extend(td)
        if self.state["policy_steps"] < cfg.init_random_frames or len(agent.buffer) < min(
            cfg.batch_size, MIN_UPDATE_BATCH
        ):
            return {}
        lengths = flat.get(("next", "chunk_length"), None)
        env_steps = int(lengths.sum()) if lengths is not None else flat.numel()
        # updates per *primitive* env step: the same compute per env step for every action space
        self.state["update_carry"] += cfg.utd_ratio * env_steps
        n_updates = int(self.state["update_carry"])
        self.state["update_carry"] -= n_updates
        stats: dict[str, float] = {}
        for _ in range(n_updates):
            # long macro actions give few transitions: sample what there is until the
            # buffer holds a full batch
            batch_size = min(cfg.batch_size, len(agent.buffer))
            stats = agent.update(agent.buffer.sample(batch_size).to(self.cfg.device))
            self.state["updates"] += 1
        return {f"train/{k}": v for k, v in stats.items()}

    def train(self) -> dict[str, Any]:
        """Train to ``total_env_steps``; evaluate, checkpoint and log along the way."""
        cfg = self.cfg
        resume = cfg.resume
        if resume not in (None, False, "", "false", "False"):
            path = Path(str(resume))
            self.load(path / CHECKPOINT_NAME if path.is_dir() else path)
        elif resume is None and self.checkpoint_path.exists():
            self.load(self.checkpoint_path)
        # rows logged past the restored step (or by an earlier run in this folder) are redone
        dropped = trim_scalar_logs(self.run_dir / "logs", self.state["env_steps"])
        if dropped:
            print(
                f"[easrl.train.trainer] {self.run_dir / 'logs'}: dropped {dropped} CSV log rows "
                f"past env step {self.state['env_steps']} (the run redoes those steps)",
                flush=True,
            )
        exp_name = f"{cfg.env.name}-{cfg.algo.name}-{cfg.action_space.name}-seed{cfg.seed}"
        self.loggers = make_loggers(
            cfg, self.run_dir, exp_name, self.wandb_id, start_step=int(self.state["env_steps"])
        )
        for lg in self.loggers:
            if type(lg).__name__ == "WandbLogger":
                self.wandb_id = getattr(lg.experiment, "id", None)
        total = int(cfg.total_env_steps)
        every_eval, every_ckpt = int(cfg.eval_every), int(cfg.checkpoint_every)
        next_eval = (self.state["env_steps"] // every_eval + 1) * every_eval if every_eval else None
        next_ckpt = (self.state["env_steps"] // every_ckpt + 1) * every_ckpt if every_ckpt else None
        start, wall0 = time.perf_counter(), float(self.state["wall_time"])
        bar = tqdm(
            total=total,
            initial=min(total, self.state["env_steps"]),
            desc="train (env steps)",
            disable=not cfg.progress,
            dynamic_ncols=True,
        )
        collector = self._collector() if self.state["env_steps"] < total else None
        try:
            for batch in collector if collector is not None else ():
                lengths = batch.get(("next", "chunk_length"), None)
                steps = int(lengths.sum()) if lengths is not None else batch.numel()
                self.state["env_steps"] += steps
                self.state["policy_steps"] += batch.numel()
                self.state["iteration"] += 1
                self.state["episodes"] += int(batch.get(("next", "done")).sum())
                if self.algo == "sac":
                    stats = self._sac_updates(batch)
                else:
                    stats = self.agent.update(batch)
                    stats = {f"train/{k}": v for k, v in stats.items()}
                    self.state["updates"] += 1
                collector.update_policy_weights_()
                stats.update(self._train_stats(batch))
                self.state["wall_time"] = wall0 + time.perf_counter() - start
                if self.state["iteration"] % int(cfg.logger.log_every) == 0:
                    self._log(stats, self.state["env_steps"])
                bar.update(min(steps, total - bar.n))
                if "train/success_rate" in stats:
                    bar.set_postfix(success=f"{stats['train/success_rate']:.2f}")
                done = self.state["env_steps"] >= total
                if next_eval is not None and (self.state["env_steps"] >= next_eval) and not done:
                    res = self._evaluate()
                    bar.set_postfix(eval_success=f"{res['success_rate']:.2f}")
                    next_eval = (self.state["env_steps"] // every_eval + 1) * every_eval
                if next_ckpt is not None and self.state["env_steps"] >= next_ckpt and not done:
                    self.save()
                    next_ckpt = (self.state["env_steps"] // every_ckpt + 1) * every_ckpt
                if done:
                    break
        finally:
            bar.close()
            if collector is not None:
                collector.shutdown()
        final = self._evaluate()
        self.state["wall_time"] = wall0 + time.perf_counter() - start
        self.save()
        plot = None
        if cfg.plot:
            plot = plot_learning_curve(
                self.history, self.run_dir / "learning_curve.png", title=exp_name
            )
        summary = {
            "status": "ok",
            "env": cfg.env.name,
            "algo": cfg.algo.name,
            "action_space": cfg.action_space.name,
            "seed": int(cfg.seed),
            "success_rate": final["success_rate"],
            "return_mean": final["return_mean"],
            "macro_length_mean": final["macro_length_mean"],
            "env_steps": int(self.state["env_steps"]),
            "policy_steps": int(self.state["policy_steps"]),
            "updates": int(self.state["updates"]),
            "resumed": int(self.state["resumed"]),
            "train_wall_time_s": round(float(self.state["wall_time"]), 2),
            "run_dir": str(self.run_dir),
            "checkpoint": str(self.checkpoint_path),
            "logs": str(self.run_dir / "logs"),
            "learning_curve": str(plot) if plot else None,
            "decoder": self.decoder_info,
            "history": self.history,
        }
        for lg in self.loggers:
            if type(lg).__name__ == "WandbLogger":
                lg.experiment.finish()
        return summary
