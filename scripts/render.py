"""``unison render``: a video (animated GIF) of one episode of a policy.

The policy is ``planner``, ``random`` or a run directory from ``unison train``;
the environment comes from the same flags as ``train`` and ``evaluate``. The
frames are the env's own ``rgb_array`` rendering. MP4 needs the optional
``imageio-ffmpeg`` package; a ``.gif`` path always works.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from .envargs import add_env_arguments, env_config


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_env_arguments(p)
    p.add_argument("--policy", default="planner",
                   help="'planner', 'random' or a run directory from 'unison train'")
    p.add_argument("--seed", type=int, default=0, help="episode seed")
    p.add_argument("--frames", type=int, default=60,
                   help="frames in the video, the first and last step included")
    p.add_argument("--fps", type=int, default=10)
    p.add_argument("--out", default="out/episode.gif", help="video file (.gif or .mp4)")


def record_episode(env: Any, agent: Any, seed: int, n_frames: int = 60) -> list:
    """Play one episode and return ``n_frames`` RGB frames spread evenly over it, the
    first (step 0) and the last (the end of the episode) included; an episode of
    fewer steps gives one frame per step. ``env`` must have
    ``render_mode="rgb_array"``.

    The episode is played twice: once by ``agent`` to learn its length and the
    extent of the flight, then again from the same seed with the recorded actions
    (the env is deterministic), rendering only the chosen steps. So the frames are
    exactly as many as asked and the renderer's view, fixed before the first
    frame, holds every path the episode draws."""
    if isinstance(n_frames, bool) or int(n_frames) != n_frames or n_frames < 1:
        raise ValueError(f"n_frames must be an integer >= 1, got {n_frames!r}")
    obs, infos = env.reset(seed=seed)
    agent.reset(env, obs, infos)
    actions = []
    limit = 10 * env.max_steps + 10
    while env.agents and len(actions) < limit:
        act = agent.act(obs)
        # a policy may hand out views of a buffer it reuses
        actions.append({a: v.copy() if isinstance(v, np.ndarray) else v
                        for a, v in act.items()})
        obs, *_ = env.step(act)
    n_steps = int(env.world.k)  # steps of dt: in events mode a step spans several
    env.render()  # the view now covers the whole flight, before the first frame is drawn
    if n_frames == 1:
        wanted = {n_steps}
    else:
        wanted = set(np.round(np.linspace(0, n_steps, int(n_frames))).astype(int).tolist())
    env.reset(seed=seed)
    frames = []

    def draw(e):
        if e.world.k in wanted:
            frames.append(e.render())

    draw(env)
    env.on_world_step = draw
    try:
        for act in actions:
            if not env.agents:
                break
            env.step(act)
    finally:
        env.on_world_step = None
    if env.world.k < n_steps or len(frames) == 0:  # the replay ended early: still end on it
        frames.append(env.render())
    return frames


def _check_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, got {path.name!r}")
    return suffix


def write_video(frames: list, path: str | Path, fps: int = 10) -> Path:
    """GIF (always) or MP4 (with imageio-ffmpeg), written through a temporary file."""
    import imageio.v2 as imageio

    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps}")
    path = Path(path)
    suffix = _check_suffix(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{suffix}")
    if suffix == ".gif":
        # imageio's GIF writer takes the frame duration in milliseconds
        imageio.mimsave(tmp, frames, duration=1000.0 / fps, loop=0)
    else:
        try:
            imageio.mimsave(tmp, frames, fps=fps)
        except (ImportError, ValueError, RuntimeError) as e:
            tmp.unlink(missing_ok=True)
            raise ValueError(f"writing MP4 needs the imageio-ffmpeg package ({e}); "
                             f"use a .gif path") from None
    tmp.replace(path)
    return path


def run(args: argparse.Namespace) -> int:
    from unison.envs import parallel_env

    from .evaluate import make_agent, policy_env_kwargs

    _check_suffix(Path(args.out))  # before the episode is played, not after
    kw, _ = policy_env_kwargs(env_config(args), args.policy)  # the policy's own interface
    kw["render_mode"] = "rgb_array"
    env = parallel_env(**kw)
    agent = make_agent(args.policy, env, args.seed)
    frames = record_episode(env, agent, args.seed, args.frames)
    summary = env.summary
    env.close()
    out = write_video(frames, args.out, args.fps)
    print(f"wrote {out} ({len(frames)} frames); arrival spread {summary['spread']:.3g} s, "
          f"lost-separation pair-steps {summary['collisions']}, intrusion steps "
          f"{summary['intrusions']}")
    return 0
