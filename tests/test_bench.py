"""The env benchmark: argument checks, and (with mpe2 installed) a tiny run whose
figures are the medians of its rounds."""

from __future__ import annotations

import numpy as np
import pytest
from unison.scripts.bench_env import bench_env


def test_bench_env_refuses_a_bad_repeat_count():
    with pytest.raises(ValueError, match="repeats"):
        bench_env(sizes=(2,), families=("dubins",), seconds=0.01, repeats=0)


def test_bench_env_reports_medians_of_its_rounds(capsys):
    pytest.importorskip("mpe2.simple_spread_v3")
    out = bench_env(sizes=(2,), families=("dubins",), seconds=0.05, repeats=3)
    fig = out[("dubins", 2)]
    rounds = fig["rounds"]
    assert len(rounds) == 3 and all(r[0] > 0 and r[3] > 0 for r in rounds)
    assert fig["random_ratio"] == pytest.approx(np.median([r[3] / r[0] for r in rounds]))
    assert fig["keep"] == pytest.approx(np.median([r[1] for r in rounds]))
    assert "medians of 3 rounds" in capsys.readouterr().out


def test_bench_scale_rows_and_ratio(capsys):
    from unison.scripts.bench_plan import bench_plan, bench_scale

    out = bench_scale(ns=(3, 6), threat_uavs=4, n_threats=1)
    assert [r["n"] for r in out["free"]] == [3, 6] and out["threats"][0]["n_threats"] == 1
    assert out["ratio"] == pytest.approx(out["free"][1]["time"] / out["free"][0]["time"])
    assert all(r["us_per_uav_length"] > 0 for r in out["free"] + out["threats"])
    assert "6 / 3 free-space UAVs" in capsys.readouterr().out
    with pytest.raises(ValueError, match="repeats"):
        bench_plan((3,), repeats=0)
    with pytest.raises(ValueError, match="n_threats"):
        bench_plan((3,), n_threats=-1)


def test_bench_clutter_counts_ok_plans_that_pass_the_check(capsys):
    from unison.scripts.bench_plan import bench_clutter

    rows = bench_clutter([("dubins", 4)], seeds=[100], n_threats=2)
    assert len(rows) == 1 and rows[0]["seeds"] == 1
    assert rows[0]["ok"] + len(rows[0]["failures"]) == 1
    assert "ok+check" in capsys.readouterr().out
    with pytest.raises(ValueError, match="seeds"):
        bench_clutter([("dubins", 4)], seeds=[])
