"""Results reporting: training run folders -> small result files -> tables, curves, markdown.

Two stages, so that ``docs/results.md`` can be regenerated from files small enough to commit:

1. :func:`collect` reads the run folders a sweep wrote (each holds the ``metrics.json``,
   ``.hydra/`` and ``logs/<exp>/scalars/**.csv`` that :mod:`easrl.train.trainer` writes) and
   saves ``results/<experiment>/{runs.csv, curves.csv, meta.json}`` (final metrics per
   run; evaluation and training curves; the command, seeds, budget and hardware).
2. :func:`render` reads every ``results/<experiment>/`` and writes ``docs/results.md``
   (one section per experiment of :data:`EXPERIMENTS`: mean ± 95% CI over seeds with the
   t-distribution, the paper's finding next to ours, PNG curves) and the README section.
   An experiment without results is listed with the command that runs it, "not run yet".

Examples:
    >>> ci = mean_ci([0.2, 0.4, 0.6])
    >>> round(ci.mean, 3), ci.n, round(ci.half_width, 3)
    (0.4, 3, 0.497)
    >>> format_ci(ci)
    '0.40 ± 0.50'
"""

from __future__ import annotations

import csv
import json
import math
import os
import platform
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from easrl.train.scalar_logs import read_scalar_log
from paper.probes.records import PROBES_FILE, format_probes, load_probe_entries

PAPER_SEEDS = (894492, 101745, 828267, 782861, 412907, 219180, 489237, 584400, 716014, 734948)
"""The ten seeds of every experiment in the paper (METHOD.md)."""

EVAL_METRICS = ("success_rate", "return_mean", "macro_length_mean")
"""Evaluation curves kept in ``curves.csv`` (``eval/<name>`` in ``metrics.json``'s history)."""

TRAIN_METRICS = ("success_rate", "macro_length", "episode_reward")
"""Training curves kept in ``curves.csv`` (``train/<name>`` in the run's CSV logs)."""

TRAIN_CURVE_POINTS = 40  # training curves are binned to at most this many points per run

UP_TASKS = (
    "ContinuousWorld-DownAndUp",
    "ContinuousWorld-PushedDownAndUp",
    "ContinuousWorld-WallGap",
)
"""Tasks that need upward moves (start at a bottom corner in half the episodes, or WallGap)."""

GROUP_DEFAULTS = {
    "env.time_penalty": 0.0,
    "decoder.model.epochs": 150,
    "decoder.model.units": [4, 2, 1],
    "algo.clip_targets": False,
    "algo.q_init": "default",
}
"""Values of group keys for runs made before the key existed (their behaviour then), and
for keys set to ``None`` (``algo.q_init``: PyTorch's initialisation)."""

NOT_APPLICABLE = {
    "decoder.model.epochs": ("action_space.name", "primitive"),
    "decoder.model.units": ("action_space.name", "primitive"),
}
"""Group keys that mean nothing for some runs: ``key: (other key, value)`` gives ``"-"``
for runs whose ``other key`` has that value (primitive-action runs use no decoder)."""

ROW_FALLBACKS = {"total_env_steps": "total_env_steps_cfg"}
"""Where a ``runs.csv`` row written before a group key existed keeps that key's value."""

LABELS = {
    "env.name": "task",
    "env.demo_env": "decoder demos",
    "env.sparse": "sparse reward",
    "env.time_penalty": "time penalty",
    "algo.name": "algo",
    "action_space.name": "action space",
    "action_space.smdp": "SMDP discount",
    "decoder.model.beta": "beta",
    "total_env_steps": "budget (env steps)",
    "decoder.model.epochs": "decoder epochs",
    "decoder.model.units": "decoder units",
    "algo.clip_targets": "TD targets clipped",
    "algo.q_init": "critic init",
}


@dataclass(frozen=True)
class ExperimentSpec:
    """One of the paper's experiments: its preset, its sweep axes, and the finding to test.

    Attributes:
        name: the preset's name (``conf/experiment/<name>.yaml``) and results folder.
        title: the section title in ``docs/results.md``.
        command: the full multirun command (the paper's 10 seeds, full budget).
        group_by: dotted config keys whose values tell the compared settings apart.
        finding: the paper's finding, in words.
        kind: ``"final"`` (final success/return), ``"macro_length"`` (training chunk
            length early vs late), ``"reach"`` (env steps to ``threshold`` success) or
            ``"transfer"`` (final success by decoder demos x task).
        threshold: success rate for ``kind="reach"``.
        setup: what the arms are, in words (shown under the finding).
        cost: why it may not have been run here (shown while it is "not run yet").

    Examples:
        >>> EXPERIMENTS["paper_smdp"].group_by
        ('action_space.smdp', 'action_space.reward_mode', 'total_env_steps')
    """

    name: str
    title: str
    command: str
    group_by: tuple[str, ...]
    finding: str
    kind: str = "final"
    threshold: float = 0.8
    setup: str = ""
    cost: str = ""


def _cmd(preset: str) -> str:
    return f"python scripts/train.py -m experiment={preset}"


EXPERIMENTS: dict[str, ExperimentSpec] = {
    spec.name: spec
    for spec in (
        ExperimentSpec(
            "paper_search",
            "1. Search-heavy task (ContinuousWorld-WallGap): EASRL vs baselines",
            _cmd("paper_search"),
            ("algo.name", "action_space.name", "total_env_steps"),
            "EASRL outperforms primitive-action RL and the other baselines on tasks that "
            "need much search.",
            setup="`latent` = EASRL (FAVAE decoder fitted on the Down&Up demos); `primitive` "
            "= plain RL; `raw_chunk` = z is a fixed chunk of 4 raw actions; `action_repeat` = "
            "one action repeated 1..8 times (FiGAR-like); `segment_library` = memorised demo "
            "segments; `vae` = plain VAE over the same macro actions; `fixed_vae` = "
            "fixed-length (SPiRL-style) VAE.",
        ),
        ExperimentSpec(
            "paper_transfer",
            "2. Transfer: one decoder per demo dataset, tasks with and without upward moves",
            _cmd("paper_transfer"),
            ("env.demo_env", "env.name", "total_env_steps"),
            "A decoder carries only the action patterns its demos hold: decoders fitted on "
            "DownOnly / PushedDownOnly demos fail on tasks that need upward moves.",
            kind="transfer",
            setup="EASRL-PPO; rows: the demo set the decoder was fitted on (`env.demo_env`); "
            "columns: the task. DownAndUp needs upward moves in half of its episodes (start "
            "at a bottom corner); DownOnly never does. The Pushed* tasks are the same tasks "
            'as their plain twins (same start/goal distribution and dynamics: "Pushed" '
            "names the demonstrator's action pattern), so they are not separate columns.",
        ),
        ExperimentSpec(
            "paper_beta",
            "3. Beta sweep (FAVAE information bottleneck)",
            _cmd("paper_beta"),
            ("env.name", "decoder.model.beta", "total_env_steps"),
            "beta = 0.1 scored best (RobotHand).",
            setup="EASRL-PPO, FAVAE decoders fitted on the Down&Up demos with each beta; C per "
            "ladder by the supplement's procedure (`decoder.model.capacity=auto`: a probe fit "
            "with beta 0.1 and C = 0, its final KL per ladder becomes C). Tasks: WallGap (the "
            "preset) and DownAndUp (`env=ContinuousWorld-DownAndUp` added to the command; "
            "same decoders).",
        ),
        ExperimentSpec(
            "paper_time_penalty",
            "4. Macro-action length with and without a per-step penalty",
            _cmd("paper_time_penalty"),
            ("env.sparse", "env.time_penalty", "total_env_steps"),
            "With a per-step time penalty the executed macro actions get shorter over "
            "training; without it they do not.",
            kind="macro_length",
            setup="EASRL-PPO on ContinuousWorld-DownAndUp, three arms: `sparse reward` False "
            "= the distance penalty -|p - g| per step (the form of the paper's RobotHand "
            "term); `sparse reward` True with `time penalty` c > 0 = a constant -c per "
            "step (`env.sparse=true env.time_penalty=c`); True with 0 = no per-step term. "
            "All get +200 at the goal. Chunk length = mean executed macro-action length of "
            "the training batches (`train/macro_length`), over the first vs the last 25% "
            "of env steps.",
        ),
        ExperimentSpec(
            "paper_smdp",
            "5. Semi-MDP discount (gamma^k bootstrap) on vs off",
            _cmd("paper_smdp"),
            ("action_space.smdp", "action_space.reward_mode", "total_env_steps"),
            "Not tested in the paper (it leaves the discount inside a macro action open); "
            "the semi-MDP treatment is the principled choice.",
            setup="EASRL-PPO on ContinuousWorld-WallGap. `SMDP discount` True = bootstrap with "
            "gamma^k (k = the executed chunk length); False = a constant gamma per policy step. "
            "`reward_mode` discounted = sum_j gamma^j r_j inside a chunk; sum = plain sum "
            "(the fully non-SMDP arm: `action_space.smdp=false action_space.reward_mode=sum`).",
        ),
        ExperimentSpec(
            "paper_fetch",
            "6. Fetch: pick-and-place decoder on FetchReach / FetchPush / FetchPickAndPlace",
            _cmd("paper_fetch"),
            (
                "env.name",
                "action_space.name",
                "total_env_steps",
                "decoder.model.units",
                "decoder.model.epochs",
                "algo.clip_targets",
                "algo.q_init",
            ),
            "EASRL (RobotHand in the paper) learns the target tasks faster than "
            "primitive-action RL.",
            kind="reach",
            setup="EASRL-SAC + macro-level HER vs SAC + HER on primitive actions; sparse "
            "-1/0 reward; decoder from scripted FetchPickAndPlace demos. Runs of different "
            "budgets are separate rows (final success depends on the budget); arms are "
            "compared at equal budget. `decoder units` / `decoder epochs`: the EASRL arm's "
            "FAVAE (latent units per ladder, fit). Runs before session 5 used [4, 2, 1] x "
            "150; the preset now uses the paper's RobotHand size [12, 8, 4] x 1000 (see the "
            "decoder ceiling below). `TD targets clipped` / `critic init`: the critic "
            "ablation of the macro-length diagnosis (`algo.clip_targets=true algo.q_init=-20`: "
            "targets bounded to the return range [-20, 0], critics started at -20); the "
            "preset keeps both off. "
            "The project's goal: EASRL-SAC reaches 0.8 eval "
            "success on FetchPickAndPlace within 200k env steps.",
            cost="SAC with one gradient update per step plus MuJoCo (about 1.4 ms per step "
            "through TorchRL here, ARCHITECTURE.md): 60 runs x 200k env steps did not fit the "
            "2 shared CPU cores of this session (a latent-SAC ContinuousWorld run reached "
            "only about 25k env steps in 5 minutes here).",
        ),
    )
}


