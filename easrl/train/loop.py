"""The training loop: collect -> relabel -> update -> evaluate -> checkpoint, top to bottom.

:func:`train` runs what :func:`easrl.train.builders.make_run` built; it holds no algorithm
of its own (SAC and PPO differ only in what their builders return). Plain Python over a
config with the fields of :class:`easrl.config.TrainConfig`; ``scripts/train.py`` only adds
Hydra around it (through :func:`easrl.train.run.run_from_config`).

Every count is kept in two units: *policy steps* (one latent action, i.e. one macro action)
and *env steps* (primitive MuJoCo / ContinuousWorld steps, the sum of
``("next", "chunk_length")``). Budgets, evaluation and checkpoint intervals use env steps.

Examples:
    >>> import tempfile
    >>> from easrl.config import SACConfig, TrainConfig, EnvConfig, ActionSpaceConfig, LoggerConfig
    >>> from easrl.train.builders import make_run
    >>> from easrl.config import SACScheduleConfig
    >>> cfg = TrainConfig(env=EnvConfig(name="FetchReach"), algo=SACConfig(hidden=[16],
    ...     schedule=SACScheduleConfig(init_random_frames=10), batch_size=16),
    ...     action_space=ActionSpaceConfig(
    ...     name="primitive", kind="primitive"), logger=LoggerConfig(wandb=False),
    ...     total_env_steps=60, eval_every=0, eval_episodes=1, checkpoint_every=0,
    ...     progress=False, plot=False)
    >>> summary = train(make_run(cfg, tempfile.mkdtemp()))
    >>> summary["env_steps"] >= 60, summary["updates"] > 0
    (True, True)
"""

from __future__ import annotations

import time
from typing import Any

import torch
from tensordict import TensorDictBase
from tqdm.auto import tqdm

from easrl.config import to_plain
from easrl.locks import run_folder_lock
from easrl.train.builders import RunParts, make_collector
from easrl.train.checkpointing import checkpoint_path, resume, save
from easrl.train.evaluation import SuccessFn, evaluate, plot_learning_curve
from easrl.train.loggers import finish_loggers, make_loggers, wandb_run_id
from easrl.train.metrics import read_metrics, write_metrics
from easrl.train.progress import Progress
from easrl.train.scalar_logs import trim_scalar_logs
from easrl.train.signals import StopSignals
from easrl.train.status_line import StatusLine


def train(run: RunParts, resume_command: str | None = None) -> dict[str, Any]:
    """Train ``run`` to ``total_env_steps``; evaluate, checkpoint and log along the way.

    Continues from a checkpoint first if ``cfg.resume`` asks for one (by default the run
    folder's own); a finished run is left as it is. Every checkpoint is a restart point:
    the run stores the unfinished episodes' hindsight copies, writes the checkpoint, and
    starts fresh episodes from a seed of its progress, exactly as a run resumed from that
    checkpoint does, so a killed and resumed run ends as an uninterrupted one. Returns the
    run's summary (what ``metrics.json`` holds).

    The run folder is locked meanwhile (:func:`easrl.locks.run_folder_lock`). SIGINT and
    SIGTERM stop the run at its next checkpoint (:mod:`easrl.train.signals`), which then
    raises :class:`~easrl.errors.RunStopped` (exit status 130 / 143) after one line with
    ``resume_command`` (default: rerun in the same folder).
    """
    with run_folder_lock(run.run_dir), StopSignals(resume_command) as stop:
        return _train(run, stop)


