"""A trained stable-baselines3 policy acting for every UAV (parameter sharing)."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .base import Agent

ALGORITHMS = ("ppo", "sac")


def _algorithm_class(name: str):
    import stable_baselines3 as sb3

    name = name.lower()
    if name not in ALGORITHMS:
        raise ValueError(f"algo must be one of {ALGORITHMS}, got {name!r}")
    return {"ppo": sb3.PPO, "sac": sb3.SAC}[name]


def resolve_model(model_path: str | Path) -> tuple[Path, dict]:
    """The model file and the training config for ``model_path``: a run directory
    written by ``unison train`` (``model.zip`` + ``config.json``) or a ``.zip``
    next to such a config. Raises ``ValueError`` with what is missing or damaged."""
    p = Path(model_path)
    if p.is_dir():
        run_dir, model = p, p / "model.zip"
    else:
        model = p if p.suffix == ".zip" else p.with_suffix(".zip")
        run_dir = model.parent.parent if model.parent.name == "checkpoints" else model.parent
    if not model.is_file():
        raise ValueError(f"model_path: no trained model at {model} (expected a directory "
                         f"written by 'unison train' or a .zip file)")
    if not zipfile.is_zipfile(model):
        raise ValueError(f"model_path: {model} is not a valid model archive (damaged or "
                         f"not written by stable-baselines3)")
    cfg_file = run_dir / "config.json"
    config: dict = {}
    if cfg_file.is_file():
        try:
            config = json.loads(cfg_file.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"model_path: {cfg_file} is not valid JSON ({e})") from None
    return model, config


class SB3Agent(Agent):
    """Loads a model trained by ``unison train`` and acts for every live agent.

    Args:
        model_path: run directory or ``.zip`` (see :func:`resolve_model`).
        deterministic: act with the policy's mode rather than sampling.
        algo: ``"ppo"`` or ``"sac"``; default: the one in the run's config.json.

    Raises:
        ValueError: when the model is missing or damaged, or its spaces do not
            match the env it is reset with.
    """

    name = "sb3"

    def __init__(self, model_path: str | Path, deterministic: bool = True,
                 algo: str | None = None):
        model_file, self.config = resolve_model(model_path)
        algo = algo or self.config.get("algo", "ppo")
        try:
            self.model = _algorithm_class(algo).load(str(model_file), device="cpu")
        except (ValueError, KeyError, zipfile.BadZipFile, RuntimeError) as e:
            raise ValueError(f"model_path: could not load {model_file} as {algo}: {e}") from None
        self.deterministic = bool(deterministic)
        self.name = Path(model_path).name or "sb3"

    def reset(self, env, observations, infos=None) -> None:
        a = env.possible_agents[0]
        if env.observation_space(a).shape != self.model.observation_space.shape:
            raise ValueError(
                f"the model expects observations of shape {self.model.observation_space.shape}, "
                f"the env gives {env.observation_space(a).shape}: evaluate it on the "
                f"configuration it was trained with (see its config.json)")
        if env.action_space(a) != self.model.action_space:
            raise ValueError(f"the model's action space {self.model.action_space} differs from "
                             f"the env's {env.action_space(a)}")

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, Any]:
        if not observations:
            return {}
        agents = list(observations)
        batch = np.stack([observations[a] for a in agents])
        actions, _ = self.model.predict(batch, deterministic=self.deterministic)
        return {a: actions[i] for i, a in enumerate(agents)}
