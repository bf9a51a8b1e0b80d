"""How :class:`~easrl.transform.LatentActionTransform` runs a decoded chunk on its parent env.

The transform steps the parent once itself (TorchRL's ``_step`` hook); the chunk's remaining
steps ``1..k-1`` run on one of three paths, chosen once per parent by :class:`ParentMeta`:

* ``generic``: ``parent.step`` + ``parent.step_mdp`` per primitive step, with ``"_step"``
  masks for batched envs whose chunks end at different steps (any TorchRL env);
* ``step_chunk``: the parent's native ``step_chunk`` runs the remainder in one call
  (e.g. :class:`~easrl.envs.continuous_world.ContinuousWorldEnv`);
* ``gym``: raw gymnasium ``step`` calls on a bare torchrl ``GymWrapper`` of one env, with
  one TensorDict written at the end (checked step by step against ``generic`` in
  tests/test_transform.py).

Each ``run_*`` function fills the caller's per-step ``rewards`` (and ``stacks``) in place,
writes the final step's outputs into ``next_tensordict`` and returns the steps it executed.
This module is the transform's engine room: users construct the transform, not these.
"""

from __future__ import annotations

import warnings
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import Tensor
from torchrl.data.tensor_specs import Bounded, Unbounded

from easrl.errors import SpecMismatchError

__all__ = ["ParentMeta", "run_generic", "run_generic_single", "run_gym", "run_step_chunk"]


def run_generic_single(
    meta: ParentMeta,
    tensordict: TensorDictBase,
    next_tensordict: TensorDictBase,
    actions: Tensor,
    n: int,
    rewards: Tensor,
    stacks: dict[NestedKey, Tensor] | None,
) -> int:
    """The generic path for one env (batch size ``[]``): no masks needed."""
    parent = meta.parent
    action_key = meta.action_key
    reward_key = meta.reward_key
    cur = parent.step_mdp(tensordict.copy().set("next", next_tensordict.copy()))
    cur.pop("_step", None)
    step_actions = actions.unbind(0)
    step_rewards = []
    nxt = None
    k = 0
    for t in range(1, n):
        cur.set(action_key, step_actions[t])
        out = parent.step(cur)
        nxt = out.get("next")
        step_rewards.append(nxt.get(reward_key))
        if stacks is not None:
            for key, st in stacks.items():
                v = nxt.get(key)
                st[t] = v.unsqueeze(-1) if v.ndim == 0 else v
        k += 1
        if t + 1 >= n or meta.any_done(nxt):
            break
        cur = parent.step_mdp(out)
    rewards[1 : 1 + k] = torch.stack(step_rewards)
    _masked_update(next_tensordict, nxt, None)
    return k


def run_generic(
    meta: ParentMeta,
    tensordict: TensorDictBase,
    next_tensordict: TensorDictBase,
    actions: Tensor,
    lengths: Tensor,
    active: Tensor,
    executed: Tensor,
    rewards: Tensor,
    stacks: dict[NestedKey, Tensor] | None,
) -> Tensor:
    """Per primitive step: ``parent.step`` + ``parent.step_mdp``, "_step" masks.

    Kept as lean as MultiAction's loop: a step where no env stops costs a handful of
    tensor ops besides the parent's own step (actions and the "chunk ends here" masks
    are unbound once, rewards stacked once at the end).
    """
    parent = meta.parent
    action_key = meta.action_key
    reward_key = meta.reward_key
    batch = next_tensordict.batch_size
    nb = len(batch)
    L = actions.shape[-2]
    step_actions = actions.unbind(-2)
    # ends[t]: the env's chunk ends with step t (t = length - 1)
    ends = (lengths.unsqueeze(-1) == torch.arange(1, L + 1, device=lengths.device)).unbind(-1)
    step_rewards = [rewards.select(nb, 0)]
    cur = parent.step_mdp(tensordict.copy().set("next", next_tensordict.copy()))
    cur.pop("_step", None)
    all_active = bool(active.all())
    for t in range(1, L):
        cur.set(action_key, step_actions[t])
        if not all_active:
            cur.set("_step", active)
        out = parent.step(cur)  # pops "_step"
        nxt = out.get("next")
        r = nxt.get(reward_key)
        if not all_active:
            r = torch.where(_expand_mask(active, r.ndim), r, 0)
        step_rewards.append(r)
        if stacks is not None:
            for key, st in stacks.items():
                v = nxt.get(key)
                if v.ndim == nb:
                    v = v.unsqueeze(-1)
                if not all_active:
                    v = torch.where(_expand_mask(active, v.ndim), v, 0)
                st.select(nb, t).copy_(v)
        stop = meta.done_mask(nxt, batch) | ends[t]
        if not all_active:
            stop = stop & active
        if bool(stop.any()):
            # the envs whose chunk ends here take this step's outputs as their final ones
            executed = torch.where(stop, t + 1, executed)
            _masked_update(next_tensordict, nxt, None if bool(stop.all()) else stop)
            active = active & ~stop
            if not bool(active.any()):
                break
            all_active = False
        cur = parent.step_mdp(out)
    k = len(step_rewards)
    rewards.narrow(nb, 0, k).copy_(torch.stack(step_rewards, dim=nb))
    return executed