def _train(run: RunParts, stop: StopSignals) -> dict[str, Any]:
    cfg, progress = run.cfg, run.progress
    resume(run)
    total = int(cfg.total_env_steps)
    if progress.finished and progress.env_steps >= total:
        return _already_finished(run)
    loggers, exp_name = _start_logs(run)
    every_eval, every_ckpt = int(cfg.eval_every), int(cfg.checkpoint_every)
    next_eval = _next_multiple(progress.env_steps, every_eval)
    next_ckpt = _next_multiple(progress.env_steps, every_ckpt)
    stop.where = _next_stop(next_ckpt)
    start, wall0 = time.perf_counter(), float(progress.wall_time)
    bar = tqdm(
        total=total,
        initial=min(total, progress.env_steps),
        desc="train (env steps)",
        disable=not cfg.progress,
        dynamic_ncols=True,
    )
    status = None  # without a bar, one plain line per evaluation says where the run is
    if not cfg.progress:
        status = StatusLine(cfg.env.name, int(cfg.seed), total, progress.env_steps, start)
    collector = None
    if progress.env_steps < total:
        collector = make_collector(cfg, run.choices, run.env, run.agent.actor, progress)
    clock = time.perf_counter()
    try:
        batches = iter(collector) if collector is not None else iter(())
        while (batch := next(batches, None)) is not None:
            collected, updates_before = time.perf_counter(), progress.updates
            # collect: the last batch is cut where the budget is reached; count what it ran
            batch = _cut_to_budget(batch, total - progress.env_steps)
            lengths = batch.get(("next", "chunk_length"), None)
            steps = int(lengths.sum()) if lengths is not None else batch.numel()
            progress.env_steps += steps
            progress.policy_steps += batch.numel()
            progress.iteration += 1
            progress.episodes += int(batch.get(("next", "done")).sum())
            # relabel (SAC: + HER copies, + sub-macro pieces; PPO: the batch as collected)
            transitions = run.relabel(batch)
            # store (SAC's replay buffer), then update (SAC: its update schedule; PPO: epochs)
            _store(run, transitions)
            stats = run.update(transitions, steps, batch.numel())
            collector.update_policy_weights_()
            updates = progress.updates - updates_before
            _time(
                progress, collected - clock, time.perf_counter() - collected, steps, batch, updates
            )
            stats.update(_train_stats(batch, run.success_fn))
            progress.wall_time = wall0 + time.perf_counter() - start
            if progress.iteration % int(cfg.logger.log_every) == 0:
                _log(loggers, stats, progress.env_steps)
            bar.update(min(steps, total - bar.n))
            if "train/success_rate" in stats:
                bar.set_postfix(success=f"{stats['train/success_rate']:.2f}")
            done = progress.env_steps >= total
            # evaluate
            if next_eval is not None and progress.env_steps >= next_eval and not done:
                result = _evaluate(run, loggers)
                bar.set_postfix(eval_success=f"{result['success_rate']:.2f}")
                if status is not None:
                    status.say(progress.env_steps, result)
                next_eval = _next_multiple(progress.env_steps, every_eval)
            # checkpoint, and restart from it as a resumed run would (or stop, if asked)
            if next_ckpt is not None and progress.env_steps >= next_ckpt and not done:
                _checkpoint(run)
                if stop.requested:
                    _stop(run, stop, loggers)
                collector = _restart_collector(run, collector)
                batches = iter(collector)
                next_ckpt = _next_multiple(progress.env_steps, every_ckpt)
                stop.where = _next_stop(next_ckpt)
            elif stop.requested and next_ckpt is None and not done:  # no restart points
                _checkpoint(run)
                _stop(run, stop, loggers)
            if done:
                break
            clock = time.perf_counter()
    finally:
        bar.close()
        if collector is not None:
            collector.shutdown()
    final = _evaluate(run, loggers)
    progress.wall_time = wall0 + time.perf_counter() - start
    progress.finished = True
    save(run)
    _say_overshoot(run)
    plot = None
    if cfg.plot:
        plot = plot_learning_curve(run.history, run.run_dir / "learning_curve.png", exp_name)
    finish_loggers(loggers)
    return _summary(run, final, plot)


def _start_logs(run: RunParts) -> tuple[list, str]:
    """Drop log rows past the restored step (the run redoes them); open the loggers."""
    cfg, progress = run.cfg, run.progress
    dropped = trim_scalar_logs(run.run_dir / "logs", progress.env_steps)
    if dropped:
        print(
            f"[easrl.train] {run.run_dir / 'logs'}: dropped {dropped} CSV log rows "
            f"past env step {progress.env_steps} (the run redoes those steps)",
            flush=True,
        )
    exp_name = f"{cfg.env.name}-{cfg.algo.name}-{cfg.action_space.name}-seed{cfg.seed}"
    loggers = make_loggers(
        cfg, run.run_dir, exp_name, run.wandb_id, start_step=int(progress.env_steps)
    )
    run.wandb_id = wandb_run_id(loggers, default=run.wandb_id)
    return loggers, exp_name


def _checkpoint(run: RunParts) -> None:
    """Store the unfinished episodes' hindsight copies, then save: a restart point."""
    flush = getattr(run.relabel, "flush", None)
    unfinished = flush() if flush is not None else []
    if unfinished:
        _store(run, unfinished)
        run.update(unfinished, 0, 0)  # no new env steps, no decisions
    save(run)


