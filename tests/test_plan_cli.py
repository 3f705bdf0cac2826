"""``unison plan`` through its installed entry point: the table against the plan
computed in-process and against independent samplings, the figures, bad input."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

UNISON = shutil.which("unison") or ""

# Two UAVs whose straight-ish paths cross at different times (the pair is safe at
# equal time), one threat away from both: the cluttered figure is drawn.
CROSSING_TOML = """\
name = "crossing-pair"
family = "dubins"

[[uavs]]
start = [0.0, 0.0, 0.0]
target = [40.0, 20.0, 0.0]
safety_radius = 1.0
sensor_radius = 10.0

[[uavs]]
start = [12.0, 20.0, 0.0]
target = [52.0, 0.0, 0.0]
safety_radius = 1.0
sensor_radius = 10.0

[[threats]]
type = "circle"
center = [20.0, 40.0]
radius = 3.0
"""

FLIGHT_3D_TOML = """\
family = "dubins3d"

[[uavs]]
start = [0.0, 0.0, 0.0, 0.0, 0.0]
target = [40.0, 10.0, 8.0, 0.5, 0.0]
kappa_max = 0.2
safety_radius = 1.5

[[uavs]]
start = [0.0, 15.0, 0.0, 0.0, 0.0]
target = [40.0, 28.0, 5.0, 0.0, 0.0]
kappa_max = 0.2
safety_radius = 1.5
"""


def run_cli(*args):
    cmd = [UNISON, *args] if UNISON else [sys.executable, "-m", "unison.scripts.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def png_size(path):
    """(width, height) from the PNG header (signature, then the IHDR chunk)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def table_rows(stdout: str) -> dict[int, list[str]]:
    """The table's rows by UAV index: uav, word/params, length, min_sep, with,
    crossings (the row is whitespace-separated, params hold no spaces)."""
    lines = stdout.splitlines()
    start = next(k for k, line in enumerate(lines) if line.split()[:2] == ["uav", "word/params"])
    rows = {}
    for line in lines[start + 1:]:
        cells = line.split()
        if not cells or not cells[0].isdigit():
            break
        rows[int(cells[0])] = cells
    return rows


def sampled_separation(pa, pb, n: int = 20001):
    """Equal-arc-length separation sampled on a fine grid (unit speeds): the
    minimum, and the grid step (separation is 2-Lipschitz in s)."""
    L = max(pa.length, pb.length)
    s = np.linspace(0.0, L, n)
    d = np.linalg.norm(pa.positions(s) - pb.positions(s), axis=1)
    return float(d.min()), L / (n - 1)


def polyline_crossing_gaps(pa, pb, n: int = 801) -> list[float]:
    """|s_a - s_b| at the intersections of the two paths sampled as polylines
    (segment-segment intersection, independent of the safety module)."""
    sa, sb = pa.grid(n), pb.grid(n)
    A, B = pa.positions(sa), pb.positions(sb)
    p, r = A[:-1, None, :], (A[1:] - A[:-1])[:, None, :]
    q, u = B[None, :-1, :], (B[1:] - B[:-1])[None, :, :]

    def cross(x, y):
        return x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]

    den = cross(r, u)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(q - p, u) / den
        w = cross(q - p, r) / den
    hit = (np.abs(den) > 1e-15) & (t >= 0) & (t < 1) & (w >= 0) & (w < 1)
    i, j = np.nonzero(hit)
    s_a = sa[i] + t[i, j] * (sa[i + 1] - sa[i])
    s_b = sb[j] + w[i, j] * (sb[j + 1] - sb[j])
    # Newton on r_a(s_a) = r_b(s_b) removes the chords' sag (tangents by differences)
    h = 1e-6
    for _ in range(6):
        f = pa.positions(s_a) - pb.positions(s_b)
        ta = (pa.positions(s_a + h) - pa.positions(s_a - h)) / (2 * h)
        tb = (pb.positions(s_b + h) - pb.positions(s_b - h)) / (2 * h)
        det = -ta[:, 0] * tb[:, 1] + ta[:, 1] * tb[:, 0]
        s_a = s_a - (-tb[:, 1] * f[:, 0] + tb[:, 0] * f[:, 1]) / det
        s_b = s_b - (-ta[:, 1] * f[:, 0] + ta[:, 0] * f[:, 1]) / det
    return sorted(np.abs(s_a - s_b).tolist())


