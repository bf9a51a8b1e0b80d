"""Algorithm configs for tests, from core fields and the groups' settings by flat names.

``sac_config(prior="learned", demo_fraction=0.5)`` is ``SACConfig(prior=SACPriorConfig(
kind="learned"), demos=SACDemosConfig(fraction=0.5))``: the flat names are those of the
configs written before the groups (:data:`easrl.config.FLAT_SAC_KEYS`), upgraded by
:func:`easrl.config.upgrade_config`, so the tests also exercise that path.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass

from easrl.config import PPOConfig, SACConfig, config_from_dict


def _plain(settings: dict[str, object]) -> dict[str, object]:
    return {k: asdict(v) if is_dataclass(v) else v for k, v in settings.items()}


def sac_config(**settings: object) -> SACConfig:
    """A :class:`~easrl.config.SACConfig` (see the module docstring)."""
    return config_from_dict({"algo": {"name": "sac", **_plain(settings)}}).algo


def ppo_config(**settings: object) -> PPOConfig:
    """A :class:`~easrl.config.PPOConfig` (see the module docstring)."""
    return config_from_dict({"algo": {"name": "ppo", **_plain(settings)}}).algo
