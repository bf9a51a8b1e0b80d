"""Where a prior-regularised latent SAC run's KL-to-prior comes from.

Two readings of a run folder trained with ``algo.prior`` set:

* :func:`log_summary`: its CSV logs over windows of env steps: ``kl_prior`` (what alpha is
  tuned on), ``alpha``, the box-space ``KL_hat`` split into the pre-tanh Gaussian term, the
  tanh Jacobian and the prior's negative log-density (``prior_*``, logged by
  :meth:`easrl.agents.sac.SACAgent.update`), the share of latent coordinates beyond 0.8 of
  the box's half-width, the macro length and the eval success;
* :func:`prior_geometry`: from its checkpoint, the prior and the policy on the states it last
  trained on: the prior's standard deviations (and how many sit at the fit's floor), its
  means against the box, the policy's pre-tanh means and scales, and the KL split.

* :func:`arm_summary`: one row of an arms table (tail means, extremes, final eval);
* :func:`kl_floor`: how far a copy of its actor gets toward the prior when trained on the
  divergence alone (no critic).

``python -m paper.probes.prior_kl RUN_DIR [...] [--window 2000] [--geometry] [--floor STEPS]``
``python -m paper.probes.prior_kl RUN_DIR [...] --summary``

Examples:
    >>> import tempfile
    >>> log_summary(tempfile.mkdtemp(), window=1000)
    []
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from pathlib import Path
from typing import Any

from easrl.train.metrics import read_metrics

__all__ = ["arm_summary", "kl_floor", "log_summary", "prior_geometry", "read_scalar"]

TRAIN_KEYS = (
    "kl_prior",
    "alpha",
    "prior_kl_hat",
    "prior_kl_hat_max",
    "prior_kl_gaussian",
    "prior_kl_jacobian",
    "prior_kl_prior_nll",
    "prior_kl_analytic",
    "prior_edge_fraction",
    "prior_policy_scale",
    "prior_policy_abs_loc",
    "prior_policy_abs_loc_max",
    "prior_prior_scale",
    "macro_length",
)


def read_scalar(run: str | os.PathLike, group: str, name: str) -> list[tuple[int, float]]:
    """``[(env_step, value)]`` of one CSV scalar of ``run`` (``group`` ``train`` or ``eval``).

    Examples:
        >>> import tempfile
        >>> read_scalar(tempfile.mkdtemp(), "train", "alpha")
        []
    """
    rows: list[tuple[int, float]] = []
    for path in sorted(Path(run).glob(f"logs/*/scalars/{group}/{name}.csv")):
        with open(path, newline="") as handle:
            for row in csv.reader(handle):
                if len(row) == 2 and row[0].strip().isdigit():
                    rows.append((int(row[0]), float(row[1])))
    return sorted(rows)


def log_summary(run: str | os.PathLike, window: int = 2000) -> list[dict[str, Any]]:
    """Means of the train scalars per window of ``window`` env steps, with eval success.

    One row per window that holds a logged value: ``steps`` (the window's end) and each of
    :data:`TRAIN_KEYS` that the run logged (``nan`` where the window has none), plus
    ``eval_success`` / ``eval_macro_length`` of the last evaluation in the window.
    """
    series = {key: read_scalar(run, "train", key) for key in TRAIN_KEYS}
    success = read_scalar(run, "eval", "success_rate")
    eval_length = read_scalar(run, "eval", "macro_length_mean")
    last = max([s for rows in series.values() for s, _ in rows] + [s for s, _ in success] + [0])
    rows = []
    for end in range(window, last + window, window):
        row: dict[str, Any] = {"steps": end}
        for key, values in series.items():
            inside = [v for s, v in values if end - window < s <= end]
            if values:
                row[key] = sum(inside) / len(inside) if inside else math.nan
        for key, values in (("eval_success", success), ("eval_macro_length", eval_length)):
            inside = [v for s, v in values if end - window < s <= end]
            if inside:
                row[key] = inside[-1]
        if len(row) > 1:
            rows.append(row)
    return rows


def prior_geometry(run: str | os.PathLike, states: int = 2048, floor: float = -1.5) -> dict:
    """The prior and the policy on the latest ``states`` replayed states of ``run``.

    ``floor`` is the fit's ``min_log_std`` (the prior's standard deviation cannot go below
    ``exp(floor)``); ``at_floor`` is the share of prior standard deviations within 5% of it.
    """
    import copy

    import torch

    from easrl.agents.prior_kl import box_centre_and_half_width, kl_parts
    from paper.probes.probed_run import load_probed_run

    trainer, batch = load_probed_run(run, states)
    with torch.no_grad():
        dist = trainer.agent.actor.get_dist(batch)
        centre, half = box_centre_and_half_width(dist)
        prior_scale = dist.prior_scale
        prior_loc = dist.prior_loc
        quantiles = torch.tensor([0.05, 0.5, 0.95])
        scale_q = torch.quantile(prior_scale.flatten(), quantiles).tolist()
        loc_pre = dist.loc
        box = copy.copy(dist)
        box.kl_space = "box"
        return {
            "states": int(batch.shape[0]),
            "box_half_width": float(half.mean()),
            "prior_std_q05_q50_q95": [round(v, 3) for v in scale_q],
            "prior_std_at_floor": float((prior_scale < 1.05 * math.exp(floor)).float().mean()),
            "prior_mean_beyond_box": float(((prior_loc - centre).abs() > half).float().mean()),
            "prior_mean_abs_over_half": float(((prior_loc - centre).abs() / half).mean()),
            "edge_nll_per_unit": float(
                (0.5 * ((half - (prior_loc - centre).abs()) / prior_scale).pow(2)).mean()
            ),
            "policy_abs_loc_q50_q95": [
                round(v, 3) for v in torch.quantile(loc_pre.abs().flatten(), quantiles[1:]).tolist()
            ],
            "policy_scale_q05_q50": [
                round(v, 4) for v in torch.quantile(dist.scale.flatten(), quantiles[:2]).tolist()
            ],
            "prior_mean_abs_max": float(prior_loc.abs().max()),
            **_outlying_states(trainer.agent.prior, batch, box),
            "kl_parts": kl_parts(dist),
            # the noise a one-draw soft target carries: spread of KL_hat over draws at a state
            "box_kl_hat_std_within_state": float(box.rsample_and_log_prob((16,))[1].std(0).mean()),
        }


def arm_summary(run: str | os.PathLike, tail: int = 2000) -> dict[str, Any]:
    """One row of the arms table: the last ``tail`` env steps' means, the run's extremes and
    its final evaluation (``metrics.json``).

    Examples:
        >>> import tempfile
        >>> arm_summary(tempfile.mkdtemp())["env_steps"]
        0
    """
    metrics_path = Path(run) / "metrics.json"
    metrics = read_metrics(metrics_path) if metrics_path.exists() else {}
    steps = int(metrics.get("env_steps", 0))

    def tail_mean(name: str) -> float:
        values = [v for s, v in read_scalar(run, "train", name) if s > steps - tail]
        return sum(values) / len(values) if values else math.nan

    def extreme(name: str) -> float:
        values = [v for _, v in read_scalar(run, "train", name)]
        return max(values) if values else math.nan

    alpha = read_scalar(run, "train", "alpha")
    critic = read_scalar(run, "train", "loss_qvalue")
    return {
        "env_steps": steps,
        "kl_prior_tail": tail_mean("kl_prior"),
        "kl_prior_max": extreme("kl_prior"),
        "box_kl_hat_max": extreme("prior_kl_hat_max"),
        "alpha_end": alpha[-1][1] if alpha else math.nan,
        "loss_qvalue_end": critic[-1][1] if critic else math.nan,
        "loss_qvalue_max": extreme("loss_qvalue"),
        "edge_fraction_tail": tail_mean("prior_edge_fraction"),
        "macro_length_tail": tail_mean("macro_length"),
        "eval_success": metrics.get("success_rate", math.nan),
        "eval_macro_length": metrics.get("macro_length_mean", math.nan),
    }


def _outlying_states(prior: Any, batch: Any, box: Any, far: float = 5.0) -> dict[str, Any]:
    """How far the states sit from the demos (in the prior's normalised units) and what the
    box-space ``KL_hat`` is on the near and the far ones."""
    import torch

    if prior is None or not hasattr(prior, "obs_mean"):
        return {}
    x = (batch["observation"].to(prior.obs_mean.dtype) - prior.obs_mean) / prior.obs_std
    reach = x.abs().max(-1).values
    kl_hat = box.rsample_and_log_prob((16,))[1].mean(0)
    is_far = reach > far
    quantiles = torch.tensor([0.5, 0.95, 1.0])
    return {
        "obs_max_abs_z_q50_q95_max": [
            round(v, 1) for v in torch.quantile(reach, quantiles).tolist()
        ],
        f"share_beyond_{far:g}_std": float(is_far.float().mean()),
        "box_kl_hat_near": float(kl_hat[~is_far].mean()) if bool((~is_far).any()) else None,
        "box_kl_hat_far": float(kl_hat[is_far].mean()) if bool(is_far.any()) else None,
    }


def kl_floor(
    run: str | os.PathLike, steps: int = 2000, states: int = 2048, kl_space: str = "box"
) -> dict[str, float]:
    """How close the run's policy can get to the prior with nothing else to follow.

    A copy of the actor is trained for ``steps`` Adam steps (the run's ``algo.lr``) on the
    ``kl_space`` divergence alone, over the latest ``states`` replayed states; returns the
    box-space ``KL_hat`` (mean of 16 draws a state) and the closed-form ``pre_tanh`` one
    before and after. A floor far below the run's ``kl_prior`` says the critic, not the
    policy's form, holds the divergence up.
    """
    import copy

    import torch

    from easrl.agents.prior_kl import configure_prior_kl, pre_tanh_kl
    from paper.probes.probed_run import load_probed_run

    trainer, batch = load_probed_run(run, states)
    actor = copy.deepcopy(trainer.agent.actor)
    configure_prior_kl(actor, kl_space)
    params = [p for p in actor.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=float(trainer.cfg.algo.lr))

    def measure() -> tuple[float, float]:
        with torch.no_grad():
            dist = actor.get_dist(batch)
            configure_prior_kl(actor, "box")
            box = actor.get_dist(batch)
            configure_prior_kl(actor, kl_space)
            _, kl_hat = box.rsample_and_log_prob((16,))
            return float(kl_hat.mean()), float(pre_tanh_kl(dist).mean())

    before = measure()
    generator = torch.Generator().manual_seed(0)
    for _ in range(int(steps)):
        index = torch.randint(0, batch.shape[0], (256,), generator=generator)
        _, kl = actor.get_dist(batch[index]).rsample_and_log_prob()
        opt.zero_grad(set_to_none=True)
        kl.mean().backward()
        opt.step()
    after = measure()
    return {
        "kl_space": kl_space,
        "steps": int(steps),
        "box_kl_before": before[0],
        "pre_tanh_kl_before": before[1],
        "box_kl_after": after[0],
        "pre_tanh_kl_after": after[1],
    }


def _markdown(rows: list[dict[str, Any]]) -> str:
    keys = list(dict.fromkeys(k for row in rows for k in row))
    if "steps" in keys:
        keys = ["steps"] + sorted(k for k in keys if k != "steps")
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        cells = []
        for key in keys:
            value = row.get(key, "")
            cells.append(f"{value:.3g}" if isinstance(value, float) else str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="run folders trained with algo.prior set")
    parser.add_argument("--window", type=int, default=2000, help="env steps per row")
    parser.add_argument("--geometry", action="store_true", help="also read the checkpoint")
    parser.add_argument("--summary", action="store_true", help="one arms-table row per run")
    parser.add_argument(
        "--floor", type=int, default=0, help="also fit the actor on the KL alone (steps)"
    )
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    if args.summary:
        print(_markdown([{"run": Path(run).name, **arm_summary(run)} for run in args.runs]))
        return
    for run in args.runs:
        print(f"## {run}")
        print(_markdown(log_summary(run, args.window)))
        if args.geometry:
            print(json.dumps(prior_geometry(run), indent=1))
        if args.floor:
            for kl_space in ("box", "pre_tanh"):
                print(json.dumps(kl_floor(run, args.floor, kl_space=kl_space)))


if __name__ == "__main__":
    main()
