"""baselines/compare_paper.py: the published evacuation times and the point-by-point comparison."""
from __future__ import annotations

import csv
import importlib.util
import math
import sys
from pathlib import Path

import pytest

BASELINES = Path(__file__).resolve().parents[1] / "baselines"


@pytest.fixture(scope="module")
def compare_paper():
    if str(BASELINES) not in sys.path:
        sys.path.insert(0, str(BASELINES))  # its helpers (_common) live beside it
    spec = importlib.util.spec_from_file_location("compare_paper", BASELINES / "compare_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_repository_copy_holds_the_papers_whole_grid_with_its_source(compare_paper):
    text = compare_paper.PAPER_CSV.read_text()
    assert text.startswith("# Source:") and "Sticco" in text.splitlines()[0]
    paper = compare_paper.load_paper()
    assert len(paper) == 7 * 20  # 7 k_n x v_d 0.5 ... 10 in steps of 0.5
    assert paper[(1.2e5, 4.0)] == (46.81, 2.99, 10)
    assert {n for _, _, n in paper.values()} == {10}


def _write_sweep(folder: Path, rows):
    folder.mkdir()
    with open(folder / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["k_n", "desired_speed", "seed", "evacuation_time", "error", "removal_distance"])
        w.writeheader()
        w.writerows(rows)


def test_relative_difference_z_and_summary_by_hand(compare_paper, tmp_path):
    rows = [dict(k_n=1.2e5, desired_speed=4.0, seed=s, evacuation_time=t, error="", removal_distance=3.0)
            for s, t in enumerate((50.0, 52.0, 54.0))]
    rows += [dict(k_n=1.2e5, desired_speed=4.0, seed=9, evacuation_time="inf", error="", removal_distance=3.0),
             dict(k_n=1.2e5, desired_speed=4.0, seed=8, evacuation_time="", error="SimulationUnstable: x",
                  removal_distance=3.0),
             dict(k_n=0.0, desired_speed=0.5, seed=0, evacuation_time=105.7, error="", removal_distance=0.0),
             dict(k_n=0.0, desired_speed=0.25, seed=0, evacuation_time=1.0, error="", removal_distance=3.0)]
    _write_sweep(tmp_path / "sweep", rows)
    ours, left_out = compare_paper.load_ours(tmp_path / "sweep")
    assert left_out == 2  # the infinite time and the error
    table = compare_paper.compare(ours, compare_paper.load_paper())
    assert [(r["k_n"], r["desired_speed"]) for r in table] == [(0.0, 0.5), (1.2e5, 4.0)]  # v_d 0.25: not published
    r = table[1]
    assert r["ours_mean"] == 52.0 and r["ours_sd"] == pytest.approx(2.0) and r["ours_n"] == 3
    assert r["relative"] == pytest.approx((52.0 - 46.81) / 46.81)
    assert r["z"] == pytest.approx((52.0 - 46.81) / math.sqrt(4.0 / 3 + 2.99 ** 2 / 10))
    one = table[0]
    assert one["relative"] == pytest.approx(0.0) and math.isnan(one["ours_sd"])
    assert one["z"] == pytest.approx(0.0)  # a single run: only the paper's error counts
    stats = compare_paper.summary(table)
    assert stats["points"] == 2 and stats["within_10_percent"] == 1 and stats["abs_z_below_2"] == 1
    # --where keeps only the runs with a setting
    only, _ = compare_paper.load_ours(tmp_path / "sweep", {"removal_distance": "0"})
    assert list(only) == [(0.0, 0.5)]


def test_the_script_writes_the_table_and_the_overlay_figure(compare_paper, tmp_path):
    rows = [dict(k_n=k, desired_speed=v, seed=s, evacuation_time=40.0 + s + v, error="", removal_distance=3.0)
            for k in (0.0, 1.2e6) for v in (1.0, 2.0) for s in range(3)]
    _write_sweep(tmp_path / "sweep", rows)
    result = compare_paper.main([str(tmp_path / "sweep"), "--markdown", str(tmp_path / "t.md"),
                                 "--figure", str(tmp_path / "f.png")])
    assert result["summary"]["points"] == 4
    text = (tmp_path / "t.md").read_text()
    assert "| 1.2e+06 | 2 |" in text and "median |relative difference|" in text
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_merged_sweeps_replace_whole_points_in_order_and_never_pool(compare_paper, tmp_path):
    old = [dict(k_n=0.0, desired_speed=v, seed=s, evacuation_time=100.0 + s, error="", removal_distance=3.0)
           for v in (7.0, 8.0) for s in range(5)]
    new = [dict(k_n=0.0, desired_speed=8.0, seed=s, evacuation_time=90.0, error="", removal_distance=3.0)
           for s in range(9)]
    new.append(dict(k_n=0.0, desired_speed=8.0, seed=9, evacuation_time="", error="SimulationUnstable: x",
                    removal_distance=3.0))
    _write_sweep(tmp_path / "old", old)
    _write_sweep(tmp_path / "new", new)
    ours, sources, left_out = compare_paper.load_merged([tmp_path / "old", tmp_path / "new"])
    assert sorted(ours) == [(0.0, 7.0), (0.0, 8.0)]
    assert ours[(0.0, 7.0)].tolist() == [100.0, 101.0, 102.0, 103.0, 104.0]  # only the old sweep has it
    assert ours[(0.0, 8.0)].tolist() == [90.0] * 9  # replaced, not pooled with the old five
    assert sources[(0.0, 7.0)].name == "old" and sources[(0.0, 8.0)].name == "new"
    assert left_out == 1  # the new sweep's error; the replaced point's runs are not counted
    result = compare_paper.main([str(tmp_path / "old"), str(tmp_path / "new"), "--markdown", str(tmp_path / "m.md")])
    assert result["summary"]["points"] == 2
    assert "| 0 | 8 | 90.0 ± 0.0 (9) |" in (tmp_path / "m.md").read_text()
    assert "| new |" in (tmp_path / "m.md").read_text()  # a merged table names each point's sweep


def test_the_committed_tables_give_every_published_grid_point_ten_seeds(compare_paper):
    ours, sources, left_out = compare_paper.load_merged([compare_paper.SWEEPS / n for n in compare_paper.PAPER_STATISTICS])
    grid = {(k, v) for k in (0.0, 1.2e4, 2.62e4, 6e4, 1.2e5, 6e5, 1.2e6)
            for v in (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)}
    assert grid <= set(ours)
    assert {ours[key].size for key in grid} == {10}
    assert left_out == 0
