"""Three-mass model (eq. 1) and its collocation solution: the math, checked on known motions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PPoly

from planners.collocation import CollocationConfig, HorizontalProblem, solve_horizontal
from planners.errors import ConfigError, PlanningError
from planners.pattern import PlannedState
from planners.three_mass import GRAVITY, FootMassPoint, ThreeMassModel, turned_offset

T_END = 2.0


def _quintic(t0: float, t1: float, y0: np.ndarray, y1: np.ndarray) -> PPoly:
    """Rest-to-rest quintic from y0 at t0 to y1 at t1 (vector-valued), constant outside."""
    y0, y1 = np.atleast_1d(np.asarray(y0, float)), np.atleast_1d(np.asarray(y1, float))
    d = t1 - t0
    c = np.zeros((6, 3, y0.size))
    dy = y1 - y0
    c[:, 1, :] = np.array([6 / d**5, -15 / d**4, 10 / d**3, 0.0, 0.0, 0.0])[:, None] * dy
    c[5, 0, :], c[5, 1, :], c[5, 2, :] = y0, y0, y1
    return PPoly(c, np.array([t0 - 10.0, t0, t1, t1 + 10.0]))


def _constant(value: np.ndarray | float) -> PPoly:
    v = np.atleast_1d(np.asarray(value, float))
    return PPoly(v[None, None, :], np.array([-10.0, 20.0]))


def _scalar(traj: PPoly):
    return lambda t, nu=0: np.asarray(traj(t, nu))[..., 0]


def _chain(times: list[float], values: list[list[float]]) -> PPoly:
    """Rest-to-rest quintics through waypoints (C2, at rest at each waypoint), constant outside."""
    pieces = [
        _quintic(a, b, va, vb)
        for a, b, va, vb in zip(times[:-1], times[1:], values[:-1], values[1:], strict=True)
    ]
    breaks = np.concatenate([[times[0] - 10.0], times, [times[-1] + 10.0]])
    coef = np.concatenate(
        [pieces[0].c[:, :1]] + [p.c[:, 1:2] for p in pieces] + [pieces[-1].c[:, 2:3]], axis=1
    )
    return PPoly(coef, breaks)


def _model(robot, height: float = 0.0) -> ThreeMassModel:
    """Left foot stands at (0, 0.09); the right foot swings from (-0.2, -0.09) to (0.2, -0.09) and turns."""
    swing = [[-0.2, -0.09, 0.0], [0.0, -0.09, 0.08], [0.2, -0.09, 0.0]]
    right = _chain([0.4, 1.0, 1.6], [np.add(v, [0.0, 0.0, height]) for v in swing])
    feet = {"left": _constant([0.0, 0.09, height]), "right": right}
    yaw = {"left": _scalar(_constant(0.0)), "right": _scalar(_quintic(0.4, 1.6, 0.0, 0.2))}
    return ThreeMassModel.from_feet(robot, feet, yaw, _scalar(_constant(height)))


def _torso(height: float = 0.0) -> PPoly:
    """A known rest-to-rest body motion r_b(t) with a varying height."""
    return _quintic(0.0, T_END, [-0.01, 0.0, 1.10 + height], [0.15, 0.04, 1.05 + height])


def _split(torso: PPoly):
    return (lambda t, nu=0: np.asarray(torso(t, nu))[..., :2]), (
        lambda t, nu=0: np.asarray(torso(t, nu))[..., 2]
    )


def _torso_of(sol, z_b):
    """r_b(t) of a solution: its (x_b, y_b) with the given z_b."""

    def torso(t, nu=0):
        return np.concatenate([sol.torso_xy(t, nu), np.asarray(z_b(t, nu))[..., None]], -1)

    return torso


def _state(torso: PPoly, t: float) -> PlannedState:
    return PlannedState(t, torso(t), torso(t, 1), torso(t, 2))


@pytest.mark.parametrize("terminal", ["capture", "rest"])
def test_collocation_recovers_a_known_motion_from_its_zmp(robot, terminal):
    model, torso = _model(robot), _torso()
    _, z_b = _split(torso)
    reference = lambda t, nu=0: model.zmp(torso, t)  # noqa: E731
    sol = solve_horizontal(model, z_b, reference, _state(torso, 0.0), np.array([0.0, 1.0, T_END]), terminal)
    t = np.linspace(0.0, T_END, 401)
    assert sol.max_residual < 1e-9
    np.testing.assert_allclose(sol.torso_xy(t), torso(t)[:, :2], atol=1e-9)


class _SmoothMotion:
    """A rest-to-rest r_b(t) that is no polynomial: x = A (s - sin(2 pi s)/(2 pi)), y = B sin^3(pi s)."""

    def __init__(self, z_b):
        self.z_b = z_b

    def __call__(self, t, nu=0):
        t = np.asarray(t, float)
        w = np.pi / T_END
        s = t / T_END
        a, b = 0.15, 0.05
        x = [
            a * (s - np.sin(2 * w * t) / (2 * np.pi)),
            a / T_END * (1 - np.cos(2 * w * t)),
            a / T_END * 2 * w * np.sin(2 * w * t),
        ]
        sn, cs = np.sin(w * t), np.cos(w * t)
        y = [b * sn**3, 3 * b * w * sn**2 * cs, 3 * b * w**2 * (2 * sn * cs**2 - sn**3)]
        return np.stack([x[nu], y[nu], self.z_b(t, nu)], -1)


def test_zmp_of_solution_matches_reference_at_and_between_collocation_points(robot):
    model = _model(robot)
    _, z_b = _split(_torso())
    motion = _SmoothMotion(z_b)
    reference = lambda t, nu=0: model.zmp(motion, t)  # noqa: E731
    sol = solve_horizontal(model, z_b, reference, _state(motion, 0.0), np.array([0.0, 1.0, T_END]))
    torso = _torso_of(sol, z_b)
    at_points = model.zmp(torso, sol.t_collocation) - reference(sol.t_collocation)
    np.testing.assert_allclose(at_points, sol.zmp_residual, atol=1e-12)
    assert sol.t_collocation.size >= 2 * 10
    assert sol.max_residual < 1e-4
    between = np.linspace(0.0, T_END, 1001)
    assert np.max(np.abs(model.zmp(torso, between) - reference(between))) < 2e-4
    np.testing.assert_allclose(sol.torso_xy(between), motion(between)[:, :2], atol=1e-5)


def test_start_joins_the_initial_state_c2(robot):
    model = _model(robot)
    _, z_b = _split(_torso())
    initial = PlannedState(
        0.0, np.array([0.02, -0.01, 1.1]), np.array([0.3, -0.1, 0.0]), np.array([0.5, 1.0, 0.0])
    )
    reference = lambda t, nu=0: np.zeros((*np.shape(t), 2))  # noqa: E731
    sol = solve_horizontal(model, z_b, reference, initial, np.array([0.0, 1.0, T_END]))
    for nu, expected in enumerate([initial.position, initial.velocity, initial.acceleration]):
        np.testing.assert_allclose(sol.torso_xy(0.0, nu), expected[:2], atol=1e-9)


def test_capture_terminal_puts_divergent_component_over_the_rest_point(robot):
    model = _model(robot)
    _, z_b = _split(_torso())
    reference = lambda t, nu=0: np.broadcast_to([0.1, 0.0], (*np.shape(t), 2))  # noqa: E731
    initial = PlannedState(0.0, np.array([0.0, 0.0, 1.1]), np.array([0.4, 0.2, 0.0]), np.zeros(3))
    sol = solve_horizontal(model, z_b, reference, initial, np.array([0.0, 1.0, T_END]), "capture")
    omega = np.sqrt((z_b(T_END, 2) + GRAVITY) / z_b(T_END))
    xi = sol.torso_xy(T_END) + sol.torso_xy(T_END, 1) / omega
    np.testing.assert_allclose(xi, model.rest_position(reference(T_END), T_END), atol=1e-9)


def test_solution_stays_bounded_after_a_push(robot):
    """A fast start away from the reference: the CoM comes back instead of diverging like the IVP."""
    model = _model(robot)
    _, z_b = _split(_torso())
    reference = lambda t, nu=0: np.zeros((*np.shape(t), 2))  # noqa: E731
    initial = PlannedState(0.0, np.array([0.0, 0.0, 1.1]), np.array([0.3, 0.3, 0.0]), np.zeros(3))
    sol = solve_horizontal(model, z_b, reference, initial, np.array([0.0, 1.0, T_END]), "rest")
    xy = sol.torso_xy(np.linspace(0.0, T_END, 201))
    assert np.max(np.abs(xy)) < 0.2  # the IVP with the reference ZMP grows like 0.3/omega e^(omega t) > 60 m
    np.testing.assert_allclose(xy[-1], model.rest_position(np.zeros(2), T_END), atol=1e-9)


def test_raised_support_gives_the_flat_solution(robot):
    """Moment balance about the ZMP at the support height: lifting the whole scene changes nothing."""
    lift = 0.14
    t = np.linspace(0.0, T_END, 301)
    solutions = []
    for h in (0.0, lift):
        model, torso = _model(robot, h), _torso(h)
        _, z_b = _split(torso)
        reference = CubicSpline([0.0, 1.0, T_END], [[0.0, 0.0], [0.05, 0.06], [0.1, 0.0]], bc_type="clamped")
        start = np.r_[model.rest_position(reference(0.0), 0.0), z_b(0.0)]
        sol = solve_horizontal(
            model, z_b, reference, PlannedState(0.0, start, np.zeros(3), np.zeros(3)), np.array([0.0, T_END])
        )
        solutions.append(sol.torso_xy(t))
    np.testing.assert_allclose(solutions[0], solutions[1], atol=1e-9)


def test_static_zmp_is_the_com_projection_and_moments_match_eq1_on_flat_ground(robot):
    model, torso = _model(robot), _torso()
    still = _constant([0.03, -0.02, 1.1])
    np.testing.assert_allclose(model.zmp(still, 0.2), model.com(still, 0.2)[:2], atol=1e-12)
    t = np.linspace(0.0, T_END, 50)
    # Eq. (1) about the origin: T_x = sum m_j [y_j (z''_j + g) - z_j y''_j],
    # T_y = -sum m_j [x_j (z''_j + g) - z_j x''_j].
    points = [(model.body_mass, torso)] + [(model.foot_mass, p) for p in model.foot_points.values()]
    t_x = sum(m * (p(t)[:, 1] * (p(t, 2)[:, 2] + GRAVITY) - p(t)[:, 2] * p(t, 2)[:, 1]) for m, p in points)
    t_y = -sum(m * (p(t)[:, 0] * (p(t, 2)[:, 2] + GRAVITY) - p(t)[:, 2] * p(t, 2)[:, 0]) for m, p in points)
    np.testing.assert_allclose(model.contact_moments(torso, t), np.stack([t_x, t_y], -1), atol=1e-9)


@pytest.mark.parametrize("nu", [1, 2])
def test_foot_mass_point_derivatives_match_finite_differences(robot, nu):
    point = _model(robot).foot_points["right"]
    assert isinstance(point, FootMassPoint)
    t, h = np.linspace(0.45, 1.55, 12), 1e-5
    fd = (point(t + h, nu - 1) - point(t - h, nu - 1)) / (2 * h)
    np.testing.assert_allclose(point(t, nu), fd, atol=1e-5)


def _stacked_derivative(nu, turned, rates, sole):
    """The foot mass point's derivative as first written (stacked (x, y) and a concatenated zero z)."""
    w = turned[..., :2]
    perp = np.stack([-w[..., 1], w[..., 0]], axis=-1)
    d_xy = (
        rates[0][..., None] * perp if nu == 1 else rates[1][..., None] * perp - rates[0][..., None] ** 2 * w
    )
    return sole + np.concatenate([d_xy, np.zeros((*w.shape[:-1], 1))], axis=-1)


