import math

import pytest

import sfm_env
from sfm_env import SFMParams


def test_paper_defaults_and_reduced_numbers():
    p = SFMParams()
    assert (p.mass, p.radius, p.tau, p.desired_speed) == (70.0, 0.23, 0.5, 1.0)
    assert (p.A, p.B, p.k_n, p.k_t, p.cutoff) == (2000.0, 0.08, 1.2e5, 2.4e5, 0.88)
    r = p.reduced()
    assert r["A"] == pytest.approx(2000 * 0.5 / 70)  # 14.29
    assert r["K"] == pytest.approx(2.4e5 * 0.08 * 0.5 / 70)  # 137.1
    assert r["K_c"] == pytest.approx(1.2e5 * 0.08 * 0.5 / 70)  # 68.6
    assert round(r["A"]) == 14 and round(r["K"]) == 137 and round(r["K_c"], 1) == 68.6


def test_from_reduced_inverts_reduced():
    p = SFMParams.from_reduced(A=14.3, K=685, K_c=68.6)
    assert isinstance(p, SFMParams)
    r = p.reduced()
    assert r["A"] == pytest.approx(14.3) and r["K"] == pytest.approx(685) and r["K_c"] == pytest.approx(68.6)
    assert p.k_t == pytest.approx(685 * 70 / (0.08 * 0.5))
    q = SFMParams.from_reduced(**SFMParams(desired_speed=4.0).reduced(), desired_speed=4.0)
    assert q.A == pytest.approx(2000) and q.k_n == pytest.approx(1.2e5) and q.k_t == pytest.approx(2.4e5)


@pytest.mark.parametrize("field", ["mass", "radius", "tau", "B", "cutoff"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_positive_fields_rejected(field, value):
    with pytest.raises(sfm_env.InvalidParameter) as err:
        SFMParams(**{field: value})
    assert field in str(err.value) and repr(value) in str(err.value)
    assert isinstance(err.value, ValueError) and isinstance(err.value, sfm_env.SFMError)


@pytest.mark.parametrize("field", ["desired_speed", "A", "k_n", "k_t"])
def test_non_negative_fields(field):
    SFMParams(**{field: 0.0})
    with pytest.raises(sfm_env.InvalidParameter, match=field):
        SFMParams(**{field: -0.5})
    with pytest.raises(sfm_env.InvalidParameter, match="finite"):
        SFMParams(**{field: math.nan})


def test_cutoff_must_exceed_contact_distance_and_reduced_needs_speed():
    with pytest.raises(sfm_env.InvalidParameter, match="cutoff"):
        SFMParams(cutoff=0.4)
    with pytest.raises(sfm_env.InvalidParameter, match="desired_speed"):
        SFMParams(desired_speed=0.0).reduced()
    with pytest.raises(sfm_env.InvalidParameter, match="k_n"):
        SFMParams.from_reduced(A=1, K=1, K_c=1, k_n=5.0)
    with pytest.raises(sfm_env.InvalidParameter, match="no field"):
        SFMParams().replace(stiffness=1.0)
