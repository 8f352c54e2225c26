"""The speed-accuracy chart (benchmarks/speed_accuracy.py): its statistics by hand, its verdicts on
a made-up case, and its committed results: the tables regenerate from the JSON, and what the
stability analysis says of each case agrees with what the fields show."""
from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

import cohfipy as cf
from cohfipy.params import apply_settings
from cohfipy.stability.analysis import decide

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_BENCH = os.path.join(ROOT, "benchmarks")
sys.path.insert(0, _BENCH)
import speed_accuracy as sa  # noqa: E402
import structured  # noqa: E402

# the benchmarks' folder off the path again: its scripts' names must not shadow packages for the rest
# of the suite (or for the processes it spawns, which inherit sys.path)
sys.path[:] = [p for p in sys.path if os.path.abspath(p) != _BENCH]

RESULTS = os.path.join(ROOT, "benchmarks", "results", "speed_accuracy.json")


def test_window_stats_by_hand():
    # four batches of 1 s each after t = 1 s, constant within each: means 1, 2, 3, 6 -> 3 +- std/2
    t = np.linspace(0.0, 5.0, 5001)
    x = np.select([t < 1, t < 2, t < 3, t < 4], [100.0, 1.0, 2.0, 3.0], 6.0)
    mean, se = sa.window_stats(t, x, 1.0)
    batch = np.array([1.0, 2.0, 3.0, 6.0])
    assert mean == pytest.approx(np.mean(x[t >= 1.0]), rel=1e-12)
    assert se == pytest.approx(np.std(batch, ddof=1) / 2.0, rel=1e-3)   # sample counts differ by one
    assert sa.window_stats(t, np.full_like(t, 0.7), 1.0) == (pytest.approx(0.7), 0.0)


def _run(label, scene, cells, wall, values, se=0.0, end_time=2.0, default=False):
    return dict(label=label, scene=scene, cells=cells, wall_time=wall, end_time=end_time, default=default,
                **{q: dict(mean=v, se=se) for q, v in zip(sa.QUANTITIES, values)})


def test_the_coverage_factor_is_students_t_for_the_batches():
    from scipy.stats import t

    assert sa.COVERAGE == pytest.approx(t.ppf(0.975, sa.BATCHES - 1), rel=1e-12)


def test_judge_on_a_made_up_case():
    """The finest run has the most cells; a run is as accurate when within 2 s.e. of the difference;
    auto's pick is its scene's default run; the cheapest as-accurate run is named."""
    case = dict(runs=[_run("0-D", "homogeneous", 1, 2.0, (0.10, 5.0, 1e-4), default=True),
                      _run("1-D", "1d", 112, 80.0, (0.052, 5.1, 2e-4), se=0.001, default=True),
                      _run("2-D coarse", "2d", 728, 300.0, (0.0515, 5.0, 2e-4), se=0.002),
                      _run("2-D", "2d", 2800, 1700.0, (0.050, 5.0, 2e-4), se=0.001, default=True),
                      _run("3-D", "3d", 70000, 2600.0, (0.2, 6.0, 1e-5), end_time=0.25, default=True),
                      # a reduced model on more cells is judged, never the reference
                      dict(_run("2-D fine, algebraic θ", "2d", 11200, 900.0, (0.07, 5.0, 3e-4), se=0.001),
                           model="algebraic")],
                band={"default": dict(agglomerate_fraction=0.1, entrainment_rate=5.0, theta=1e-4),
                      "a=b": dict(agglomerate_fraction=0.13, entrainment_rate=5.5, theta=1e-4)},
                auto=dict(scene="2d", own_branch_rule="homogeneous"))
    next(r for r in case["runs"] if r["label"] == "3-D")["not_compared"] = "0.25 s only"
    out = sa.judge(case)
    assert out["finest"] == "2-D"    # the 3-D box is not compared: 0.25 s
    runs = {r["label"]: r for r in out["runs"]}
    assert runs["0-D"]["error"]["agglomerate_fraction"] == pytest.approx(1.0)
    assert runs["0-D"]["as_accurate"]["agglomerate_fraction"] is False
    # |0.052 - 0.050| = 0.002 <= 3.18 sqrt(0.001^2 + 0.001^2) = 0.0045; J_s 5.1 vs 5.0 with se 0: no
    assert runs["1-D"]["as_accurate"]["agglomerate_fraction"] is True
    assert runs["1-D"]["as_accurate"]["entrainment_rate"] is False
    assert all(runs["2-D coarse"]["as_accurate"].values())
    assert out["cheapest_as_accurate"] == "2-D coarse"
    assert out["floor"]["agglomerate_fraction"] == pytest.approx(3.18245 * 0.001 / 0.050, rel=1e-5)
    assert out["auto"]["run"] == "2-D" and out["auto"]["own_branch_rule_run"] == "0-D"
    assert out["band_relative"]["agglomerate_fraction"] == pytest.approx([0.3])
    assert "error" not in runs["3-D"]
    reduced = runs["2-D fine, algebraic θ"]
    assert reduced["error"]["agglomerate_fraction"] == pytest.approx(0.4)
    assert reduced["as_accurate"]["agglomerate_fraction"] is False