# -- statistics -----------------------------------------------------------------------
@dataclass(frozen=True)
class CI:
    """A mean with the half width of its confidence interval (t-distribution).

    ``half_width`` is ``nan`` for fewer than 2 values (no interval can be given).

    Examples:
        >>> CI(1.0, 0.5, 4, 0.3).low
        0.5
    """

    mean: float
    half_width: float
    n: int
    std: float

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width


def mean_ci(values: Iterable[float], confidence: float = 0.95) -> CI:
    """Mean ± ``t_{n-1, (1+confidence)/2} * s / sqrt(n)`` of ``values`` (NaNs dropped).

    Examples:
        >>> mean_ci([1.0, 1.0]).half_width
        0.0
        >>> math.isnan(mean_ci([3.0]).half_width)
        True
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    arr = np.asarray([float(v) for v in values], dtype=float)
    arr = arr[~np.isnan(arr)]
    n = int(arr.size)
    if n == 0:
        return CI(math.nan, math.nan, 0, math.nan)
    mean = float(arr.mean())
    if n < 2:
        return CI(mean, math.nan, 1, math.nan)
    from scipy import stats

    std = float(arr.std(ddof=1))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1) * std / math.sqrt(n))
    return CI(mean, half, n, std)


def format_ci(ci: CI, digits: int = 2) -> str:
    """``"mean ± half"`` (``"mean (n=1)"`` without an interval, ``"–"`` without values)."""
    if ci.n == 0:
        return "–"
    if math.isnan(ci.half_width):
        return f"{ci.mean:.{digits}f} (n=1)"
    return f"{ci.mean:.{digits}f} ± {ci.half_width:.{digits}f}"


def compare(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> str:
    """``"higher"``, ``"lower"`` (``a`` vs ``b``; the CIs do not overlap) or ``"overlap"``.

    Examples:
        >>> compare([0.9, 0.95, 1.0], [0.1, 0.0, 0.05])
        'higher'
        >>> compare([0.5, 0.1], [0.3, 0.4])
        'overlap'
    """
    ca, cb = mean_ci(a, confidence), mean_ci(b, confidence)
    if ca.n < 2 or cb.n < 2:
        return "overlap"
    if ca.low > cb.high:
        return "higher"
    if ca.high < cb.low:
        return "lower"
    return "overlap"


# -- run folders ----------------------------------------------------------------------
@dataclass
class Run:
    """One training run folder as :mod:`easrl.train.trainer` writes it.

    Examples:
        >>> Run(path="r", status="ok", config={"algo": {"name": "ppo"}}).value("algo.name")
        'ppo'
    """

    path: str
    status: str
    config: dict[str, Any] = field(default_factory=dict)
    overrides: list[str] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    history: list[dict[str, float]] = field(default_factory=list)
    train_curves: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    error: str | None = None

    def value(self, dotted: str, default: Any = None) -> Any:
        """A config entry by dotted key (``"decoder.model.beta"``)."""
        node: Any = self.config
        for part in dotted.split("."):
            if not isinstance(node, Mapping) or part not in node:
                return default
            node = node[part]
        return node

    @property
    def seed(self) -> int | None:
        seed = self.metrics.get("seed", self.value("seed"))
        return None if seed is None else int(seed)


def _read_yaml(path: Path) -> Any:
    import yaml

    return yaml.safe_load(path.read_text())


def _read_scalar_csvs(scalars: Path) -> dict[str, list[tuple[float, float]]]:
    return {
        file.relative_to(scalars).with_suffix("").as_posix(): read_scalar_log(file)
        for file in sorted(scalars.rglob("*.csv"))
    }


def load_run(run_dir: str | os.PathLike) -> Run:
    """Read one run folder (``metrics.json`` is required; the rest is optional).

    Raises:
        FileNotFoundError: ``run_dir`` holds no ``metrics.json`` (the run has not finished
            or is not a training run folder).
    """
    run_dir = Path(run_dir)
    path = run_dir / "metrics.json"
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} does not exist: {run_dir} is not a finished training run folder "
            "(scripts/train.py writes metrics.json at the end of each run)"
        )
    metrics = json.loads(path.read_text())
    config = metrics.get("config") or {}
    hydra_dir = run_dir / ".hydra"
    if not config and (hydra_dir / "config.yaml").is_file():
        config = _read_yaml(hydra_dir / "config.yaml") or {}
    overrides = []
    if (hydra_dir / "overrides.yaml").is_file():
        overrides = [str(o) for o in (_read_yaml(hydra_dir / "overrides.yaml") or [])]
    curves: dict[str, list[tuple[float, float]]] = {}
    for scalars in sorted((run_dir / "logs").glob("*/scalars")):  # several after a resume
        for name, points in _read_scalar_csvs(scalars).items():
            curves[name] = sorted(curves.get(name, []) + points)
    return Run(
        path=str(run_dir),
        status=str(metrics.get("status", "ok")),
        config=config,
        overrides=overrides,
        metrics={k: v for k, v in metrics.items() if k not in ("config", "history")},
        history=list(metrics.get("history") or []),
        train_curves={k: v for k, v in curves.items() if k.startswith("train/")},
        error=metrics.get("error"),
    )


def find_runs(roots: Iterable[str | os.PathLike]) -> list[Run]:
    """Every run folder (a folder with ``metrics.json``) under ``roots``, sorted by path."""
    runs = []
    for root in roots:
        root = Path(root)
        if not root.exists():
            raise FileNotFoundError(f"{root} does not exist; pass a sweep or run folder")
        files = [root / "metrics.json"] if (root / "metrics.json").is_file() else []
        files += sorted(p for p in root.rglob("metrics.json") if p.parent != root)
        runs += [load_run(f.parent) for f in files]
    return sorted(runs, key=lambda r: r.path)


def hardware_info() -> str:
    """The machine in one line: CPU model, logical cores, torch version, OS."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import torch

        tv = f"torch {torch.__version__}"
    except ImportError:  # pragma: no cover
        tv = "torch ?"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{cpu}, {cores} logical cores, CPU only, {tv}, {platform.system()}"


def sweep_command(sweep_dir: str | os.PathLike) -> str | None:
    """The command line of a Hydra multirun, from its ``multirun.yaml`` (``None`` if absent)."""
    path = Path(sweep_dir) / "multirun.yaml"
    if not path.is_file():
        return None
    cfg = _read_yaml(path) or {}
    task = ((cfg.get("hydra") or {}).get("overrides") or {}).get("task") or []
    return " ".join(["python scripts/train.py -m", *[str(t) for t in task]])


# -- result files ---------------------------------------------------------------------
def _relative(path: str | os.PathLike) -> str:
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def _fmt_value(value: Any) -> str:
    return "" if value is None else str(value)


def _bin_curve(points: Sequence[tuple[float, float]], n_bins: int) -> list[tuple[float, float]]:
    """At most ``n_bins`` points: the mean step and value of consecutive groups of points."""
    if len(points) <= n_bins:
        return list(points)
    groups = np.array_split(np.asarray(points, dtype=float), n_bins)
    return [(float(g[:, 0].mean()), float(g[:, 1].mean())) for g in groups if len(g)]


SETTING_KEYS = (
    "algo.lr",
    "algo.gamma",
    "algo.frames_per_batch",
    "algo.epochs",
    "env.num_envs",
    "env.max_episode_steps",
    "env.sparse",
    "env.demo_env",
    "action_space.reward_mode",
    "action_space.smdp",
    "decoder.model.epochs",
    "decoder.model.probe_epochs",
    "decoder.model.beta",
    "decoder.model.capacity",
    "demos.n_episodes",
    "eval_every",
    "eval_episodes",
)
"""Config entries recorded (their values across the runs) in each experiment's meta.json."""

DECODER_FIELDS = (
    "decoder_capacity",
    "decoder_val_kl",
    "decoder_val_mse",
    "decoder_val_length_exact",
)


def decoder_summary(run: Run) -> dict[str, str]:
    """The run's decoder as its build report (``<decoder>.json`` beside the checkpoint,
    written by :func:`easrl.decoders.build.ensure_decoder`) describes it: capacity C per ladder,
    held-out KL per ladder, reconstruction MSE and exact-length rate. Empty if unknown.

    Examples:
        >>> decoder_summary(Run(path="r", status="ok"))
        {}
    """
    path = (run.metrics.get("decoder") or {}).get("path")
    if not path:
        return {}
    candidates = [Path(path).with_suffix(".json")]
    if not Path(path).is_absolute():
        candidates.append(Path(run.path) / Path(path).with_suffix(".json"))
    for file in candidates:
        if file.is_file():
            try:
                report = json.loads(file.read_text()).get("report") or {}
            except (OSError, json.JSONDecodeError):
                return {}
            val = report.get("val") or report.get("train") or {}
            kls = [val[k] for k in sorted(val) if k.startswith("kl_")]

            def fmt(x: Any) -> str:
                return (
                    ""
                    if x is None
                    else (
                        "[" + ", ".join(f"{float(v):.2f}" for v in x) + "]"
                        if isinstance(x, list)
                        else f"{float(x):.4g}"
                    )
                )

            return {
                "decoder_capacity": fmt(report.get("capacity")),
                "decoder_val_kl": fmt(kls) if kls else "",
                "decoder_val_mse": fmt(val.get("mse")),
                "decoder_val_length_exact": fmt(val.get("length_exact")),
            }
    return {}