def run_step_chunk(
    meta: ParentMeta,
    tensordict: TensorDictBase,
    next_tensordict: TensorDictBase,
    actions: Tensor,
    lengths: Tensor,
    active: Tensor,
    executed: Tensor,
    rewards: Tensor,
    stacks: dict[NestedKey, Tensor] | None,
) -> Tensor:
    """The parent's native ``step_chunk`` runs the chunk's remainder in one call.

    The env keeps its state itself (contract of ``step_chunk``); the tensordict passed
    only says which worlds may move.
    """
    cur = TensorDict({"_step": active}, batch_size=active.shape, device=active.device)
    rest = torch.where(active, lengths - 1, 0)
    out = meta.base.step_chunk(cur, actions[:, 1:], rest, return_stacks=stacks is not None)
    n_rest = out.get("chunk_length").reshape(active.shape)
    rewards[:, 1:] = out.get("chunk_rewards").reshape(rewards[:, 1:].shape).to(rewards.dtype)
    if stacks is not None:
        for key, st in stacks.items():
            st[:, 1:] = out.get(("chunk", key)).reshape(st[:, 1:].shape)
    if meta.chunk_keys is None:
        have = set(next_tensordict.keys(True, True))
        meta.chunk_keys = [
            k for k in out.keys(True, True) if k in meta.chunk_out_keys and k in have
        ]
    moved = n_rest > 0
    if bool(moved.all()):
        next_tensordict.update({k: out.get(k) for k in meta.chunk_keys})
    else:
        _masked_update(next_tensordict, out.select(*meta.chunk_keys), moved)
    return executed + n_rest


def run_gym(
    meta: ParentMeta,
    next_tensordict: TensorDictBase,
    actions: Tensor,
    n: int,
    rewards: Tensor,
    stacks: dict[NestedKey, Tensor] | None,
) -> int:
    """Raw gymnasium ``step`` calls for steps ``1..n-1``; one TensorDict at the end."""
    base = meta.base
    env = base._env
    if meta.numpy_actions:
        chunk = actions[1:n].detach().cpu().numpy()
    else:
        chunk = base.read_action(actions[1:n])
    step_rewards: list[float] = []
    obs_dicts = []
    result = None
    gymnasium_api = True
    for t in range(n - 1):
        result = env.step(chunk[t])
        if len(result) == 5:  # gymnasium: obs, reward, terminated, truncated, info
            step_rewards.append(result[1])
            stop = bool(result[2]) or bool(result[3])
        else:  # older gym APIs: let the wrapper read them
            gymnasium_api = False
            out = base._output_transform(result)
            step_rewards.append(out[1])
            stop = bool(base.read_done(terminated=out[2], truncated=out[3], done=out[4])[3])
        if stacks is not None:
            obs_dicts.append(base.read_obs(result[0]))
        if stop:
            break
    k = len(step_rewards)
    r = torch.as_tensor(step_rewards, dtype=torch.float64)
    rewards[1 : 1 + k] = r.to(rewards.dtype).reshape(k, *rewards.shape[1:])
    if stacks is not None:
        for key, st in stacks.items():
            st[1 : 1 + k] = torch.stack([_as_obs(d, key) for d in obs_dicts]).reshape(
                st[1 : 1 + k].shape
            )
    if gymnasium_api:
        obs, _, terminated, truncated, info = result
        done = terminated or truncated
    else:
        obs, _, terminated, truncated, done, info = base._output_transform(result)
    terminated, truncated, done, _ = base.read_done(
        terminated=terminated, truncated=truncated, done=done
    )
    _gym_final_outputs(base, next_tensordict, obs, terminated, truncated, done, info)
    return k


