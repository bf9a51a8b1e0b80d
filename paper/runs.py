"""Training run folders -> the small result files of an experiment, and those files read back.

:func:`collect_runs` reads the run folders a sweep wrote (each holds the ``metrics.json``,
``.hydra/`` and ``logs/<exp>/scalars/**.csv`` that :mod:`easrl.train.trainer` writes) and saves
``<results>/<experiment>/{runs.csv, curves.csv, meta.json}`` (final metrics per run; evaluation
and training curves; the command, seeds, budget and hardware). :func:`load_result_set` reads
such a folder back as a :class:`ResultSet`, whose runs are grouped by the experiment's compared
settings. Nothing here knows the paper's experiments: the caller names the group keys.

Examples:
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "demo"
    >>> out.mkdir()
    >>> row = dict(run="0", seed="7", status="ok")
    >>> write_csv(out / "runs.csv", ["run", "seed", "status"], [row])
    >>> rs = load_result_set(out, group_by=("seed",))
    >>> list(rs.groups())
    [('7',)]
"""

from __future__ import annotations

import csv
import json
import os
import platform
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from easrl.config import flat_algo_keys, upgrade_config
from easrl.train.metrics import read_metrics
from easrl.train.scalar_logs import read_scalar_log
from paper.arms import ARM_COLUMN, arm_name, legacy_arm
from paper.stats import early_late

EVAL_METRICS = ("success_rate", "return_mean", "macro_length_mean")
"""Evaluation curves kept in ``curves.csv`` (``eval/<name>`` in ``metrics.json``'s history)."""

TRAIN_METRICS = ("success_rate", "macro_length", "episode_reward")
WEIGHTED = ("success_rate", "episode_reward")
"""Training metrics of a batch's finished episodes: binned weighted by ``train/episodes``
(logged since the WallGap probes, docs/wallgap.md; older runs are binned unweighted)."""
"""Training curves kept in ``curves.csv`` (``train/<name>`` in the run's CSV logs)."""

TRAIN_CURVE_POINTS = 40  # training curves are binned to at most this many points per run

GROUP_DEFAULTS = {
    "env.time_penalty": 0.0,
    "level": "-",
    "algo.frames_per_batch": 512,
    "algo.prior": "none",
    "algo.kl_space": "box",
    "algo.utd_basis": "env_steps",
    "algo.utd_ratio": 1.0,
    "algo.actor_every": 1,
    "algo.prior_init_steps": 0,
    "algo.kl_in_target": True,
    "action_space.min_macro_length": 1,
    "algo.demo_fraction": 0.0,
    "algo.bc_weight": 0.0,
    "algo.bc_target": "window",
    "decoder.model.epochs": 150,
    "decoder.model.units": [4, 2, 1],
    "algo.clip_targets": False,
    "algo.q_init": "default",
    "algo.reward_scale": 1.0,
    "algo.gamma": 0.99,
    "algo.prior_coef": 0.01,
}
"""Values of group keys for runs made before the key existed (their behaviour then), and
for keys set to ``None`` (``algo.q_init``: PyTorch's initialisation)."""

NOT_APPLICABLE = {
    "decoder.model.epochs": ("action_space.name", "primitive"),
    "decoder.model.units": ("action_space.name", "primitive"),
    "action_space.min_macro_length": ("action_space.name", "primitive"),
    "algo.reward_scale": ("algo.name", "sac"),
    "algo.prior_coef": ("algo.prior", "none"),
}
"""Group keys that mean nothing for some runs: ``key: (other key, value)`` gives ``"-"``
for runs whose ``other key`` has that value (primitive-action runs use no decoder and
execute no macro actions)."""

COLUMN_SOURCES = {"level": "env.level"}
"""Group columns named apart from the config key they read (``level``: a difficulty
ladder's rung, ``env.level`` in the run's config)."""

