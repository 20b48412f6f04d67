"""Force terms declare themselves (kernels/force_law.py, ``TERMS``), and the package reads the
declarations: these tests hold every declaration to what the compiled law does, and add a term
in this file alone to show that the consumers pick it up with no edit elsewhere."""
import dataclasses

import numpy as np
import pytest

import sfm_env
from sfm_env import SFMParams
from sfm_env.errors import InvalidParameter
from sfm_env.kernels import force_law, friction_split, stiffness
from sfm_env.kernels.state import model_record

PARAM_FIELDS = {f.name for f in dataclasses.fields(SFMParams)}
#: each term switched on alone (every other term's parameters at their ``off`` values)
ALONE = {"social": dict(A=2000.0), "body": dict(k_n=1.2e5), "friction": dict(k_t=2.4e5)}
ALL_OFF = dict(A=0.0, k_n=0.0, k_n2=0.0, k_t=0.0)


def model(**values):
    return model_record(SFMParams(**{**ALL_OFF, **values}))


def test_every_declared_parameter_is_a_parameter_and_the_lists_derive_from_the_declarations():
    for term in force_law.TERMS:
        assert set(term.parameters) <= PARAM_FIELDS, term
        assert term.stability in ("relaxation", "stiffness", "damping", "none"), term
        assert term.random == (term.stability == "none"), term  # only a random force has no rate of its own
        assert len(term.off) in (0, len(term.parameters)), term
    assert force_law.DISSIPATIVE_TERMS == tuple(t.name for t in force_law.TERMS if t.velocity_dependent)
    assert set(force_law.DISSIPATIVE_TERMS) | set(force_law.CONSERVATIVE_TERMS) == {t.name for t in force_law.TERMS}


#: a value of each declared term's first parameter at which it acts
ON_VALUES = {"desire": {}, "social": dict(A=2000.0), "body": dict(k_n=1.2e5), "friction": dict(k_t=2.4e5),
             "anisotropy": dict(anisotropy=0.5), "wall_social": dict(wall_B_factor=0.5),
             "speed_range": dict(range_time=0.3), "fluctuation": dict(fluctuation=0.3)}


def test_the_split_integrators_have_a_flow_for_every_velocity_dependent_term_or_refuse_it():
    assert set(friction_split.FLOWS) <= set(force_law.DISSIPATIVE_TERMS)
    for names in friction_split.FLOWS.values():
        for name in names:
            assert callable(getattr(friction_split, name))
    assert set(ON_VALUES) == {t.name for t in force_law.TERMS}  # a new term must say how it is switched on here
    for name in set(force_law.DISSIPATIVE_TERMS) - set(friction_split.FLOWS):
        scene = sfm_env.scenarios.bottleneck(n_pedestrians=4, params=SFMParams(**ON_VALUES[name]))
        with pytest.raises(InvalidParameter, match=f"no exact or implicit flow for the force term '{name}'"):
            sfm_env.Simulator(scene, dt=1e-3, integrator="split_implicit")


@pytest.mark.parametrize("name", ["social", "body"])
def test_a_stiffness_term_is_counted_by_normal_magnitude(name):
    term = force_law.term(name)
    assert term.stability == "stiffness" and not term.velocity_dependent
    overlap = 0.01
    on, off = model(**ALONE[name]), model()
    assert force_law.normal_magnitude(overlap, on) != force_law.normal_magnitude(overlap, off)
    assert stiffness.normal_stiffness(0.45, 0.46, on) > stiffness.normal_stiffness(0.45, 0.46, off)


def test_damping_and_relaxation_terms_are_the_ones_the_stability_rates_count():
    declared = {t.stability: set() for t in force_law.TERMS}
    for t in force_law.TERMS:
        declared[t.stability].add(t.name)
    assert declared["damping"] == set(stiffness.DAMPING_TERMS)
    assert declared["relaxation"] == set(stiffness.RELAXATION_TERMS)


def test_contact_only_terms_switch_the_contact_branch_and_only_they_do():
    assert not force_law.has_contact_terms(model(), True)
    assert not force_law.has_contact_terms(model(A=2000.0), True)  # the social force acts at any distance
    for term in force_law.TERMS:
        if term.contact_only:
            values = ALONE[term.name]
            assert term.is_on(SFMParams(**{**ALL_OFF, **values}))
            assert force_law.has_contact_terms(model(**values), True)
            # a dissipative contact term (friction) is only part of the branch when friction is asked for
            assert force_law.has_contact_terms(model(**values), False) == (not term.velocity_dependent)
        assert not (term.contact_only and term.name not in ALONE), term


@pytest.mark.parametrize("overlap", [1e-4, 0.01, 0.05])
def test_the_contact_magnitude_is_the_contact_only_position_terms(overlap):
    m = model_record(SFMParams(k_n2=1e4))
    assert force_law.contact_normal_magnitude(overlap, m) == pytest.approx(
        force_law.normal_magnitude(overlap, m) - force_law.social_magnitude(overlap, m), rel=1e-15)


def test_the_comfort_read_out_takes_the_whole_parameter_set():
    from sfm_env.analysis.comfort import body_force_magnitudes

    x = np.array([[0.0, 0.0], [0.45, 0.0]])
    by_args = body_force_magnitudes(positions=x, radii=0.23, k_n=1e5, k_n2=2e4)
    by_params = body_force_magnitudes(positions=x, radii=0.23, params=SFMParams(k_n=1e5, k_n2=2e4))
    np.testing.assert_array_equal(by_args, by_params)
    assert by_args[0] == pytest.approx((1e5 + 2e4 * 0.01) * 0.01)