@pytest.mark.parametrize("nu", [1, 2])
def test_foot_mass_point_derivatives_are_the_stacked_formula_to_the_bit(nu):
    """Component by component (planners/three_mass.py) as the stacked form: every value and sign of zero."""
    rng = np.random.default_rng(3)
    psi, rates = rng.uniform(-1.0, 1.0, 50), [rng.uniform(-2.0, 2.0, 50) for _ in range(2)]
    rates[0][:5] = 0.0
    sole = rng.uniform(-1.0, 1.0, (50, 3))
    sole[:10, 2] = -0.0
    turned = turned_offset(np.array([0.03, -0.01, 0.08]), psi)
    got = FootMassPoint._derivative(nu, psi, turned, rates, sole)
    expected = _stacked_derivative(nu, turned, rates, sole)
    np.testing.assert_array_equal(got, expected)
    assert np.array_equal(np.signbit(got), np.signbit(expected))
    c, s = np.cos(psi), np.sin(psi)
    stacked = np.stack([c * 0.03 - s * -0.01, s * 0.03 + c * -0.01, np.full(50, 0.08)], axis=-1)
    np.testing.assert_array_equal(turned, stacked)


def test_torso_below_the_support_is_a_planning_error(robot):
    model = _model(robot)
    z_b = lambda t, nu=0: np.full(np.shape(t), -0.1 if nu == 0 else 0.0)  # noqa: E731
    reference = lambda t, nu=0: np.zeros((*np.shape(t), 2))  # noqa: E731
    with pytest.raises(PlanningError, match="z_b - p_z"):
        solve_horizontal(
            model, z_b, reference, PlannedState(0.0, np.zeros(3), np.zeros(3), np.zeros(3)), [0.0, 1.0]
        )


