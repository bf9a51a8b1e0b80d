"""Shared test setup: one torch thread (CI has 2 cores), wandb off, artifacts in tmp dirs."""

import os

os.environ.setdefault("WANDB_MODE", "disabled")
os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

torch.set_num_threads(1)