ROW_FALLBACKS = {"total_env_steps": "total_env_steps_cfg"}
"""Where a ``runs.csv`` row written before a group key existed keeps that key's value."""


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
    composed: dict[str, Any] = field(default_factory=dict)
    """The config as Hydra composed it (``.hydra/config.yaml``, interpolations unresolved);
    empty where the folder has none: :attr:`config` stands in (see :func:`run_arm`)."""

    def __post_init__(self) -> None:
        # runs written before the algo groups: today's layout and override spellings
        self.config = upgrade_config(self.config)
        self.composed = upgrade_config(self.composed) if self.composed else {}
        algo = str(self.value("algo.name", "sac"))
        self.overrides = [upgrade_override(o, algo) for o in self.overrides]

    def value(self, dotted: str, default: Any = None) -> Any:
        """A config entry by dotted key (``"decoder.model.beta"``); a result column named by
        an algorithm's old flat key reads its group (``"algo.prior"`` is
        ``algo.prior.kind``, :func:`config_key`)."""
        node: Any = self.config
        dotted = config_key(dotted, str((self.config.get("algo") or {}).get("name", "sac")))
        for part in dotted.split("."):
            if not isinstance(node, Mapping) or part not in node:
                return default
            node = node[part]
        return node

    @property
    def seed(self) -> int | None:
        seed = self.metrics.get("seed", self.value("seed"))
        return None if seed is None else int(seed)


def config_key(column: str, algo: str) -> str:
    """The config path a result column reads: results keep the algorithm's old flat key
    names as column names (``algo.demo_fraction``), the config has them in groups.

    Examples:
        >>> config_key("algo.demo_fraction", "sac"), config_key("algo.prior", "ppo")
        ('algo.demos.fraction', 'algo.prior.kind')
        >>> config_key("algo.gamma", "sac")
        'algo.gamma'
    """
    head, _, key = column.partition(".")
    moved = flat_algo_keys(algo).get(key) if head == "algo" else None
    return f"algo.{moved[0]}.{moved[1]}" if moved else column


def upgrade_override(override: str, algo: str) -> str:
    """A command-line override of a run made before the algorithm groups, spelled as today.

    Examples:
        >>> upgrade_override("algo.prior=learned", "sac"), upgrade_override("seed=1", "sac")
        ('algo.prior.kind=learned', 'seed=1')
    """
    plus = override[: len(override) - len(override.lstrip("+"))]
    key, eq, value = override.lstrip("+").partition("=")
    return f"{plus}{config_key(key, algo)}{eq}{value}" if eq else override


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
    metrics = read_metrics(path)
    config = metrics.get("config") or {}
    hydra_dir = run_dir / ".hydra"
    composed = {}
    if (hydra_dir / "config.yaml").is_file():
        composed = _read_yaml(hydra_dir / "config.yaml") or {}
    if not config:
        config = composed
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
        composed=composed,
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


def _runs_under(runs: Sequence[Run], root: str | os.PathLike) -> list[Run]:
    """The runs whose folder is ``root`` or lies under it."""
    root = Path(root).resolve()
    return [
        r for r in runs if root == Path(r.path).resolve() or root in Path(r.path).resolve().parents
    ]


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


def _sets(overrides: Sequence[str], key: str) -> bool:
    """Whether one of ``overrides`` sets ``key`` (``key=``, ``+key=`` or ``++key=``)."""
    return any(o.lstrip("+").split("=", 1)[0] == key for o in overrides)