def test_bad_arguments_raise_value_error(robot):
    model = _model(robot)
    _, z_b = _split(_torso())
    reference = lambda t, nu=0: np.zeros((*np.shape(t), 2))  # noqa: E731
    initial = PlannedState(0.0, np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ConfigError, match="terminal"):
        solve_horizontal(model, z_b, reference, initial, [0.0, 1.0], "periodic")
    with pytest.raises(ConfigError, match="breaks"):
        solve_horizontal(model, z_b, reference, initial, [0.5, 1.0])
    with pytest.raises(ConfigError, match="knot_spacing"):
        CollocationConfig(knot_spacing=0.0)
    with pytest.raises(ConfigError, match="break_continuity"):
        CollocationConfig(break_continuity=5)


def test_knots_at_kinks_let_the_body_compensate_a_fast_foot_motion(robot):
    """A 0.08 s foot lift against a smooth reference: only C2 knots at its start and end resolve it."""
    lift = _chain(
        [0.55, 0.63, 1.4, 1.48],
        [[-0.2, -0.09, 0.0], [-0.2, -0.09, 0.04], [0.2, -0.09, 0.04], [0.2, -0.09, 0.0]],
    )
    yaw = {s: _scalar(_constant(0.0)) for s in ("left", "right")}
    flat = _scalar(_constant(0.0))
    model = ThreeMassModel.from_feet(robot, {"left": _constant([0.0, 0.09, 0.0]), "right": lift}, yaw, flat)
    still = ThreeMassModel.from_feet(
        robot, {"left": _constant([0.0, 0.09, 0.0]), "right": _constant([-0.2, -0.09, 0.0])}, yaw, flat
    )
    _, z_b = _split(_torso())
    motion = _SmoothMotion(z_b)
    reference = lambda t, nu=0: still.zmp(motion, t)  # noqa: E731
    t = np.linspace(0.0, T_END, 4001)
    deviation = {}
    for kinks in ((), (0.55, 0.63, 1.4, 1.48)):
        sol = solve_horizontal(model, z_b, reference, _state(motion, 0.0), [0.0, T_END], "rest", kinks=kinks)
        torso = _torso_of(sol, z_b)
        deviation[kinks] = np.max(np.abs(model.zmp(torso, t) - reference(t)))
    assert deviation[(0.55, 0.63, 1.4, 1.48)] < 0.005 < 0.03 < deviation[()]


