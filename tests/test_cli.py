"""The ``unison`` command line, run through its installed entry point as a user would."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

UNISON = shutil.which("unison") or ""


def run_cli(*args, cwd=None):
    cmd = [UNISON, *args] if UNISON else [sys.executable, "-m", "unison.scripts.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=cwd)


def png_size(path):
    """(width, height) read from the PNG header: no image library needed."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_help_lists_every_subcommand():
    from unison.scripts.cli import COMMANDS

    r = run_cli("--help")
    assert r.returncode == 0
    for name in COMMANDS:
        assert name in r.stdout
        sub = run_cli(name, "--help")
        assert sub.returncode == 0 and "usage: unison " + name in sub.stdout


def test_demo_prints_the_table_and_writes_the_figure(tmp_path):
    r = run_cli("demo", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    for family in ("dubins", "clothoid", "ph"):
        assert family in r.stdout
    w, h = png_size(tmp_path / "curves_2d.png")
    assert w > 400 and h > 200
    # The flown episode: the summary table, its last frame and the animation.
    assert "arrival spread" in r.stdout and "uav_2" in r.stdout
    assert "no threats" in r.stdout and "none threats" not in r.stdout
    assert png_size(tmp_path / "episode.png") == (800, 800)
    gif = (tmp_path / "episode.gif").read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and gif.count(b"\x21\xf9\x04") >= 2
    from PIL import Image

    # --frames defaults to 40, shown at the env's 10 frames per second
    with Image.open(tmp_path / "episode.gif") as im:
        assert im.n_frames == 40 and im.size == (800, 800)
        for k in range(im.n_frames):
            im.seek(k)
            assert im.info["duration"] == 100


@pytest.mark.parametrize("args", [["demo", "--bogus"], ["no-such-command"]])
def test_bad_usage_exits_2_with_one_message(args):
    r = run_cli(*args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and r.stderr.strip()


def test_render_writes_an_animated_gif(tmp_path):
    out = tmp_path / "ep.gif"
    r = run_cli("render", "--policy", "random", "--n-uavs", "2", "--max-steps", "30",
                "--frames", "5", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "(5 frames)" in r.stdout
    data = out.read_bytes()
    # GIF header, and one graphic-control block per frame (>= 2 frames)
    assert data[:6] in (b"GIF87a", b"GIF89a") and data.count(b"\x21\xf9\x04") >= 2
    assert not list(tmp_path.glob(".*tmp*")), "temporary file left behind"
    bad = run_cli("render", "--out", str(tmp_path / "ep.avi"))
    assert bad.returncode == 2 and ".gif or .mp4" in bad.stderr and "Traceback" not in bad.stderr


def test_reward_weights_from_the_command_line(tmp_path):
    import argparse

    from unison.envs import EnvConfig
    from unison.scripts.envargs import REWARD_WEIGHTS, add_env_arguments, env_config

    p = argparse.ArgumentParser()
    add_env_arguments(p)
    cfg = env_config(p.parse_args(["--w-replan", "0.05", "--w-timeout", "3"]))
    assert cfg["w_replan"] == 0.05 and cfg["w_timeout"] == 3.0
    assert not set(REWARD_WEIGHTS) - {f for f in EnvConfig.__dataclass_fields__}
    # unset weights stay the env's defaults (absent from the saved config)
    assert "w_arrival" not in env_config(p.parse_args([]))
    bad = run_cli("render", "--w-intrusion", "-1", "--out", str(tmp_path / "x.gif"))
    assert bad.returncode == 2 and "w_intrusion" in bad.stderr and "Traceback" not in bad.stderr
