"""Skill priors ``p(z | s)`` over a decoder's latent space, fitted on the base-task demos.

A latent policy that leaves the region its decoder was fitted on gets degenerate macro
actions. A *prior* says which latents the demonstrations use: SAC or PPO can then be
regularised by ``KL(pi(z|s) || p(z|s))`` (see :mod:`easrl.agents.prior_kl`). Two priors:

* :class:`StandardNormalPrior`: ``N(0, I)`` whatever the state, the prior the decoder was
  trained under (its VAE's KL term);
* :class:`LearnedPrior`: a state-conditioned diagonal Gaussian, an MLP from the
  observation to a mean and a log-std per latent unit. It is fitted on the demos (every
  segment's *start* observation -> the decoder's posterior ``q(z | segment)``) by
  minimising ``KL(q || p)`` in closed form (SPiRL's skill-prior objective; equivalently
  the cross-entropy ``E_q[-log p]``), with a share of the demos held out to report how
  well it predicts their segments.

The learned prior reads the observation alone, not the goal: the demos come from the base
task, whose goals mean something else than a target task's (FetchReach's goal is the
gripper's target, PickAndPlace's the object's), while what the expert does in a given
arm/object state transfers. A prior file (format ``easrl.prior/1``) holds its config,
weights, observation normalisation and fit report; :func:`load_prior` reads it with
``weights_only=True``.

Examples:
    >>> import torch
    >>> prior = LearnedPrior(obs_dim=5, latent_dim=3, hidden=[16])
    >>> loc, scale = prior(torch.zeros(4, 5))
    >>> loc.shape, bool((scale > 0).all())
    (torch.Size([4, 3]), True)
    >>> StandardNormalPrior(3)(torch.zeros(2, 5))[1].tolist()
    [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import torch
from torch import Tensor, nn

from easrl.checkpoint import atomic_save, content_hash, safe_load
from easrl.errors import CheckpointError, DatasetError, SpecMismatchError

PRIOR_FORMAT = "easrl.prior/1"

LOG_2PI = math.log(2.0 * math.pi)


def gaussian_kl(loc_q: Tensor, scale_q: Tensor, loc_p: Tensor, scale_p: Tensor) -> Tensor:
    """``KL(N(loc_q, scale_q^2) || N(loc_p, scale_p^2))`` of diagonal Gaussians, summed
    over the last dimension.

    Examples:
        >>> import torch
        >>> one, zero = torch.ones(1, 2), torch.zeros(1, 2)
        >>> gaussian_kl(zero, one, zero, one).tolist()
        [0.0]
        >>> round(float(gaussian_kl(one, one, zero, one)), 3)  # 2 units, mean off by 1
        1.0
    """
    var_ratio = (scale_q / scale_p).pow(2)
    mean_term = ((loc_q - loc_p) / scale_p).pow(2)
    return 0.5 * (var_ratio + mean_term - 1.0 - var_ratio.log()).sum(-1)


def gaussian_log_prob(z: Tensor, loc: Tensor, scale: Tensor) -> Tensor:
    """``log N(z; loc, diag(scale^2))`` summed over the last dimension.

    Examples:
        >>> import torch
        >>> round(float(gaussian_log_prob(torch.zeros(1), torch.zeros(1), torch.ones(1))), 4)
        -0.9189
    """
    return (-0.5 * ((z - loc) / scale).pow(2) - scale.log() - 0.5 * LOG_2PI).sum(-1)


class StandardNormalPrior(nn.Module):
    """``p(z | s) = N(0, I)``: the prior the decoder's VAE was trained under.

    ``forward(observation)`` returns ``(loc, scale)`` of shape ``[*B, latent_dim]``
    (zeros and ones); the observation only gives the batch shape.

    Examples:
        >>> import torch
        >>> loc, scale = StandardNormalPrior(2)(torch.zeros(3, 10))
        >>> loc.shape, float(scale.mean())
        (torch.Size([3, 2]), 1.0)
    """

    kind = "standard"

    def __init__(self, latent_dim: int) -> None:
        super().__init__()
        self.latent_dim = int(latent_dim)

    def forward(self, observation: Tensor) -> tuple[Tensor, Tensor]:
        shape = (*observation.shape[:-1], self.latent_dim)
        loc = observation.new_zeros(shape)
        return loc, torch.ones_like(loc)

    def config(self) -> dict[str, Any]:
        return {"latent_dim": self.latent_dim}


class LearnedPrior(nn.Module):
    """``p(z | s) = N(mu(s), diag(sigma(s)^2))``: an MLP over the normalised observation.

    Args:
        obs_dim: the size of the ``"observation"`` it reads.
        latent_dim: the decoder's latent size.
        hidden: hidden layer sizes.
        obs_mean, obs_std: the observation normalisation (fitted on the demos).
        min_log_std, max_log_std: the log-std is squashed smoothly into this range.

    Examples:
        >>> import torch
        >>> prior = LearnedPrior(obs_dim=3, latent_dim=2, hidden=[8])
        >>> prior.log_prob(torch.zeros(5, 2), torch.zeros(5, 3)).shape
        torch.Size([5])
        >>> sorted(prior.config())[:3]
        ['hidden', 'latent_dim', 'max_log_std']
    """

    kind = "learned"

    def __init__(
        self,
        obs_dim: int,
        latent_dim: int,
        hidden: Sequence[int] = (128, 128),
        obs_mean: Sequence[float] | Tensor | None = None,
        obs_std: Sequence[float] | Tensor | None = None,
        min_log_std: float = -5.0,
        max_log_std: float = 1.0,
    ) -> None:
        super().__init__()
        if obs_dim < 1 or latent_dim < 1 or not list(hidden):
            raise ValueError(
                f"LearnedPrior needs obs_dim, latent_dim >= 1 and a hidden layer, got "
                f"{obs_dim}, {latent_dim}, {list(hidden)}"
            )
        if not min_log_std < max_log_std:
            raise ValueError(f"min_log_std {min_log_std} must be < max_log_std {max_log_std}")
        self.obs_dim, self.latent_dim = int(obs_dim), int(latent_dim)
        self.hidden = [int(h) for h in hidden]
        self.min_log_std, self.max_log_std = float(min_log_std), float(max_log_std)
        layers: list[nn.Module] = []
        width = self.obs_dim
        for h in self.hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, 2 * self.latent_dim))
        self.net = nn.Sequential(*layers)
        mean = torch.zeros(obs_dim) if obs_mean is None else torch.as_tensor(obs_mean)
        std = torch.ones(obs_dim) if obs_std is None else torch.as_tensor(obs_std)
        self.register_buffer("obs_mean", mean.float().reshape(obs_dim).clone())
        self.register_buffer("obs_std", std.float().reshape(obs_dim).clamp_min(1e-6).clone())

    def forward(self, observation: Tensor) -> tuple[Tensor, Tensor]:
        if observation.shape[-1] != self.obs_dim:
            raise SpecMismatchError(
                f"the learned prior reads {self.obs_dim}-d observations, got shape "
                f"{tuple(observation.shape)}; use algo.prior.kind=standard for this env"
            )
        x = (observation.to(self.obs_mean.dtype) - self.obs_mean) / self.obs_std
        loc, raw = self.net(x).chunk(2, dim=-1)
        span = self.max_log_std - self.min_log_std
        log_std = self.min_log_std + span * torch.sigmoid(raw)
        return loc, log_std.exp()

    def log_prob(self, z: Tensor, observation: Tensor) -> Tensor:
        """``log p(z | observation)`` ``[*B]``."""
        loc, scale = self(observation)
        return gaussian_log_prob(z, loc, scale)

    def config(self) -> dict[str, Any]:
        return {
            "obs_dim": self.obs_dim,
            "latent_dim": self.latent_dim,
            "hidden": list(self.hidden),
            "min_log_std": self.min_log_std,
            "max_log_std": self.max_log_std,
        }


@dataclass
class PriorFitConfig:
    """How :func:`fit_prior` fits a :class:`LearnedPrior` (part of its cache key).

    The demos give few segments (a few hundred), so the fit is regularised three ways:
    a small MLP with weight decay, a floor on the prior's standard deviation, and early
    stopping on a share of the training demos.

    Attributes:
        hidden: the MLP's hidden layers.
        max_steps: the most full-batch AdamW steps; the kept weights are those that scored
            best on the stopping demos (checked every ``check_every`` steps).
        lr, weight_decay: AdamW's.
        val_fraction: share of the demos held out for the report (never trained on).
        stop_fraction: share of the remaining demos the early stopping scores.
        min_log_std, max_log_std: the prior's log-std range (:class:`LearnedPrior`).
        obs_std_floor: observation units whose spread in the demos is below this are
            scaled by it instead (a unit the expert never moves must not blow up).
        target: ``"posterior"`` (minimise ``KL(q(z|segment) || p(z|s))``, SPiRL's) or
            ``"mean"`` (maximise ``log p(mu_q | s)``, the posterior means only).
        seed: the splits' and the initialisation's seed.

    Examples:
        >>> PriorFitConfig(max_steps=10).target
        'posterior'
    """

    hidden: list[int] = field(default_factory=lambda: [32])
    max_steps: int = 3000
    check_every: int = 10
    lr: float = 1e-3
    weight_decay: float = 1e-2
    val_fraction: float = 0.2
    stop_fraction: float = 0.2
    min_log_std: float = -1.5
    max_log_std: float = 1.0
    obs_std_floor: float = 1e-2
    target: str = "posterior"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.target not in ("posterior", "mean"):
            raise ValueError(f"PriorFitConfig.target={self.target!r}; use 'posterior' or 'mean'")
        if int(self.max_steps) < 1 or int(self.check_every) < 1:
            raise ValueError(
                f"PriorFitConfig needs max_steps, check_every >= 1, got {self.max_steps}, "
                f"{self.check_every}"
            )
        for name in ("val_fraction", "stop_fraction"):
            if not 0.0 <= float(getattr(self, name)) < 1.0:
                raise ValueError(f"PriorFitConfig.{name}={getattr(self, name)} must be in [0, 1)")


@dataclass
class PriorPairs:
    """What a prior is fitted on: one row per demo segment.

    Attributes:
        observation: ``[N, O]`` each segment's start observation.
        loc, log_var: ``[N, D]`` the decoder's posterior ``q(z | segment)``.
        episode: ``[N]`` the demo each segment came from (the held-out split is by demo).

    Examples:
        >>> import torch
        >>> pairs = PriorPairs(torch.zeros(4, 3), torch.zeros(4, 2), torch.zeros(4, 2),
        ...                    torch.tensor([0, 0, 1, 1]))
        >>> len(pairs), len(pairs.subset(pairs.episode == 1))
        (4, 2)
    """

    observation: Tensor
    loc: Tensor
    log_var: Tensor
    episode: Tensor

    def __len__(self) -> int:
        return int(self.observation.shape[0])

    def subset(self, index: Tensor) -> PriorPairs:
        return PriorPairs(
            self.observation[index], self.loc[index], self.log_var[index], self.episode[index]
        )

    def split(self, val_fraction: float, seed: int) -> tuple[PriorPairs, PriorPairs]:
        """``(train, held_out)`` by demo; ``held_out`` is empty for ``val_fraction`` 0."""
        episodes = torch.unique(self.episode)
        n_val = min(int(round(val_fraction * len(episodes))), len(episodes) - 1)
        perm = episodes[
            torch.randperm(len(episodes), generator=torch.Generator().manual_seed(seed))
        ]
        held = torch.isin(self.episode, perm[:n_val])
        return self.subset(~held), self.subset(held)


def posterior_of(decoder: nn.Module, sequences: Tensor) -> tuple[Tensor, Tensor]:
    """The decoder's posterior ``(mu, log_var)`` ``[N, D]`` of padded macro actions.

    Needs a VAE decoder (FAVAE or a baseline built on it: ``decoder.model.encode``).
    """
    model = getattr(decoder, "model", None)
    if model is None or not hasattr(model, "encode"):
        raise SpecMismatchError(
            f"a learned prior needs a decoder with an encoder (favae, vae), not "
            f"{getattr(decoder, 'kind', type(decoder).__name__)!r}; use algo.prior.kind=standard"
        )
    with torch.no_grad():
        mus, log_vars = model.encode(sequences.to(decoder.action_mean.dtype))
    return torch.cat(mus, dim=-1), torch.cat(log_vars, dim=-1)


def prior_pairs(
    action_episodes: Sequence[Tensor],
    observation_episodes: Sequence[Tensor],
    cut_points: Sequence[Sequence[int]],
    decoder: nn.Module,
) -> PriorPairs:
    """Segment start observations and the decoder's posteriors of those segments.

    The segments are the decoder's own (its cut points, its ``L_max``, its action
    normalisation), so each posterior is what the decoder's encoder made of a segment it
    was fitted on.

    Raises:
        DatasetError: observation and action episodes do not line up.

    Examples:
        >>> import torch
        >>> from easrl.decoders.favae import FAVAEDecoder
        >>> dec = FAVAEDecoder(action_dim=2, max_length=4, units=[2, 1])
        >>> pairs = prior_pairs([torch.zeros(6, 2)], [torch.randn(6, 5)], [[3]], dec)
        >>> pairs.observation.shape, pairs.loc.shape, pairs.episode.tolist()
        (torch.Size([2, 5]), torch.Size([2, 3]), [0, 0])
    """
    from easrl.demos.macro import build_macro_dataset

    if len(observation_episodes) != len(action_episodes):
        raise DatasetError(
            f"{len(observation_episodes)} observation episodes for {len(action_episodes)} "
            "action episodes; record the demos' observations (DemoDataset does)"
        )
    for e, (obs, act) in enumerate(zip(observation_episodes, action_episodes)):
        if obs.shape[0] != act.shape[0]:
            raise DatasetError(
                f"demo {e} has {obs.shape[0]} observations for {act.shape[0]} actions; "
                "re-record the demos"
            )
    dataset = build_macro_dataset(
        action_episodes,
        cut_points,
        max_length=int(decoder.max_length),
        action_low=decoder.action_low,
        action_high=decoder.action_high,
        mean=decoder.action_mean,
        std=decoder.action_std,
    )
    loc, log_var = posterior_of(decoder, dataset.sequences)
    observation = torch.stack(
        [
            observation_episodes[e][s].float()
            for e, s in zip(dataset.episode.tolist(), dataset.start.tolist())
        ]
    )
    return PriorPairs(observation, loc, log_var, dataset.episode.clone())


def _scores(prior: nn.Module, pairs: PriorPairs, train: PriorPairs) -> dict:
    """Mean per-segment log-likelihoods of the posterior means and KLs, in nats.

    The state-free baselines are fitted on ``train``: for the means' likelihood, the
    Gaussian of the training means; for the KL, the Gaussian of the aggregated training
    posterior (the best state-free prior under the fit's own objective).
    """
    if len(pairs) == 0:
        return {}
    with torch.no_grad():
        loc, scale = prior(pairs.observation)
        q_scale = (0.5 * pairs.log_var).exp()
        zeros, ones = torch.zeros_like(pairs.loc), torch.ones_like(pairs.loc)
        m_loc = train.loc.mean(0).expand_as(pairs.loc)
        spread = train.loc.var(0, unbiased=False)
        m_scale = spread.sqrt().clamp_min(1e-3).expand_as(pairs.loc)
        a_scale = (spread + train.log_var.exp().mean(0)).sqrt().expand_as(pairs.loc)
        return {
            "n_segments": len(pairs),
            "log_lik": float(gaussian_log_prob(pairs.loc, loc, scale).mean()),
            "log_lik_standard": float(gaussian_log_prob(pairs.loc, zeros, ones).mean()),
            "log_lik_marginal": float(gaussian_log_prob(pairs.loc, m_loc, m_scale).mean()),
            "kl_posterior": float(gaussian_kl(pairs.loc, q_scale, loc, scale).mean()),
            "kl_posterior_standard": float(gaussian_kl(pairs.loc, q_scale, zeros, ones).mean()),
            "kl_posterior_marginal": float(gaussian_kl(pairs.loc, q_scale, m_loc, a_scale).mean()),
            "mean_prior_std": float(scale.mean()),
        }


def _fit_loss(prior: LearnedPrior, pairs: PriorPairs, target: str) -> Tensor:
    loc, scale = prior(pairs.observation)
    if target == "posterior":
        return gaussian_kl(pairs.loc, (0.5 * pairs.log_var).exp(), loc, scale).mean()
    return -gaussian_log_prob(pairs.loc, loc, scale).mean()


def fit_prior(
    pairs: PriorPairs, cfg: PriorFitConfig | None = None
) -> tuple[LearnedPrior, dict[str, Any]]:
    """Fit a :class:`LearnedPrior` on ``pairs``; hold out ``cfg.val_fraction`` of the demos.

    The training demos are split again: the prior is fitted on one part and the weights
    that score best on the other (``cfg.stop_fraction``) are kept (early stopping). Draws
    only from its own generators: the global random streams are left as they were.

    Returns:
        ``(prior, report)``: the fitted prior (frozen, eval mode) and a plain report with
        ``train`` and ``held_out`` scores: ``log_lik`` (mean ``log p(mu_q | s)`` per
        segment, nats), the same under ``N(0, I)`` (``log_lik_standard``) and under one
        state-independent Gaussian fitted on the training means (``log_lik_marginal``),
        ``kl_posterior`` (mean ``KL(q || p)``, what the fit minimises) beside
        ``kl_posterior_standard`` (``KL(q || N(0, I))``, the VAE's own term) and
        ``kl_posterior_marginal``; ``steps`` (the kept step).

    Examples:
        >>> import torch
        >>> g = torch.Generator().manual_seed(0)
        >>> obs = torch.randn(200, 2, generator=g)
        >>> pairs = PriorPairs(obs, obs[:, :1] * 2.0, torch.full((200, 1), -4.0),
        ...                    torch.arange(200) // 4)
        >>> prior, report = fit_prior(pairs, PriorFitConfig(max_steps=300))
        >>> report["held_out"]["log_lik"] > report["held_out"]["log_lik_standard"]
        True
    """
    import copy

    cfg = cfg or PriorFitConfig()
    if len(pairs) == 0:
        raise DatasetError("no demo segments to fit a prior on; record some demos first")
    if not bool(torch.isfinite(pairs.observation).all() and torch.isfinite(pairs.loc).all()):
        raise DatasetError("the prior's training pairs hold NaN or inf; re-record the demos")
    train, held_out = pairs.split(float(cfg.val_fraction), int(cfg.seed))
    fit_part, stop_part = train.split(float(cfg.stop_fraction), int(cfg.seed) + 1)
    if len(stop_part) == 0:
        stop_part = fit_part
    obs_mean = fit_part.observation.mean(0)
    obs_std = fit_part.observation.std(0, unbiased=False).clamp_min(float(cfg.obs_std_floor))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(cfg.seed))
        prior = LearnedPrior(
            pairs.observation.shape[-1],
            pairs.loc.shape[-1],
            cfg.hidden,
            obs_mean,
            obs_std,
            cfg.min_log_std,
            cfg.max_log_std,
        )
        opt = torch.optim.AdamW(prior.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        best, best_state, best_step = float("inf"), copy.deepcopy(prior.state_dict()), 0
        for step in range(1, int(cfg.max_steps) + 1):
            loss = _fit_loss(prior, fit_part, cfg.target)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if step % int(cfg.check_every) == 0 or step == int(cfg.max_steps):
                with torch.no_grad():
                    score = float(_fit_loss(prior, stop_part, cfg.target))
                if score < best:
                    best, best_state, best_step = score, copy.deepcopy(prior.state_dict()), step
    prior.load_state_dict(best_state)
    prior.eval().requires_grad_(False)
    report = {
        "config": asdict(cfg),
        "steps": best_step,
        "stop_loss": best,
        "n_demos": int(torch.unique(pairs.episode).numel()),
        "train": _scores(prior, train, train),
        "held_out": _scores(prior, held_out, train),
    }
    return prior, report


def fit_prior_for_decoder(
    decoder: nn.Module,
    action_episodes: Sequence[Tensor],
    observation_episodes: Sequence[Tensor],
    cut_points: Sequence[Sequence[int]] | None = None,
    cfg: PriorFitConfig | None = None,
) -> tuple[LearnedPrior, dict[str, Any]]:
    """Fit a skill prior ``p(z | s)`` for ``decoder`` on demos: the entry for transform users.

    Each demo segment's start observation is paired with the decoder's posterior of that
    segment (:func:`prior_pairs`), and a :class:`LearnedPrior` is fitted on the pairs
    (:func:`fit_prior`). The prior then gives ``loc, scale = prior(observation)`` (a
    diagonal Gaussian over the decoder's latents, the distribution a latent policy is
    kept near by ``KL(pi(z|s) || p(z|s))``, :mod:`easrl.agents.prior_kl`) and
    ``prior.log_prob(z, observation)``; :func:`save_prior` / :func:`load_prior` store it.

    Args:
        decoder: a VAE decoder (favae, vae) the demos were segmented for.
        action_episodes, observation_episodes: the demos, ``[T_e, A]`` and ``[T_e, O]``
            per episode (the observations the policy will see).
        cut_points: each episode's cut points; default: the ones stored with the decoder
            (``decoder.checkpoint_meta["cut_points"]``, written by ``scripts/fit_decoder.py``
            and ``scripts/train.py``'s cache), or ``cut_points.json`` of ``scripts/segment.py``.
        cfg: the fit's settings (:class:`PriorFitConfig`).

    Raises:
        DatasetError: no cut points given or stored; demos that do not line up.

    Examples:
        >>> import torch
        >>> from easrl.decoders.favae import FAVAEDecoder
        >>> dec = FAVAEDecoder(action_dim=2, max_length=4, units=[2, 1])
        >>> g = torch.Generator().manual_seed(0)
        >>> actions = [torch.rand(12, 2, generator=g) * 2 - 1 for _ in range(8)]
        >>> observations = [torch.randn(12, 5, generator=g) for _ in range(8)]
        >>> prior, report = fit_prior_for_decoder(dec, actions, observations,
        ...     cut_points=[[4, 8]] * 8, cfg=PriorFitConfig(max_steps=20, hidden=[16]))
        >>> loc, scale = prior(torch.zeros(3, 5))  # p(z | s) for 3 observations
        >>> loc.shape, bool((scale > 0).all()), report["n_demos"]
        (torch.Size([3, 3]), True, 8)
        >>> prior.log_prob(torch.zeros(3, 3), torch.zeros(3, 5)).shape
        torch.Size([3])
    """
    if cut_points is None:
        cut_points = (getattr(decoder, "checkpoint_meta", None) or {}).get("cut_points")
    if cut_points is None:
        raise DatasetError(
            "no cut points for the prior: the decoder file stores none (fitted before they "
            "were stored); pass cut_points= (scripts/segment.py writes cut_points.json) or "
            "refit it with scripts/fit_decoder.py"
        )
    if len(cut_points) != len(action_episodes):
        raise DatasetError(
            f"{len(cut_points)} episodes of cut points for {len(action_episodes)} demos; "
            "pass the demos the decoder was fitted on, in the same order"
        )
    pairs = prior_pairs(action_episodes, observation_episodes, cut_points, decoder)
    return fit_prior(pairs, cfg)


def prior_fingerprint(prior: nn.Module) -> str:
    """A content hash of a prior's kind, config and weights (what a checkpoint records).

    Examples:
        >>> prior_fingerprint(StandardNormalPrior(3)) == prior_fingerprint(StandardNormalPrior(3))
        True
    """
    return content_hash(
        {"kind": prior.kind, "config": prior.config(), "state": dict(prior.state_dict())}
    )


def save_prior(
    prior: LearnedPrior, path: str | os.PathLike, meta: Mapping[str, Any] | None = None
) -> None:
    """Write a learned prior to one file (format ``easrl.prior/1``, atomically)."""
    atomic_save(
        {
            "format": PRIOR_FORMAT,
            "kind": prior.kind,
            "config": prior.config(),
            "state_dict": {k: v.detach().cpu() for k, v in prior.state_dict().items()},
            "meta": dict(meta or {}),
        },
        path,
    )


_PRIOR_SIZE_LIMIT = 1 << 16


def load_prior(path: str | os.PathLike) -> LearnedPrior:
    """Read a prior written by :func:`save_prior` (untrusted input: ``weights_only=True``,
    content hash verified, sizes bounded, weights checked against the config).

    The prior comes back frozen, in eval mode; building it draws nothing from the global
    random streams.

    Raises:
        CheckpointError: a missing, corrupt or foreign file.

    Examples:
        >>> import tempfile
        >>> path = tempfile.mkdtemp() + "/prior.pt"
        >>> save_prior(LearnedPrior(4, 2, hidden=[8]), path)
        >>> load_prior(path).config()["obs_dim"]
        4
    """
    ckpt = safe_load(path, expected_format="easrl.prior")
    where = f"prior file {str(path)!r}"
    if ckpt.get("kind") != LearnedPrior.kind or not isinstance(ckpt.get("config"), Mapping):
        raise CheckpointError(f"{where} is not a learned prior; delete it to refit it")
    config = dict(ckpt["config"])
    sizes = [config.get("obs_dim"), config.get("latent_dim"), *list(config.get("hidden") or [])]
    if set(config) != {"obs_dim", "latent_dim", "hidden", "min_log_std", "max_log_std"} or any(
        isinstance(s, bool) or not isinstance(s, int) or not 1 <= s <= _PRIOR_SIZE_LIMIT
        for s in sizes
    ):
        raise CheckpointError(f"{where} has an unusable config {config!r}; delete it to refit it")
    with torch.random.fork_rng(devices=[]):
        prior = LearnedPrior(**config)
    try:
        prior.load_state_dict(ckpt["state_dict"])
    except (KeyError, RuntimeError, TypeError) as err:
        raise CheckpointError(
            f"{where}: its weights do not fit its config ({type(err).__name__}); delete it to "
            "refit it"
        ) from err
    prior.checkpoint_meta = dict(ckpt.get("meta") or {})
    return prior.eval().requires_grad_(False)
