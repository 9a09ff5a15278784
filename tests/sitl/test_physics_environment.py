"""ISA and the wind block: steady wind, Dryden scales and sample statistics, gust, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crosswind_sitl.atmosphere import density, isa
from crosswind_sitl.params import SitlConfigError, TurbulenceScale, WindParams, load_wind_params
from crosswind_sitl.wind import WindInputs, WindModel, dryden_scales

KT = 0.514444
LIGHT_W20 = 15.0 * KT  # MIL-F-8785C "light": 15 kt at 20 ft


@pytest.mark.parametrize(("alt", "rho"), [(570.0, 1.159), (3000.0, 0.909), (3840.0, 0.833),
                                          (5000.0, 0.736)])
def test_isa_density_matches_plant_reference_section_5(alt: float, rho: float) -> None:
    assert isa(alt)[0] == pytest.approx(rho, rel=0.005)
    assert density(alt) == pytest.approx(isa(alt)[0], rel=1e-12)


def test_isa_sea_level_and_out_of_range() -> None:
    rho, p, t = isa(0.0)
    assert (rho, p, t) == pytest.approx((1.225, 101325.0, 288.15), rel=1e-6)
    with pytest.raises(ValueError, match="troposphere"):
        isa(12_000.0)


def test_steady_wind_from_the_west_blows_east() -> None:
    wm = WindModel(WindParams(speed_mps=3.0, direction_from_deg=270.0), seed=0)
    sample = wm.update(WindInputs(50.0, 13.0, 0.0), 0.02)
    assert sample.velocity_ned == pytest.approx((0.0, 3.0, 0.0), abs=1e-12)
    assert sample.angular_body == (0.0, 0.0, 0.0)
    wm.set_steady(5.0, math.radians(0.0))  # from the north: blows south
    assert wm.update(WindInputs(50.0, 13.0, 0.02), 0.02).velocity_ned == pytest.approx(
        (-5.0, 0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize(("h", "L_uv", "L_w", "s_u", "s_w"), [
    (10.0, 67.0, 10.0, 1.46, 0.77), (20.0, 116.0, 20.0, 1.39, 0.77),
    (50.0, 202.0, 50.0, 1.23, 0.77), (100.0, 263.0, 100.0, 1.07, 0.77)])
def test_dryden_low_altitude_scales_match_plant_reference_table(
        h: float, L_uv: float, L_w: float, s_u: float, s_w: float) -> None:
    sc = dryden_scales(h, LIGHT_W20)
    assert sc.L_u == pytest.approx(L_uv, rel=0.01)
    assert sc.L_v == sc.L_u
    assert sc.L_w == pytest.approx(L_w, rel=1e-9)
    assert sc.sigma_u == pytest.approx(s_u, rel=0.01)
    assert sc.sigma_w == pytest.approx(s_w, rel=0.01)
    # moderate doubles the intensities, not the lengths
    assert dryden_scales(h, 2 * LIGHT_W20).sigma_u == pytest.approx(2 * sc.sigma_u)


def test_dryden_high_altitude_uses_1750_ft_and_the_fig7_table() -> None:
    sc = dryden_scales(3.0 * 1750 * 0.3048, LIGHT_W20)  # 5 250 ft: between 3 750 and 7 500 ft
    assert sc.L_u == sc.L_w == pytest.approx(533.4)
    expected = 2.3 + (2.0 - 2.3) * (5250 - 3750) / (7500 - 3750)
    assert sc.sigma_w == pytest.approx(expected, rel=1e-9)
    mid = dryden_scales(1500 * 0.3048, LIGHT_W20)  # interpolated between the two models
    assert dryden_scales(1000 * 0.3048, LIGHT_W20).L_w < mid.L_w < 533.4


def _series(seed: int, n: int, dt: float, h: float = 50.0, v: float = 13.0,
            scale: TurbulenceScale | None = None, roll_8785c: bool = False) -> np.ndarray:
    wm = WindModel(WindParams(speed_mps=3.0, direction_from_deg=270.0, turbulence=True,
                              w20_mps=LIGHT_W20, turbulence_scale=scale or TurbulenceScale(),
                              roll_gust_8785c=roll_8785c), seed=seed)
    out = np.empty((n, 6))
    for i in range(n):
        s = wm.update(WindInputs(h, v, i * dt), dt)
        out[i, :3] = s.velocity_ned
        out[i, 3:] = s.angular_body
    return out


def test_dryden_sample_sigma_at_50_m_within_10_percent_of_the_table() -> None:
    # 4 000 s at 13 m/s is ~260 correlation lengths of L_u = 202 m: the estimate's own
    # scatter is ~5 %, inside the +-10 % the test allows
    out = _series(seed=7, n=40_000, dt=0.1)
    # wind from the west: u_g (along the wind) is east, v_g is south (-north)
    assert np.std(out[:, 1]) == pytest.approx(1.23, rel=0.10)
    assert np.std(out[:, 0]) == pytest.approx(1.23, rel=0.10)
    assert np.std(out[:, 2]) == pytest.approx(0.77, rel=0.10)
    assert np.mean(out[:, 1]) == pytest.approx(3.0, abs=0.25)  # the steady part survives
    # rotational gusts exist and are small (rad/s)
    assert 0.01 < np.std(out[:, 3]) < 0.2
    assert 0.001 < np.std(out[:, 4]) < 0.1


def test_same_seed_gives_identical_series_and_another_seed_does_not() -> None:
    a, b, c = _series(3, 500, 0.02), _series(3, 500, 0.02), _series(4, 500, 0.02)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_turbulence_scale_removes_one_axis_and_keeps_the_others_realisation() -> None:
    base = _series(3, 500, 0.02, h=15.0)
    no_roll = _series(3, 500, 0.02, h=15.0, scale=TurbulenceScale(p=0.0))
    assert np.all(no_roll[:, 3] == 0.0) and np.std(base[:, 3]) > 0.01
    # Every other axis is the same draw, gust for gust.
    assert np.array_equal(no_roll[:, [0, 1, 2, 4, 5]], base[:, [0, 1, 2, 4, 5]])
    # A factor scales its axis only: v_g (south, wind from the west) and r_g from the unscaled v_g.
    double_v = _series(3, 500, 0.02, h=15.0, scale=TurbulenceScale(v=2.0))
    steady_n = 0.0  # a westerly has no north component
    assert double_v[:, 0] - steady_n == pytest.approx(2.0 * (base[:, 0] - steady_n), abs=1e-12)
    assert np.array_equal(double_v[:, 5], base[:, 5])


def _lag_correlation(x: np.ndarray, lag: int) -> float:
    return float(np.corrcoef(x[:-lag], x[lag:])[0, 1])


def test_roll_gust_forms_have_the_sigma_and_correlation_time_of_their_spectra() -> None:
    # At 15 m, 13 m/s, b = 7 m, sigma_w = 0.1 W20: plant-reference (JSBSim) sigma_p =
    # 1.9 sigma_w / sqrt(L_w b), tau_p = sqrt(L_w b) / (2.6 V); MIL-F-8785C's own spectrum
    # sigma_p^2 = sigma_w^2 0.8 pi^2 / (8 b L_w) (pi L_w / 4b)^(1/3), tau_p = 4b / (pi V).
    h, v, b, dt = 15.0, 13.0, 7.0, 0.05
    sigma_w = 0.1 * LIGHT_W20
    root = math.sqrt(h * b)
    jsb = _series(5, 40_000, dt, h=h, v=v)[:, 3]
    mil = _series(5, 40_000, dt, h=h, v=v, roll_8785c=True)[:, 3]
    sigma_mil = sigma_w * math.sqrt(0.8 * math.pi ** 2 / (8 * b * h)
                                    * (math.pi * h / (4 * b)) ** (1 / 3))
    assert np.std(jsb) == pytest.approx(1.9 * sigma_w / root, rel=0.05)
    assert np.std(mil) == pytest.approx(sigma_mil, rel=0.05)
    assert sigma_mil / (1.9 * sigma_w / root) == pytest.approx(0.57, abs=0.01)
    lag = 10  # 0.5 s
    assert _lag_correlation(jsb, lag) == pytest.approx(math.exp(-0.5 * 2.6 * v / root), abs=0.03)
    assert _lag_correlation(mil, lag) == pytest.approx(math.exp(-0.5 * math.pi * v / (4 * b)),
                                                       abs=0.03)


@pytest.mark.parametrize(("mapping", "message"), [
    ({"turbulence_scale": {"x": 0.0}}, r"turbulence_scale: unknown key\(s\) x"),
    ({"turbulence_scale": {"p": -1.0}}, r"turbulence_scale\.p: must be >= 0"),
    ({"turbulence_scale": 0.5}, r"turbulence_scale: must be a mapping"),
])
def test_a_bad_turbulence_scale_names_the_key(mapping: dict[str, object], message: str) -> None:
    with pytest.raises(SitlConfigError, match=message):
        load_wind_params(mapping)


def test_turbulence_can_be_switched_on_and_off_live() -> None:
    wm = WindModel(WindParams(speed_mps=2.0, direction_from_deg=0.0), seed=1)
    calm = pytest.approx((-2.0, 0.0, 0.0), abs=1e-12)
    assert wm.update(WindInputs(30.0, 12.0, 0.0), 0.02).velocity_ned == calm
    wm.set_turbulence(sigma_mps=0.5)  # sigma_w = 0.1 W20 -> W20 = 5 m/s
    moved = [wm.update(WindInputs(30.0, 12.0, 0.02 * i), 0.02).velocity_ned for i in range(50)]
    assert any(abs(v[2]) > 1e-3 for v in moved)
    wm.set_turbulence(w20_mps=0.0)
    assert wm.update(WindInputs(30.0, 12.0, 2.0), 0.02).velocity_ned == calm
    with pytest.raises(ValueError, match="exactly one"):
        wm.set_turbulence()


def test_one_minus_cosine_gust_peaks_at_mid_duration_and_ends_at_zero() -> None:
    p = WindParams(gust=True, gust_start_s=10.0, gust_duration_s=4.0, gust_e_mps=3.0)
    wm = WindModel(p, seed=0)

    def east(t: float) -> float:
        return wm.update(WindInputs(50.0, 13.0, t), 0.02).velocity_ned[1]

    assert east(9.9) == 0.0
    assert east(11.0) == pytest.approx(1.5)
    assert east(12.0) == pytest.approx(3.0)
    assert east(14.0) == pytest.approx(0.0, abs=1e-12)
    assert east(14.1) == 0.0
