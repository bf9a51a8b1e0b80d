"""ContinuousWorld's settings: its variants, its observation keys and its physics.

:data:`VARIANTS` names the start / goal layouts of
:class:`~easrl.envs.continuous_world.ContinuousWorldEnv` (:func:`check_variant` validates a
name), :data:`OBSERVATION_KEYS` its observation entries, and :class:`ContinuousWorldPhysics`
holds its physical constants (the env's ``**physics`` keyword arguments). The physics and
the variants themselves are described in :mod:`easrl.envs.continuous_world`.

Examples:
    >>> from easrl.envs.cw_physics import ContinuousWorldPhysics, check_variant
    >>> check_variant("WallGap"), ContinuousWorldPhysics(dt=0.2).cruise_step
    ('WallGap', 0.1)
"""

from __future__ import annotations

import dataclasses
import difflib

from easrl.envs.batched_world import WorldPhysics

__all__ = ["OBSERVATION_KEYS", "VARIANTS", "ContinuousWorldPhysics", "check_variant"]

VARIANTS: tuple[str, ...] = (
    "DownAndUp",
    "DownOnly",
    "PushedDownAndUp",
    "PushedDownOnly",
    "WallGap",
)
OBSERVATION_KEYS: tuple[str, ...] = ("observation", "achieved_goal", "desired_goal")


@dataclasses.dataclass(frozen=True)
class ContinuousWorldPhysics(WorldPhysics):
    """Physical constants of ContinuousWorld (all keyword arguments of the env).

    Attributes:
        dt: time step (s).
        accel: acceleration at ``|action| = 1`` (units/s^2).
        damping: linear damping (1/s); velocity is multiplied by ``1 - damping * dt``.
        max_speed: per-axis speed limit (units/s).
        box_size: half width of the square box ``[-box_size, box_size]^2``.
        goal_radius: the goal is reached when ``|p - g| <= goal_radius``.
        corner_inset: distance of starts (both axes) and goals (x) from the walls.
        goal_wall_gap: distance of goals from the top/bottom wall.
        start_jitter: half width of the uniform jitter on start positions.
        goal_jitter_x: half width of the uniform jitter on goal x.
        goal_jitter_y: half width of the uniform jitter on goal y.
        wall_half_thickness: WallGap only: the wall spans ``|x| < wall_half_thickness``.
        gap_low: WallGap only: lower end of the gap in the wall.
        gap_high: WallGap only: upper end of the gap in the wall.
        goal_fraction: how far along the way from the start to the variant's goal corner
            the goal sits, in ``(0, 1]`` (1: the corner itself; smaller values give nearer
            goals, the easy rungs of a search-difficulty ladder).

    Examples:
        >>> ContinuousWorldPhysics().cruise_step
        0.05
    """

    _world = "ContinuousWorld"
    dt: float = 0.1
    accel: float = 0.5
    damping: float = 0.5
    max_speed: float = 0.5
    box_size: float = 1.0
    goal_radius: float = 0.15
    corner_inset: float = 0.2
    goal_wall_gap: float = 0.1
    start_jitter: float = 0.05
    goal_jitter_x: float = 0.05
    goal_jitter_y: float = 0.02
    wall_half_thickness: float = 0.05
    gap_low: float = -1.0
    gap_high: float = -0.6
    goal_fraction: float = 1.0

    def __post_init__(self) -> None:
        positive = ("dt", "accel", "max_speed", "box_size", "goal_radius")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"physics {name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.damping * self.dt < 1:
            raise ValueError(
                f"physics damping * dt must lie in [0, 1), got {self.damping * self.dt}; "
                "lower damping or dt"
            )
        if not 0 < self.goal_fraction <= 1:
            raise ValueError(
                f"physics goal_fraction must lie in (0, 1] (the share of the way from the start "
                f"to the goal corner), got {self.goal_fraction}"
            )
        if self.gap_low >= self.gap_high:
            raise ValueError(
                f"physics gap_low ({self.gap_low}) must be below gap_high ({self.gap_high})"
            )

    @property
    def decay(self) -> float:
        """Per-step velocity factor ``1 - damping * dt``."""
        return 1.0 - self.damping * self.dt


def check_variant(variant: str) -> str:
    """Return ``variant`` if it is a ContinuousWorld variant, else raise a clear error.

    Examples:
        >>> check_variant("DownOnly")
        'DownOnly'
    """
    if variant in VARIANTS:
        return variant
    from easrl.errors import UnknownEnvError

    close = difflib.get_close_matches(str(variant), VARIANTS, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise UnknownEnvError(
        f"unknown ContinuousWorld variant {variant!r}.{hint} Valid variants: {', '.join(VARIANTS)}"
    )
