"""What a user reads: the episode frames, the GIF, evaluate's table and plot, the
startup notice and the error wording, each read back independently of the code
that wrote it (PIL for the GIF, matplotlib artists for the plots, text columns)."""

from __future__ import annotations

import io
import json
import math
import re

import numpy as np
import pytest
from test_cli import run_cli
from unison.agents import PlannerAgent, RandomAgent
from unison.envs import EnvConfig, parallel_env, rendering
from unison.scripts.render import record_episode, write_video


def _axes_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


# -- frames and the GIF --------------------------------------------------------------


def test_default_render_size_and_frame_size():
    assert EnvConfig().render_size == (800, 800)
    env = parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (800, 800, 3)
    env.close()


@pytest.mark.parametrize("n_frames", [1, 2, 7, 40])
def test_record_episode_gives_the_frames_asked_first_and_last_included(monkeypatch, n_frames):
    times = []
    orig = rendering.Renderer.render

    def spy(self, env):
        times.append(env.world.t)
        return orig(self, env)

    monkeypatch.setattr(rendering.Renderer, "render", spy)
    env = parallel_env(render_mode="rgb_array", render_size=(120, 120))
    frames = record_episode(env, PlannerAgent(env), 0, n_frames)
    assert len(frames) == n_frames
    end = env.world.t
    shown = times[1:]  # the first render fixes the view after the rehearsal
    assert len(shown) == n_frames and shown[-1] == end
    if n_frames > 1:
        assert shown[0] == 0.0
        assert np.all(np.diff(shown) > 0)
    env.close()


def test_record_episode_replays_the_episode_it_rehearsed():
    env = parallel_env(render_mode="rgb_array", render_size=(100, 100), threats="popup",
                       n_threats=2, n_uavs=2, max_steps=80)
    record_episode(env, RandomAgent(seed=4), 3, 5)
    replayed = env.summary
    env2 = parallel_env(threats="popup", n_threats=2, n_uavs=2, max_steps=80)
    from unison.agents.base import run_episode

    run_episode(env2, RandomAgent(seed=4), seed=3)
    assert replayed["path_lengths"] == env2.summary["path_lengths"]
    assert replayed["collisions"] == env2.summary["collisions"]


@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_record_episode_rejects_a_bad_frame_count(bad):
    env = parallel_env(render_mode="rgb_array", render_size=(100, 100))
    with pytest.raises(ValueError, match="n_frames"):
        record_episode(env, PlannerAgent(env), 0, bad)


@pytest.mark.parametrize("fps", [5, 10, 20])
def test_gif_frame_delay_is_one_over_fps_read_back_with_pil(tmp_path, fps):
    from PIL import Image

    frames = [np.full((32, 32, 3), 40 * k, dtype=np.uint8) for k in range(4)]
    path = write_video(frames, tmp_path / "a.gif", fps=fps)
    with Image.open(path) as im:
        assert im.n_frames == 4
        for k in range(im.n_frames):
            im.seek(k)
            assert im.info["duration"] == 1000 / fps


def test_the_view_is_fixed_over_the_episode_and_holds_the_flight(monkeypatch):
    # pop-up threats revealed on the way make the planner replan off its first plan
    limits = []
    orig = rendering.Renderer.render

    def spy(self, env):
        img = orig(self, env)
        limits.append((self.ax.get_xlim(), self.ax.get_ylim()))
        return img

    monkeypatch.setattr(rendering.Renderer, "render", spy)
    env = parallel_env(render_mode="rgb_array", render_size=(160, 160), threats="popup",
                       n_threats=2)
    record_episode(env, PlannerAgent(env), 0, 6)
    assert env.summary["replans"] and max(env.summary["replans"]) > 0
    assert len(limits) == 7 and all(lim == limits[1] for lim in limits[1:])
    (x0, x1), (y0, y1) = limits[1]
    flown = env.world.pose[: env.world.k + 1, :, :2].reshape(-1, 2)
    assert flown[:, 0].min() > x0 and flown[:, 0].max() < x1
    assert flown[:, 1].min() > y0 and flown[:, 1].max() < y1
    env.close()


# -- what a frame says -----------------------------------------------------------------