RUN_FIELDS = (
    "success_rate",
    "return_mean",
    "macro_length_mean",
    "env_steps",
    "policy_steps",
    "updates",
    "train_wall_time_s",
    "total_wall_time_s",
)


def collect(
    name: str,
    run_roots: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike = "paper/results",
    command: str | Sequence[str] | None = None,
    note: str = "",
    hardware: str | None = None,
    where: Mapping[str, str] | None = None,
    append: bool = False,
) -> Path:
    """Save the small result files of experiment ``name`` from its run folders.

    Writes ``<out_dir>/<name>/runs.csv`` (one row per run: group keys, seed, status, final
    metrics), ``curves.csv`` (``run, source, metric, env_steps, value``: every evaluation,
    and the training curves binned to :data:`TRAIN_CURVE_POINTS` points) and ``meta.json``
    (command, seeds, budget, hardware, note). Replaces any earlier files of ``name``,
    unless ``append``: then the new runs are added to those already collected (run folders
    of earlier sessions or other machines need not exist any more).

    Args:
        name: a key of :data:`EXPERIMENTS`.
        run_roots: sweep folders (or single run folders) holding the runs.
        command: the command that produced them; default: read from each sweep's
            ``multirun.yaml``.
        note: free text shown under the table (e.g. "reduced budget, CPU shared").
        hardware: default :func:`hardware_info`.
        where: keep only runs whose config values match (dotted key -> value as text,
            alternatives separated by ``|``; e.g. ``{"action_space.smdp": "True"}``), to
            reuse runs of another sweep or drop some.
        append: keep the experiment's collected runs and add these (a run already
            collected is refused, so that none counts twice).

    Returns:
        the experiment's results folder.

    Raises:
        ValueError: unknown experiment, or with ``append``, a run that is already in the
            experiment's ``runs.csv`` (see :data:`RUN_IDENTITY`).
    """
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; pick one of {', '.join(EXPERIMENTS)}")
    spec = EXPERIMENTS[name]
    runs = find_runs(run_roots)
    where = dict(where or {})
    runs = [r for r in runs if all(str(r.value(k)) in str(v).split("|") for k, v in where.items())]
    if not runs:
        raise FileNotFoundError(
            f"no run folder (metrics.json) under {', '.join(map(str, run_roots))}"
            + (f" matching {where}" if where else "")
            + "; pass the sweep folder that `python scripts/train.py -m ...` printed"
        )
    out = Path(out_dir) / name
    earlier = _earlier_results(out) if append else None
    keys = list(spec.group_by)
    header = [
        "run",
        *keys,
        "seed",
        "status",
        *RUN_FIELDS,
        "total_env_steps_cfg",
        *DECODER_FIELDS,
        "error",
    ]
    rows: list[dict[str, str]] = list(earlier.runs) if earlier else []
    curve_rows: list[dict[str, str]] = list(earlier.curves) if earlier else []
    first_id = 1 + max((int(r["run"]) for r in rows), default=-1)
    for i, run in enumerate(runs, start=first_id):
        dec = decoder_summary(run)
        rows.append(
            dict(
                zip(
                    header,
                    [
                        str(i),
                        *[_run_group_value(run, k) for k in keys],
                        _fmt_value(run.seed),
                        run.status,
                        *[_fmt_value(run.metrics.get(k)) for k in RUN_FIELDS],
                        _fmt_value(run.value("total_env_steps")),
                        *[dec.get(k, "") for k in DECODER_FIELDS],
                        (run.error or "")[:200],
                    ],
                )
            )
        )
        curve_rows += _curve_rows(i, run)
    if earlier:
        _refuse_duplicates(earlier.runs, rows[len(earlier.runs) :], out)
    out.mkdir(parents=True, exist_ok=True)
    for row in rows:  # rows collected before a group key existed: fill it in
        for k in keys:
            row[k] = _group_value(row, k)
    _write_csv(out / "runs.csv", header, rows)
    _write_csv(out / "curves.csv", ["run", "source", "metric", "env_steps", "value"], curve_rows)
    commands = sorted({c for c in (sweep_command(r) for r in run_roots) if c})
    if not commands:  # single runs: their own command lines
        commands = sorted({" ".join(["python scripts/train.py", *r.overrides]) for r in runs})
    budgets = sorted(
        {int(r.value("total_env_steps")) for r in runs if r.value("total_env_steps") is not None}
    )
    settings = {}
    for key in SETTING_KEYS:
        values = sorted({json.dumps(r.value(key)) for r in runs if r.value(key) is not None})
        if values:
            settings[key] = ", ".join(values)
    decoders = sorted(
        {
            Path(str((r.metrics.get("decoder") or {}).get("path"))).name
            for r in runs
            if (r.metrics.get("decoder") or {}).get("path")
        }
    )
    meta = {
        "experiment": name,
        "decoders": decoders,
        "settings": settings,
        "commands": ([command] if isinstance(command, str) else list(command))
        if command
        else commands,
        "seeds": sorted({r.seed for r in runs if r.seed is not None}),
        "total_env_steps": budgets,
        "n_runs": len(runs),
        "n_failed": sum(r.status != "ok" for r in runs),
        "wall_time_s_sum": round(
            sum(float(r.metrics.get("total_wall_time_s") or 0.0) for r in runs), 1
        ),
        "hardware": hardware or hardware_info(),
        "collected_utc": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "sources": [_relative(r) for r in run_roots],
        "where": where,
        "note": note,
    }
    if earlier:
        meta = _merged_meta(earlier.meta, meta)
    (out / "meta.json").write_text(json.dumps(meta, indent=2))
    return out


def _earlier_results(out: Path) -> ResultSet | None:
    """The experiment's collected files (for ``collect(append=True)``), or None if none."""
    if not (out / "runs.csv").is_file():
        return None
    meta = json.loads((out / "meta.json").read_text()) if (out / "meta.json").is_file() else {}
    curves = _read_csv(out / "curves.csv") if (out / "curves.csv").is_file() else []
    return ResultSet(out.name, meta, _read_csv(out / "runs.csv"), curves)


RUN_IDENTITY = ("seed", "status", "env_steps", "updates", "train_wall_time_s", "total_wall_time_s")
"""Columns that together tell one finished run from any other (its wall times above all)."""


def _refuse_duplicates(
    old: Sequence[Mapping[str, str]], new: Sequence[Mapping[str, str]], out: Path
) -> None:
    """Raise if an appended run is already among the collected ones (it would count twice)."""
    seen = {tuple(r.get(k, "") for k in RUN_IDENTITY) for r in old}
    again = [r for r in new if tuple(r.get(k, "") for k in RUN_IDENTITY) in seen]
    if again:
        raise ValueError(
            f"{len(again)} of the appended runs (seeds "
            f"{', '.join(sorted({r['seed'] for r in again}))}) are already collected in "
            f"{out}/runs.csv; pass only new run folders with --append (nothing was written)"
        )


