"""The validated set's calibration (sfm_env.validation.calibration) and the three named sets:
the search space's mapping, the objective, the lazy optimiser import, and the fit/test split."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import sfm_env
from sfm_env import SFMParams
from sfm_env.errors import InvalidParameter
from sfm_env.validation import calibration as cal
from sfm_env.validation.parameters import PARAMETER_SETS, fit_runs, parameter_set, physics_step

REPO = Path(__file__).resolve().parents[2]


def test_unit_cube_round_trip_and_bounds():
    point = dict(cal.START)
    assert cal.from_unit(cal.to_unit(point)) == pytest.approx(point, rel=1e-5)
    low, high = cal.from_unit(np.zeros(len(cal.SPACE))), cal.from_unit(np.full(len(cal.SPACE), 2.0))  # clipped
    for name, lo, hi, _ in cal.SPACE:
        assert low[name] == pytest.approx(lo) and high[name] == pytest.approx(hi)


def test_the_walls_space_adds_the_wall_factors_and_the_base_space_leaves_them_at_one():
    walls = cal.SPACES["walls"]
    assert walls[:len(cal.SPACE)] == cal.SPACE and {c[0] for c in walls[len(cal.SPACE):]} == {"wall_A_factor", "wall_B_factor"}
    start = cal.STARTS["walls"]
    best = json.loads((REPO / "docs/validation/cma/best.json").read_text())["candidate"]
    assert {k: start[k] for k in best} == best  # the walls search refines where the base search ended
    assert start["wall_A_factor"] == start["wall_B_factor"] == 1.0
    assert all(len(cal.STEP_SCALES[name]) == len(cal.SPACES[name]) for name in cal.SPACES)
    assert cal.from_unit(cal.to_unit(start, walls), walls) == pytest.approx(start, rel=1e-5)
    assert cal.candidate_params(start) == cal.candidate_params(cal.BASE_BEST)  # factors 1: the base candidate
    params = cal.candidate_params({**cal.START, "wall_A_factor": 0.5, "wall_B_factor": 0.4})
    assert (params.wall_A_factor, params.wall_B_factor) == (0.5, 0.4)
    assert (cal.candidate_params(cal.START).wall_A_factor, cal.candidate_params(cal.START).wall_B_factor) == (1.0, 1.0)


def test_candidate_params_have_the_reduced_numbers_asked_for():
    params = cal.candidate_params(cal.START)
    reduced = params.reduced()
    assert reduced["A"] == pytest.approx(cal.START["A_reduced"])
    assert reduced["K"] == pytest.approx(cal.START["K"])
    assert reduced["K_c"] == pytest.approx(cal.START["K_c"])
    assert params.anisotropy == cal.START["anisotropy"] and params.radius == cal.START["radius"]
    assert params.desired_speed_sd == pytest.approx(cal.SPEED_CV * cal.START["desired_speed"], abs=1e-6)


def test_cost_is_the_mean_squared_relative_error_and_a_failed_run_is_the_worst():
    targets = {"a": {"density": 2.0, "speed": 1.0, "flow": 2.0}, "b": {"density": 1.0, "speed": 1.0, "flow": 1.0}}
    rows = [{"name": "a", "density": 2.2, "speed": 0.9, "flow": 2.0, "left_behind": 0.0, "error": ""},
            {"name": "a", "density": 2.2, "speed": 0.7, "flow": 2.0, "left_behind": 0.2, "error": ""},
            {"name": "b", "error": "SimulationUnstable: ..."}]
    total, errors = cal.cost(rows, targets)
    assert errors["a"] == pytest.approx({"density": 0.1, "speed": -0.2, "flow": 0.0, "left_behind": 0.1})
    assert errors["b"] == {"density": 1.0, "speed": 1.0, "flow": 1.0, "left_behind": 1.0}
    assert total == pytest.approx((0.01 + 0.04 + 0.0 + 0.01 + 4.0) / 2)


def test_a_clogged_seed_of_a_clog_failure_run_counts_as_everyone_left_behind():
    targets = {"door": {"density": 1.0, "speed": 1.0, "flow": 1.0}}
    rows = [{"name": "door", "density": 1.0, "speed": 1.0, "flow": 1.0, "left_behind": 1 / 75, "clogged": True},
            {"name": "door", "density": 1.0, "speed": 1.0, "flow": 1.0, "left_behind": 0.0, "clogged": "False"}]
    total, errors = cal.cost(rows, targets)
    assert errors["door"]["left_behind"] == pytest.approx(0.5 / 75) and total == pytest.approx((0.5 / 75) ** 2)
    total, errors = cal.cost(rows, targets, clog_failures=("door",))
    assert errors["door"]["left_behind"] == 0.5 and total == pytest.approx(0.25)
    reloaded = [{**r, "clogged": str(r["clogged"])} for r in rows]  # a results.csv cell
    assert cal.cost(reloaded, targets, clog_failures=("door",))[0] == pytest.approx(0.25)
    assert cal.cost(rows, targets, clog_failures=("elsewhere",))[0] == pytest.approx((0.5 / 75) ** 2)


def test_without_cma_the_message_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)
    with pytest.raises(ImportError, match=r"sfm_env\[calibration\]"):
        cal.cma_module()


def test_calibrate_refuses_bad_budgets(tmp_path):
    from sfm_env.errors import InvalidParameter

    with pytest.raises(InvalidParameter):
        cal.calibrate(tmp_path, generations=0)
    with pytest.raises(InvalidParameter):
        cal.calibrate(tmp_path, sigma=2.0)
    with pytest.raises(sfm_env.UnknownOption, match="space"):
        cal.calibrate(tmp_path, space="doors")
    with pytest.raises(InvalidParameter, match="clog_failures"):
        cal.calibrate(tmp_path, clog_failures=("uo-180-180-120",))  # a test run


def test_the_named_sets():
    assert PARAMETER_SETS == ("paper", "calibrated", "validated")
    validated = SFMParams.validated()
    assert validated == parameter_set("validated")
    assert validated.anisotropy < 1.0 and validated.desired_speed_sd > 0.0  # the opt-in terms are used
    assert physics_step("validated") == 1e-3 and physics_step("paper") == "auto"
    assert SFMParams(desired_speed=1.34) == parameter_set("paper")  # the default model, unchanged
    assert not set(fit_runs("validated")) & {"uo-100-180-180", "uo-180-180-120"}  # the corridor test runs
    assert set(fit_runs("validated")) == set(cal.FIT_RUNS)


def test_validate_lists_every_set_by_default():
    import argparse

    from sfm_env.validation.cli import add_validate_arguments

    parser = argparse.ArgumentParser()
    add_validate_arguments(parser)
    assert parser.parse_args(["uo-050-180-180"]).parameters == list(PARAMETER_SETS)


def test_publish_writes_the_confirmed_best_as_the_package_record(tmp_path):
    """``calibrate_validated.py --publish``: best.json + the search's log -> the record SFMParams.validated() reads."""
    import json
    from pathlib import Path

    pytest.importorskip("cma", reason="cma ([calibration] extra) not installed")
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))
    from calibrate_validated import publish

    out = tmp_path / "cma"
    (out / "runs").mkdir(parents=True)
    best = {"candidate": dict(cal.START), "cost": 0.1, "errors": {"uo-050-180-180": {"density": 0.1}},
            "fit_runs": list(cal.FIT_RUNS), "confirmed_seeds": [0, 1, 2], "targets": {"uo-050-180-180": {"speed": 1.34}}}
    (out / "best.json").write_text(json.dumps(best))
    (out / "evaluations.jsonl").write_text("".join(json.dumps({"generation": g, "cost": 1.0 / (g + 1), "cpu_s": 0.0})
                                                   + "\n" for g in (0, 0, 1, 1, 2, 2)))
    for k, wall in enumerate((2.0, 3.5)):
        (out / "runs" / f"{k}.json").write_text(json.dumps({"wall_time_s": wall}))
    record = publish(out, tmp_path / "validated.json")
    assert json.loads((tmp_path / "validated.json").read_text()) == record
    assert record["candidate"] == cal.START and record["fit_runs"] == list(cal.FIT_RUNS)
    assert record["search"]["generations_completed"] == 3 and record["search"]["evaluations"] == 6
    assert "popsize 2" in record["search"]["optimizer"] and record["search"]["confirmed_seeds"] == [0, 1, 2]
    assert record["search"]["runs"] == 2 and record["search"]["run_wall_s_total"] == 5.5
    assert cal.candidate_params(record["candidate"]) == cal.candidate_params(cal.START)