def test_the_wall_social_force_has_its_own_strength_and_range_and_is_counted_in_the_walls_stiffness():
    """A_w exp((R - d)/B_w) with A_w = wall_A_factor A, B_w = wall_B_factor B; factors 1: the pedestrians'
    law bit for bit; the stability estimate and the wall's push read the wall's own law."""
    paper, own = model_record(SFMParams()), model_record(SFMParams(wall_A_factor=0.25, wall_B_factor=0.5))
    for overlap in (-0.4, -0.05, 0.0, 0.03):
        assert force_law.wall_social_magnitude(overlap, paper) == force_law.social_magnitude(overlap, paper)
        assert force_law.wall_social_magnitude(overlap, own) == pytest.approx(500.0 * np.exp(overlap / 0.04), rel=1e-14)
        assert force_law.wall_normal_magnitude(overlap, own) == pytest.approx(
            500.0 * np.exp(overlap / 0.04) + (1.2e5 * overlap if overlap > 0 else 0.0), rel=1e-14)
    # the pair law is untouched by the wall's numbers
    assert force_law.normal_magnitude(-0.05, own) == force_law.normal_magnitude(-0.05, paper)
    # stiffness at d = 0.3 m from a wall (R = 0.23): A_w/B_w e^((R - d)/B_w)
    expected = 500.0 / 0.04 * np.exp(-0.07 / 0.04)
    assert stiffness.wall_normal_stiffness(0.3, 0.23, own) == pytest.approx(expected, rel=1e-5)
    assert stiffness.wall_normal_stiffness(0.3, 0.23, paper) == stiffness.normal_stiffness(0.3, 0.23, paper)
    for bad in (dict(wall_A_factor=-1.0), dict(wall_B_factor=0.0)):
        with pytest.raises(InvalidParameter, match=next(iter(bad))):
            SFMParams(**bad)


def test_a_pedestrian_at_rest_before_a_wall_feels_the_walls_own_social_force():
    """The engine's force on a pedestrian 0.4 m from a wall (no desire: at its target) is A_w e^((R - d)/B_w)
    along the wall's normal, with the wall's numbers, and the pair law's with factors 1."""
    def force(params):
        scene = sfm_env.Scene(walls=[((-5.0, 0.0), (5.0, 0.0))], positions=[(0.0, 0.4)], velocities=[(0.0, 0.0)],
                              targets=[None], params=params)
        sim = sfm_env.Simulator(scene, dt=1e-3)
        return sim.forces[0]

    R, d = 0.23, 0.4
    np.testing.assert_allclose(force(SFMParams(k_t=0.0)), [0.0, 2000.0 * np.exp((R - d) / 0.08)], rtol=1e-12)
    np.testing.assert_allclose(force(SFMParams(k_t=0.0, wall_A_factor=0.5, wall_B_factor=2.0)),
                               [0.0, 1000.0 * np.exp((R - d) / 0.16)], rtol=1e-12)


# ---------------------------------------------------------------------------- a term added here alone
@dataclasses.dataclass(frozen=True)
class ParamsWithDrag(SFMParams):
    """SFMParams with the test term's parameter (what a new field in params.py gives)."""

    k_drag: float = 0.0  # velocity-dependent drag [kg/s]


DRAG = force_law.ForceTerm("drag", ("k_drag",), velocity_dependent=True, contact_only=False, stability="damping",
                           off=(0.0,))


@pytest.fixture
def with_drag(monkeypatch):
    monkeypatch.setattr(force_law, "TERMS", force_law.TERMS + (DRAG,))
    return DRAG


def test_a_new_velocity_dependent_term_is_refused_by_the_split_integrators_until_it_has_a_flow(with_drag):
    scene = sfm_env.scenarios.bottleneck(n_pedestrians=4, params=ParamsWithDrag(k_drag=5.0))
    with pytest.raises(InvalidParameter, match="no exact or implicit flow for the force term 'drag'"):
        sfm_env.Simulator(scene, dt=1e-3, integrator="split")
    sfm_env.Simulator(scene, dt=1e-3, integrator="velocity_verlet")  # explicit: nothing to refuse
    quiet = sfm_env.scenarios.bottleneck(n_pedestrians=4, params=ParamsWithDrag(k_drag=0.0))
    sfm_env.Simulator(quiet, dt=1e-3, integrator="split")  # the term is off: no flow needed


def test_a_validated_step_covers_a_new_term_only_where_its_evidence_bounds_it(with_drag):
    from sfm_env.stability import ValidatedStep

    step = ValidatedStep(1e-3, "test", k_n_min=1e5)
    assert step.covers(ParamsWithDrag(k_drag=0.0)) and not step.covers(ParamsWithDrag(k_drag=2.0))
    bounded = ValidatedStep(1e-3, "test", k_n_min=1e5, bounds=(("k_drag", 0.0, 5.0),))
    assert bounded.covers(ParamsWithDrag(k_drag=2.0)) and not bounded.covers(ParamsWithDrag(k_drag=6.0))
    assert "0 <= k_drag <= 5" in bounded.region


def test_changed_paper_values_fall_back_to_the_papers_step():
    """The evidence of the declared steps ran the paper's A, B, tau and an isotropic social force."""
    from sfm_env.stability import PAPER_DT, validated_dt

    assert validated_dt(scene_name="bottleneck", params=SFMParams(desired_speed=4.0))[0] == 1e-3
    for changed in (dict(tau=0.3), dict(A=3000.0), dict(anisotropy=0.5), dict(wall_A_factor=0.5)):
        assert validated_dt(scene_name="bottleneck", params=SFMParams(desired_speed=4.0, **changed))[0] == PAPER_DT
