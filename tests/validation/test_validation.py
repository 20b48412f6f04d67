"""Validation against experiments: scene geometry, the PedPy analysis on a synthetic run with a known
answer, the measured free-flow speed, and the ``sfm-env validate`` command's JSON."""
from __future__ import annotations

import json

import numpy as np
import pytest

import sfm_env
from sfm_env.scenarios import uo_corridor, wuppertal_bottleneck
from sfm_env.scenarios.experiments import (BUFFER_END, CORRIDOR_HALF_LENGTH, RUN_COUNTS, BOTTLENECK_START_AREA,
                                           uo_pedestrian_count)
from sfm_env.validation.experiments import experiment, experiments_with_data


def _gaps(scene, y):
    """Openings [m] along the horizontal line y between the walls lying on it."""
    on_line = sorted((min(a[0], b[0]), max(a[0], b[0])) for a, b in scene.walls
                     if abs(a[1] - y) < 1e-9 and abs(b[1] - y) < 1e-9)
    return [round(b0 - a1, 9) for (_, a1), (b0, _) in zip(on_line, on_line[1:]) if b0 - a1 > 1e-9]


@pytest.mark.parametrize("entrance, exit", [(0.5, 1.8), (1.0, 1.8), (1.45, 1.8), (1.8, 0.7), (1.8, 0.95), (1.8, 1.8)])
def test_uo_corridor_geometry(entrance, exit):
    scene = uo_corridor(entrance=entrance, exit=exit)
    assert scene.name == f"uo-{round(100 * entrance):03d}-180-{round(100 * exit):03d}"
    assert _gaps(scene, BUFFER_END) == [entrance]
    assert _gaps(scene, -CORRIDOR_HALF_LENGTH) == [exit]
    # everyone starts in the waiting area, clear of every wall (the Scene also refuses overlaps)
    assert (scene.positions[:, 1] > BUFFER_END + scene.params.radius).all()
    assert (scene.wall_distances(scene.positions) > scene.params.radius).all()
    # thin walls with walkable space on both sides are two-sided; the others face the walkable side
    for (a, b), side in zip(scene.walls, scene.wall_sides):
        two_sided = abs(a[1] - b[1]) < 1e-9 and a[1] in (BUFFER_END, -CORRIDOR_HALF_LENGTH) and \
            -1.0 <= min(a[0], b[0]) and max(a[0], b[0]) <= 2.8 and not (a[1] == -CORRIDOR_HALF_LENGTH and
                                                                        (max(a[0], b[0]) <= 0 or min(a[0], b[0]) >= 1.8))
        assert (side == 0) == two_sided, (a, b, side)


def test_uo_counts_are_the_runs_and_interpolate_between_them():
    for (entrance, exit), count in RUN_COUNTS.items():
        assert uo_corridor(entrance=entrance / 100, exit=exit / 100).n_pedestrians == count
    assert uo_pedestrian_count(1.45, 1.8) == round(121 + (145 - 100) / 80 * (220 - 121))
    assert uo_pedestrian_count(1.8, 0.95) == round(148 + (95 - 70) / 50 * (170 - 148))
    assert uo_corridor(entrance=1.0, exit=1.8, n_pedestrians=40).n_pedestrians == 40


def test_uo_corridor_refuses_impossible_widths():
    with pytest.raises(sfm_env.InvalidParameter, match="exit = 2.0 m is wider"):
        uo_corridor(exit=2.0)
    with pytest.raises(sfm_env.InvalidParameter, match="entrance = 0.4"):
        uo_corridor(entrance=0.4)


@pytest.mark.parametrize("mouth", ["chamfered", "square"])
def test_wuppertal_bottleneck_geometry(mouth):
    scene = wuppertal_bottleneck(seed=3, mouth=mouth)
    assert scene.n_pedestrians == 75
    (x0, x1), (y0, y1) = BOTTLENECK_START_AREA
    x, y = scene.positions.T
    assert ((x > x0) & (x < x1) & (y > y0) & (y < y1)).all()
    assert (scene.wall_distances(scene.positions) > scene.params.radius).all()
    passage = [(a, b) for a, b in scene.walls if abs(a[0] - b[0]) < 1e-9 and abs(abs(a[0]) - 0.25) < 1e-9]
    assert sorted({round(a[0], 9) for a, _ in passage}) == [-0.25, 0.25]  # 0.5 m wide
    d = np.hypot(*(scene.positions[:, None] - scene.positions[None]).transpose(2, 0, 1)) + 10 * np.eye(75)
    assert d.min() >= 2 * scene.params.radius


def test_experiment_names():
    assert experiment("uo-145-180-180").scene_options == {"entrance": 1.45, "exit": 1.8}
    assert experiment("uo-145-180-180").data_file is None
    assert experiment("040_c_56_h-").kind == "bottleneck"
    assert set(experiments_with_data()) == {"040_c_56_h-", "uo-050-180-180", "uo-100-180-180", "uo-180-180-070",
                                            "uo-180-180-120", "uo-180-180-180"}
    for bad in ("uo-50-180-180", "uo-050-200-180", "bottleneck", 5):
        with pytest.raises(sfm_env.UnknownOption):
            experiment(bad)