@pytest.mark.parametrize("family", ["dubins", "dubins3d"])
def test_frames_have_a_title_units_and_a_legend(family):
    env = parallel_env(family=family, dim=3 if family.endswith("3d") else 2,
                       render_mode="rgb_array", render_size=(200, 200), threats="mixed",
                       n_threats=2)
    env.reset(seed=1)
    env.render()
    r = env._renderer
    title = r.ax.get_title()
    assert ("Dubins" in title) and "t = 0.0 s" in title
    assert r.ax.get_xlabel() == "x (units)" and r.ax.get_ylabel() == "y (units)"
    if family == "dubins3d":
        assert r.ax.get_zlabel() == "z (units)"
    assert len(r.fig.legends) == 1
    labels = [t.get_text() for t in r.fig.legends[0].get_texts()]
    for want in ("uav_0", "target", "UAV now", "flown", "known threat",
                 "pop-up threat, hidden", "pop-up threat, revealed"):
        assert want in labels
    assert any(t.startswith("sensor range") for t in labels)
    # another frame does not pile up legends
    env.step({})
    env.render()
    assert len(r.fig.legends) == 1
    env.close()


def test_popup_threats_are_drawn_hidden_then_revealed_with_their_time():
    # seed 1: both pop-up threats lie beyond the sensors at the start
    env = parallel_env(family="ph", threats="popup", n_threats=2, render_mode="rgb_array",
                       render_size=(160, 160))
    obs, infos = env.reset(seed=1)
    agent = PlannerAgent(env)
    agent.reset(env, obs, infos)
    env.render()
    ax = env._renderer.ax
    dashed = [p for p in ax.patches if p.get_linestyle() == "--" and p.get_facecolor()[3] == 0]
    assert len(dashed) == 2 and not _axes_texts(ax)
    revealed_in = {}
    while env.agents:
        obs, _, _, _, infos = env.step(agent.act(obs))
        for info in infos.values():
            for j in info.get("revealed_threats", ()):
                revealed_in.setdefault(j, env.world.t)
    assert revealed_in, "the scenario revealed no threat"
    env.render()
    for j, t in revealed_in.items():
        assert math.isclose(env.world.revealed_at[j], t)
        assert f"revealed at t = {t:.1f} s" in _axes_texts(ax)
    filled = [p for p in ax.patches if p.get_linestyle() != "--" and p.get_facecolor()[3] > 0]
    assert len(filled) == len(revealed_in)
    env.close()


def test_a_reset_world_forgets_the_reveal_times():
    env = parallel_env(family="ph", threats="popup", n_threats=2)
    obs, infos = env.reset(seed=1)
    agent = PlannerAgent(env)
    agent.reset(env, obs, infos)
    while env.agents:
        obs, *_ = env.step(agent.act(obs))
    assert np.isfinite(env.world.revealed_at).any()
    env.reset(seed=1)
    assert np.isnan(env.world.revealed_at).all()


# -- evaluate's table and plot -------------------------------------------------------


def _results():
    from unison.scripts.evaluate import METRICS

    rows = {"planner": (0.2436, 0.35), "random": (62.4, 24.6), "runs/popup-ppo-long": (1e4, 3e3)}
    out = {}
    for name, (mean, ci) in rows.items():
        r = {}
        for k, m in enumerate(METRICS):
            r[f"{m}_mean"] = mean * (k + 1) * (-1 if m == "return" else 1)
            r[f"{m}_ci95"] = ci * (k + 1) * 3  # intervals wider than the means
        out[name] = r
    return out


def _cells(line: str) -> list[re.Match]:
    # a cell is words separated by single spaces; columns are 2+ spaces apart
    return list(re.finditer(r"\S+(?: \S+)*", line))


def test_evaluate_table_columns_align_under_their_headers():
    from unison.scripts.evaluate import METRICS, format_table

    lines = format_table(_results()).splitlines()
    head, rule, *rows = lines
    assert set(rule) == {"-"} and len(rule) == len(head)
    h = _cells(head)
    assert len(h) == 1 + len(METRICS)
    for line in rows:
        c = _cells(line)
        assert len(c) == len(h), line
        assert c[0].start() == h[0].start()
        assert [m.end() for m in c[1:]] == [m.end() for m in h[1:]], (head, line)
    assert "spread (s)" in head and "collisions (pair-steps)" in head


def test_error_bars_of_counts_stop_at_zero_read_back_from_the_plot():
    from matplotlib.container import ErrorbarContainer
    from unison.scripts.evaluate import METRICS, NON_NEGATIVE, bar_figure

    res = _results()
    fig = bar_figure(res)
    for ax, m in zip(fig.axes, METRICS):
        bars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        assert len(bars) == 1
        segs = np.concatenate([lc.get_segments() for lc in bars[0].lines[2]])
        lows, highs = segs[:, :, 1].min(axis=1), segs[:, :, 1].max(axis=1)
        means = np.array([res[n][f"{m}_mean"] for n in res])
        cis = np.array([res[n][f"{m}_ci95"] for n in res])
        np.testing.assert_allclose(highs, means + cis)
        if m in NON_NEGATIVE:
            assert lows.min() >= 0.0
            # a count axis shows no negative values, even when every count is 0
            assert ax.get_ylim()[0] == 0.0 and ax.get_ylim()[1] >= 1.0
        else:
            np.testing.assert_allclose(lows, means - cis)
        assert "(" in ax.get_ylabel() and ax.get_xlabel() == "policy"


