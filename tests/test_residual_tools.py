"""The residual-analysis scripts of baselines/ (docs/reproduction.md §1-2): their bookkeeping on cases worked by hand."""
from __future__ import annotations

import math

import numpy as np
import pytest
from baseline_scripts import load_baseline

_load = load_baseline


def test_push_through_summary_counts_the_first_180_and_times_the_180th_through_the_gap():
    push = _load("push_throughs")
    times = np.arange(1.0, 201.0)  # exits at t = 1, 2, ..., 200 s
    through_gap = np.ones(200, bool)
    through_gap[[4, 9, 189]] = False  # two wall exits among the first 180, one after
    r = push.summarise(times, through_gap)
    assert r["t_e"] == 180.0  # the 180th exit, either way
    assert r["through_wall"] == 2 and r["first_through_wall"] == 5.0
    assert r["t_gap"] == 182.0  # 180 through the gap: the 182nd exit (two wall exits before it)
    short = push.summarise(times[:181], through_gap[:181])
    assert short["t_gap"] == math.inf  # fewer than 180 ever through the gap


def test_vx_candidates_on_a_hand_made_snapshot():
    vx = _load("vx_definitions")
    # two touching pedestrians at the door (1 m/s), one lone walker 15 m behind (5 m/s)
    positions = np.array([[19.5, 10.0], [19.5, 10.4], [4.0, 10.0]])
    velocities = np.array([[1.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    out = vx.snapshot_averages(positions=positions, velocities=velocities, radii=np.full(3, 0.23),
                               door_centre=(20.0, 10.0), fresh=np.array([False, False, True]),
                               previous_x=np.array([19.0, 19.0, 19.0]), interval=5.0)
    assert out["room"] == pytest.approx(7.0 / 3.0) and out["median"] == 1.0
    assert out["in_contact"] == out["giant"] == out["bulk_7"] == out["not_fresh"] == 1.0
    assert out["n_bulk_7"] == 2 and out["n_in_contact"] == 2 and out["n_room"] == 3
    # a re-injection jump (19 -> 4 m) counts as a displacement of -15 m in the wrapped estimate
    assert out["wrapped_5s"] == pytest.approx((0.5 + 0.5 - 15.0) / 3 / 5.0)