def _single_file(pedpy, *, speed=1.0, spacing=1.0, n=40, frame_rate=16.0):
    """n pedestrians in single file at x = 0.9 walking -y at ``speed`` [m/s], ``spacing`` [m] apart."""
    import pandas as pd

    frames = np.arange(int(frame_rate * (n * spacing + 14.0) / speed))
    rows = []
    for i in range(n):
        y = 7.9 + i * spacing - speed * frames / frame_rate
        inside = (y < 7.95) & (y > -6.4)
        rows.append(pd.DataFrame({"id": i, "frame": frames[inside], "x": 0.9, "y": y[inside]}))
    return pedpy.TrajectoryData(data=pd.concat(rows, ignore_index=True), frame_rate=frame_rate)


def test_analysis_of_a_single_file_with_a_known_answer():
    pedpy = pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    from sfm_env.validation import analysis

    exp = experiment("uo-180-180-180")
    result = analysis.analyse(_single_file(pedpy, speed=1.0, spacing=1.0), exp)
    assert result["speed"] == pytest.approx(1.0, abs=1e-6)  # everyone walks at 1 m/s
    assert result["flow_rate"] == pytest.approx(1.0, rel=0.05)  # one crossing per second
    assert result["flow"] == pytest.approx(1.0 / 1.8, rel=0.05)
    assert result["classic_density"] == pytest.approx(2.0 / 3.6, rel=0.05)  # 2 in the 1.8 m x 2 m area
    slow = analysis.analyse(_single_file(pedpy, speed=0.5, spacing=1.0), exp)
    assert slow["speed"] == pytest.approx(0.5, abs=1e-6) and slow["flow_rate"] == pytest.approx(0.5, rel=0.05)
    assert result["occupied_fraction"] == 1.0 and result["speed_all_frames"] == result["speed"]


def test_the_speed_is_a_mean_over_occupied_frames():
    """A thin single file (4 m apart) leaves the 2 m long area empty half of the time: the speed is
    still the walking speed, PedPy's plain frame mean (empty frames as 0) about half of it."""
    pedpy = pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    from sfm_env.validation import analysis

    result = analysis.analyse(_single_file(pedpy, speed=1.0, spacing=4.0), experiment("uo-180-180-180"))
    assert result["speed"] == pytest.approx(1.0, abs=1e-6)
    assert result["occupied_fraction"] == pytest.approx(0.5, abs=0.03)
    assert result["speed_all_frames"] == pytest.approx(result["occupied_fraction"] * 1.0, abs=1e-6)


def test_steady_state_rule():
    from sfm_env.validation.analysis import steady_frames

    assert steady_frames(np.arange(100, 200)) == (119, 179)
    with pytest.raises(sfm_env.InvalidParameter, match="only 3 pedestrians crossed"):
        steady_frames(np.array([1, 2, 3]))


def test_the_free_flow_speed_is_the_measured_one():
    pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    from sfm_env.validation import measured
    from sfm_env.validation.parameters import FREE_FLOW_RUN, FREE_FLOW_SPEED

    assert measured(FREE_FLOW_RUN)["speed"] == pytest.approx(FREE_FLOW_SPEED, abs=0.005)