def test_a_merge_takes_the_runs_since_the_fix_and_keeps_the_rest(tmp_path):
    """structured.py --merge: a case from another worktree replaces this JSON's when it records
    a commit (a run since the sign fix); one without a commit, or equal to this JSON's, is not taken."""
    mine = {"cases": {"a": dict(steps=1), "b": dict(steps=2, commit="x"), "c": dict(steps=3)}}
    other = {"cases": {"a": dict(steps=10, commit="y"), "b": dict(steps=2, commit="x"), "c": dict(steps=30),
                       "d": dict(steps=40, commit="y")}}
    path = tmp_path / "structured.json"
    path.write_text(json.dumps(other))
    assert structured.merge(mine, [str(path)]) == ["a", "d"]
    assert {n: c["steps"] for n, c in mine["cases"].items()} == dict(a=10, b=2, c=3, d=40)


def test_a_merge_of_a_missing_file_is_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        structured.main(["--out", str(tmp_path), "--merge", str(tmp_path / "none.json")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--merge" in err and "none.json" in err
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(SystemExit) as exc:
        structured.main(["--out", str(tmp_path), "--merge", str(tmp_path / "bad.json")])
    assert exc.value.code == 2
    assert "not a structured.json" in capsys.readouterr().err


@pytest.fixture(scope="module")
def chart():
    if not os.path.exists(RESULTS):
        pytest.skip("benchmarks/results/speed_accuracy.json not made yet")
    return json.load(open(RESULTS))


def test_the_committed_tables_are_the_ones_the_json_gives(chart, tmp_path):
    path = tmp_path / "speed_accuracy.md"
    sa.write_doc(chart, str(path))
    with open(os.path.join(ROOT, "docs", "speed_accuracy.md")) as f:
        assert path.read_text() == f.read()


def test_the_fields_agree_with_the_homogeneous_scene_exactly_where_the_analysis_says_stable(chart):
    """Stable (the analysis, computed here): the uniform state's answer is as accurate as the finest
    field run. Unstable: it is not, and the structured field holds fewer doublets (the strands'
    higher theta breaks them: f_agg below the homogeneous one) - the direction the chart shows."""
    for name, case in chart["cases"].items():
        scene = apply_settings(cf.load_model(os.path.join(ROOT, "models", "riser.py")).scene,
                               {"solids_fraction": case["solids_fraction"]})
        stable = decide(scene).kind == "homogeneous"
        finest = next(r for r in case["runs"] if r["label"] == case["finest"])
        homogeneous = next(r for r in case["runs"] if r["scene"] == "homogeneous" and r["default"])
        if stable:
            assert all(homogeneous["as_accurate"].values()), name
        else:
            assert not homogeneous["as_accurate"]["agglomerate_fraction"], name
            assert finest["agglomerate_fraction"]["mean"] < homogeneous["agglomerate_fraction"]["mean"], name
        assert case["auto"]["scene"] == decide(scene).kind   # the JSON was made with today's rule


SCENE_COST = ("homogeneous", "1d", "2d", "3d")   # cheapest first, at any grid


def test_auto_picks_the_cheapest_scene_and_model_the_chart_supports_in_every_case_of_its_regime(chart):
    """Issue 13's rule, against the committed chart: group the cases by what auto decides (one
    regime a scene kind), keep the runs (scene, model, grid) that are as accurate as the finest in
    every case of the regime, and the cheapest scene kind among them must be auto's, run with the
    full model on the model's own grid. A cheaper grid or a reduced model that passes in one case
    of a regime and fails in another is not evidence for the regime."""
    regimes = {}
    for case in chart["cases"].values():
        regimes.setdefault(case["auto"]["scene"], []).append(case)
    for kind, cases in regimes.items():
        passing = None
        for case in cases:
            ok = {r["label"].replace(" †", ""): r for r in case["runs"]
                  if r.get("as_accurate") and all(r["as_accurate"].values())}
            passing = set(ok) if passing is None else passing & set(ok)
        runs = {r["label"].replace(" †", ""): r for r in cases[0]["runs"]}
        cheapest = min((runs[label]["scene"] for label in passing), key=SCENE_COST.index)
        assert cheapest == kind, (kind, sorted(passing))
        for case in cases:   # auto's run: its scene's default run, the full model on the model's grid
            assert case["auto"]["run"].replace(" †", "") in passing
            assert runs[case["auto"]["run"].replace(" †", "")].get("model", "full") == "full"