def _merged_meta(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """``meta.json`` of earlier runs and of appended ones, as one."""
    merged = dict(new)
    for key in ("decoders", "seeds", "total_env_steps"):
        merged[key] = sorted({*(old.get(key) or []), *(new.get(key) or [])})
    for key in ("commands", "sources"):
        merged[key] = [
            *(old.get(key) or []),
            *[v for v in new.get(key) or [] if v not in (old.get(key) or [])],
        ]
    settings = dict(old.get("settings") or {})
    for key, value in (new.get("settings") or {}).items():
        values = {*_split_values(settings.get(key, "")), *_split_values(value)}
        settings[key] = ", ".join(sorted(values))
    merged["settings"] = settings
    for key in ("n_runs", "n_failed", "wall_time_s_sum"):
        merged[key] = round((old.get(key) or 0) + (new.get(key) or 0), 1)
    merged["n_runs"], merged["n_failed"] = int(merged["n_runs"]), int(merged["n_failed"])
    notes = [n.strip() for n in (old.get("note"), new.get("note")) if n and n.strip()]
    merged["note"] = " ".join(n if n[-1] in ".!?" else n + "." for n in dict.fromkeys(notes))
    if old.get("hardware") and old.get("hardware") != new.get("hardware"):
        merged["hardware"] = f"{old['hardware']}; appended runs: {new.get('hardware')}"
    if old.get("where") != new.get("where") and (old.get("where") or new.get("where")):
        merged["where"] = {"earlier": old.get("where") or {}, "appended": new.get("where") or {}}
    return merged


def _split_values(text: str) -> list[str]:
    """The JSON values of a ``meta.json`` setting (``", "``-joined; lists stay whole).

    Examples:
        >>> _split_values('"auto", [12.0, 5.5, 3.1]')
        ['"auto"', '[12.0, 5.5, 3.1]']
    """
    out, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif depth == 0 and text.startswith(", ", i):
            out.append(text[start:i])
            start = i + 2
    out.append(text[start:])
    return [v.strip() for v in out if v.strip()]


def _curve_rows(run_id: int, run: Run) -> list[dict[str, str]]:
    """``curves.csv`` rows of one run: every evaluation, and binned training curves."""
    rows = []
    for row in run.history:
        for metric, value in row.items():
            if metric.startswith("eval/") and metric[5:] in EVAL_METRICS:
                rows.append(
                    {
                        "run": str(run_id),
                        "source": "eval",
                        "metric": metric[5:],
                        "env_steps": str(int(row["env_steps"])),
                        "value": f"{float(value):.6g}",
                    }
                )
    for metric, points in sorted(run.train_curves.items()):
        if metric[6:] not in TRAIN_METRICS:
            continue
        for step, value in _bin_curve(points, TRAIN_CURVE_POINTS):
            rows.append(
                {
                    "run": str(run_id),
                    "source": "train",
                    "metric": metric[6:],
                    "env_steps": str(round(step)),
                    "value": f"{value:.6g}",
                }
            )
    return rows


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Mapping[str, str]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(header), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


@dataclass
class ResultSet:
    """The result files of one experiment, read back (see :func:`load_results`).

    Examples:
        >>> rs = ResultSet("paper_smdp", {}, [], [])
        >>> rs.groups()
        {}
    """

    name: str
    meta: dict[str, Any]
    runs: list[dict[str, str]]
    curves: list[dict[str, str]]
    ceiling: list[dict[str, Any]] = field(default_factory=list)
    """Entries of ``decoder_ceiling.json`` (written by ``paper/scripts/decoder_ceiling.py``)."""
    probes: list[dict[str, Any]] = field(default_factory=list)
    """Entries of ``macro_length_probes.json`` (:mod:`paper.probes.records`)."""

    @property
    def spec(self) -> ExperimentSpec:
        return EXPERIMENTS[self.name]

    def ok_runs(self) -> list[dict[str, str]]:
        return [r for r in self.runs if r["status"] == "ok"]

    def groups(self) -> dict[tuple[str, ...], list[dict[str, str]]]:
        """Finished runs keyed by their values of the experiment's ``group_by`` keys."""
        out: dict[tuple[str, ...], list[dict[str, str]]] = {}
        for row in self.ok_runs():
            key = tuple(_group_value(row, k) for k in self.spec.group_by)
            out.setdefault(key, []).append(row)
        return dict(sorted(out.items(), key=lambda kv: [_sort_key(v) for v in kv[0]]))

    def add_curve_stats(self) -> None:
        """Per-run numbers read off the training curves, added to each run's row:
        ``train_success_late`` (training-episode success rate over the last 25% of env
        steps: the stochastic policy's search, whatever the deterministic eval says),
        ``train_macro_early`` / ``train_macro_late`` (executed chunk length, first / last
        25%)."""
        for row in self.runs:
            _, row["train_success_late"] = early_late(
                self.curve(row["run"], "train", "success_rate")
            )
            row["train_macro_early"], row["train_macro_late"] = early_late(
                self.curve(row["run"], "train", "macro_length")
            )

    def curve(self, run: str, source: str, metric: str) -> list[tuple[float, float]]:
        pts = [
            (float(c["env_steps"]), float(c["value"]))
            for c in self.curves
            if c["run"] == run and c["source"] == source and c["metric"] == metric
        ]
        return sorted(pts)


def _not_applicable(key: str, value_of: Callable[[str], str]) -> bool:
    """Whether group key ``key`` means nothing for a run (:data:`NOT_APPLICABLE`), given
    how to read the run's other values."""
    if key not in NOT_APPLICABLE:
        return False
    other, value = NOT_APPLICABLE[key]
    return value_of(other) == value


def _run_group_value(run: Run, key: str) -> str:
    """A run's value of group key ``key`` for ``runs.csv``."""
    if _not_applicable(key, lambda k: _fmt_value(run.value(k))):
        return "-"
    value = run.value(key, GROUP_DEFAULTS.get(key))
    return _fmt_value(GROUP_DEFAULTS.get(key) if value is None else value)


def _group_value(row: Mapping[str, str], key: str) -> str:
    """A row's value of group key ``key``; rows written before the key existed fall back
    to :data:`ROW_FALLBACKS`' column, then to :data:`GROUP_DEFAULTS` (``"-"`` where
    :data:`NOT_APPLICABLE`)."""
    if _not_applicable(key, lambda k: row.get(k, "")):
        return "-"
    if row.get(key) not in (None, ""):
        return row[key]
    if row.get(ROW_FALLBACKS.get(key, "")) not in (None, ""):
        return row[ROW_FALLBACKS[key]]
    return row.get(key, _fmt_value(GROUP_DEFAULTS.get(key)))


def _sort_key(value: str) -> tuple[int, float, str]:
    try:
        return (0, float(value), "")
    except ValueError:
        return (1, 0.0, value)


def _read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


CEILING_FILE = "decoder_ceiling.json"
"""Per experiment folder: the decoder-ceiling diagnostic's entries (one per decoder)."""


def add_ceiling_entry(
    path: str | os.PathLike,
    decoder: str,
    units: Any,
    epochs: Any,
    action_range: Mapping[str, Any],
    rows: Sequence[Mapping[str, Any]],
    command: str,
    seconds: float,
) -> Path:
    """Add one decoder's :func:`paper.probes.ceiling.decoder_ceiling` rows to a
    :data:`CEILING_FILE` (atomically). Rows measured again (same task, plan end and
    execution) replace the old ones in place, the others stay; every command is kept; a
    decoder keeps its place in the file.

    Examples:
        >>> import json, tempfile
        >>> path = Path(tempfile.mkdtemp()) / CEILING_FILE
        >>> row = dict(env="FetchReach-v4", chunk="5", through="raw", success=1.0)
        >>> _ = add_ceiling_entry(path, "d.pt", [4, 2, 1], 150, {}, [row], "cmd a", 1.0)
        >>> _ = add_ceiling_entry(path, "d.pt", [4, 2, 1], 150, {}, [row], "cmd b", 2.0)
        >>> entry = json.loads(path.read_text())[0]
        >>> len(entry["rows"]), entry["commands"], entry["wall_time_s"]
        (1, ['cmd a', 'cmd b'], 3.0)
    """
    path = Path(path)
    entries = json.loads(path.read_text()) if path.exists() else []
    names = [e.get("decoder") for e in entries]
    old = entries[names.index(decoder)] if decoder in names else {}

    def key(r: Mapping[str, Any]) -> tuple[str, str, str]:
        return r["env"], r["chunk"], r["through"]

    fresh = {key(r): dict(r) for r in rows}
    merged = [fresh.pop(key(r), r) for r in old.get("rows", [])] + list(fresh.values())
    entry = {
        "decoder": decoder,
        "units": units,
        "epochs": epochs,
        "commands": [c for c in old.get("commands", []) if c != command] + [command],
        "hardware": hardware_info(),
        "wall_time_s": round(old.get("wall_time_s", 0.0) + seconds, 1),
        "action_range": dict(action_range),
        "rows": merged,
    }
    if old:
        entries[names.index(decoder)] = entry
    else:
        entries.append(entry)
    from easrl.checkpoint import atomic_write_text

    return atomic_write_text(path, json.dumps(entries, indent=2) + "\n")


def load_results(results_dir: str | os.PathLike = "paper/results") -> dict[str, ResultSet]:
    """Every ``<results_dir>/<experiment>/`` written by :func:`collect`, by experiment name."""
    out = {}
    root = Path(results_dir)
    for name in EXPERIMENTS:
        folder = root / name
        if (folder / "runs.csv").is_file():
            meta = (
                json.loads((folder / "meta.json").read_text())
                if (folder / "meta.json").is_file()
                else {}
            )
            curves = _read_csv(folder / "curves.csv") if (folder / "curves.csv").is_file() else []
            ceiling = (
                json.loads((folder / CEILING_FILE).read_text())
                if (folder / CEILING_FILE).is_file()
                else []
            )
            probes = load_probe_entries(folder / PROBES_FILE)
            rs = ResultSet(name, meta, _read_csv(folder / "runs.csv"), curves, ceiling, probes)
            rs.add_curve_stats()
            out[name] = rs
    return out


# -- tables ---------------------------------------------------------------------------
def _floats(rows: Sequence[Mapping[str, str]], key: str) -> list[float]:
    out = []
    for r in rows:
        try:
            out.append(float(r[key]))
        except (KeyError, TypeError, ValueError):
            continue
    return out


def _penalty_arm(key: tuple[str, ...]) -> tuple[bool, str]:
    """Experiment 4: whether the arm ``(env.sparse, env.time_penalty[, budget])`` has a
    per-step penalty, and its name."""
    sparse, penalty = key[0] == "True", float(key[1] or 0.0) if len(key) > 1 else 0.0
    if not sparse:
        return True, "distance penalty -|p - g|" + (f" and -{penalty:g}" if penalty else "")
    if penalty:
        return True, f"constant penalty -{penalty:g}"
    return False, "no per-step penalty"


def _budget(value: str) -> str:
    """``"300000"`` -> ``"300,000 env steps"`` (a budget group value)."""
    try:
        return f"{int(float(value)):,} env steps"
    except ValueError:
        return f"{value} env steps"


def _label(spec: ExperimentSpec, key: tuple[str, ...]) -> str:
    if spec.name == "paper_time_penalty":
        arm = _penalty_arm(key)[1]
        return f"{arm}, {_budget(key[2])}" if len(key) > 2 else arm
    if len(key) == 1:
        return f"{LABELS.get(spec.group_by[0], spec.group_by[0])} {key[0]}"
    parts = [
        f"{LABELS.get(name, name)} {value}" if name in SHOWN_WHEN_SET else value
        for name, value in zip(spec.group_by, key)
        if value != "-" and not _is_unset(name, value)
    ]
    return " / ".join(k.replace("ContinuousWorld-", "") for k in parts)


SHOWN_WHEN_SET = ("algo.clip_targets", "algo.q_init")
"""Group keys of ablations: their columns (and plot labels) appear only once a run sets
them (to a value other than :data:`GROUP_DEFAULTS`')."""


def _is_unset(key: str, value: str) -> bool:
    return key in SHOWN_WHEN_SET and value == _fmt_value(GROUP_DEFAULTS[key])


def _without_default_columns(
    spec: ExperimentSpec, header: list[str], rows: list[list[str]]
) -> tuple[list[str], list[list[str]]]:
    """``header`` and ``rows`` without the :data:`SHOWN_WHEN_SET` columns no run sets."""
    drop = {
        i
        for i, key in enumerate(spec.group_by)
        if key in SHOWN_WHEN_SET and all(_is_unset(key, row[i]) for row in rows)
    }
    keep = [i for i in range(len(header)) if i not in drop]
    return [header[i] for i in keep], [[row[i] for i in keep] for row in rows]


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub markdown table.

    Examples:
        >>> print(markdown_table(["a", "b"], [["1", "2"]]))
        | a | b |
        |---|---|
        | 1 | 2 |
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def first_reach(curve: Sequence[tuple[float, float]], threshold: float) -> float | None:
    """The first evaluation's env steps at which the value reached ``threshold``.

    Examples:
        >>> first_reach([(1000, 0.2), (2000, 0.85), (3000, 0.9)], 0.8)
        2000.0
        >>> first_reach([(1000, 0.2)], 0.8) is None
        True
    """
    for step, value in sorted(curve):
        if value >= threshold:
            return float(step)
    return None


def early_late(curve: Sequence[tuple[float, float]], fraction: float = 0.25) -> tuple[float, float]:
    """Mean value over the first and over the last ``fraction`` of a curve's env steps.

    Examples:
        >>> early_late([(0, 10.0), (1, 10.0), (2, 6.0), (3, 4.0)], 0.25)
        (10.0, 4.0)
    """
    if not curve:
        return math.nan, math.nan
    pts = np.asarray(sorted(curve), dtype=float)
    lo, hi = pts[0, 0], pts[-1, 0]
    span = hi - lo
    early = pts[pts[:, 0] <= lo + fraction * span, 1]
    late = pts[pts[:, 0] >= hi - fraction * span, 1]
    return float(early.mean()), float(late.mean())


def experiment_table(rs: ResultSet) -> str:
    """The experiment's markdown table (one row per compared setting)."""
    spec = rs.spec
    cols = [LABELS.get(k, k) for k in spec.group_by]
    rows = []
    if spec.kind == "macro_length":
        header = [
            *cols,
            "seeds",
            "train chunk length, first 25%",
            "last 25%",
            "change (last - first)",
            "final eval success",
            "final eval return",
        ]
        for key, runs in rs.groups().items():
            first = _floats(runs, "train_macro_early")
            last = _floats(runs, "train_macro_late")
            rows.append(
                [
                    *key,
                    str(len(runs)),
                    format_ci(mean_ci(first)),
                    format_ci(mean_ci(last)),
                    format_ci(mean_ci(np.subtract(last, first))),
                    format_ci(mean_ci(_floats(runs, "success_rate"))),
                    format_ci(mean_ci(_floats(runs, "return_mean")), 1),
                ]
            )
        return markdown_table(header, rows)
    if spec.kind == "reach":
        header = [
            *cols,
            "seeds",
            f"reached {spec.threshold:g} success",
            f"env steps to {spec.threshold:g} (reached runs)",
            "final eval success",
            "best eval success",
            "train chunk length, last 25%",
            "env steps per run",
        ]
        for key, runs in rs.groups().items():
            evals = [rs.curve(r["run"], "eval", "success_rate") for r in runs]
            reach = [first_reach(curve, spec.threshold) for curve in evals]
            hit = [s for s in reach if s is not None]
            best = [max(v for _, v in curve) for curve in evals if curve]
            rows.append(
                [
                    *key,
                    str(len(runs)),
                    f"{len(hit)}/{len(runs)}",
                    format_ci(mean_ci(hit), 0) if hit else "never",
                    format_ci(mean_ci(_floats(runs, "success_rate"))),
                    format_ci(mean_ci(best)),
                    format_ci(mean_ci(_floats(runs, "train_macro_late")), 1),
                    format_ci(mean_ci(_floats(runs, "env_steps")), 0),
                ]
            )
        return markdown_table(*_without_default_columns(spec, header, rows))
    if spec.kind == "transfer":
        return _transfer_tables(rs)
    header = [
        *cols,
        "seeds",
        "final eval success",
        "final eval return",
        "eval success AUC",
        "train-episode success, last 25%",
        "eval chunk length",
        "env steps per run",
        "train wall s per run",
    ]
    with_decoder = spec.name == "paper_beta"
    if with_decoder:
        header += [
            "decoder C per ladder",
            "decoder val KL per ladder",
            "decoder val MSE",
            "decoder val exact length",
        ]
    for key, runs in rs.groups().items():
        aucs = [_auc(rs.curve(r["run"], "eval", "success_rate")) for r in runs]
        rows.append(
            [
                *key,
                str(len(runs)),
                format_ci(mean_ci(_floats(runs, "success_rate"))),
                format_ci(mean_ci(_floats(runs, "return_mean")), 1),
                format_ci(mean_ci(aucs)),
                format_ci(mean_ci(_floats(runs, "train_success_late"))),
                format_ci(mean_ci(_floats(runs, "macro_length_mean")), 1),
                format_ci(mean_ci(_floats(runs, "env_steps")), 0),
                format_ci(mean_ci(_floats(runs, "train_wall_time_s")), 0),
            ]
        )
        if with_decoder:  # one decoder per setting, shared by its seeds
            rows[-1] += [runs[0].get(k) or "?" for k in DECODER_FIELDS]
    return markdown_table(header, rows)


def _budget_tails(groups: Mapping[tuple[str, ...], Any], start: int) -> list[tuple[str, ...]]:
    """The distinct ``key[start:]`` of the groups, shortest budget first: ``(budget,)`` where
    the experiment groups by budget last, ``()`` where it does not.

    Examples:
        >>> _budget_tails({("a", "x", "1000000"): [], ("b", "x", "300000"): []}, 2)
        [('300000',), ('1000000',)]
    """
    return sorted({k[start:] for k in groups}, key=lambda b: _sort_key(b[0]) if b else (0, 0.0, ""))


def _transfer_tables(rs: ResultSet) -> str:
    """Decoder demos (rows) x task (columns), one pair of tables per budget: final eval
    success and training-episode success."""
    groups = rs.groups()
    out = []
    for budget in _budget_tails(groups, 2):
        at = f" at {_budget(budget[0])} per run" if budget else ""
        sub = {k[:2]: v for k, v in groups.items() if k[2:] == budget}
        demos = sorted({k[0] for k in sub})
        tasks = sorted({k[1] for k in sub}, key=lambda t: (t in UP_TASKS, t))
        short = {
            t: t.replace("ContinuousWorld-", "") + (" (up)" if t in UP_TASKS else "") for t in tasks
        }
        for key, title in (
            ("success_rate", "Final eval success"),
            ("train_success_late", "Training-episode success, last 25% of env steps"),
        ):
            rows = []
            for demo in demos:
                cells = []
                for task in tasks:
                    ci = mean_ci(_floats(sub.get((demo, task), []), key))
                    cells.append(f"{format_ci(ci)} (n={ci.n})" if ci.n > 1 else format_ci(ci))
                rows.append([demo.replace("ContinuousWorld-", ""), *cells])
            out.append(
                f"{title}{at} (rows: decoder demos; columns: task, (up) = needs upward "
                "moves):\n\n" + markdown_table(["decoder demos", *[short[t] for t in tasks]], rows)
            )
    return "\n\n".join(out)


def _auc(curve: Sequence[tuple[float, float]]) -> float:
    """Mean of a curve over its evaluations (the normalised area under it)."""
    if not curve:
        return math.nan
    return float(np.mean([v for _, v in curve]))


# -- the paper's findings vs ours -----------------------------------------------------
_WORDS = {"higher": "higher than", "lower": "lower than", "overlap": "not distinguishable from"}


def _stat(runs: Sequence[Mapping[str, str]], key: str = "success_rate") -> str:
    ci = mean_ci(_floats(runs, key))
    return format_ci(ci) if ci.n < 2 else f"{format_ci(ci)} (n={ci.n})"


def verdicts(rs: ResultSet) -> list[str]:
    """Sentences that set our numbers against the paper's finding (agree / disagree /
    inconclusive: the 95% CIs overlap)."""
    groups = rs.groups()
    spec = rs.spec
    out: list[str] = []

    def verdict(direction: str, expected: str) -> str:
        if direction == "overlap":
            return "**inconclusive** (95% CIs overlap)"
        return (
            "**agrees** with the paper"
            if direction == expected
            else ("**disagrees** with the paper")
        )

    if spec.name == "paper_search":  # EASRL against each baseline of its algo and budget
        for algo, budget in sorted(
            {(k[0], k[2]) for k in groups}, key=lambda ab: (ab[0], _sort_key(ab[1]))
        ):
            mine = groups.get((algo, "latent", budget))
            if not mine:
                continue
            at = f"At {_budget(budget)}, EASRL-{algo.upper()}"
            for key, runs in groups.items():
                if (key[0], key[2]) != (algo, budget) or key[1] == "latent":
                    continue
                other = f"{algo}/{key[1]}"
                d = compare(_floats(mine, "success_rate"), _floats(runs, "success_rate"))
                out.append(
                    f"{at} final eval success {_stat(mine)} is {_WORDS[d]} {other} "
                    f"{_stat(runs)}: {verdict(d, 'higher')}."
                )
                k = "train_success_late"
                d = compare(_floats(mine, k), _floats(runs, k))
                out.append(
                    f"{at} training-episode success (last 25%) {_stat(mine, k)} is "
                    f"{_WORDS[d]} {other} {_stat(runs, k)}: {verdict(d, 'higher')}."
                )
    elif spec.name == "paper_beta":
        for task, *budget in sorted(
            {(k[0], *k[2:]) for k in groups},
            key=lambda tb: (tb[0], _sort_key(tb[1]) if len(tb) > 1 else 0),
        ):
            at = f" at {_budget(budget[0])}" if budget else ""
            for metric, what in (
                ("success_rate", "final eval success"),
                ("train_success_late", "training-episode success (last 25%)"),
            ):
                sub = {k[1]: v for k, v in groups.items() if (k[0], *k[2:]) == (task, *budget)}
                means = {b: mean_ci(_floats(v, metric)).mean for b, v in sub.items()}
                means = {b: m for b, m in means.items() if not math.isnan(m)}
                if not means:
                    continue
                best = max(means, key=lambda b: (means[b], b == "0.1"))
                line = f"{task}{at}, {what}: best beta {best} ({means[best]:.2f})"
                ref = sub.get("0.1")
                if len(set(means.values())) == 1:
                    line += "; all betas score the same: **inconclusive**."
                elif best == "0.1":  # best only if it beats the runner-up beyond the CIs
                    runner = max((b for b in means if b != best), key=lambda b: means[b])
                    d = compare(_floats(sub[best], metric), _floats(sub[runner], metric))
                    line += (
                        "; **agrees** with the paper: it is higher than the runner-up, "
                        f"beta={runner} {_stat(sub[runner], metric)}."
                        if d == "higher"
                        else f"; beta={runner} {_stat(sub[runner], metric)} is level with it "
                        "(95% CIs overlap): **inconclusive**."
                    )
                elif ref:
                    d = compare(_floats(sub[best], metric), _floats(ref, metric))
                    line += (
                        f"; beta=0.1 scored {_stat(ref, metric)}, beta={best} "
                        f"{_stat(sub[best], metric)} is {_WORDS[d]} it: "
                        + (
                            "**disagrees** with the paper"
                            if d == "higher"
                            else "**inconclusive** (95% CIs overlap)"
                        )
                        + "."
                    )
                out.append(line)
    elif spec.name == "paper_smdp":
        for budget in _budget_tails(groups, 2):
            on = groups.get(("True", "discounted", *budget))
            at = f"at {_budget(budget[0])}, " if budget else ""
            for off_key, name in (
                (("False", "discounted", *budget), "SMDP off (bootstrap only)"),
                (("False", "sum", *budget), "SMDP off (bootstrap and summed rewards)"),
            ):
                off = groups.get(off_key)
                if not (on and off):
                    continue
                for k, what in (
                    ("success_rate", "final eval success"),
                    ("train_success_late", "training-episode success (last 25%)"),
                ):
                    d = compare(_floats(on, k), _floats(off, k))
                    text = (
                        f"{at}{what}: SMDP on {_stat(on, k)} is {_WORDS[d]} {name} "
                        f"{_stat(off, k)} (the paper has no result to compare with)."
                    )
                    out.append(text[0].upper() + text[1:])
    elif spec.name == "paper_time_penalty":
        changes = {}
        for key, runs in groups.items():
            changes[key] = np.subtract(
                _floats(runs, "train_macro_late"), _floats(runs, "train_macro_early")
            )
            diff = mean_ci(changes[key])
            penalty, arm = _penalty_arm(key)
            if diff.n < 2:
                word, tag = "cannot be judged", "(fewer than 2 seeds)"
            elif diff.high < 0:
                word = "shrinks"
                tag = "**agrees** with the paper" if penalty else "**disagrees** with the paper"
            elif diff.low > 0:
                word = "grows"
                tag = "**disagrees** with the paper" if penalty else "**agrees** with the paper"
            else:
                word = "does not change measurably (95% CI covers 0)"
                tag = "**not confirmed**" if penalty else "**agrees** with the paper"
            at = f" ({_budget(key[2])} per run)" if len(key) > 2 else ""
            out.append(
                f"{arm[0].upper()}{arm[1:]}{at}: the training chunk length {word}: change "
                f"{format_ci(diff)} env steps (n={diff.n}), {tag}."
            )
        for key in changes:
            # the arm without a per-step term, at the same budget
            free = [k for k in changes if not _penalty_arm(k)[0] and k[2:] == key[2:]]
            if free and _penalty_arm(key)[0]:
                d = compare(changes[key], changes[free[0]])
                at = f"At {_budget(key[2])}, b" if len(key) > 2 else "B"
                out.append(
                    f"{at}etween the arms, the change with the {_penalty_arm(key)[1]} is "
                    f"{_WORDS[d]} the change without a per-step penalty"
                    + (" (the arms are not told apart at this n)." if d == "overlap" else ".")
                )
    elif spec.name == "paper_transfer":
        up_demos = sorted({k[0] for k in groups if "DownAndUp" in k[0]})
        down_demos = sorted({k[0] for k in groups if "DownOnly" in k[0]})
        for budget in _budget_tails(groups, 2):
            at = f"At {_budget(budget[0])}, " if budget else ""
            for metric, what in (
                ("success_rate", "final eval success"),
                ("train_success_late", "training-episode success (last 25%)"),
            ):
                for task in sorted({k[1] for k in groups if k[2:] == budget}):
                    with_up = [r for d in up_demos for r in groups.get((d, task, *budget), [])]
                    without = [r for d in down_demos for r in groups.get((d, task, *budget), [])]
                    if not (with_up and without):
                        continue
                    d = compare(_floats(with_up, metric), _floats(without, metric))
                    short = task.replace("ContinuousWorld-", "")
                    if task in UP_TASKS:  # the demos' patterns should matter here
                        tag = verdict(d, "higher")
                    else:
                        tag = (
                            "consistent with the paper (no upward moves needed)"
                            if d == "overlap"
                            else "the decoders differ although the task needs no upward moves"
                        )
                    text = (
                        f"{at}{short} task, {what}: decoders whose demos hold upward moves "
                        f"{_stat(with_up, metric)} are {_WORDS[d]} decoders whose demos do "
                        f"not {_stat(without, metric)} (runs pooled over "
                        f"{len(up_demos)} and {len(down_demos)} demo sets): {tag}."
                    )
                    out.append(text[0].upper() + text[1:])
    elif spec.name == "paper_fetch":
        # group keys: (task, action space, budget, decoder units, decoder epochs, *critic
        # ablation); each EASRL setting is compared with default SAC+HER at equal budget
        settings = {k[3:] for k in groups if k[1] == "latent"}
        for key in sorted(
            (k for k in groups if k[1] == "latent"),
            key=lambda k: (k[0], _sort_key(k[2]), k[3], _sort_key(k[4]), k[5:]),
        ):
            task, _, budget = key[:3]
            mine = groups[key]
            base = groups.get((task, "primitive", budget, "-", "-", *_FETCH_DEFAULT_CRITIC))
            at = f" at {_budget(budget)}" if budget else ""
            name = f"EASRL-SAC ({_fetch_setting(key)})" if len(settings) > 1 else "EASRL-SAC"
            if base:
                d = compare(_floats(mine, "success_rate"), _floats(base, "success_rate"))
                out.append(
                    f"{task}{at}: {name} final success {_stat(mine)} is "
                    f"{_WORDS[d]} SAC+HER {_stat(base)}: {verdict(d, 'higher')}."
                )
                speed = [
                    [
                        first_reach(rs.curve(r["run"], "eval", "success_rate"), spec.threshold)
                        for r in runs
                    ]
                    for runs in (mine, base)
                ]
                if all(s is not None for arm in speed for s in arm):  # both always reach it
                    d = compare(*speed)
                    out.append(
                        f"{task}{at}: env steps to {spec.threshold:g} success, {name} "
                        f"{format_ci(mean_ci(speed[0]), 0)} are {_WORDS[d]} SAC+HER "
                        f"{format_ci(mean_ci(speed[1]), 0)}: {verdict(d, 'lower')}."
                    )
        out += _fetch_goal(rs, groups)
    return out


FETCH_GOAL = ("FetchPickAndPlace", 0.8, 200_000)
"""The project's headline goal: EASRL-SAC reaches this success on this task within this
many env steps (issue 6)."""

_FETCH_DEFAULT_CRITIC = ("False", "default")
"""``(algo.clip_targets, algo.q_init)`` of the preset: the critic ablation's off values."""


def _fetch_setting(key: tuple[str, ...]) -> str:
    """An EASRL Fetch row's decoder and, where it is not the preset's, its critic.

    Examples:
        >>> _fetch_setting(("FetchReach", "latent", "4000", "[12, 8, 4]", "1000", "True", "-20.0"))
        'decoder [12, 8, 4] x 1000 epochs, TD targets clipped, critic init -20.0'
    """
    units, epochs, clip, q_init = key[3:7]
    parts = [f"decoder {units} x {epochs} epochs"]
    if clip != _FETCH_DEFAULT_CRITIC[0]:
        parts.append("TD targets clipped")
    if q_init != _FETCH_DEFAULT_CRITIC[1]:
        parts.append(f"critic init {q_init}")
    return ", ".join(parts)


def _fetch_goal(rs: ResultSet, groups: Mapping[tuple[str, ...], list[dict[str, str]]]) -> list[str]:
    """Whether EASRL-SAC met :data:`FETCH_GOAL` in the runs that had the full budget, per
    setting (group keys: task, action space, budget, decoder units, decoder epochs, critic
    ablation)."""
    task, threshold, budget = FETCH_GOAL
    by_setting: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for key, runs in groups.items():
        if key[:2] == (task, "latent") and float(key[2] or 0) >= budget:
            by_setting.setdefault(key, []).extend(runs)
    out = []
    for key, full in sorted(by_setting.items(), key=lambda kv: (kv[0][3], _sort_key(kv[0][4]))):
        reached = [first_reach(rs.curve(r["run"], "eval", "success_rate"), threshold) for r in full]
        hit = [s for s in reached if s is not None and s <= budget]
        best = max(
            max((v for _, v in rs.curve(r["run"], "eval", "success_rate")), default=0.0)
            for r in full
        )
        status = (
            f"**met** in {len(hit)} of {len(full)} runs"
            if hit
            else f"**not met** in any of {len(full)} run(s) (best eval success {best:.2f})"
        )
        out.append(
            f"Goal (EASRL-SAC reaches {threshold:g} eval success on {task} within "
            f"{budget:,} env steps), {_fetch_setting(key)}: {status}."
        )
    return out


# -- plots ----------------------------------------------------------------------------
def _mean_curve(curves: Sequence[Sequence[tuple[float, float]]], points: int = 25):
    curves = [c for c in curves if len(c) >= 1]
    if not curves:
        return None
    lo = max(c[0][0] for c in curves)
    hi = min(c[-1][0] for c in curves)
    if hi <= lo:
        grid = np.array([hi])
    else:
        grid = np.linspace(lo, hi, points)
    ys = np.stack([np.interp(grid, [p[0] for p in c], [p[1] for p in c]) for c in curves])
    mean = ys.mean(0)
    if len(curves) > 1:
        from scipy import stats

        half = stats.t.ppf(0.975, len(curves) - 1) * ys.std(0, ddof=1) / math.sqrt(len(curves))
    else:
        half = np.zeros_like(mean)
    return grid, mean, half


def _steps_label(x: float, _pos: Any = None) -> str:
    """``1.5M``, ``250k``, ``800`` (tick labels for env steps)."""
    if abs(x) >= 1e6:
        return f"{x / 1e6:g}M"
    return f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


def _longest_budget_groups(
    spec: ExperimentSpec, groups: Mapping[tuple[str, ...], list[dict[str, str]]]
) -> dict[tuple[str, ...], list[dict[str, str]]]:
    """The groups to plot: of a setting run at several budgets, only its longest runs.

    A shorter run's curve is, in expectation, the start of the longer one's, so drawing
    both only doubles the lines; the tables keep every budget.
    """
    if "total_env_steps" not in spec.group_by:
        return dict(groups)
    at = spec.group_by.index("total_env_steps")

    def setting(key: tuple[str, ...]) -> tuple[str, ...]:
        return key[:at] + key[at + 1 :]

    longest: dict[tuple[str, ...], float] = {}
    for key in groups:
        budget = _sort_key(key[at])[1]
        longest[setting(key)] = max(longest.get(setting(key), budget), budget)
    return {k: v for k, v in groups.items() if _sort_key(k[at])[1] == longest[setting(k)]}


def plot_experiment(rs: ResultSet, path: str | os.PathLike) -> Path | None:
    """Curves of an experiment, mean and 95% CI band over seeds, against env steps."""
    spec = rs.spec
    if spec.kind == "macro_length":
        panels = [
            ("train", "macro_length", "train chunk length (env steps)"),
            ("eval", "success_rate", "eval success rate"),
        ]
    else:
        panels = [
            ("eval", "success_rate", "eval success rate"),
            ("train", "success_rate", "train-episode success rate"),
            ("eval", "return_mean", "eval return"),
        ]
    groups = _longest_budget_groups(spec, rs.groups())
    if not groups:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    labels = {key: f"{_label(spec, key)} (n={len(runs)})" for key, runs in groups.items()}
    # many settings: one legend under the panels, as many columns as fit the figure's
    # width (about 150 characters at this size), and the figure grows by its rows
    shared_legend = len(groups) > 4
    ncol = max(1, min(4, len(labels), 150 // max(len(t) for t in labels.values())))
    legend_h = 0.17 * math.ceil(len(labels) / ncol) + 0.15 if shared_legend else 0.0
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4 + legend_h))
    drawn = False
    palette = plt.get_cmap("tab10" if len(groups) <= 10 else "tab20").colors
    for gi, (key, runs) in enumerate(groups.items()):
        color = palette[gi % len(palette)]  # no two settings share a colour up to 20
        for ax, (source, metric, ylabel) in zip(axes, panels):
            res = _mean_curve([rs.curve(r["run"], source, metric) for r in runs])
            if res is None:
                continue
            grid, mean, half = res
            ax.plot(grid, mean, color=color, label=labels[key])
            ax.fill_between(grid, mean - half, mean + half, color=color, alpha=0.15)
            ax.set_ylabel(ylabel)
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    for ax, (_, metric, _) in zip(axes, panels):
        ax.set_xlabel("env steps (primitive)")
        ax.xaxis.set_major_formatter(FuncFormatter(_steps_label))
        ax.grid(alpha=0.3)
        if metric == "success_rate":
            ax.set_ylim(-0.05, 1.05)
    dropped = len(groups) < len(rs.groups())
    fig.suptitle(
        spec.title + (" (each setting at its longest budget)" if dropped else ""), fontsize=9
    )
    if shared_legend:
        handles, drawn_labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, drawn_labels, loc="lower center", ncol=ncol, fontsize=7)
        fig.tight_layout(rect=(0, legend_h / (3.4 + legend_h), 1, 1))
    else:
        axes[0].legend(fontsize=7)
        fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=70)
    plt.close(fig)
    return path