def test_deviation_time_constant_spreads_the_start_from_rest(robot):
    """At rest, a reference ZMP off the CoM: the ZMP must swing out; tau > 0 makes that swing gentler."""
    model = _model(robot)
    _, z_b = _split(_torso())
    reference = lambda t, nu=0: np.broadcast_to([0.0, -0.06] if nu == 0 else [0.0, 0.0], (*np.shape(t), 2))  # noqa: E731
    start = np.r_[model.rest_position(np.zeros(2), 0.0), z_b(0.0)]
    initial = PlannedState(0.0, start, np.zeros(3), np.zeros(3))
    t = np.linspace(0.0, T_END, 2001)
    rate = {}
    for tau in (0.0, 0.2):
        sol = solve_horizontal(
            model,
            z_b,
            reference,
            initial,
            [0.0, 1.0, T_END],
            config=CollocationConfig(deviation_time_constant=tau),
        )
        torso = _torso_of(sol, z_b)
        rate[tau] = np.max(np.abs(np.diff(model.zmp(torso, t), axis=0)) / np.diff(t)[:, None])
    assert rate[0.2] < 0.25 * rate[0.0]


def test_turned_offset_turns_the_horizontal_part_by_the_yaw_and_keeps_the_height():
    offset = np.array([0.03, -0.01, 0.08])
    turned = turned_offset(offset, np.array([0.0, np.pi / 2, np.pi]))
    assert turned.shape == (3, 3)
    expected = [[0.03, -0.01, 0.08], [0.01, 0.03, 0.08], [-0.03, 0.01, 0.08]]
    np.testing.assert_allclose(turned, expected, atol=1e-15)


