"""The PettingZoo environment of simultaneous arrival (and its codecs).

``parallel_env(**config)`` returns the :class:`SimultaneousArrivalEnv`
(a ``pettingzoo.ParallelEnv``), ``env(**config)`` its AEC form; both accept the
fields of :class:`EnvConfig` as keywords (``max_cycles`` is an alias of
``max_steps``), so this module works with PettingZoo's ``max_cycles_test``.
"""

from __future__ import annotations

from typing import Any

from .actions import ActionCodec, Decoded
from .arrival_env import SimultaneousArrivalEnv
from .config import EnvConfig

__all__ = ["ActionCodec", "Decoded", "EnvConfig", "SimultaneousArrivalEnv", "env",
           "parallel_env"]


def parallel_env(**config: Any) -> SimultaneousArrivalEnv:
    """The parallel environment; keywords are :class:`EnvConfig` fields."""
    return SimultaneousArrivalEnv(**config)


def env(**config: Any):
    """The AEC form of :func:`parallel_env` (``pettingzoo.utils.parallel_to_aec``)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(**config))
