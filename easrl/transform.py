"""LatentActionTransform: a TorchRL transform that turns latent actions into action chunks.

The policy outputs a latent action ``z``; the transform decodes it once (batched over all
envs) into a macro action -- a chunk of primitive actions and its length -- and executes the
chunk open-loop on the parent env. One outer step is one macro transition of a semi-MDP:

* ``("next", "reward")``: the reward accumulated over the executed steps
  (``sum_i r_i``, or ``sum_i gamma**i r_i`` with ``reward_mode="discounted"``);
* ``("next", "chunk_length")`` ``[*B, 1]`` int64: the number ``k`` of executed steps;
* ``("next", "chunk_discount")`` ``[*B, 1]`` float32: ``gamma**k``, the bootstrap discount
  of a semi-MDP value target ``R + gamma**k * V(s')``;
* done / terminated / truncated and the observations as the parent gave them at the
  chunk's last executed step. An env's chunk stops early at its first done.
* with ``stack_steps=True``: per-step stacks ``("next", "chunk", "reward")`` ``[*B, L, 1]``,
  ``("next", "chunk", key)`` ``[*B, L, ...]`` for each stacked observation key (e.g.
  ``"achieved_goal"`` for hindsight relabelling) and ``("next", "chunk", "mask")``
  ``[*B, L]`` (True for executed steps; the stacks hold zeros after the stop).

The transform needs only a decoder (:class:`easrl.decoders.base.ActionSequenceDecoder`) and the
parent env's specs. It imports neither Hydra nor any easrl training code.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from typing import Any, Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import Tensor
from torchrl.data.tensor_specs import Bounded, Composite, TensorSpec, Unbounded
from torchrl.envs.transforms import Transform

from easrl.chunk_execution import (
    ParentMeta,
    run_generic,
    run_generic_single,
    run_gym,
    run_step_chunk,
)
from easrl.decoders.base import ActionSequenceDecoder, load_decoder
from easrl.errors import LatentActionError, SpecMismatchError

__all__ = ["LatentActionTransform"]

# Private entries that carry the decoded chunk from ``_inv_call`` to ``_step`` on the
# inner tensordict; they never reach the tensordict the user holds.
_CHUNK_ACTIONS = "_latent_action_chunk"
_CHUNK_LENGTHS = "_latent_action_chunk_length"

_PATHS = ("auto", "generic", "step_chunk", "gym")


class LatentActionTransform(Transform):
    """Execute decoded macro actions: the env's action becomes a latent ``z``.

    The parent's action spec is replaced by a continuous box of the decoder's latent size
    (``[latent_low, latent_high]``, default ``+-3``: three standard deviations of the
    N(0, I) prior a VAE decoder is trained against). On each step the latent is checked
    (NaN/inf raise :class:`~easrl.errors.LatentActionError` naming the env; out-of-bound
    values are clipped or rejected), decoded *once* for the whole batch, and env ``i``
    executes ``actions[i, :length[i]]``, stopping at its first done without being stepped
    again. The outputs are listed in the module docstring; their specs are declared, so
    :func:`torchrl.envs.utils.check_env_specs` passes.

    Execution paths (``execution="auto"`` picks the fastest that applies; results are
    identical, see tests/test_transform.py):

    * ``"step_chunk"``: the parent is an env with a native ``step_chunk`` method (such as
      :class:`easrl.envs.continuous_world.ContinuousWorldEnv`) and no transform sits
      before this one: the chunk's remainder runs inside the env, one tensor op per step.
    * ``"gym"``: the parent is a bare TorchRL ``GymWrapper``/``GymEnv`` of one gymnasium
      env (no frame skip, no pixels): the raw gymnasium ``step`` is called in a loop and
      TensorDicts are built only at the chunk's ends. It reads ``GymWrapper`` internals
      (``_env``, ``_output_transform``, ``read_done``...), so ``"auto"`` takes it only
      where they are as this path expects (the torchrl version it was verified with, and
      no override of ``_step`` or ``read_reward``, which it would bypass); otherwise it
      warns and takes the generic path.
    * ``"generic"``: everything else (transforms before this one, ``SerialEnv``,
      ``ParallelEnv``, other envs): ``parent.step`` + ``parent.step_mdp`` per primitive
      step with a ``"_step"`` mask for the envs still running, as
      :class:`~torchrl.envs.transforms.MultiAction` does. Pass ``execution="generic"`` to force
      it.

    Why not a :class:`~torchrl.envs.transforms.MultiAction` subclass: MultiAction runs a
    chunk's first ``L-1`` actions inside ``_inv_call`` and lets the *last* one go through
    the normal ``TransformedEnv._step``. With per-env lengths and early stops that last
    step may be skipped for every env, and a fully skipped step bypasses all transforms'
    ``_step`` (so nothing after the chunk would see it), and its stacks become ragged lazy
    stacks. This transform inverts the order: the chunk's *first* action (always
    executed: lengths are >= 1) goes through the normal path, and ``_step`` runs the
    remainder, so every outer step is a regular step and the stacks are dense
    ``[*B, L_max]`` tensors with a mask. Its spec handling and ``"_step"`` masking follow
    MultiAction's. As with MultiAction, transforms placed *before* it run once per
    primitive step, those after it once per macro step.

    Where it can sit (the TorchRL transform checklist, tests/test_transform_contract.py):

    * on one env, inside each worker (``SerialEnv(n, make_transformed)``,
      ``ParallelEnv(n, make_transformed)``) or on a batched env
      (``TransformedEnv(SerialEnv(n, make_env), transform)``, the same with
      ``ParallelEnv``): all pass :func:`~torchrl.envs.utils.check_env_specs` and give the
      same transitions world for world. Give ``ParallelEnv`` a module-level function or a
      ``functools.partial`` (it wraps a lambda in an ``EnvCreator``, which builds the env
      once more in the main process).
    * in a :class:`~torchrl.envs.transforms.Compose`, attached to an env before or after
      the Compose is built.
    * *not* offline: the inverse executes the chunk on the parent env, so ``inv`` without
      one (a replay buffer's ``extend``, a bare Compose, a model) raises a ``RuntimeError``
      that says so. ``forward`` leaves a tensordict unchanged, so collected macro
      transitions go into a replay buffer as they are (without this transform); decode
      latents offline with :meth:`decode`.
    * :meth:`clone` gives an unattached copy sharing the decoder; appended to another env
      it picks its execution path for that env.

    ``torch.compile``: pass ``compile=True`` (or a dict of :func:`torch.compile` options,
    e.g. ``compile={"mode": "reduce-overhead"}``) and the transform compiles the decode
    path (``decoder.decode``) on first use. A compiled module, ``torch.compile(decoder)``,
    is accepted too: the transform reads the decoder's sizes from its ``_orig_mod`` and
    decodes through the compiled module; a decoder compiled in place
    (``decoder.compile()``) is decoded through its compiled ``__call__``. Compiling changes
    the speed, not the actions (tests/test_transform_compile.py checks them equal to eager).

    Args:
        decoder: the :class:`~easrl.decoders.base.ActionSequenceDecoder` (any device; latents
            are moved to it and the actions back to the env's device). Its ``min_length``
            (default 1) floors the executed length: ``decoder.min_length = 3`` runs at least
            3 decoded steps per latent action.

    Keyword Args:
        latent_low, latent_high: bounds of the latent box (scalars or one per unit).
            Default ``-3.0``, ``3.0``.
        reward_mode: ``"sum"`` (``sum_i r_i``, default) or ``"discounted"``
            (``sum_i gamma**i r_i``).
        gamma: the discount of ``"discounted"`` rewards and of ``chunk_discount``
            (``gamma**k``). Default ``0.99``.
        out_of_bounds: ``"clip"`` (default) clips latents to the box before decoding;
            ``"raise"`` raises :class:`~easrl.errors.LatentActionError`.
        stack_steps: also write the per-step stacks under ``("next", "chunk")``.
        stack_keys: observation keys to stack (default: all of the parent's).
        latent_key: the policy-facing latent action key (default ``"action"``).
        action_key: the parent's primitive action key (default: the parent's only one).
        execution: ``"auto"``, ``"generic"``, ``"step_chunk"`` or ``"gym"`` (see above;
            forcing a fast path that does not apply raises).
        check_bounds: raise :class:`~easrl.errors.SpecMismatchError` when the decoder's
            action bounds differ from the parent's action spec (default ``True``: a decoder
            fit for other bounds emits actions on the wrong scale); ``False`` only warns.
        in_key: deprecated alias of ``latent_key`` (warns with a ``DeprecationWarning``;
            removed in the next release): pass ``latent_key=...`` instead.
        compile: compile the decode path with :func:`torch.compile` (``True`` for its
            defaults, or a dict of its keyword arguments); default ``False`` (eager).

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from easrl.decoders import ConstantChunkDecoder
        >>> from easrl.transform import LatentActionTransform
        >>> decoder = ConstantChunkDecoder(torch.full((5, 1), 0.5), length=5,
        ...                                latent_dim=3, action_low=-2.0, action_high=2.0)
        >>> env = TransformedEnv(GymEnv("Pendulum-v1"), LatentActionTransform(decoder))
        >>> env.action_spec.shape
        torch.Size([3])
        >>> _ = env.set_seed(0)
        >>> data = env.rollout(4)
        >>> data["action"].shape, data["next", "chunk_length"].squeeze(-1).tolist()
        (torch.Size([4, 3]), [5, 5, 5, 5])
    """

    def __init__(
        self,
        decoder: ActionSequenceDecoder,
        *,
        latent_low: float | Sequence[float] | Tensor = -3.0,
        latent_high: float | Sequence[float] | Tensor = 3.0,
        reward_mode: Literal["sum", "discounted"] = "sum",
        gamma: float = 0.99,
        out_of_bounds: Literal["clip", "raise"] = "clip",
        stack_steps: bool = False,
        stack_keys: Sequence[NestedKey] | None = None,
        latent_key: NestedKey = "action",
        action_key: NestedKey | None = None,
        execution: Literal["auto", "generic", "step_chunk", "gym"] = "auto",
        check_bounds: bool = True,
        in_key: NestedKey | None = None,
        compile: bool | dict[str, Any] = False,
    ) -> None:
        if in_key is not None:  # a deprecated alias of latent_key
            warnings.warn(
                "in_key is deprecated; use latent_key=... (removed in the next release)",
                DeprecationWarning,
                stacklevel=2,
            )
            latent_key = in_key
        compiled_module = None
        if isinstance(getattr(decoder, "_orig_mod", None), ActionSequenceDecoder):
            compiled_module, decoder = decoder, decoder._orig_mod  # torch.compile(decoder)
            if type(decoder).forward is not ActionSequenceDecoder.forward:
                raise TypeError(
                    f"torch.compile({type(decoder).__name__}) compiles its own forward(), not "
                    "decode(); pass the decoder itself with compile=True"
                )
        if not isinstance(compile, (bool, dict)):
            raise TypeError(
                f"compile must be True, False or a dict of torch.compile options, got "
                f"{type(compile).__name__}"
            )
        if not isinstance(decoder, ActionSequenceDecoder):
            raise TypeError(
                f"decoder must be an easrl.decoders.base.ActionSequenceDecoder, got "
                f"{type(decoder).__name__}; wrap your module in a subclass implementing decode()"
            )
        if reward_mode not in ("sum", "discounted"):
            raise ValueError(f"reward_mode must be 'sum' or 'discounted', got {reward_mode!r}")
        if out_of_bounds not in ("clip", "raise"):
            raise ValueError(f"out_of_bounds must be 'clip' or 'raise', got {out_of_bounds!r}")
        if execution not in _PATHS:
            raise ValueError(f"execution must be one of {_PATHS}, got {execution!r}")
        if not 0.0 < float(gamma) <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        super().__init__(
            in_keys_inv=None if action_key is None else [action_key], out_keys_inv=[latent_key]
        )
        self.decoder = decoder
        low = torch.as_tensor(latent_low, dtype=torch.float32).flatten()
        high = torch.as_tensor(latent_high, dtype=torch.float32).flatten()
        n = decoder.latent_dim
        if low.numel() == 1:
            low = low.expand(n).clone()
        if high.numel() == 1:
            high = high.expand(n).clone()
        if low.numel() != n or high.numel() != n:
            raise ValueError(
                f"latent_low/latent_high need 1 or {n} (= decoder.latent_dim) entries, got "
                f"{low.numel()} and {high.numel()}"
            )
        if not bool((low < high).all()):
            raise ValueError(f"latent_low {low.tolist()} must be < latent_high {high.tolist()}")
        self.register_buffer("latent_low", low)
        self.register_buffer("latent_high", high)
        self.reward_mode = reward_mode
        self.gamma = float(gamma)
        self.out_of_bounds = out_of_bounds
        self.stack_steps = bool(stack_steps)
        self._stack_keys_arg = None if stack_keys is None else list(stack_keys)
        self.stack_keys: list[NestedKey] = []
        self.latent_key = latent_key
        self.execution = execution
        self.check_bounds = bool(check_bounds)
        self.__dict__["_meta_cache"] = None
        # None: eager; a dict: torch.compile(decoder.decode, **options) on first use
        self.compile_options: dict[str, Any] | None = (
            dict(compile) if isinstance(compile, dict) else ({} if compile else None)
        )
        # the compiled callable (never pickled, never a submodule: rebuilt on demand)
        self.__dict__["_compiled_decode"] = compiled_module

    # -- construction from a checkpoint ------------------------------------------------
    @classmethod
    def from_checkpoint(
        cls,
        path: str | os.PathLike,
        env: Any | None = None,
        *,
        decoder_device: str | torch.device = "cpu",
        action_key: NestedKey | None = None,
        min_length: int = 1,
        **kwargs: Any,
    ) -> LatentActionTransform:
        """Build the transform from a decoder checkpoint (:func:`easrl.decoders.base.save_decoder`).

        Args:
            path: the decoder checkpoint file.
            env: optional env the transform is meant for; its action spec (size and
                bounds) is checked against the checkpoint's now. Without it the check
                runs when the transform is appended to an env.
            decoder_device: where the decoder lives.
            action_key: the env's action key (default: its only one).
            min_length: the shortest executed macro action (the decoder's ``min_length``).
            **kwargs: the other :class:`LatentActionTransform` keyword arguments.

        Raises:
            CheckpointError: the file is missing, corrupt or not a decoder.
            SpecMismatchError: the checkpoint's action size or bounds differ from ``env``'s,
                naming each difference.

        Examples:
            >>> import tempfile, torch
            >>> from easrl.decoders import RawChunkDecoder, save_decoder
            >>> path = tempfile.mkdtemp() + "/decoder.pt"
            >>> save_decoder(RawChunkDecoder(action_dim=4, chunk_length=3), path)
            >>> t = LatentActionTransform.from_checkpoint(path, latent_low=-1.0, latent_high=1.0)
            >>> t.decoder.latent_dim
            12
            >>> LatentActionTransform.from_checkpoint(path, min_length=2).decoder.min_length
            2
        """
        decoder = load_decoder(path, map_location=decoder_device)
        decoder.min_length = min_length
        transform = cls(decoder, action_key=action_key, **kwargs)
        transform._source = str(path)
        if env is not None:
            spec = env.full_action_spec
            key = action_key if action_key is not None else env.action_keys[0]
            transform._check_action_spec(spec[key], strict=transform.check_bounds)
        return transform

    def __repr__(self) -> str:
        dec = self.decoder
        path = self.execution
        try:
            if self.parent is not None and path == "auto":
                path = f"auto: {self._select_path()}"
        except Exception:  # noqa: BLE001 - not attached, or a path that does not apply
            pass
        kind = dec.kind or type(dec).__name__
        return (
            f"{type(self).__name__}(latent_dim={dec.latent_dim}, max_length={dec.max_length}, "
            f"decoder={kind!r}, execution={path!r}, reward_mode={self.reward_mode!r}, "
            f"gamma={self.gamma}, latent_key={self.latent_key!r}, "
            f"check_bounds={self.check_bounds})"
        )

    # -- spec checks ---------------------------------------------------------------------
    def _check_action_spec(self, spec: TensorSpec, strict: bool) -> None:
        dec = self.decoder
        source = getattr(self, "_source", None)
        what = f"decoder checkpoint {source!r}" if source else f"decoder {type(dec).__name__}"
        size = spec.shape[-1] if len(spec.shape) else 1
        if size != dec.action_dim:
            raise SpecMismatchError(
                f"{what} decodes actions of size {dec.action_dim}, but the environment's "
                f"action spec has size {size} (shape {tuple(spec.shape)}); fit a decoder on "
                "demos of this environment (scripts/fit_decoder.py) or pick the matching env"
            )
        space = getattr(spec, "space", None)
        if space is None or not hasattr(space, "low"):
            return
        env_low = space.low.reshape(-1, size).to("cpu", torch.float32)
        env_high = space.high.reshape(-1, size).to("cpu", torch.float32)
        diffs = []
        for name, env_b, dec_b in (
            ("low", env_low, dec.action_low.cpu()),
            ("high", env_high, dec.action_high.cpu()),
        ):
            if not torch.allclose(env_b, dec_b.expand_as(env_b), atol=1e-5):
                diffs.append(f"action {name}: env {env_b[0].tolist()} vs decoder {dec_b.tolist()}")
        if diffs:
            msg = (
                f"{what} was fit for other action bounds than the environment's: "
                + "; ".join(diffs)
                + ". Fit the decoder on demos of this environment, or rescale the env's "
                "actions (torchrl ActionScaling) before this transform"
            )
            if strict:
                raise SpecMismatchError(msg)
            warnings.warn(msg, stacklevel=3)

    def set_container(self, container: Any) -> None:
        """Attach to an env or Compose; checks the decoder against the parent's action spec."""
        try:
            super().set_container(container)
        except AttributeError as err:
            if "already set" not in str(err):
                raise
            raise AttributeError(
                f"this {type(self).__name__} is already attached to an env; give each env its "
                "own: transform.clone(), or build env and transform inside the factory of "
                "SerialEnv(n, make_env) / ParallelEnv(n, make_env) (in TorchRL's Hydra "
                "batched_env: no _partial_ on create_env_fn; see easrl.transform_config)"
            ) from None
        self.__dict__["_meta_cache"] = None
        try:
            parent = self.parent
        except AttributeError:  # inside a Compose that is not attached to an env yet
            return
        if parent is None:
            return
        spec = parent.full_action_spec
        keys = self.in_keys_inv or list(spec.keys(True, True))
        if len(keys) == 1:
            self._check_action_spec(spec[keys[0]], strict=self.check_bounds)
        self.empty_cache()

    # -- specs ---------------------------------------------------------------------------
    def transform_input_spec(self, input_spec: Composite) -> Composite:
        try:
            action_spec = input_spec["full_action_spec"]
        except KeyError as err:
            raise KeyError(f"{type(self).__name__} requires an action spec") from err
        keys = list(action_spec.keys(True, True))
        if self.in_keys_inv:
            action_key = self.in_keys_inv[0]
        elif len(keys) == 1:
            action_key = keys[0]
        else:
            raise SpecMismatchError(
                f"the environment has several action keys {keys}; pass action_key= to "
                f"{type(self).__name__} to say which one the decoded chunks drive"
            )
        leaf = action_spec[action_key]
        self._check_action_spec(leaf, strict=self.check_bounds)
        self._action_dtype = leaf.dtype
        batch = input_spec.shape
        n = self.decoder.latent_dim
        latent = Bounded(
            low=self.latent_low.to(leaf.device).expand(*batch, n).clone(),
            high=self.latent_high.to(leaf.device).expand(*batch, n).clone(),
            shape=(*batch, n),
            dtype=torch.float32,
            device=leaf.device,
        )
        if action_key != self.latent_key:
            del action_spec[action_key]
        action_spec[self.latent_key] = latent
        input_spec["full_action_spec"] = action_spec
        return input_spec

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch = observation_spec.shape
        device = observation_spec.device
        L = self.decoder.max_length
        if self.stack_steps:
            self.stack_keys = self._resolve_stack_keys(observation_spec)
        observation_spec["chunk_length"] = Bounded(
            low=0, high=L, shape=(*batch, 1), dtype=torch.int64, device=device
        )
        observation_spec["chunk_discount"] = Bounded(
            low=0.0, high=1.0, shape=(*batch, 1), dtype=torch.float32, device=device
        )
        if self.stack_steps:
            chunk = Composite(shape=(*batch, L), device=device)
            for key in self.stack_keys:
                leaf = observation_spec[key]
                chunk[key] = Unbounded(
                    shape=(*batch, L, *leaf.shape[len(batch) :]), dtype=leaf.dtype, device=device
                )
            chunk["mask"] = Bounded(
                low=0, high=1, shape=(*batch, L), dtype=torch.bool, device=device
            )
            observation_spec["chunk"] = chunk
        return observation_spec

    def _resolve_stack_keys(self, observation_spec: Composite) -> list[NestedKey]:
        """The observation keys to stack: ``stack_keys`` or all of the parent's."""
        parent_keys = [
            k
            for k in observation_spec.keys(True, True)
            if k not in ("chunk_length", "chunk_discount")
            and not (isinstance(k, tuple) and k[0] == "chunk")
        ]
        keys = list(self._stack_keys_arg) if self._stack_keys_arg is not None else parent_keys
        for key in keys:
            if key not in parent_keys:
                raise KeyError(
                    f"stack_keys entry {key!r} is not an observation of the parent env; "
                    f"its observations are {parent_keys}"
                )
        return keys

    def transform_output_spec(self, output_spec: Composite) -> Composite:
        output_spec = super().transform_output_spec(output_spec)
        if self.stack_steps:
            reward_spec = output_spec["full_reward_spec"]
            reward_keys = list(reward_spec.keys(True, True))
            if len(reward_keys) != 1:
                raise SpecMismatchError(
                    f"{type(self).__name__} supports one reward key, the env has {reward_keys}"
                )
            batch = output_spec.shape
            r = reward_spec[reward_keys[0]]
            obs = output_spec["full_observation_spec"]
            obs["chunk", "reward"] = Unbounded(
                shape=(*batch, self.decoder.max_length, *r.shape[len(batch) :]),
                dtype=r.dtype,
                device=r.device,
            )
            output_spec["full_observation_spec"] = obs
        return output_spec

    # -- reset ---------------------------------------------------------------------------
    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        batch = tensordict_reset.batch_size
        meta = self._meta()
        device = meta.reward_device
        tensordict_reset.set(
            "chunk_length", torch.zeros((*batch, 1), dtype=torch.int64, device=device)
        )
        tensordict_reset.set(
            "chunk_discount", torch.ones((*batch, 1), dtype=torch.float32, device=device)
        )
        if self.stack_steps:
            spec = meta.parent.output_spec["full_observation_spec"]
            chunk = self._zero_chunk(batch, spec, device, tensordict_reset.device)
            tensordict_reset.set("chunk", chunk)
        return tensordict_reset

    def _zero_chunk(
        self, batch: torch.Size, spec: Composite, device: Any, td_device: Any
    ) -> TensorDictBase:
        L = self.decoder.max_length
        parent = self.parent
        chunk = TensorDict({}, batch_size=(*batch, L), device=td_device)
        for key in self.stack_keys:
            leaf = spec[key]
            chunk.set(
                key,
                torch.zeros(
                    (*batch, L, *leaf.shape[len(batch) :]), dtype=leaf.dtype, device=device
                ),
            )
        r = parent.output_spec["full_reward_spec"][parent.reward_keys[0]]
        chunk.set(
            "reward",
            torch.zeros((*batch, L, *r.shape[len(batch) :]), dtype=r.dtype, device=device),
        )
        chunk.set("mask", torch.zeros((*batch, L), dtype=torch.bool, device=device))
        return chunk

    # -- decoding ------------------------------------------------------------------------
    def _check_latent(self, z: Tensor) -> Tensor:
        n = self.decoder.latent_dim
        if z.shape[-1:] != (n,):
            raise LatentActionError(
                f"latent actions must end with the decoder's latent size {n}, got shape "
                f"{tuple(z.shape)}; the policy's output layer must have {n} units"
            )
        seen = z.detach()  # a policy's output may track gradients: read it without them
        if not math.isfinite(float(seen.sum())) and not bool(torch.isfinite(seen).all()):
            bad = (~torch.isfinite(seen)).any(-1)
            where = (
                "the env" if bad.ndim == 0 else f"env index {bad.nonzero().squeeze(-1).tolist()}"
            )
            raise LatentActionError(
                f"the latent action of {where} is NaN or inf ({seen[bad].tolist()[:3]}...); the "
                "policy diverged or its inputs are not finite: check the learning rate, the "
                "observations and the loss"
            )
        low = self.latent_low.to(z.device)
        high = self.latent_high.to(z.device)
        if self.out_of_bounds == "raise":
            out = (z < low) | (z > high)
            if bool(out.any()):
                bad = out.any(-1)
                where = (
                    "the env"
                    if bad.ndim == 0
                    else f"env index {bad.nonzero().squeeze(-1).tolist()}"
                )
                raise LatentActionError(
                    f"the latent action of {where} leaves the box [{low.tolist()}, "
                    f"{high.tolist()}]: {seen[bad].tolist()[:3]}; squash the policy's output "
                    "(e.g. TanhNormal with these bounds) or use out_of_bounds='clip'"
                )
            return z
        return z.clamp(low, high)

    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        """Check, bound and decode latents ``[*B, latent_dim]`` into ``(actions, lengths)``.

        Returns ``actions [*B, L, A]`` and ``lengths [*B]`` (int64, in
        ``[decoder.min_length, L]``) on ``z``'s device.
        """
        z = self._check_latent(z)
        dec = self.decoder
        dec_device = dec.action_low.device
        with torch.no_grad():
            actions, lengths = self._decode_fn()(z.to(dec_device, torch.float32))
        actions = actions.to(z.device, getattr(self, "_action_dtype", actions.dtype))
        lengths = dec.floor_lengths(lengths).to(z.device, torch.int64)
        return actions, lengths

    def _decode_fn(self) -> Any:
        """What decodes: the compiled module or function if any, else ``decoder.decode``."""
        fn = self.__dict__.get("_compiled_decode")
        if fn is not None:
            return fn
        dec = self.decoder
        if self.compile_options is not None:
            fn = torch.compile(dec.decode, **self.compile_options)
            self.__dict__["_compiled_decode"] = fn
            return fn
        if getattr(dec, "_compiled_call_impl", None) is not None:  # decoder.compile()
            return dec  # its __call__ runs the compiled forward(), i.e. decode()
        return dec.decode

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        compiled = state.pop("_compiled_decode", None)
        if compiled is not None and self.compile_options is None:
            state["compile_options"] = {}  # a torch.compile(decoder) given: compile again
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self.__dict__.setdefault("_compiled_decode", None)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        meta = self._meta()
        z = tensordict.get(self.latent_key, None)
        if z is None:
            raise KeyError(
                f"{type(self).__name__} expected a latent action at {self.latent_key!r}; "
                f"the tensordict holds {list(tensordict.keys(True, True))}"
            )
        if z.shape[:-1] != tensordict.batch_size:
            raise LatentActionError(
                f"latent actions of shape {tuple(z.shape)} for a tensordict of batch size "
                f"{tuple(tensordict.batch_size)}: give one latent of size "
                f"{self.decoder.latent_dim} per env, shape "
                f"{(*tensordict.batch_size, self.decoder.latent_dim)} (e.g. z.squeeze(0) "
                "for an unbatched env)"
            )
        actions, lengths = self.decode(z)
        action_key = meta.action_key
        if self.latent_key != action_key:
            del tensordict[self.latent_key]
        tensordict.set(action_key, actions[..., 0, :])
        # ride along to _step (batch-indexed with the tensordict on partial steps)
        tensordict.set(_CHUNK_ACTIONS, actions)
        tensordict.set(_CHUNK_LENGTHS, lengths)
        return tensordict

    # -- execution -----------------------------------------------------------------------
    def empty_cache(self) -> None:
        super().empty_cache()
        self.__dict__["_meta_cache"] = None

    def clone(self) -> LatentActionTransform:
        out = super().clone()
        out.__dict__["_meta_cache"] = None
        return out

    def _meta(self) -> ParentMeta:
        """What the hot path needs about the parent, computed once per parent."""
        parent = self.parent
        meta = self.__dict__.get("_meta_cache")
        if meta is not None and meta.parent_id == id(parent):
            return meta
        if parent is None:
            raise RuntimeError(
                f"{type(self).__name__} has no parent env: it executes each decoded chunk on "
                "the env it is appended to, so it has no offline inverse (a replay buffer's "
                "extend, a bare Compose, a model). Append it to an env "
                "(TransformedEnv(env, transform)); to decode latents offline call "
                "transform.decode(z)"
            )
        meta = ParentMeta(self, parent)
        if self.stack_steps:  # a reset may come before the env's specs are computed
            self.stack_keys = self._resolve_stack_keys(parent.output_spec["full_observation_spec"])
        self.__dict__["_meta_cache"] = meta
        return meta

    def _select_path(self) -> str:
        """The execution path used with the current parent (see the class docstring)."""
        return self._meta().path

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.pop(_CHUNK_ACTIONS, None)
        lengths = tensordict.pop(_CHUNK_LENGTHS, None)
        if actions is None:
            raise RuntimeError(
                f"{type(self).__name__}._step found no decoded chunk: step the env through "
                "env.step / env.rollout / a collector, not by calling the transform directly"
            )
        meta = self._meta()
        L = actions.shape[-2]
        batch = next_tensordict.batch_size
        nb = len(batch)
        reward0 = next_tensordict.get(meta.reward_key)
        rewards = reward0.new_zeros((*batch, L, *reward0.shape[nb:]))
        rewards.select(nb, 0).copy_(reward0)
        stacks = None
        if self.stack_steps:
            stacks = {}
            for key in self.stack_keys:
                v = next_tensordict.get(key)
                if v.ndim == nb:
                    v = v.unsqueeze(-1)
                st = v.new_zeros((*batch, L, *v.shape[nb:]))
                st.select(nb, 0).copy_(v)
                stacks[key] = st
        if nb == 0:  # one env: plain python control flow, no masks
            outer = tensordict.get("_step", None)
            started = outer is None or bool(outer)
            k = int(started)
            if started and L > 1 and int(lengths) > 1 and not meta.any_done(next_tensordict):
                n = int(lengths)
                if meta.path == "gym":
                    k += run_gym(meta, next_tensordict, actions, n, rewards, stacks)
                else:
                    k += run_generic_single(
                        meta, tensordict, next_tensordict, actions, n, rewards, stacks
                    )
            executed = torch.full((1,), k, dtype=torch.int64, device=lengths.device)
        else:
            outer = tensordict.get("_step", None)
            if outer is None:
                started = torch.ones(batch, dtype=torch.bool, device=lengths.device)
            else:
                started = outer.reshape(batch).to(lengths.device)
            active = started & (lengths > 1) & ~meta.done_mask(next_tensordict, batch)
            executed = started.long()
            if L > 1 and bool(active.any()):
                run = run_step_chunk if meta.path == "step_chunk" else run_generic
                executed = run(
                    meta,
                    tensordict,
                    next_tensordict,
                    actions,
                    lengths,
                    active,
                    executed,
                    rewards,
                    stacks,
                )
        self._write_outputs(next_tensordict, meta.reward_key, rewards, executed, stacks, batch, L)
        return next_tensordict

    def _write_outputs(self, next_td, reward_key, rewards, executed, stacks, batch, L) -> None:
        nb = len(batch)
        if self.reward_mode == "discounted":
            w = self._weights(L, rewards, nb)
            total = (rewards * w).sum(nb)
        else:
            total = rewards.sum(nb)
        k = executed.reshape(*batch, 1)
        discount = self._gamma_powers(L, k.device)[k]  # gamma**k, float32 (a copy)
        next_td.update({reward_key: total, "chunk_length": k, "chunk_discount": discount})
        if stacks is not None:
            mask = torch.arange(L, device=k.device) < k
            chunk = TensorDict(stacks, batch_size=(*batch, L), device=next_td.device)
            chunk.set("reward", rewards)
            chunk.set("mask", mask)
            next_td.set("chunk", chunk)

    def _gamma_powers(self, L: int, device: torch.device) -> Tensor:
        """``gamma**i`` for ``i = 0..L`` (computed in float64, stored float32), cached."""
        key = (L, str(device), self.gamma)
        cache = self.__dict__.setdefault("_pow_cache", {})
        table = cache.get(key)
        if table is None:
            table = (self.gamma ** torch.arange(L + 1, dtype=torch.float64)).to(
                device, torch.float32
            )
            cache[key] = table
        return table

    def _weights(self, L: int, rewards: Tensor, nb: int) -> Tensor:
        w = self._gamma_powers(L, rewards.device)[:L].to(rewards.dtype)
        return w.view(L, *[1] * (rewards.ndim - nb - 1))