class ParentMeta:
    """Per-parent facts the hot path uses (keys, execution path, base env).

    Built once per parent by the transform (``transform._meta()``); raises a clear error
    when ``transform.execution`` names a path the parent cannot run.

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from easrl.decoders import ConstantChunkDecoder
        >>> from easrl.transform import LatentActionTransform
        >>> decoder = ConstantChunkDecoder(torch.full((5, 1), 0.5), length=5,
        ...                                latent_dim=3, action_low=-2.0, action_high=2.0)
        >>> env = TransformedEnv(GymEnv("Pendulum-v1"), LatentActionTransform(decoder))
        >>> meta = ParentMeta(env.transform, env.transform.parent)
        >>> meta.path, meta.reward_key, meta.done_keys
        ('gym', 'reward', ['done'])
    """

    def __init__(self, transform: Any, parent: Any) -> None:
        self.parent = parent
        self.parent_id = id(parent)
        base = parent.base_env
        self.base = base
        reward_keys = parent.reward_keys
        if len(reward_keys) != 1:
            raise SpecMismatchError(
                f"{type(transform).__name__} supports one reward key, the env has {reward_keys}"
            )
        self.reward_key = reward_keys[0]
        self.reward_device = parent.output_spec["full_reward_spec"][self.reward_key].device
        self.action_key = (
            transform.in_keys_inv[0] if transform.in_keys_inv else parent.action_keys[0]
        )
        done_keys = [
            k
            for k in parent.done_keys
            if (k if isinstance(k, str) else k[-1]) in ("done", "terminated", "truncated")
            and (isinstance(k, str) or len(k) == 1)
        ]
        # "done" is terminated | truncated (TorchRL completes it); one key is enough
        self.done_keys = ["done"] if "done" in done_keys else done_keys
        self.chunk_out_keys = set(parent.full_observation_spec.keys(True, True)) | set(done_keys)
        bare = len(parent.transform) == 0 if hasattr(parent, "transform") else True
        can_chunk = (
            bare
            # the class, not the instance: batched envs forward attribute queries to workers
            and callable(getattr(type(base), "step_chunk", None))
            and parent.batch_dims == 1
        )
        can_gym = bare and _is_single_gym(base)
        execution = transform.execution
        if can_gym:
            problem = _gym_internals_problem(base)
            if problem is None and execution == "auto":
                problem = _torchrl_version_problem()
            if problem is not None:
                can_gym = False
                if execution == "gym":
                    raise ValueError(
                        f"execution='gym' cannot run on this env: {problem}; use "
                        "execution='auto' or 'generic'"
                    )
                warnings.warn(
                    f"{type(transform).__name__}: the raw-gym fast path is off ({problem}); "
                    "using the generic path (same results, slower)",
                    stacklevel=2,
                )
        if execution == "step_chunk" and not can_chunk:
            raise ValueError(
                "execution='step_chunk' needs the parent to be an env with a step_chunk method "
                "(e.g. ContinuousWorldEnv) with no transform before this one"
            )
        if execution == "gym" and not can_gym:
            raise ValueError(
                "execution='gym' needs the parent to be a bare torchrl GymWrapper/GymEnv of "
                "one gymnasium env (no frame skip, no pixels, no transform before this one)"
            )
        if execution == "auto":
            execution = "step_chunk" if can_chunk else "gym" if can_gym else "generic"
        self.path = execution
        self.chunk_keys: list[NestedKey] | None = None  # filled on the first step_chunk call
        self.numpy_actions = False
        if can_gym:
            spec = base.full_action_spec[self.action_key]
            self.numpy_actions = isinstance(spec, (Bounded, Unbounded))

    def done_mask(self, td: TensorDictBase, batch: torch.Size) -> Tensor:
        if self.done_keys == ["done"]:
            done = td.get("done")
            if done.shape[len(batch) :] == (1,):
                return done.squeeze(-1)
            return done.reshape(*batch, -1).any(-1)
        done = None
        for key in self.done_keys:
            v = td.get(key, None)
            if v is None:
                continue
            v = v.reshape(*batch, -1).any(-1)
            done = v if done is None else done | v
        if done is None:
            return torch.zeros(batch, dtype=torch.bool)
        return done

    def any_done(self, td: TensorDictBase) -> bool:
        for key in self.done_keys:
            v = td.get(key, None)
            if v is not None and bool(v.any()):
                return True
        return False


# -- helpers -----------------------------------------------------------------------------
def _is_single_gym(env: Any) -> bool:
    try:
        from torchrl.envs.libs.gym import GymWrapper
    except ImportError:  # pragma: no cover - gym backends are optional in torchrl
        return False
    return (
        isinstance(env, GymWrapper)
        and env.batch_size == torch.Size([])
        and getattr(env, "wrapper_frame_skip", 1) == 1
        and not getattr(env, "from_pixels", False)
        and not getattr(env, "_is_batched", False)
        and len(env.action_keys) == 1
        and len(env.reward_keys) == 1
    )