def test_validate_json(capsys):
    pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    from sfm_env.cli import main

    assert main(["validate", "uo-180-180-120", "uo-145-180-180", "--json", "--seeds", "0",
                 "--parameters", "paper"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["name"] for r in lines] == ["uo-180-180-120", "uo-145-180-180"]
    with_data, without = lines
    for result in lines:
        assert {"name", "density", "speed", "flow", "measured", "parameters"} <= set(result)
        assert result["density"] > 0.3 and 0.1 < result["speed"] < 2.0 and result["flow"] > 0.1
    assert without["measured"] is None
    assert {"name", "density", "speed", "flow"} <= set(with_data["measured"])
    assert with_data["measured"]["density"] == pytest.approx(2.045, abs=0.01)  # PedPy on the recorded run


def test_validate_refuses_an_unknown_name_before_running(capsys):
    from sfm_env.cli import main

    assert main(["validate", "uo-145-180-180", "nonsense"]) == 2
    assert "unknown experiment 'nonsense'" in capsys.readouterr().err


def test_crossing_rate_when_no_whole_flow_window_fits():
    from sfm_env.validation.analysis import crossing_rate

    assert crossing_rate(np.array([10, 26, 42]), (0, 50), 16.0) == pytest.approx(1.0)  # 2 gaps of 1 s
    assert crossing_rate(np.array([10]), (0, 160), 16.0) == pytest.approx(0.1)  # 1 in a 10 s window


@pytest.mark.parametrize("entrance, exit", [(0.5, 1.8), (1.8, 1.2), (1.0, 0.7)])
def test_uo_corridor_opening_jambs(entrance, exit):
    """``opening_depth``: each opening becomes a passage of that length centred on its wall line (two thin
    walls along y at the opening's edges); 0 is the thin-walled scene, wall for wall."""
    from sfm_env.scenarios.experiments import opening_jambs

    thin = uo_corridor(entrance=entrance, exit=exit)
    assert uo_corridor(entrance=entrance, exit=exit, opening_depth=0.0).walls.tolist() == thin.walls.tolist()
    deep = uo_corridor(entrance=entrance, exit=exit, opening_depth=0.12)
    assert deep.walls[:len(thin.walls)].tolist() == thin.walls.tolist()
    jambs = deep.walls[len(thin.walls):]
    openings = [(entrance, BUFFER_END)] + ([(exit, -CORRIDOR_HALF_LENGTH)] if exit < 1.8 else [])
    # a full-width exit's jambs are the corridor's own walls
    expected = [[[0.9 + side * width / 2, y - 0.06], [0.9 + side * width / 2, y + 0.06]]
                for width, y in openings for side in (-1, 1)]
    assert np.allclose(jambs, expected, rtol=0, atol=1e-12)
    assert list(deep.wall_sides[len(thin.walls):]) == [0] * len(jambs)  # walkable on both sides
    assert opening_jambs(0.9, 0.0, 1.0, 0.0) == []


@pytest.mark.parametrize("depth", [-0.1, float("nan"), 1.5])
def test_uo_corridor_refuses_a_bad_opening_depth(depth):
    with pytest.raises(sfm_env.InvalidParameter, match="opening_depth"):
        uo_corridor(opening_depth=depth)


def test_a_jamb_pushes_a_body_out_of_the_door_frame_where_a_thin_wall_tip_exerts_nothing():
    """A pedestrian at rest in a 1.2 m opening with its centre d = 0.1 m from the edge (R = 0.23 m: the body
    overlaps the frame by 0.13 m): the thin wall's tip gives no force (the projection rule); the jamb of depth
    0.1 m pushes it into the opening with the wall law A e^((R - d)/B) + k_n (R - d), exactly."""
    from sfm_env import Scene, SFMParams, Simulator
    from sfm_env.scenarios.experiments import opening_jambs

    params = SFMParams()
    walls = [((-2.0, 0.0), (0.0, 0.0)), ((1.2, 0.0), (3.0, 0.0))]
    forces = {}
    for depth in (0.0, 0.1):
        scene = Scene(params=params, positions=[[0.1, 0.0]], walls=walls + opening_jambs(0.6, 0.0, 1.2, depth),
                      max_initial_overlap=None)
        forces[depth] = Simulator(scene, dt=1e-4).evaluate_forces()[0]
    assert forces[0.0].tolist() == [0.0, 0.0]
    overlap = params.radius - 0.1
    assert forces[0.1][0] == pytest.approx(params.A * np.exp(overlap / params.B) + params.k_n * overlap, rel=1e-12)
    assert forces[0.1][1] == 0.0


def test_opening_clearances_of_walkers_crossing_the_line_on_known_slants():
    """Walkers crossing y = -4 on straight lines x = x0 + 0.1 (y - y0): the clearance is where each line meets
    y = -4, measured from the nearer edge of the opening (0.3, 1.5); one walks outside it (negative)."""
    import pandas as pd

    pedpy = pytest.importorskip("pedpy", reason="PedPy ([analysis] extra) not installed")
    from sfm_env.validation.analysis import opening_clearances

    frames = np.arange(200)
    starts = [0.4, 0.9, 1.45, 1.6]
    rows = []
    for i, x0 in enumerate(starts):
        y = -1.0 - 0.0625 * frames  # 1 m/s at 16 fps, crossing y = -4 between frames 48 and 49 (at frame 48 exactly)
        rows.append(pd.DataFrame({"id": i, "frame": frames, "x": x0 + 0.1 * (y + 1.0), "y": y}))
    traj = pedpy.TrajectoryData(data=pd.concat(rows, ignore_index=True), frame_rate=16.0)
    at = np.array(starts) - 0.3  # x where each crosses y = -4
    assert opening_clearances(traj, -4.0, (0.3, 1.5)) == pytest.approx(np.minimum(at - 0.3, 1.5 - at), abs=1e-12)


def test_the_clearance_script_measures_the_narrower_opening():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from baseline_scripts import load_baseline

    script = load_baseline("opening_clearance")
    y, edges, label = script.opening("uo-180-180-070")
    assert (y, label) == (-CORRIDOR_HALF_LENGTH, "exit 0.7 m") and edges == pytest.approx((0.55, 1.25))
    y, edges, label = script.opening("uo-050-180-180")
    assert y == BUFFER_END - script.ENTRANCE_LINE_OFFSET and edges == pytest.approx((0.65, 1.15))
    assert load_baseline("exit_capacity").PACKAGED == {0.7: "uo-180-180-070", 1.2: "uo-180-180-120",
                                                       1.8: "uo-180-180-180"}