def _store(run: RunParts, transitions: list[TensorDictBase]) -> None:
    """Write the relabelled transitions into the replay buffer (SAC; PPO has none)."""
    if run.replay is not None:
        for part in transitions:
            run.replay.extend(part)


def _restart_collector(run: RunParts, collector: Any) -> Any:
    """Start fresh episodes after a checkpoint, as a run resumed from it does.

    A resumed run continues from the checkpoint with a new collector seeded from the
    progress (:func:`~easrl.train.builders.make_collector`); doing the same here makes the
    uninterrupted run take the very same path.
    """
    collector.shutdown()
    return make_collector(run.cfg, run.choices, run.env, run.agent.actor, run.progress)


def _next_stop(next_ckpt: int | None) -> str:
    """When a signal stops the run (what :class:`StopSignals` says when one arrives)."""
    if next_ckpt is None:
        return "after the current batch's update (checkpoint_every=0)"
    return f"at the next checkpoint (env step {next_ckpt})"


def _stop(run: RunParts, stop: StopSignals, loggers: list) -> None:
    """End the run at the checkpoint just written: flush the logs, say how to resume."""
    finish_loggers(loggers)
    raise stop.stop(int(run.progress.env_steps), str(checkpoint_path(run)))


def _already_finished(run: RunParts) -> dict[str, Any]:
    """A finished run asked to run again: say so, change nothing, return its summary."""
    path = run.run_dir / "metrics.json"
    print(
        f"[easrl] {run.run_dir} already finished at {run.progress.env_steps} env steps "
        f"(total_env_steps={run.cfg.total_env_steps}); nothing to do. Raise "
        "total_env_steps to train on, or pass resume=false to start over",
        flush=True,
    )
    if path.exists() or path.is_symlink():
        summary = read_metrics(path)
    else:  # deleted (or never written): rebuilt from the checkpoint and written again
        last = run.history[-1] if run.history else {}
        final = {k[len("eval/") :]: v for k, v in last.items() if k.startswith("eval/")}
        summary = _summary(run, final, None)
        summary["config"] = to_plain(run.cfg)
        write_metrics(run.run_dir, summary)
    summary.update(_paths_here(run, summary))  # a copied or moved folder: its own paths
    summary["already_finished"] = True
    return summary


def _paths_here(run: RunParts, summary: dict[str, Any]) -> dict[str, Any]:
    """The summary's file paths moved from the folder that wrote it to ``run.run_dir``."""
    old, new = str(summary.get("run_dir") or ""), str(run.run_dir)
    out: dict[str, Any] = {"run_dir": new}
    for key in ("checkpoint", "logs", "learning_curve"):
        value = summary.get(key)
        if isinstance(value, str) and old and value.startswith(old):
            out[key] = new + value[len(old) :]
    return out