def extends_the_walls_search(space_name, coordinate, *, base="walls", folder="cma-walls"):
    """The space ``space_name`` is the ``base`` space plus ``coordinate``, and starts where that search
    ended (its best.json in ``docs/validation/<folder>``); returns ``(start, its best)``."""
    space = cal.SPACES[space_name]
    assert space[:len(cal.SPACES[base])] == cal.SPACES[base] and [c[0] for c in space[-1:]] == [coordinate]
    assert len(space) == len(cal.SPACES[base]) + 1
    start = cal.STARTS[space_name]
    base_best = json.loads((REPO / "docs/validation" / folder / "best.json").read_text())["candidate"]
    assert {k: start[k] for k in base_best} == base_best
    assert cal.from_unit(cal.to_unit(start, space), space) == pytest.approx(start, rel=1e-5)
    # the base's coordinates refined (0.4 sigma), the new one explored
    assert cal.STEP_SCALES[space_name] == (0.4,) * len(cal.SPACES[base]) + (1.0,)
    return start, base_best


def test_the_jambs_space_adds_the_opening_depth_as_a_scene_option_of_the_corridors_only():
    from sfm_env.validation.experiments import experiment
    from sfm_env.validation.parameters import scene_options

    start, walls_best = extends_the_walls_search("jambs", "opening_depth")
    assert cal.candidate_params(start) == cal.candidate_params(walls_best)  # a scene option, not a force parameter
    corridor, bottleneck = experiment("uo-180-180-120"), experiment("040_c_56_h-")
    assert cal.candidate_scene_options(start, corridor) == {"opening_depth": start["opening_depth"]}
    assert cal.candidate_scene_options(start, bottleneck) == {}  # its passage is the data's geometry
    assert cal.candidate_scene_options(walls_best, corridor) == {}  # searches before the term: thin walls
    for name in ("paper", "calibrated"):
        assert scene_options(name, "uo-180-180-120") == {}
    assert scene_options("validated", "040_c_56_h-") == {}
    from sfm_env.validation.parameters import VALIDATED

    assert scene_options("validated", "uo-180-180-120") == (
        {"opening_depth": VALIDATED["opening_depth"]} if "opening_depth" in VALIDATED else {})