# -- text -----------------------------------------------------------------------------


def test_params_are_printed_to_four_significant_digits():
    from unison.scripts.figures import format_params

    got = format_params({"word": "RSR", "radius": 2.0, "segments": (2.0537904824909137,
                         9.66224527988306), "solution": 0, "ok": True})
    assert got == "word=RSR, radius=2, segments=(2.054, 9.662), solution=0, ok=True"


def test_compile_notice_speaks_only_when_numba_compiles():
    from numba import njit
    from unison.scripts.startup import HEADER, CompileNotice

    @njit(cache=False)
    def twice(x):
        return 2.0 * x

    buf = io.StringIO()
    with CompileNotice(buf) as notice:
        with notice.stage("first"):
            twice(1.0)
        with notice.stage("second"):
            twice(2.0)  # compiled already: nothing to say
    lines = buf.getvalue().splitlines()
    assert lines[0] == HEADER and len(lines) == 2
    assert lines[1].startswith("  first: 1 kernel compiled in ")
    buf2 = io.StringIO()
    with CompileNotice(buf2) as notice, notice.stage("again"):
        twice(3.0)
    assert buf2.getvalue() == ""


def test_train_asks_for_whole_rollouts_so_the_bar_total_is_what_it_trains(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    from unison.scripts.train import train

    cfg = {"family": "dubins", "dim": 2, "threats": "none", "n_uavs": 2, "max_steps": 40,
           "action_mode": "continuous", "initial_plan": "shortest"}
    model = train(cfg, tmp_path, timesteps=100, n_envs=1, progress_bar=False,
                  algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1})
    # one rollout is 32 steps of 2 sub-envs
    assert model.num_timesteps == 128
    # the total the progress bar is given is the one reached
    assert model._total_timesteps == model.num_timesteps


@pytest.mark.parametrize("cmd", ["train", "evaluate", "render"])
def test_a_missing_scenario_file_is_worded_as_in_plan(tmp_path, cmd):
    missing = str(tmp_path / "missing.toml")
    args = [cmd, "--scenario", missing]
    if cmd == "train":
        args += ["--out", str(tmp_path / "run")]
    if cmd == "render":
        args += ["--out", str(tmp_path / "x.gif")]
    r = run_cli(*args)
    plan = run_cli("plan", "--scenario", missing)
    assert r.returncode == 2 == plan.returncode
    assert "Errno" not in r.stderr and "Traceback" not in r.stderr
    assert r.stderr.split("error: ", 1)[1] == plan.stderr.split("error: ", 1)[1]


def test_a_missing_policy_names_the_flag(tmp_path):
    r = run_cli("evaluate", "--policy", str(tmp_path / "nonexistent"), "--episodes", "1")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--policy" in r.stderr and "model_path" not in r.stderr


def test_a_residual_run_starts_at_the_planner_and_is_scored_against_it(tmp_path):
    """``unison train --action-reference planner`` records the residual's defaults:
    returns against the planner's episode, and a prior on the planner and keep;
    uniform logits can be asked for."""
    base = ["train", "--threats", "popup", "--n-uavs", "2", "--action-reference", "planner",
            "--timesteps", "64", "--n-steps", "32", "--batch-size", "32", "--n-envs", "1",
            "--no-progress"]
    r = run_cli(*base, "--out", str(tmp_path / "a"))
    assert r.returncode == 0, r.stderr
    cfg = json.loads((tmp_path / "a" / "config.json").read_text())
    assert cfg["env"]["return_reference"] == "planner"
    assert cfg["action_prior"] == [0.4, 0.4]
    r = run_cli(*base, "--action-prior", "none", "--return-reference", "plan",
                "--out", str(tmp_path / "b"))
    assert r.returncode == 0, r.stderr
    cfg = json.loads((tmp_path / "b" / "config.json").read_text())
    assert "action_prior" not in cfg and "return_reference" not in cfg["env"]
    r = run_cli(*base, "--action-prior", "0.9,0.3", "--out", str(tmp_path / "c"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--action-prior: expected" in r.stderr