def check_rows_against_plan(rows, plan):
    n = len(plan.paths)
    assert sorted(rows) == list(range(n))
    for i in range(n):
        length = float(rows[i][2])
        assert abs(length - plan.lengths[i]) <= 1e-9 * max(1.0, plan.lengths[i])
        assert abs(length - plan.length) <= 1e-6 * plan.length  # equal lengths
        if n == 1:
            continue
        # the refined minimum lies below every sample and above the sampled
        # minimum less one step (2-Lipschitz over half a step each side)
        samples = {j: sampled_separation(plan.paths[i], plan.paths[j])
                   for j in range(n) if j != i}
        best = min(m for m, _ in samples.values())
        step = max(h for _, h in samples.values())
        printed = float(rows[i][3])
        assert best - step - 1e-6 <= printed <= best + 1e-6
        partner = int(rows[i][4])
        assert samples[partner][0] <= best + 2 * step + 1e-6


def test_named_scenario_table_and_figures(tmp_path):
    from unison.planners import plan
    from unison.planners.scenarios import named

    r = run_cli("plan", "--scenario", "thesis-dubins-2d", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    expected = plan(named("thesis-dubins-2d"), "dubins")
    assert expected.ok and "ok: True" in r.stdout
    rows = table_rows(r.stdout)
    check_rows_against_plan(rows, expected)
    for i, cells in rows.items():
        assert cells[1].split(",")[0] == expected.paths[i].params["word"]
    for name in ("flyable", "equal_length", "separation"):
        w, h = png_size(tmp_path / f"{name}.png")
        assert w >= 500 and h >= 400, (name, w, h)
    # Dubins paths have no offset curves, the scenario no threats, and it is 2D
    for absent in ("offsets", "cluttered", "tubes", "curvature_torsion"):
        assert not (tmp_path / f"{absent}.png").exists()


def test_scenario_file_crossings_and_cluttered_figure(tmp_path):
    from unison.planners import plan
    from unison.planners.scenario import Scenario

    f = tmp_path / "crossing.toml"
    f.write_text(CROSSING_TOML)
    out = tmp_path / "figs"
    r = run_cli("plan", "--scenario", str(f), "--out", str(out))
    assert r.returncode == 0, r.stderr
    expected = plan(Scenario.load(f), "dubins")
    rows = table_rows(r.stdout)
    check_rows_against_plan(rows, expected)
    gaps = polyline_crossing_gaps(*expected.paths)
    assert len(gaps) == 1 and gaps[0] > 2.0  # crossed at different times
    for i, other in ((0, 1), (1, 0)):
        tag, values = rows[i][5].split(":")
        assert int(tag) == other
        printed = [float(v) for v in values.split(",")]
        assert np.allclose(printed, gaps, atol=1e-3)
    for name in ("flyable", "equal_length", "separation", "cluttered"):
        w, h = png_size(out / f"{name}.png")
        assert w >= 500 and h >= 400, (name, w, h)


def test_3d_scenario_writes_tubes_and_curvature_torsion(tmp_path):
    from unison.planners import plan
    from unison.planners.scenario import Scenario

    f = tmp_path / "flight3d.json"
    Scenario.load(_write(tmp_path / "flight3d.toml", FLIGHT_3D_TOML)).save(f)
    r = run_cli("plan", "--scenario", str(f), "--out", str(tmp_path / "figs"))
    assert r.returncode == 0, r.stderr
    check_rows_against_plan(table_rows(r.stdout), plan(Scenario.load(f), "dubins3d"))
    for name in ("flyable", "equal_length", "separation", "tubes", "curvature_torsion"):
        w, h = png_size(tmp_path / "figs" / f"{name}.png")
        assert w >= 500 and h >= 400, (name, w, h)


def _write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("case, needle", [
    ("unknown-name", "--scenario must be one of"),
    ("malformed-toml", "not valid TOML"),
    ("bad-field", "uavs[0].start"),
    ("missing-file", "no such file"),
    ("unknown-family", "family must be one of"),
    ("3d-family-on-2d", "is 3D but the scenario is 2D"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, case, needle):
    args = {"unknown-name": ["--scenario", "no-such-scenario"],
            "missing-file": ["--scenario", str(tmp_path / "absent.toml")],
            "unknown-family": ["--scenario", "thesis-dubins-2d", "--family", "spline"],
            "3d-family-on-2d": ["--scenario", "thesis-dubins-2d", "--family", "ph3d"]}
    if case == "malformed-toml":
        args[case] = ["--scenario", str(_write(tmp_path / "bad.toml", "[[uavs]\nstart = [0"))]
    if case == "bad-field":
        text = CROSSING_TOML.replace("start = [0.0, 0.0, 0.0]", "start = [0.0, 0.0]")
        args[case] = ["--scenario", str(_write(tmp_path / "field.toml", text))]
    r = run_cli("plan", *args[case])
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("unison plan: error:"), r.stderr
    assert needle in lines[0]


def test_table_of_a_generated_fleet_matches_independent_samplings():
    from unison.planners import get_family, plan
    from unison.planners.scenarios import generate
    from unison.scripts.plan import format_table

    sc = generate(8, seed=2, pairing="random")
    pl = plan(sc, "dubins")
    assert pl.ok
    rows = table_rows(format_table(sc, pl, get_family("dubins")))
    check_rows_against_plan(rows, pl)
    listed = set()
    for i, cells in rows.items():
        if cells[5] == "-":
            continue
        for item in cells[5].split(";"):
            tag, values = item.split(":")
            j = int(tag)
            listed.add(tuple(sorted((i, j))))
            printed = sorted(float(v) for v in values.split(","))
            assert np.allclose(printed, polyline_crossing_gaps(pl.paths[i], pl.paths[j]),
                               atol=2e-4), (i, j)
    assert listed  # random pairing: some paths cross
    for i in range(8):
        for j in range(i + 1, 8):
            if (i, j) not in listed:
                assert polyline_crossing_gaps(pl.paths[i], pl.paths[j]) == []


def test_unequal_speeds_separation_is_at_equal_time():
    from unison.planners import get_family, plan
    from unison.planners.scenario import UAV, Scenario
    from unison.scripts.plan import format_table

    kw = {"kappa_max": 0.5, "safety_radius": 1.0, "sensor_radius": 5.0}
    sc = Scenario((UAV((0.0, 0.0, 0.0), (40.0, 20.0, 0.0), speed=1.0, **kw),
                   UAV((12.0, 20.0, 0.0), (52.0, 0.0, 0.0), speed=1.5, **kw)))
    pl = plan(sc, "dubins")
    assert pl.ok
    rows = table_rows(format_table(sc, pl, get_family("dubins")))
    a, b = pl.paths
    assert a.length / 1.0 == pytest.approx(b.length / 1.5, rel=1e-9)  # equal times
    t = np.linspace(0.0, a.length, 40001)
    d = np.linalg.norm(a.positions(t) - b.positions(1.5 * t), axis=1)
    lipschitz_slack = 2.5 * (t[1] - t[0]) / 2.0
    for i in (0, 1):
        assert d.min() - lipschitz_slack - 1e-6 <= float(rows[i][3]) <= d.min() + 1e-6