def test_validate_runs_each_set_with_its_own_step_and_scene_options(monkeypatch):
    import argparse

    from sfm_env.validation import cli
    from sfm_env.validation.parameters import scene_options
    from sfm_env.validation.predict import resolve_set

    calls = []
    monkeypatch.setattr(cli, "validate", lambda name, params, **kw: calls.append((name, params)) or {
        "name": name, "measured": None, "density": 1.0, "speed": 1.0, "flow": 1.0, "clogged": 0, "seeds": [0]})
    parser = argparse.ArgumentParser()
    cli.add_validate_arguments(parser)
    cli.run_validate(parser.parse_args(["uo-180-180-120", "040_c_56_h-", "--seeds", "0"]))
    names = ("uo-180-180-120", "040_c_56_h-")
    assert calls == [(name, s) for name in names for s in PARAMETER_SETS]  # by name: the set brings the rest
    for name in names:
        for s in PARAMETER_SETS:
            assert resolve_set(name, s, None, None) == (parameter_set(s), physics_step(s), scene_options(s, name))
        assert resolve_set(name, "validated", 5e-4, {}) == (parameter_set("validated"), 5e-4, {})
        params = SFMParams()
        assert resolve_set(name, params, None, None) == (params, None, None)  # plain parameters: as given


def test_the_range_space_adds_the_speed_dependent_range_as_a_force_parameter():
    from sfm_env.validation.experiments import experiment

    start, walls_best = extends_the_walls_search("range", "range_time")
    assert cal.candidate_params(start).range_time == start["range_time"] == 0.1
    assert cal.candidate_params(walls_best).range_time == 0.0  # searches before the term: the plain range
    assert cal.candidate_scene_options(start, experiment("uo-180-180-120")) == {}
    best = json.loads((REPO / "docs/validation/cma-range/best.json").read_text())
    assert best["clog_failures"] == ["040_c_56_h-"] and best["space"] == "range"
    assert best["candidate"] == cal.RANGE_BEST


