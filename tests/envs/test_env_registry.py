"""Name-based env construction and its errors."""

import pytest

from easrl.envs import ENV_NAMES, is_fetch, make_env
from easrl.errors import UnknownEnvError


def test_unknown_name_suggests_the_closest():
    with pytest.raises(UnknownEnvError, match="Did you mean 'FetchReach'"):
        make_env("FetchReech")
    with pytest.raises(KeyError, match="Known environments"):
        make_env("CartPole")


def test_is_fetch():
    assert is_fetch("FetchPush") and not is_fetch("ContinuousWorld-DownOnly")
    assert len(ENV_NAMES) == 11