def _override_text(value: Any) -> str:
    """A config value as Hydra's command line writes it (``true``, ``null``, ``0.5``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return "null" if value is None else str(value)


def pinned_overrides(
    runs: Sequence[Run], overrides: Sequence[str], pin: Sequence[str]
) -> list[str]:
    """``key=value`` for each key of ``pin`` that ``overrides`` leave to the preset, with
    the value ``runs`` ran with (:data:`GROUP_DEFAULTS` for runs made before the key
    existed); a key the runs disagree on (swept by the preset itself) is left out.

    Examples:
        >>> runs = [Run(path="r", status="ok", config={"algo": {"demo_fraction": 0.5}})]
        >>> pinned_overrides(runs, ["seed=1"], ("algo.demo_fraction", "algo.bc_weight"))
        ['algo.demos.fraction=0.5', 'algo.demos.bc_weight=0.0']
    """
    out = []
    for key in pin:
        algos = {str(r.value("algo.name", "sac")) for r in runs} or {"sac"}
        path = config_key(key, algos.pop()) if len(algos) == 1 else key
        if _sets(overrides, key) or _sets(overrides, path):
            continue
        values = {_override_text(r.value(key, GROUP_DEFAULTS.get(key))) for r in runs}
        if len(values) == 1:
            out.append(f"{path}={values.pop()}")
    return out


def run_command(run: Run, pin: Sequence[str] = ()) -> str:
    """The command line of a single run: its overrides, plus its own value of each key of
    ``pin`` they leave to the preset, so the command reproduces the run after the
    preset's default changes.

    Examples:
        >>> run = Run(path="r", status="ok", config={"algo": {"bc_weight": 1.0}},
        ...           overrides=["experiment=fetch_pick_and_place_prior", "seed=1"])
        >>> run_command(run, pin=("algo.demo_fraction", "algo.bc_weight")).split()[3:]
        ['seed=1', 'algo.demos.fraction=0.0', 'algo.demos.bc_weight=1.0']
    """
    overrides = [o for o in run.overrides if not _sets([o], "artifacts_dir")]  # where, not what
    return " ".join(
        ["python scripts/train.py", *overrides, *pinned_overrides([run], run.overrides, pin)]
    )


def sweep_command(
    sweep_dir: str | os.PathLike, runs: Sequence[Run] = (), pin: Sequence[str] = ()
) -> str | None:
    """The command line of a Hydra multirun, from its ``multirun.yaml`` (``None`` if absent),
    plus the value its ``runs`` share of each key of ``pin`` it leaves to the preset (see
    :func:`pinned_overrides`)."""
    path = Path(sweep_dir) / "multirun.yaml"
    if not path.is_file():
        return None
    cfg = _read_yaml(path) or {}
    task = [str(t) for t in ((cfg.get("hydra") or {}).get("overrides") or {}).get("task") or []]
    algos = {str(r.value("algo.name", "sac")) for r in runs} or {"sac"}
    if len(algos) == 1:  # a sweep made before the algo groups: today's spellings
        algo = algos.pop()
        task = [upgrade_override(t, algo) for t in task]
    pins = pinned_overrides(runs, task, pin) if runs else []
    return " ".join(["python scripts/train.py -m", *task, *pins])


# -- result files ---------------------------------------------------------------------
def _relative(path: str | os.PathLike) -> str:
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def _fmt_value(value: Any) -> str:
    return "" if value is None else str(value)


def _bin_curve(
    points: Sequence[tuple[float, float]],
    n_bins: int,
    weights: Mapping[float, float] | None = None,
) -> list[tuple[float, float]]:
    """At most ``n_bins`` points: the mean step and value of consecutive groups of points.

    With ``weights`` (``{step: weight}``, e.g. the episodes each batch's success rate
    covers) a group's value is the weighted mean, and a run's points are binned by weight
    even when there are few of them: a batch that saw 2 episodes does not count as much as
    one that saw 32.

    Examples:
        >>> _bin_curve([(1, 1.0), (2, 0.0)], 1, {1: 1.0, 2: 3.0})
        [(1.5, 0.25)]
    """
    if weights is not None and all(step in weights for step, _ in points):
        arr = np.asarray(points, dtype=float)
        w = np.array([weights[step] for step, _ in points], dtype=float)
        groups = np.array_split(np.arange(len(arr)), min(n_bins, len(arr)))
        return [
            (float(arr[g, 0].mean()), float((arr[g, 1] * w[g]).sum() / w[g].sum()))
            for g in groups
            if len(g) and w[g].sum() > 0
        ]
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


def collect_runs(
    name: str,
    group_by: Sequence[str],
    run_roots: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike = "paper/results",
    command: str | Sequence[str] | None = None,
    note: str = "",
    hardware: str | None = None,
    where: Mapping[str, str] | None = None,
    append: bool = False,
    pin: Sequence[str] = (),
) -> Path:
    """Save the small result files of experiment ``name`` from its run folders.

    Writes ``<out_dir>/<name>/runs.csv`` (one row per run: group keys, seed, status, final
    metrics), ``curves.csv`` (``run, source, metric, env_steps, value``: every evaluation,
    and the training curves binned to :data:`TRAIN_CURVE_POINTS` points) and ``meta.json``
    (command, seeds, budget, hardware, note). Replaces any earlier files of ``name``,
    unless ``append``: then the new runs are added to those already collected (their run
    folders, on this or another machine, need not exist any more).

    Args:
        name: the experiment (its results folder's name).
        group_by: dotted config keys whose values tell the compared settings apart (a
            ``runs.csv`` column each).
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
        pin: config keys whose recorded value each command carries where its overrides
            leave it to the preset (:func:`run_command`): keys whose preset default
            changed, so that the command still reproduces the run.

    Returns:
        the experiment's results folder.

    Raises:
        ValueError: with ``append``, a run that is already in the experiment's ``runs.csv``
            (see :data:`RUN_IDENTITY`).
        FileNotFoundError: no run folder under ``run_roots`` (matching ``where``).
    """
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
    keys = list(group_by)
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
    fill_arms(rows, keys)  # rows collected before the arm column get a legacy arm
    for row in rows:  # rows collected before a group key existed: fill it in
        for k in keys:
            row[k] = group_value(row, k)
    write_csv(out / "runs.csv", header, rows)
    write_csv(out / "curves.csv", ["run", "source", "metric", "env_steps", "value"], curve_rows)
    commands = sorted(
        {c for c in (sweep_command(r, _runs_under(runs, r), pin) for r in run_roots) if c}
    )
    if not commands:  # single runs: their own command lines
        commands = sorted({run_command(r, pin) for r in runs})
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
    """The experiment's collected files (for ``append``), or None if there are none."""
    if not (out / "runs.csv").is_file():
        return None
    meta = json.loads((out / "meta.json").read_text()) if (out / "meta.json").is_file() else {}
    curves = read_csv(out / "curves.csv") if (out / "curves.csv").is_file() else []
    return ResultSet(out.name, meta, read_csv(out / "runs.csv"), curves)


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
            f"{out}/runs.csv; pass only run folders not collected yet when appending "
            "(nothing was written)"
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
        merged["hardware"] = merge_hardware(old["hardware"], new.get("hardware"))
    if old.get("where") != new.get("where") and (old.get("where") or new.get("where")):
        merged["where"] = {"earlier": old.get("where") or {}, "appended": new.get("where") or {}}
    return merged


def merge_hardware(old: str, new: str | None) -> str:
    """The distinct machines of a result set's runs, first seen first, ``"; "``-joined.

    Older files joined every append as ``"...; appended runs: ..."``, repeating a machine
    once per append; those are split and de-duplicated too.

    Examples:
        >>> merge_hardware("Intel, 2 cores; appended runs: AMD, 2 cores", "AMD, 2 cores")
        'Intel, 2 cores; AMD, 2 cores'
        >>> merge_hardware("Intel, 2 cores", "AMD, 2 cores")
        'Intel, 2 cores; AMD, 2 cores'
    """
    parts = [old, *([new] if new else [])]
    machines = [m.strip() for p in parts for m in p.replace("; appended runs: ", "; ").split("; ")]
    return "; ".join(dict.fromkeys(m for m in machines if m))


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
    weights = dict(run.train_curves.get("train/episodes", []))
    for metric, points in sorted(run.train_curves.items()):
        if metric[6:] not in TRAIN_METRICS:
            continue
        binned = _bin_curve(points, TRAIN_CURVE_POINTS, weights if metric[6:] in WEIGHTED else None)
        for step, value in binned:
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


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Mapping[str, str]]) -> None:
    """Write ``rows`` under ``header`` (keys outside it are left out)."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(header), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


@dataclass
class ResultSet:
    """The result files of one experiment, read back (see :func:`load_result_set`).

    Examples:
        >>> rs = ResultSet("paper_smdp", {}, [], [], group_by=("action_space.smdp",))
        >>> rs.groups()
        {}
    """

    name: str
    meta: dict[str, Any]
    runs: list[dict[str, str]]
    curves: list[dict[str, str]]
    ceiling: list[dict[str, Any]] = field(default_factory=list)
    """Entries of the decoder-ceiling record (:mod:`paper.probes.ceiling_record`)."""
    probes: list[dict[str, Any]] = field(default_factory=list)
    """Entries of the macro-length probe record (:mod:`paper.probes.records`)."""
    group_by: tuple[str, ...] = ()
    """The config keys whose values tell the compared settings apart (see :meth:`groups`)."""

    def ok_runs(self) -> list[dict[str, str]]:
        return [r for r in self.runs if r["status"] == "ok"]

    def groups(self) -> dict[tuple[str, ...], list[dict[str, str]]]:
        """Finished runs keyed by their values of the experiment's ``group_by`` keys."""
        out: dict[tuple[str, ...], list[dict[str, str]]] = {}
        for row in self.ok_runs():
            key = tuple(group_value(row, k) for k in self.group_by)
            out.setdefault(key, []).append(row)
        return dict(sorted(out.items(), key=lambda kv: [sort_key(v) for v in kv[0]]))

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