def test_the_fluctuation_space_adds_the_fluctuation_force_to_the_range_search():
    start, range_best = extends_the_walls_search("fluctuation", "fluctuation", base="range", folder="cma-range")
    assert range_best == cal.RANGE_BEST
    assert cal.candidate_params(start).fluctuation == start["fluctuation"] == 0.3
    assert cal.candidate_params(start).fluctuation_interval == 0.1  # not searched: the default
    assert cal.candidate_params(range_best).fluctuation == 0.0  # searches before the term: no draws
    best = json.loads((REPO / "docs/validation/cma-fluctuation/best.json").read_text())
    assert best["clog_failures"] == ["040_c_56_h-"] and best["space"] == "fluctuation"
    assert "left_out" not in best  # the searches before the refit counted every quantity


def test_a_left_out_quantity_is_reported_but_not_counted():
    targets = {"door": {"density": 2.0, "speed": 1.0, "flow": 1.0}, "corridor": {"density": 1.0, "speed": 1.0, "flow": 1.0}}
    rows = [{"name": "door", "density": 1.0, "speed": 1.1, "flow": 1.0, "left_behind": 0.0},
            {"name": "corridor", "density": 1.2, "speed": 1.0, "flow": 1.0, "left_behind": 0.0}]
    total, errors = cal.cost(rows, targets)
    assert total == pytest.approx((0.25 + 0.01 + 0.04) / 2)
    left, errors_left = cal.cost(rows, targets, left_out=(("door", "density"),))
    assert left == pytest.approx((0.01 + 0.04) / 2) and errors_left == errors  # still reported
    assert cal.cost(rows, targets, left_out=(("corridor", "density"),))[0] == pytest.approx((0.25 + 0.01) / 2)
    assert cal.checked_left_out(["040_c_56_h-:density"], cal.FIT_RUNS) == (("040_c_56_h-", "density"),)
    for bad in ("uo-180-180-120:density", "040_c_56_h-:clearance", "040_c_56_h-"):  # a test run, no quantity
        with pytest.raises(InvalidParameter, match="left_out"):
            cal.checked_left_out([bad], cal.FIT_RUNS)


def test_the_refit_space_starts_at_the_fluctuation_searchs_best_evaluation_under_its_objective():
    assert cal.SPACES["refit"] == cal.SPACES["fluctuation"] and cal.STEP_SCALES["refit"] == (1.0,) * 12
    records = [json.loads(line) for line in
               (REPO / "docs/validation/cma-fluctuation/evaluations.jsonl").read_text().splitlines() if line.strip()]

    def refit_cost(record):
        return np.mean([sum(e[k] ** 2 for k in ("density", "speed", "flow", "left_behind")
                            if (name, k) != ("040_c_56_h-", "density")) for name, e in record["errors"].items()])

    assert min(records, key=refit_cost)["candidate"] == cal.STARTS["refit"] == cal.REFIT_START
    assert all(0.0 <= u <= 1.0 for u in cal.to_unit(cal.REFIT_START, cal.SPACES["refit"]))


def test_the_published_set_is_the_refit_searchs_confirmed_best_with_its_objective():
    best = json.loads((REPO / "docs/validation/cma-refit/best.json").read_text())
    assert best["space"] == "refit" and best["clog_failures"] == ["040_c_56_h-"]
    assert best["left_out"] == [["040_c_56_h-", "density"]] and best["confirmed_seeds"] == [0, 1, 2]
    assert SFMParams.validated() == cal.candidate_params(best["candidate"])
    assert SFMParams.validated().range_time > 0.0 and SFMParams.validated().fluctuation > 0.0
    from sfm_env.validation.parameters import VALIDATED_RECORD

    assert VALIDATED_RECORD["search"]["left_out"] == best["left_out"]  # the record says how it was fitted
    assert VALIDATED_RECORD["fit_cost"] == best["cost"]