# -- markdown -------------------------------------------------------------------------
HEADER = """# Results

Generated by `python paper/scripts/report.py render` from the small result files under
`results/` (final metrics per run, evaluation and training curves; no checkpoints).
Do not edit by hand: rerun an experiment's command, `python paper/scripts/report.py collect
<experiment> <sweep folder>`, then `python paper/scripts/report.py render`.

Tables give the mean ± the half width of the 95% confidence interval over seeds
(t-distribution, n - 1 degrees of freedom). "Final" is the last evaluation at the end of
the run (deterministic policy, seeded episodes). Env steps are primitive steps, whatever
one policy step executes. The paper ran 10 seeds per experiment
({seeds}); where we ran fewer, the table says how many and which.
"""


def _section(rs: ResultSet | None, spec: ExperimentSpec, docs_dir: Path, link_prefix: str) -> str:
    lines = [f"## {spec.title}", "", f"*Paper's finding:* {spec.finding}", ""]
    if spec.setup:
        lines += [f"*Setup:* {spec.setup}", ""]
    preset = f"conf/experiment/{spec.name}.yaml"
    if rs is None or not rs.ok_runs():
        lines += [
            "**Not run yet.** Command (the paper's 10 seeds, the preset's full budget):",
            "",
            "```bash",
            spec.command,
            "```",
            "",
            f"then `python paper/scripts/report.py collect {spec.name} multirun/<date>` and "
            f"`python paper/scripts/report.py render`. Preset: `{preset}`.",
            "",
        ]
        if spec.cost:
            lines += [f"*Why not yet:* {spec.cost}", ""]
        if rs is not None and rs.runs:
            lines += [
                f"({len(rs.runs)} run(s) were collected but none finished: "
                f"{rs.runs[0].get('error', '')[:160]})",
                "",
            ]
        return "\n".join(lines)
    meta = rs.meta
    seeds = meta.get("seeds") or []
    paper = set(PAPER_SEEDS)
    which = "the paper's" if seeds and set(seeds) <= paper else "not the paper's"
    budgets = ", ".join(f"{b:,}" for b in meta.get("total_env_steps", [])) or "?"
    lines += [
        "Produced by:",
        "",
        "```bash",
        *(meta.get("commands") or ["(command not recorded)"]),
        "```",
        "",
        f"- seeds: {len(seeds)} ({which}: {', '.join(map(str, seeds))})"
        + ("" if len(seeds) >= 10 else f"; the paper used 10, full command: `{spec.command}`"),
        f"- budget: {budgets} env steps per run"
        + ("" if not meta.get("note") else f"; {meta['note']}"),
        f"- runs: {meta.get('n_runs', len(rs.runs))} ({meta.get('n_failed', 0)} failed)"
        + (
            f", {meta['wall_time_s_sum'] / 60:.0f} min of run wall time in all"
            if meta.get("wall_time_s_sum")
            else ""
        ),
        f"- hardware: {meta.get('hardware', '?')}",
        *(
            [
                (
                    "- settings (values across the runs): "
                    + "; ".join(f"`{k}` {v}" for k, v in meta["settings"].items())
                )
            ]
            if meta.get("settings")
            else []
        ),
        *(
            [
                "- decoders (artifacts/decoders/, rebuilt by the command if absent): "
                + ", ".join(f"`{d}`" for d in meta["decoders"])
            ]
            if meta.get("decoders")
            else []
        ),
        f"- collected: {meta.get('collected_utc', '?')}",
        "",
        experiment_table(rs),
        "",
    ]
    found = verdicts(rs)
    if found:
        lines += ["*Ours vs the paper:*", "", *[f"- {v}" for v in found], ""]
    png = plot_experiment(rs, docs_dir / f"results_{spec.name}.png")
    if png is not None:
        lines += [f"![{spec.title}]({link_prefix}{png.name})", ""]
    if rs.ceiling:
        lines += [_ceiling_section(rs.ceiling), ""]
    if rs.probes:
        lines += [format_probes(rs.probes), ""]
    failed = [r for r in rs.runs if r["status"] != "ok"]
    if failed:
        lines += [
            "Failed runs: "
            + "; ".join(
                f"seed {r['seed']} {' / '.join(r[k] for k in spec.group_by)}: {r['error'][:120]}"
                for r in failed[:5]
            ),
            "",
        ]
    return "\n".join(lines)