def _hash_defaults(algo: str) -> dict[str, Any]:
    """:data:`GROUP_DEFAULTS` by config path (``algo.prior`` is ``algo.prior.kind``), for
    the arm's config hash: a config made before a key existed hashes as one that sets the
    key's value then (display-only values, ``"-"``, left out)."""
    return {
        config_key(COLUMN_SOURCES.get(k, k), algo): v for k, v in GROUP_DEFAULTS.items() if v != "-"
    }


def _hash_not_applicable(algo: str) -> dict[str, tuple[str, Any]]:
    """:data:`NOT_APPLICABLE` by config path, for the arm's config hash."""
    return {
        config_key(k, algo): (config_key(other, algo), value)
        for k, (other, value) in NOT_APPLICABLE.items()
    }


def run_arm(run: Run) -> str:
    """The run's arm (:func:`paper.arms.arm_name`): the preset and the non-bookkeeping
    overrides it was launched with, and the hash of its training config, read from
    ``.hydra/config.yaml`` (``metrics.json``'s config where the folder has none), keys
    made after the run filled in with :data:`GROUP_DEFAULTS`, keys that mean nothing for
    it (:data:`NOT_APPLICABLE`) dropped.

    Examples:
        >>> a = Run(path="r", status="ok", config={"algo": {"name": "sac"}, "seed": 1},
        ...         overrides=["experiment=fetch_push_her", "seed=1"])
        >>> b = Run(path="s", status="ok", overrides=["experiment=fetch_push_her", "seed=2"],
        ...         config={"algo": {"name": "sac", "demo_fraction": 0.0}, "seed": 2})
        >>> run_arm(a) == run_arm(b), run_arm(a).split(" #")[0]
        (True, 'fetch_push_her')
    """
    algo = str(run.value("algo.name", "sac"))
    return arm_name(
        run.overrides,
        run.composed or run.config,
        defaults=_hash_defaults(algo),
        not_applicable=_hash_not_applicable(algo),
    )