def test_the_wide_space_widens_only_the_edges_the_refit_searchs_best_sits_on_and_starts_there():
    refit = json.loads((REPO / "docs/validation/cma-refit/best.json").read_text())["candidate"]
    assert cal.STARTS["wide"] == cal.REFIT_BEST == refit
    on_edge = {name for (name, *_), u in zip(cal.SPACES["refit"], cal.to_unit(refit, cal.SPACES["refit"]))
               if min(u, 1.0 - u) < 0.02}
    assert on_edge == set(cal.WIDENED) == {"A_reduced", "B", "desired_speed"}
    for old, new in zip(cal.SPACES["refit"], cal.SPACES["wide"]):
        assert new == old if old[0] not in cal.WIDENED else (new[0] == old[0] and new[1] <= old[1] and new[2] >= old[2]
                                                              and new[1:3] != old[1:3])
    inside = cal.to_unit(refit, cal.SPACES["wide"])
    assert all(0.1 < u < 0.9 for u in inside)  # every coordinate now away from its edge
    assert cal.from_unit(inside, cal.SPACES["wide"]) == pytest.approx(refit, rel=1e-5)
    assert cal.STEP_SCALES["wide"] == tuple(1.0 if name in cal.WIDENED else 0.4 for name, *_ in cal.SPACES["wide"])


def test_a_searchs_record_runs_by_its_path_as_the_search_ran_it(tmp_path, monkeypatch):
    """``--parameters docs/validation/<search>/best.json``: that search's candidate at the searches' 1 ms
    step, its fit runs, its scene options; every other path refused before anything runs, naming it."""
    import argparse

    from sfm_env.validation import cli
    from sfm_env.validation.parameters import scene_options
    from sfm_env.validation.predict import resolve_set

    record = REPO / "docs/validation/cma-fluctuation/best.json"
    candidate = json.loads(record.read_text())["candidate"]
    assert parameter_set(str(record)) == cal.candidate_params(candidate) != parameter_set("validated")
    assert physics_step(str(record)) == cal.DT == 1e-3
    assert fit_runs(str(record)) == cal.FIT_RUNS
    assert resolve_set("uo-180-180-120", str(record), None, None) == (cal.candidate_params(candidate), 1e-3, {})
    assert resolve_set("uo-180-180-120", record, None, None) == (cal.candidate_params(candidate), 1e-3, {})  # a Path too
    published = REPO / "src/sfm_env/validation/validated.json"  # the package's record: the validated set itself
    assert parameter_set(str(published)) == parameter_set("validated")
    jambs = REPO / "docs/validation/cma-jambs/best.json"  # a candidate with a scene option: on the corridors only
    depth = json.loads(jambs.read_text())["candidate"]["opening_depth"]
    assert scene_options(str(jambs), "uo-180-180-120") == {"opening_depth": depth} and depth > 0.0
    assert scene_options(str(jambs), "040_c_56_h-") == {}

    calls = []
    monkeypatch.setattr(cli, "validate", lambda name, params, **kw: calls.append((name, params)) or {
        "name": name, "measured": None, "density": 1.0, "speed": 1.0, "flow": 1.0, "clogged": 0, "seeds": [0]})
    parser = argparse.ArgumentParser()
    cli.add_validate_arguments(parser)
    cli.run_validate(parser.parse_args(["uo-180-180-120", "--seeds", "0", "--parameters", "validated", str(record)]))
    assert calls == [("uo-180-180-120", "validated"), ("uo-180-180-120", str(record))]

    no_candidate = tmp_path / "no_candidate.json"
    no_candidate.write_text(json.dumps({"fit_runs": list(cal.FIT_RUNS)}))
    strange = tmp_path / "strange.json"
    strange.write_text(json.dumps({"candidate": {**candidate, "charisma": 1.0}, "fit_runs": []}))
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    for path, message in ((tmp_path / "missing.json", "not a readable JSON record"), (broken, "not a readable JSON record"),
                          (no_candidate, "needs 'candidate'"), (strange, "unknown coordinates \\['charisma'\\]")):
        with pytest.raises(InvalidParameter, match=message):
            parameter_set(str(path))
        with pytest.raises(SystemExit):  # argparse refuses it before anything runs
            parser.parse_args(["uo-180-180-120", "--parameters", str(path)])
    with pytest.raises(InvalidParameter, match="unknown parameter set 'fluctuation'"):
        parameter_set("fluctuation")


def test_the_validate_command_names_a_bad_record_path(capsys):
    from sfm_env.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["validate", "uo-145-180-180", "--parameters", "no/such/best.json"])
    assert stop.value.code == 2
    assert "'no/such/best.json': not a readable JSON record" in capsys.readouterr().err