def _ceiling_summary(
    entries: Sequence[Mapping[str, Any]], task: str = "FetchPickAndPlace-v4"
) -> str:
    """One row per decoder: its x-channel range and its success on ``task`` per
    (plan end, execution) measured through the decoder."""
    cols: list[tuple[str, str]] = []
    for e in entries:
        for r in e["rows"]:
            col = (r["chunk"], r["through"])
            if r["env"] == task and r["through"] != "raw" and col not in cols:
                cols.append(col)
    cols.sort(key=lambda c: (c[1] != "encoded", c[0] != "phase", _sort_key(c[0])))
    rows = []
    for e in entries:
        found = {(r["chunk"], r["through"]): r for r in e["rows"] if r["env"] == task}
        lo, hi = e["action_range"]["low"][0], e["action_range"]["high"][0]
        rows.append(
            [
                f"{e['units']} x {e.get('epochs') or '?'}",
                f"{lo:+.2f}..{hi:+.2f}",
                *[f"{found[c]['success']:.2f}" if c in found else "-" for c in cols],
            ]
        )
    short = task.removesuffix("-v4")
    return markdown_table(
        [
            "decoder (units x epochs)",
            "x channel range",
            *[f"{short}: {c[1]}, plans end at {c[0]}" for c in cols],
        ],
        rows,
    )