_VERIFIED_TORCHRL = "0.14."
"""The torchrl release line whose ``GymWrapper`` internals the raw-gym path was checked
against (tests/test_transform.py compares it with the generic path step by step)."""


def _torchrl_version_problem() -> str | None:
    import torchrl

    version = str(getattr(torchrl, "__version__", "unknown"))
    if version.startswith(_VERIFIED_TORCHRL):
        return None
    return (
        f"it was verified with torchrl {_VERIFIED_TORCHRL}x and this is torchrl {version}; "
        "pass execution='gym' to use it anyway"
    )


def _gym_internals_problem(env: Any) -> str | None:
    """Why the raw-gym path cannot mirror ``GymLikeEnv._step`` on ``env`` (``None``: it can).

    The path calls ``env._env.step``, ``_output_transform``, ``read_done``, ``read_obs``
    and ``read_action`` itself and reads ``info_dict_reader``; it replaces ``_step`` and
    ``read_reward``, so a wrapper that overrides those must take the generic path.
    """
    from torchrl.envs.gym_like import GymLikeEnv

    missing = [
        name
        for name in ("_output_transform", "read_done", "read_obs", "read_action")
        if not callable(getattr(env, name, None))
    ]
    if not callable(getattr(getattr(env, "_env", None), "step", None)):
        missing.append("_env.step")
    for name in ("wrapper_frame_skip", "from_pixels"):
        if not hasattr(env, name):
            missing.append(name)
    if not isinstance(getattr(env, "info_dict_reader", None), list):
        missing.append("info_dict_reader (a list)")
    if missing:
        return f"torchrl's GymWrapper has no {', '.join(missing)}"
    overridden = [
        name
        for name in ("_step", "read_reward", "_read_reward_eager")
        if getattr(type(env), name, None) is not getattr(GymLikeEnv, name, None)
    ]
    if overridden:
        return f"{type(env).__name__} overrides {', '.join(overridden)}, which the path bypasses"
    try:
        out = env._output_transform((None, 0.0, False, False, {}))
        done = env.read_done(terminated=False, truncated=False, done=False)
    except Exception as err:  # noqa: BLE001 - any failure means the internals changed
        return f"its _output_transform / read_done calls fail ({type(err).__name__}: {err})"
    if not (
        isinstance(out, tuple) and len(out) == 6 and isinstance(done, tuple) and len(done) == 4
    ):
        return "its _output_transform / read_done return other tuples than expected"
    return None


def _as_obs(obs_dict: dict, key: NestedKey) -> Tensor:
    if isinstance(key, tuple):
        v: Any = obs_dict
        for k in key:
            v = v[k]
        return torch.as_tensor(v)
    return torch.as_tensor(obs_dict[key])


def _gym_final_outputs(base, next_td, obs, terminated, truncated, done, info) -> None:
    """Write one raw step's outputs into ``next_td`` as ``GymLikeEnv._step`` would.

    Uses the wrapper's own readers (``read_obs``, ``read_done`` outputs,
    ``info_dict_reader``); the reward is written by the caller (the chunk's total). Tests
    check the result equals the generic path's.
    """
    obs_dict = base.read_obs(obs)
    if terminated is None:
        terminated = done.clone()
    if truncated is not None:
        obs_dict["truncated"] = truncated
    obs_dict["done"] = done
    obs_dict["terminated"] = terminated
    if base.info_dict_reader and isinstance(info, dict):
        td = TensorDict(obs_dict, batch_size=base.batch_size, device=base.device)
        for reader in base.info_dict_reader:
            out = reader(info, td)
            if out is not None:
                td = out
        next_td.update(td)
        return
    device = base.device
    if device is not None and device.type != "cpu":
        obs_dict = {k: v.to(device) if isinstance(v, Tensor) else v for k, v in obs_dict.items()}
    next_td.update(obs_dict)


def _expand_mask(mask: Tensor, ndim: int) -> Tensor:
    return mask.reshape(*mask.shape, *[1] * (ndim - mask.ndim))


def _masked_update(final: TensorDictBase, new: TensorDictBase, mask: Tensor | None) -> None:
    """``final[key] = where(mask, new[key], final[key])`` for every tensor leaf of both.

    ``mask=None`` takes every leaf of ``new`` that ``final`` holds.
    """
    if mask is None:
        keys = set(final.keys(True, True))
        final.update({k: v for k, v in new.items(True, True) if k in keys})
        return
    for key in list(final.keys(True, True)):
        old = final.get(key)
        v = new.get(key, None)
        if not isinstance(old, Tensor) or not isinstance(v, Tensor):
            continue
        final.set(key, torch.where(_expand_mask(mask.to(v.device), v.ndim), v, old))
