"""The validation diagnostics' own arithmetic (baselines/capacity_shape.py, the walls' table of
baselines/neighbour_distances.py), on inputs with known answers."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from baseline_scripts import load_baseline  # noqa: E402


def test_capacity_shape_of_known_flow_rates():
    script = load_baseline("capacity_shape")
    widths = [0.7, 1.2, 1.8]
    # a middle exit passing as much as the narrowest: 0; as the widest: 1; people's packaged runs: 0.64
    assert script.shape({0.7: 1.5, 1.2: 1.5, 1.8: 3.0}, widths) == (0.0, 0.5)
    assert script.shape({0.7: 1.5, 1.2: 3.0, 1.8: 3.0}, widths) == (1.0, 1.0)
    c, ratio = script.shape({0.7: 1.68, 1.2: 2.48, 1.8: 2.93}, widths)
    assert c == pytest.approx(0.80 / 1.25) and ratio == pytest.approx(2.48 / 2.93)


def test_capacity_shape_moves_one_coordinate_by_the_step_in_the_unit_cube():
    script = load_baseline("capacity_shape")
    from sfm_env.validation.calibration import to_unit

    cases = script.variants(0.15)
    base = cases.pop("validated")
    u0 = to_unit(base, script.SPACE)
    names = [name for name, *_ in script.SPACE]
    assert set(base) == set(names)
    seen = set()
    for label, candidate in cases.items():
        moved = [n for n in names if candidate[n] != base[n]]
        assert len(moved) == 1 and label.startswith(moved[0] + " "), label
        k = names.index(moved[0])
        du = to_unit(candidate, script.SPACE)[k] - u0[k]
        # the search's step, or less where the box ends (then exactly at its edge)
        assert abs(du) == pytest.approx(0.15, abs=1e-5) or to_unit(candidate, script.SPACE)[k] in (
            pytest.approx(0.0, abs=1e-6), pytest.approx(1.0, abs=1e-6))
        seen.add((moved[0], np.sign(du)))
    assert {n for n, _ in seen} == set(names)  # every coordinate moved at least one way


def test_wall_distances_of_known_positions():
    import pandas as pd

    pedpy = pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    script = load_baseline("neighbour_distances")
    xs = [0.2, 0.5, 0.9, 1.7, 1.75]
    frames = np.arange(0, 20)
    rows = [pd.DataFrame({"id": i, "frame": frames, "x": x, "y": 0.0}) for i, x in enumerate(xs)]
    # outside the region (y beyond 3 m, x outside the corridor): not counted
    rows.append(pd.DataFrame({"id": 9, "frame": frames, "x": 0.9, "y": 5.0}))
    rows.append(pd.DataFrame({"id": 10, "frame": frames, "x": -0.5, "y": 0.0}))
    traj = pedpy.TrajectoryData(data=pd.concat(rows, ignore_index=True), frame_rate=16.0)
    d = script.wall_distances(traj)
    per_frame = [0.2, 0.5, 0.9, 0.1, 0.05]
    kept_frames = len([f for f in frames if f % script.FRAME_STRIDE == 0])
    assert sorted(d) == pytest.approx(sorted(per_frame * kept_frames))
    line = script.wall_row("synthetic", d)
    assert "| 60.0 % |" in line  # 0.2, 0.1 and 0.05 m: within 0.25 m


def test_capacity_shape_extra_variants_set_one_coordinate():
    script = load_baseline("capacity_shape")
    (label, candidate), = script.extra_variants(["wall_A_factor=0.1"]).items()
    base = script.variants(0.15)["validated"]
    assert label.startswith("wall_A_factor ") and label.endswith("-> 0.1")
    assert candidate == {**base, "wall_A_factor": 0.1}
    with pytest.raises(SystemExit, match="not a coordinate"):
        script.extra_variants(["mass=80"])


def test_corridor_feed_of_a_known_stream():
    """Walkers at 1 m/s on fixed lanes: a band lane, a lane beside it and none at the head: the density is
    the walkers per area present in the window, the speed 1 m/s along -y."""
    import pandas as pd

    pedpy = pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    script = load_baseline("corridor_feed")
    rate = 16.0
    frames = np.arange(0, 400)
    rows = []
    # one walker at a time crossing the buffer's band (x = 0.9) from y = 8 to 4 in 4 s (64 frames), then gone;
    # and one standing still beside the band (x = 2.3, y = 6) all along
    for k in range(6):
        f = np.arange(k * 64, (k + 1) * 64)
        rows.append(pd.DataFrame({"id": k, "frame": f, "x": 0.9, "y": 8.0 - (f - k * 64 + 0.5) / rate}))
    rows.append(pd.DataFrame({"id": 99, "frame": frames, "x": 2.3, "y": 6.0}))
    traj = pedpy.TrajectoryData(data=pd.concat(rows, ignore_index=True), frame_rate=rate)
    out = script.feed(traj, (64, 319))  # walkers 1-4 cross wholly inside the window
    band, beside, head = (out[label] for label, *_ in script.REGIONS)
    assert band[0] == pytest.approx(1.0 / (1.8 * 4.0))  # one walker in the band at every frame
    assert band[1] == pytest.approx(1.0)
    assert beside == (pytest.approx(1.0 / (2.0 * 4.0)), pytest.approx(0.0))  # the one standing, two 1 m strips
    assert head[0] == 0.0 and np.isnan(head[1])