def format_ceiling(rows: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of :func:`paper.probes.ceiling.decoder_ceiling` rows.

    Examples:
        >>> print(format_ceiling([dict(env="FetchReach-v4", chunk="5", through="raw",
        ...                            success=1.0, ci_low=0.84, ci_high=1.0, macro_length=5)]))
        | task | plan ends | executed as | success (95% CI) | mean chunk length | action MSE |
        |---|---|---|---|---|---|
        | FetchReach | 5 | raw | 1.00 (0.84-1.00) | 5.0 | - |
    """
    return markdown_table(
        ["task", "plan ends", "executed as", "success (95% CI)", "mean chunk length", "action MSE"],
        [
            [
                r["env"].removesuffix("-v4"),
                r["chunk"],
                r["through"],
                f"{r['success']:.2f} ({r['ci_low']:.2f}-{r['ci_high']:.2f})",
                f"{r['macro_length']:.1f}",
                f"{r['mse']:.4f}" if "mse" in r else "-",
            ]
            for r in rows
        ],
    )


def _ceiling_section(entries: Sequence[Mapping[str, Any]]) -> str:
    """The decoder-ceiling diagnostic (``paper/scripts/decoder_ceiling.py``) as Markdown."""
    lines = [
        "**Decoder ceiling** (no RL): the scripted expert plans each macro action in a copy "
        "of the simulator; the plan is executed as is (*raw*), through its encoded latent "
        "(*encoded*), or, with `--through fitted`, through the latent in the policy's box "
        "that best reproduces it (*fitted*, found by gradient descent: the best any latent "
        "policy could do with these plans). Plans end at the expert's phase change "
        "(*phase*) or after a fixed number of steps; the decoder picks the executed length. "
        "Success is the eval rule, over the same reset seeds in every row; 95% Wilson "
        "intervals.",
        "",
    ]
    lines += [_ceiling_summary(entries), ""]
    for e in entries:
        r = e["action_range"]
        chans = ", ".join(f"[{lo:+.2f}, {hi:+.2f}]" for lo, hi in zip(r["low"], r["high"]))
        short = (
            f", mean {r['length_mean']:.1f}, {r['length_short']:.0%} of latents decode to 1-2 steps"
            if "length_mean" in r
            else ""
        )
        lines += [
            f"Decoder `{e['decoder']}` (latent units {e['units']}, "
            f"{e.get('epochs') or '?'} epochs); commandable actions per channel (1st-99th "
            f"percentile over uniform latents, env bounds [-1, 1]): {chans}; lengths "
            f"{r['length_low']:.0f}-{r['length_high']:.0f}{short}. Produced by "
            + " and ".join(f"`{c}`" for c in e["commands"])
            + f" ({e.get('wall_time_s', 0) / 60:.0f} min, {e.get('hardware', '?')}):",
            "",
            format_ceiling(e["rows"]),
            "",
        ]
    return "\n".join(lines).rstrip()


GAPS = (
    "Budgets: the runs here are reduced (fewer seeds, fewer env steps than the presets' "
    "full commands); each table says which. The paper's budgets are not given in METHOD.md.",
    "PPO learning rate: `algo.lr` 3e-4 (conf/algo/ppo.yaml) where the paper used 1e-4 "
    "(its search over 1e-2..1e-5 with primitive actions); `algo.lr=1e-4` on the command "
    "line gives the paper's value.",
    "FAVAE fit: `decoder.model.epochs` 150 for experiments 1-5 (conf/config.yaml; probe "
    "fit for C: `probe_epochs` 300) and 1000 for experiment 6 since session 5 "
    "(conf/experiment/paper_fetch.yaml, with the paper's RobotHand size [12, 8, 4]: at "
    "[4, 2, 1] x 150 the Fetch decoder was underfit, see its decoder ceiling), where the "
    "paper trained 10000 epochs, batch 128.",
    "Environments: ContinuousWorld is our re-implementation from the paper's description; "
    "WallGap (must move away from the goal, through a gap, and back) is our search-heavy "
    "task. RobotHand is not public: Fetch takes its place (experiment 6).",
    "Time penalty (experiment 4): the paper's per-step term is RobotHand's -|b - g|; our "
    "`env.sparse=false` arm is its ContinuousWorld form (-|p - g|). The constant penalty "
    "(`env.time_penalty`, ContinuousWorld only) is our addition; the paper gives no value, "
    "we ran c = 1 (the distance term's order of magnitude: the worlds are 2 x 2).",
    "SMDP off (experiment 5): `action_space.smdp=false` changes only the bootstrap (constant "
    "gamma per policy step); the reward inside a chunk stays `sum_j gamma**j r_j` "
    "(`reward_mode=discounted`). The fully non-SMDP arm also sets "
    "`action_space.reward_mode=sum`; it is a separate sweep (the basic sweeper cannot tie "
    "two keys): `python scripts/train.py -m experiment=paper_smdp action_space.smdp=false "
    "action_space.reward_mode=sum`.",
    "Batched worlds: ContinuousWorld runs `env.num_envs` worlds per collector (8, or 32 "
    "for experiment 1, where primitive-action runs are bound by the per-step framework "
    "cost); the paper's setting is not given.",
    "Fetch critic (experiment 6): EASRL-SAC's critics score a latent by its decoded macro "
    "action (summed actions and length, `algo.critic_input=macro`, the default on "
    "position-controlled Fetch) and learn from pieces of executed macro actions too "
    "(`algo.sub_macro_samples=8`); the paper does not describe its critic. "
    "`algo.critic_input=latent` gives a critic that reads `z` only.",
    '"Final eval success" uses the policy\'s deterministic action (its mean latent); '
    '"train-episode success" counts the stochastic policy\'s training episodes that '
    "reached the goal (the search itself).",
)
"""Differences between the paper's setup and ours, listed at the end of docs/results.md."""

README_SECTION = """## Results

Reproduced experiments of the paper, each one command (a Hydra multirun over an
`experiment/` preset); full tables, curves, seeds and hardware in
[docs/results.md](docs/results.md), regenerated by `python paper/scripts/report.py render`.
"""


def render(
    results_dir: str | os.PathLike = "paper/results", docs_dir: str | os.PathLike = "docs"
) -> Path:
    """Write ``docs/results.md``, ``docs/results_<experiment>.png`` and
    ``docs/results_readme_section.md`` from the result files under ``results_dir``."""
    docs = Path(docs_dir)
    docs.mkdir(parents=True, exist_ok=True)
    results = load_results(results_dir)
    parts = [HEADER.format(seeds=", ".join(map(str, PAPER_SEEDS)))]
    done = [n for n in EXPERIMENTS if n in results and results[n].ok_runs()]
    todo = [n for n in EXPERIMENTS if n not in done]
    parts.append(
        "Status: "
        + (f"run: {', '.join(done)}" if done else "nothing run yet")
        + (f"; not run yet: {', '.join(todo)}." if todo else ".")
        + "\n"
    )
    if done:
        n_seeds = sorted({len(runs) for n in done for runs in results[n].groups().values()})
        seeds = _seed_range(*(results[n] for n in done))
        budgets = sorted({b for n in done for b in results[n].meta.get("total_env_steps", [])})
        hardware = sorted({results[n].meta.get("hardware", "?") for n in done})
        reduced = max(n_seeds) < len(PAPER_SEEDS)
        parts.append(
            ("**These are reduced runs**: " if reduced else "Runs: ")
            + f"{seeds} of the paper's {len(PAPER_SEEDS)} seeds per compared setting, "
            + f"{' / '.join(f'{b:,}' for b in budgets)} env steps per run, on "
            + "; ".join(hardware)
            + ". Small budgets favour whatever learns fastest; read "
            "the tables as what these budgets show, not as the paper's full-budget numbers.\n"
        )
    parts.append(_summary(results) + "\n")
    for name, spec in EXPERIMENTS.items():
        parts.append(_section(results.get(name), spec, docs, link_prefix=""))
    parts.append(
        "## Where our setup differs from the paper's\n\n" + "\n".join(f"- {g}" for g in GAPS) + "\n"
    )
    path = docs / "results.md"
    path.write_text("\n".join(parts).rstrip() + "\n")
    (docs / "results_readme_section.md").write_text(_readme_section(results, done))
    return path


def _seed_range(*result_sets: ResultSet) -> str:
    """Seeds per compared setting: ``"5"``, or ``"3-5"`` where settings got different counts."""
    counts = sorted({len(runs) for rs in result_sets for runs in rs.groups().values()})
    if not counts:
        return "0"
    return str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"


def _summary(results: Mapping[str, ResultSet]) -> str:
    """One row per experiment: seeds, budget, and how our comparisons came out."""
    rows = []
    for name, spec in EXPERIMENTS.items():
        rs = results.get(name)
        if rs is None or not rs.ok_runs():
            rows.append([spec.title, "not run yet", "–", "–", "–"])
            continue
        found = verdicts(rs)
        tally = {
            w: sum(f"**{w}" in v.lower() for v in found)
            for w in ("agrees", "disagrees", "inconclusive", "not confirmed")
        }
        verdict = (
            ", ".join(f"{w}: {n}" for w, n in tally.items() if n)
            or "no paper result to test (see section)"
        )
        budgets = ", ".join(f"{b:,}" for b in rs.meta.get("total_env_steps", []))
        rows.append([spec.title, str(len(rs.ok_runs())), _seed_range(rs), budgets, verdict])
    return "## Summary\n\n" + markdown_table(
        [
            "experiment",
            "finished runs",
            "seeds per setting",
            "env steps per run",
            "comparisons with the paper's finding",
        ],
        rows,
    )


def _readme_section(results: Mapping[str, ResultSet], done: Sequence[str]) -> str:
    lines = [README_SECTION]
    head = next((n for n in ("paper_search", "paper_smdp", *done) if n in done), None)
    if head is None:
        lines.append("No experiment has been run yet; the commands are in docs/results.md.\n")
        return "\n".join(lines)
    rs = results[head]
    meta = rs.meta
    seeds = meta.get("seeds") or []
    budgets = ", ".join(f"{b:,}" for b in meta.get("total_env_steps", []))
    lines += [
        f"**{rs.spec.title}** ({len(seeds)} seeds, {budgets} env steps per run"
        + (f"; {meta['note']}" if meta.get("note") else "")
        + f"; {meta.get('hardware')})"
        + ":",
        "",
        experiment_table(rs),
        "",
        f"![{rs.spec.title}](docs/results_{head}.png)",
        "",
    ]
    found = verdicts(rs)
    if found:
        lines += [*[f"- {v}" for v in found], ""]
    lines.append("Command: `" + "`, `".join(meta.get("commands") or [rs.spec.command]) + "`.\n")
    lines.append(
        "All experiments (details, the commands of those not run yet, and where our "
        "setup differs from the paper's: [docs/results.md](docs/results.md)):\n"
    )
    lines.append(_summary(results).split("\n\n", 1)[1] + "\n")
    return "\n".join(lines)
