"""Tests of hydroarm.uvms.stability: the vehicle's discrete loops and the arm's inertia ratios."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hydroarm.params import Water
from hydroarm.uvms import stability as us
from hydroarm.uvms.config import StationGains, VehicleConfig
from hydroarm.uvms.control import StationPID
from hydroarm.uvms.dynamics import UVMSModel
from hydroarm.uvms.params import UVMSParams, VehicleParams

PERIOD, LAG = 0.1, 0.1


def _simulate(m, d, k, law, steps, x0, delay):
    """Continuous plant m ẍ + d ẋ + k x = F, τ Ḟ = u − F, integrated to 1e-11 per period.

    ``law(x_meas, v_meas)`` gives the held command at each sample; the samples it
    sees are ``delay`` periods old (the plant at rest at x0 before t = 0).
    """

    def rhs(_t, s, u):
        x, v, f = s
        return [v, (f - d * v - k * x) / m, (u - f) / LAG]

    s = np.array([x0, 0.0, 0.0])
    history = [s.copy()] * (delay + 1)
    xs, us_ = [s[0]], []
    for _ in range(steps):
        seen = history[-(delay + 1)]
        u = law(seen[0], seen[1])
        us_.append(u)
        sol = solve_ivp(rhs, (0.0, PERIOD), s, args=(u,), rtol=1e-11, atol=1e-13)
        s = sol.y[:, -1]
        history.append(s.copy())
        xs.append(s[0])
    return np.array(xs), np.array(us_)


@pytest.mark.parametrize("delay", [0, 1])
def test_pid_loop_matches_a_direct_simulation_with_the_code_s_pid(delay):
    # surge-like dof; the law is the project's StationPID itself, on synthetic observations
    m, d, k = 150.0, 160.0, 0.0
    gains = StationGains(K_P=(400.0,) * 6, K_I=(150.0,) * 6, K_D=(250.0,) * 6)
    pid = StationPID(gains, PERIOD, np.zeros(3))

    def law(x, v):
        obs = {
            "vehicle_pos": np.array([x, 0.0, 0.0]),
            "vehicle_quat": np.array([1.0, 0.0, 0.0, 0.0]),
            "vehicle_vel": np.array([v, 0.0, 0.0, 0.0, 0.0, 0.0]),
        }
        return float(pid.wrench(obs)[0])

    xs, cmds = _simulate(m, d, k, law, 60, -0.1, delay)
    loop = us.loop_matrices([[m]], [[d]], [[k]], (400.0, 150.0, 250.0), delay=delay)
    resp = us.step_response(loop, 0.1, steps=60)
    np.testing.assert_allclose(resp["x"], xs, atol=1e-9)
    np.testing.assert_allclose(resp["u"], cmds, atol=1e-7)
    assert abs(xs[-1]) < 0.05  # it does move: the comparison is not of two zeros


def test_model_based_loop_matches_a_direct_simulation():
    # a roll-like dof with a stiffness the model under-estimates (a Munk term)
    m, d, k = 17.6, 1.5, 195.0
    mh, dh, kh = 17.6, 0.0, 197.4
    kp, ki, kd = 6.5, 4.7, 2.0

    integral = [0.0]

    def law(x, v):
        e = -x
        integral[0] += PERIOD * e
        return mh * (kp * e + ki * integral[0] - kd * v) + dh * v + kh * x

    xs, cmds = _simulate(m, d, k, law, 60, -0.1, 0)
    loop = us.loop_matrices(
        [[m]], [[d]], [[k]], (kp, ki, kd), law="model", model=([[mh]], [[dh]], [[kh]])
    )
    resp = us.step_response(loop, 0.1, steps=60)
    np.testing.assert_allclose(resp["x"], xs, atol=1e-9)
    np.testing.assert_allclose(resp["u"], cmds, atol=1e-7)


@pytest.mark.parametrize("law", ["pid", "model"])
def test_placed_poles_are_where_asked(law):
    model = ([[150.0]], [[13.7]], [[0.0]]) if law == "model" else None
    template = us.loop_matrices(
        [[150.0]], [[160.0]], [[0.0]], (0.0, 0.0, 0.0), law=law, model=model
    )
    targets = us.target_poles(1.4, PERIOD, zeta=0.7, real=1.2)
    gains = us.place_gains(template, targets)
    poles = template.with_gains(gains).poles
    for z in (targets[0], np.conj(targets[0]), targets[1]):
        assert np.min(np.abs(poles - z)) < 1e-9
    # the pair's decay sets ρ here: e^{−ζωT}
    assert template.with_gains(gains).radius == pytest.approx(math.exp(-0.7 * 1.4 * PERIOD))


def test_margin_bounds_reach_the_unit_circle():
    loop = us.loop_matrices([[150.0]], [[160.0]], [[0.0]], (539.0, 272.0, 302.0))
    margins = us.margins_of(us.open_loop(loop))
    g = margins.gain_margin
    assert g > 1.0
    rho = us.spectral_radius(loop.A0 + g * loop.b @ loop.G)
    assert rho == pytest.approx(1.0, abs=1e-6)


def test_margins_equal_python_control_s_on_the_vehicle_loops():
    # python-control's stability_margins agrees with margins_of on the small loops of
    # the shipped task (it reports the gain margin nearest 1: the lower one when the
    # loop has one); on the arm's 30-state loops it does not (hydroarm.stability)
    plant = us.linearise_station()
    for law, gains in (("pid", VehicleConfig().pid), ("model", VehicleConfig().model)):
        for i in range(6):
            sys = us.open_loop(
                us.dof_loop(plant, i, (gains.K_P[i], gains.K_I[i], gains.K_D[i]), law=law)
            )
            m = us.margins_of(sys, i)
            gm, pm, _, wpc, wgc, _ = control.stability_margins(sys)
            lower = m.gain_margin_low > 0.0
            assert gm == pytest.approx(m.gain_margin_low if lower else m.gain_margin, rel=1e-6)
            assert abs(pm) == pytest.approx(m.phase_margin_deg, rel=1e-6)  # it signs it
            assert wgc == pytest.approx(m.gain_crossover, rel=1e-6)
            if not lower:
                assert wpc == pytest.approx(m.phase_crossover, rel=1e-6)


def test_munk_stiffness_by_hand():
    v = VehicleParams()
    A = v.added_mass[:3]
    u = 0.49
    K = us.munk_stiffness(A, [u, 0.0, 0.0])
    # pure surge: pitch −(A_z − A_x)u², yaw −(A_y − A_x)u², roll nothing
    assert K[1, 1] == pytest.approx(-(18.6863 - 6.3567) * u * u)
    assert K[1, 1] == pytest.approx(-2.960, abs=1e-3)
    assert K[2, 2] == pytest.approx(-(7.1206 - 6.3567) * u * u)
    assert K[0, 0] == 0.0
    # 45° sideslip, each component a: roll −(A_z − A_y)a², pitch −(A_z − A_x)a², yaw 0
    a = 0.5 * math.sqrt(0.5)
    K = us.munk_stiffness(A, [a, a, 0.0])
    assert K[0, 0] == pytest.approx(-(18.6863 - 7.1206) * a * a)
    assert K[1, 1] == pytest.approx(-(18.6863 - 6.3567) * a * a)
    assert K[2, 2] == pytest.approx(0.0, abs=1e-12)


def test_munk_stiffness_is_the_model_s_current_stiffness_for_the_vehicle_alone():
    params = UVMSParams(arm=None)
    qpos = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    still = us.bias_slopes(UVMSModel(params, Water()), qpos)[1]
    moving = us.bias_slopes(UVMSModel(params, Water().with_current(0.49)), qpos)[1]
    hand = us.munk_stiffness(params.vehicle.added_mass, [0.49, 0.0, 0.0])
    np.testing.assert_allclose(np.diag(moving - still)[3:], np.diag(hand), atol=1e-6)
    # and the still-water stiffness is the restoring W·BG of the hull (1 cm)
    hess = us.potential_hessian(UVMSModel(params, Water()), qpos)
    np.testing.assert_allclose(np.diag(still)[3:5], np.diag(hess)[:2], rtol=1e-5)


def test_inertia_ratio_of_a_one_dof_arm_on_a_one_dof_base():
    # base of mass m_v sliding along x; a 1-dof arm whose joint moves its mass m_a at
    # a lever along x: M = [[m_v + m_a, m_a lever], [m_a lever, I]]
    m_v, m_a, lever, inertia = 10.0, 5.0, 0.4, 1.2
    M = np.array([[m_v + m_a, m_a * lever], [m_a * lever, inertia]])
    eff = us.floating_inertia(M, base=1)
    hand = inertia - (m_a * lever) ** 2 / (m_v + m_a)
    assert eff[0, 0] == pytest.approx(hand)
    assert us.inertia_ratios([[inertia]], eff)[0] == pytest.approx(hand / inertia)
    # a diagonal 2-dof case: the ratios are the diagonal's
    ratios = us.inertia_ratios(np.diag([2.0, 4.0]), np.diag([1.0, 6.0]))
    np.testing.assert_allclose(ratios, [0.5, 1.5])


def test_floating_inertia_is_the_arm_model_s_effective_inertia():
    from hydroarm.uvms.arm_model import effective_dynamics

    model = UVMSModel(UVMSParams.default(payload=10.0), Water())
    qpos = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.3, 1.0, -1.2])
    M_eff, _ = effective_dynamics(model, qpos, np.zeros(9), np.zeros(6))
    np.testing.assert_allclose(us.floating_inertia(model.mass_matrix(qpos)), M_eff, atol=1e-10)


@pytest.mark.parametrize("argv, status", [(["--help"], 0), (["--out", "x.md"], 2)])
def test_the_report_s_command_line_runs_nothing_for_help_or_a_stray_argument(
    argv: list[str], status: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hydroarm.reports import uvms_stability

    def never() -> str:
        raise AssertionError("the report ran")

    monkeypatch.setattr(uvms_stability, "markdown", never)
    with pytest.raises(SystemExit) as exit_:
        uvms_stability.main(argv)
    assert exit_.value.code == status