DERIVED_COLUMNS: dict[str, Callable[[Run], str]] = {ARM_COLUMN: run_arm}
"""Group columns computed from the whole run rather than read off one config key."""

LEGACY_ARM_FIELDS = DECODER_FIELDS
"""Recorded columns besides the group keys that a backfilled arm keeps apart (rows made
with different decoders, per their build reports): :func:`fill_arms`."""


def fill_arms(rows: Sequence[dict[str, str]], group_by: Sequence[str]) -> int:
    """Backfill the ``arm`` column (where ``group_by`` has it) of rows collected before it
    existed: :func:`paper.arms.legacy_arm` of the row's other group-key values (as
    :func:`group_value` reads them, so rows the tables pooled share an arm) and its
    :data:`LEGACY_ARM_FIELDS`. Changes ``rows`` in place; returns how many it filled.

    Examples:
        >>> rows = [{"env.name": "FetchPush"}, {"env.name": "FetchPush", "arm": "base #00"}]
        >>> fill_arms(rows, ("env.name", "arm")), rows[0]["arm"].startswith("legacy #")
        (1, True)
    """
    if ARM_COLUMN not in group_by:
        return 0
    keys = [k for k in group_by if k != ARM_COLUMN]
    filled = 0
    for row in rows:
        if row.get(ARM_COLUMN):
            continue
        values = {k: group_value(row, k) for k in keys}
        values.update({k: row.get(k, "") for k in LEGACY_ARM_FIELDS})
        row[ARM_COLUMN] = legacy_arm(values)
        filled += 1
    return filled