def _cut_to_budget(batch: TensorDictBase, remaining: int) -> TensorDictBase:
    """The first time steps of ``batch`` whose env steps reach ``remaining`` (all if fewer).

    A collector batch holds ``frames_per_batch`` decisions, each one or more env steps
    (``("next", "chunk_length")``). The batch that crosses ``total_env_steps`` is cut after
    the first time step (one decision per env) at which the run's env steps reach the
    budget, so a run ends within one decision per env of it: exactly at it with primitive
    actions and one env, at most ``num_envs * L_max - 1`` past it otherwise. The decisions
    after the cut were collected (the collector's whole batch) but are dropped: not
    counted, not learnt from. A batch that ends within the budget is left whole, so runs
    whose budget whole batches reach are unchanged.
    """
    if batch.ndim == 0:
        return batch
    time_dim = batch.names.index("time") if "time" in (batch.names or ()) else batch.ndim - 1
    n_time = batch.shape[time_dim]
    lengths = batch.get(("next", "chunk_length"), None)
    if lengths is None:  # primitive actions: one env step per decision
        per_step = torch.full((n_time,), batch.numel() // max(n_time, 1), dtype=torch.int64)
    else:
        per_step = lengths.reshape(batch.shape).movedim(time_dim, -1).reshape(-1, n_time)
        per_step = per_step.sum(0)
    reached = torch.nonzero(per_step.cumsum(0) >= remaining)
    if remaining <= 0 or reached.numel() == 0 or int(reached[0]) == n_time - 1:
        return batch
    index = (slice(None),) * time_dim + (slice(0, int(reached[0]) + 1),)
    return batch[index]


def _say_overshoot(run: RunParts) -> None:
    """One line when the run ended well past ``total_env_steps`` (macro actions with many envs)."""
    total, ran = int(run.cfg.total_env_steps), int(run.progress.env_steps)
    if ran > 1.1 * total:
        print(
            f"[easrl] ran {ran} env steps for total_env_steps={total}: the last batch stops "
            f"after the decision (one per env, env.num_envs={run.cfg.env.num_envs}) that "
            "reaches the budget, and each macro action runs to its end; lower env.num_envs "
            "for a tighter budget",
            flush=True,
        )


def _time(
    progress: Progress,
    collect_s: float,
    update_s: float,
    steps: int,
    batch: TensorDictBase,
    updates: int,
) -> None:
    """Add one batch's collection and relabel + update seconds to ``progress.timing``.

    The clock starts with the first batch that trains (``progress.updates`` past 0), so
    the random warm-up is not in it; evaluation and checkpoints never are.
    """
    timing = progress.timing
    if not timing:
        timing.update(collect_s=0.0, update_s=0.0, env_steps=0, decisions=0, updates=0)
    if progress.updates == 0:
        return
    timing["collect_s"] += collect_s
    timing["update_s"] += update_s
    timing["env_steps"] += steps
    timing["decisions"] += batch.numel()
    timing["updates"] += updates


def _next_multiple(steps: int, every: int) -> int | None:
    """The first multiple of ``every`` past ``steps`` (``None`` when ``every`` is 0: never)."""
    return (steps // every + 1) * every if every else None


def _log(loggers: list, metrics: dict[str, float], step: int) -> None:
    for logger in loggers:
        for k, v in metrics.items():
            logger.log_scalar(k, float(v), step=step)


def _evaluate(run: RunParts, loggers: list) -> dict[str, float]:
    """Evaluate the policy; add the row to ``run.history`` and log it as ``eval/...``."""
    cfg = run.cfg
    result = evaluate(
        run.eval_env,
        run.agent.actor,
        int(cfg.eval_episodes),
        int(cfg.seed) + 10_000,
        int(cfg.env.max_episode_steps) + 1,
        success_fn=run.success_fn,
    )
    scalars = {f"eval/{k}": v for k, v in result.items()}
    steps = run.progress.env_steps
    run.history.append({"env_steps": steps, "policy_steps": run.progress.policy_steps, **scalars})
    _log(loggers, scalars, steps)
    return result


def _train_stats(batch: TensorDictBase, success_fn: SuccessFn) -> dict[str, float]:
    """The batch's finished episodes (mean return, success rate, count) and mean macro length.

    A batch's rate covers only the episodes that ended in it: with synchronised worlds the
    first batches hold just the episodes that reached the goal early, so a curve over many
    batches must weight each rate by its ``train/episodes``.
    """
    done = batch.get(("next", "done")).reshape(-1)
    out: dict[str, float] = {}
    flat = batch.reshape(-1)
    if done.any():
        fin = flat[done]
        out["train/episode_reward"] = float(fin.get(("next", "episode_reward")).mean())
        ok = [success_fn(fin[i]) for i in range(fin.shape[0])]
        out["train/success_rate"] = sum(ok) / len(ok)
        out["train/episodes"] = float(len(ok))  # the weight of this batch's rate
    lengths = flat.get(("next", "chunk_length"), None)
    if lengths is not None:
        out["train/macro_length"] = float(lengths.float().mean())
    return out


def _summary(run: RunParts, final: dict[str, float], plot: Any) -> dict[str, Any]:
    """What ``metrics.json`` records of a finished run."""
    cfg, progress = run.cfg, run.progress
    return {
        "status": "ok",
        "env": cfg.env.name,
        "algo": cfg.algo.name,
        "action_space": cfg.action_space.name,
        "seed": int(cfg.seed),
        "success_rate": final["success_rate"],
        "return_mean": final["return_mean"],
        "macro_length_mean": final["macro_length_mean"],
        "env_steps": int(progress.env_steps),
        "policy_steps": int(progress.policy_steps),
        "updates": int(progress.updates),
        "resumed": int(progress.resumed),
        "train_wall_time_s": round(float(progress.wall_time), 2),
        "timing": dict(progress.timing),
        "run_dir": str(run.run_dir),
        "checkpoint": str(checkpoint_path(run)),
        "logs": str(run.run_dir / "logs"),
        "learning_curve": str(plot) if plot else None,
        "decoder": run.decoder_info,
        "history": run.history,
    }
