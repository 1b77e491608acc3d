"""The controller on a plant it was not tuned on, driven only through ``step``.

The plant here is the closed form of PAPER.md with other masses, viscous and
Coulomb friction and a bounded disturbance, integrated by RK4 in this file:
neither Pinocchio nor :func:`genfuzz.simulate` is involved.
"""

from __future__ import annotations

import numpy as np

from genfuzz import paper_controller, paper_reference
from tests.conftest import paper_arm


def plant_acceleration(q, dq, tau, t):
    """Other masses than the controller's tuning, friction and a bounded disturbance."""
    m, cdq, grav = paper_arm(q, dq, m1=1.6, m2=0.7)
    friction = np.array([0.8, 0.4]) * dq + np.array([0.3, 0.2]) * np.sign(dq)
    disturbance = np.array([0.5, 0.3]) * np.sin(2.0 * t + np.array([0.0, 1.0]))
    return np.linalg.solve(m, tau - cdq - grav - friction - disturbance)


def test_converges_on_an_untuned_plant() -> None:
    ctrl = paper_controller()
    ref = paper_reference()
    dt, duration = 1e-3, 60.0
    q, dq = np.array([0.5, -0.5]), np.zeros(2)
    errors = []
    for k in range(int(duration / dt)):
        t = k * dt
        r = ref(t)
        tau = ctrl.step(q, dq, r.q, r.dq, r.ddq, dt)
        errors.append(q - r.q)
        # RK4 with the torque held over the step.
        a1 = plant_acceleration(q, dq, tau, t)
        a2 = plant_acceleration(q + 0.5 * dt * dq, dq + 0.5 * dt * a1, tau, t + 0.5 * dt)
        v2 = dq + 0.5 * dt * a1
        a3 = plant_acceleration(q + 0.5 * dt * v2, dq + 0.5 * dt * a2, tau, t + 0.5 * dt)
        v3 = dq + 0.5 * dt * a2
        a4 = plant_acceleration(q + dt * v3, dq + dt * a3, tau, t + dt)
        v4 = dq + dt * a3
        q = q + dt / 6 * (dq + 2 * v2 + 2 * v3 + v4)
        dq = dq + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        assert np.all(np.isfinite(q))
    e = np.array(errors)
    n = e.shape[0]
    early = np.sqrt(np.mean(e[: n // 3] ** 2, axis=0))
    late = np.sqrt(np.mean(e[2 * n // 3 :] ** 2, axis=0))
    assert np.all(late < early)
    assert np.all(late < 0.05)


def test_realistic_loop_tracks_without_shaking_the_arm() -> None:
    """Issue 11: UR5, realistic sensing, 20 s: afismc-prior against computed torque."""
    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.metrics import compute_metrics
    from genfuzz.robots import load_robot
    from genfuzz.scenarios import default_scenario, scenario_variant
    from genfuzz.sim import simulate_scenario

    robot = load_robot("ur5")
    scenario = scenario_variant(robot, default_scenario(robot, 20.0), "realistic")
    figures = {}
    for name in ("afismc-prior", "ctc"):
        result = simulate_scenario(robot, CONTROLLERS[name](robot, scenario), scenario)
        m = compute_metrics(result, tail_s=20.0 / 3.0)
        assert not result.diverged and np.all(np.asarray(m.max_abs_tau) <= robot.effort_limit)
        figures[name] = (max(m.rms_error_tail), sum(m.chattering))
    (tail, chatter), (ctc_tail, ctc_chatter) = figures["afismc-prior"], figures["ctc"]
    assert tail <= 0.01 and 5.0 * tail <= ctc_tail
    assert chatter <= 1.5 * ctc_chatter