@pytest.mark.parametrize("terminal", ["capture", "rest"])
def test_one_collocation_problem_solved_for_two_heights_gives_what_two_solves_give(robot, terminal):
    """The planning cycle builds the problem once and solves it for z_b,est and the strategy's z_b."""
    model, torso = _model(robot), _torso()
    reference = lambda t, nu=0: model.zmp(torso, t)  # noqa: E731
    initial, breaks = _state(torso, 0.0), np.array([0.0, 1.0, T_END])
    problem = HorizontalProblem(model, reference, initial, breaks, terminal)
    t = np.linspace(0.0, T_END, 201)
    for height in (0.0, -0.05):
        _, z_b = _split(_torso(height))
        alone = solve_horizontal(model, z_b, reference, initial, breaks, terminal)
        shared = problem.solve(z_b)
        np.testing.assert_array_equal(shared.torso_xy(t), alone.torso_xy(t))
        np.testing.assert_array_equal(shared.zmp_residual, alone.zmp_residual)


def test_shared_motion_samples_give_the_same_zmp_force_and_moments(robot):
    model, torso = _model(robot), _torso()
    t = np.linspace(0.0, T_END, 57)
    samples = model.sample(torso, t)
    np.testing.assert_array_equal(model.zmp(torso, t, samples), model.zmp(torso, t))
    np.testing.assert_array_equal(model.contact_forces(torso, t, samples), model.contact_forces(torso, t))
    np.testing.assert_array_equal(
        model.contact_moments(torso, t, samples=samples), model.contact_moments(torso, t)
    )
    for point, (r, a) in zip(model.foot_points.values(), samples.feet, strict=True):
        np.testing.assert_array_equal(r, point(t))
        np.testing.assert_array_equal(a, point(t, 2))