def _run_group_value(run: Run, key: str) -> str:
    """A run's value of group key ``key`` for ``runs.csv``."""
    if key in DERIVED_COLUMNS:
        return DERIVED_COLUMNS[key](run)
    if _not_applicable(key, lambda k: _fmt_value(run.value(k))):
        return "-"
    value = run.value(COLUMN_SOURCES.get(key, key), GROUP_DEFAULTS.get(key))
    return _fmt_value(GROUP_DEFAULTS.get(key) if value is None else value)


def group_value(row: Mapping[str, str], key: str) -> str:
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


def sort_key(value: str) -> tuple[int, float, str]:
    """Numbers before text, numbers by value: the order of group values in tables.

    Examples:
        >>> sorted(["1000000", "300000", "latent"], key=sort_key)
        ['300000', '1000000', 'latent']
    """
    try:
        return (0, float(value), "")
    except ValueError:
        return (1, 0.0, value)


def read_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file with a header, as dicts of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def floats(rows: Sequence[Mapping[str, str]], key: str) -> list[float]:
    """The values of column ``key`` that read as numbers (others are skipped).

    Examples:
        >>> floats([{"x": "0.5"}, {"x": ""}, {"y": "1"}, {"x": "2"}], "x")
        [0.5, 2.0]
    """
    out = []
    for r in rows:
        try:
            out.append(float(r[key]))
        except (KeyError, TypeError, ValueError):
            continue
    return out


def load_result_set(folder: str | os.PathLike, group_by: Sequence[str]) -> ResultSet | None:
    """The result files in ``folder`` (written by :func:`collect_runs`; ``None`` without a
    ``runs.csv``), with the per-run curve numbers of :meth:`ResultSet.add_curve_stats`."""
    folder = Path(folder)
    if not (folder / "runs.csv").is_file():
        return None
    meta_file, curves_file = folder / "meta.json", folder / "curves.csv"
    meta = json.loads(meta_file.read_text()) if meta_file.is_file() else {}
    curves = read_csv(curves_file) if curves_file.is_file() else []
    runs = read_csv(folder / "runs.csv")
    fill_arms(runs, group_by)  # rows collected before the arm column, as migrate_results does
    rs = ResultSet(folder.name, meta, runs, curves, group_by=tuple(group_by))
    rs.add_curve_stats()
    return rs


def migrate_results(folder: str | os.PathLike, group_by: Sequence[str]) -> int:
    """Rewrite ``folder/runs.csv`` in today's layout: a column for every key of
    ``group_by`` (after ``run``, in its order), each row's value filled in where it was
    collected before the key existed (:func:`group_value`; the ``arm`` column by
    :func:`fill_arms`), the other columns as they were. Reads and writes nothing else;
    running it again changes nothing. Returns how many arms it backfilled.

    Raises:
        FileNotFoundError: ``folder`` holds no ``runs.csv``.

    Examples:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> row = {"run": "0", "env.name": "x", "seed": "1"}
        >>> write_csv(out / "runs.csv", ["run", "env.name", "seed"], [row])
        >>> migrate_results(out, ("env.name", "arm")), migrate_results(out, ("env.name", "arm"))
        (1, 0)
        >>> (out / "runs.csv").read_text().splitlines()[0]
        'run,env.name,arm,seed'
    """
    path = Path(folder) / "runs.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: collect the experiment's runs first")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        old_header = list(reader.fieldnames or [])
        rows = list(reader)
    keys = list(group_by)
    header = ["run", *keys, *[c for c in old_header if c not in ("run", *keys)]]
    filled = fill_arms(rows, keys)
    for row in rows:
        for k in keys:
            row[k] = group_value(row, k)
    write_csv(path, header, rows)
    return filled
