from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from genfuzz import (
    ComputedTorque,
    ConfigError,
    Controller,
    Friction,
    Payload,
    PinocchioPlant,
    Plant,
    Sinusoid,
    Uncertainty,
    load_robot,
    simulate,
)
from genfuzz.plants import PLANTS, MuJoCoPlant, make_plant
from genfuzz.plants.mujoco_plant import mujoco_urdf

#: Largest |q_MuJoCo − q_Pinocchio| [rad] over a 2 s free swing of the UR5 at
#: 1 kHz, RK4 in both, extras off (measured 1.3e-14 rad, q̇ 1.2e-13 rad/s; docs/architecture.md).
FREE_SWING_TOLERANCE = 1e-10


class Zero(Controller):
    name = "zero"

    def compute(self, q, dq, ddq_des, err, dt):
        return np.zeros(self.n)


def test_payload_changes_the_plant(twolink) -> None:
    payload = Payload(1, times=[0.0, 1.0], masses=[0.0, 0.5], point=[0.8, 0, 0])
    plant = PinocchioPlant(twolink, Uncertainty(payloads=(payload,)))
    q = np.array([0.2, 0.1])
    plant.set_time(0.0)
    assert plant.robot.mass_matrix(q)[1, 1] == pytest.approx(0.64)
    plant.set_time(0.5)
    assert plant.robot.mass_matrix(q)[1, 1] == pytest.approx(1.25 * 0.64)
    plant.set_time(3.0)
    assert plant.robot.mass_matrix(q)[1, 1] == pytest.approx(1.5 * 0.64)
    assert twolink.mass_matrix(q)[1, 1] == pytest.approx(0.64)  # the nominal model is untouched


def test_payload_follows_time_inside_advance(twolink) -> None:
    """The steady window skips set_time only while no mass changes."""
    payload = Payload(1, times=[0.0, 0.01, 0.02], masses=[0.0, 0.0, 0.5], point=[0.8, 0, 0])
    plant = PinocchioPlant(twolink, Uncertainty(payloads=(payload,)))
    plant.reset(np.zeros(2), np.zeros(2))
    masses = []
    for _ in range(30):
        plant.advance(np.zeros(2), 1e-3)
        masses.append(plant.robot.model.inertias[2].mass)
    expected = [1.0 + payload.mass(k * 1e-3) for k in range(30)]  # set at each step's start
    np.testing.assert_allclose(masses, expected, atol=1e-12)


def test_payload_cannot_remove_all_mass(twolink) -> None:
    payload = Payload("joint2", times=[0.0], masses=[-1.0])
    with pytest.raises(ConfigError, match="would leave the body without mass"):
        PinocchioPlant(twolink, Uncertainty(payloads=(payload,)))


def test_friction_enters_the_plant(twolink) -> None:
    plant = PinocchioPlant(twolink, Uncertainty(friction=Friction(viscous=[2.0, 1.0], coulomb=0.5)))
    q, dq, tau = np.array([0.1, 0.2]), np.array([1.0, -2.0]), np.array([5.0, 1.0])
    expected = twolink.forward_dynamics(q, dq, tau - (np.array([2.0, -2.0]) + 0.5 * np.sign(dq)))
    np.testing.assert_allclose(plant.acceleration(0.0, q, dq, tau), expected)


def test_rk4_step_matches_a_plain_rk4_on_pinocchio(twolink) -> None:
    """The fused stages are RK4 on ``pin.aba`` (with friction in every stage)."""
    fr = Friction(viscous=[0.3, 0.1], coulomb=[0.2, 0.4])
    plant = PinocchioPlant(twolink, Uncertainty(friction=fr))
    q, v, tau, h = np.array([0.3, -0.2]), np.array([0.5, -1.0]), np.array([3.0, 1.0]), 1e-2

    def f(q, v):
        return twolink.forward_dynamics(q, v, tau - fr.torque(v))

    a1 = f(q, v)
    a2 = f(q + h / 2 * v, v + h / 2 * a1)
    a3 = f(q + h / 2 * (v + h / 2 * a1), v + h / 2 * a2)
    a4 = f(q + h * (v + h / 2 * a2), v + h * a3)
    v2, v3, v4 = v + h / 2 * a1, v + h / 2 * a2, v + h * a3
    plant.reset(q, v)
    plant.advance(tau, h)
    np.testing.assert_allclose(plant.q, q + h / 6 * (v + 2 * v2 + 2 * v3 + v4), atol=1e-14)
    np.testing.assert_allclose(plant.dq, v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4), atol=1e-13)
    assert plant.t == pytest.approx(h)


def test_state_arrays_are_not_modified_later(twolink) -> None:
    plant = PinocchioPlant(twolink)
    plant.reset(np.array([0.1, 0.2]), np.zeros(2))
    q = plant.q
    before = q.copy()
    plant.advance(np.zeros(2), 1e-3)
    np.testing.assert_array_equal(q, before)
    assert not np.array_equal(plant.q, before)


class Pendulums(Plant):
    """A user's plant: n decoupled unit pendulums, q̈ = τ − sin q (explicit Euler)."""

    def __init__(self, names):
        self.n = len(names)
        self.joint_names = list(names)
        self.calls = 0

    def reset(self, q0, dq0):
        self._q, self._dq, self._t = np.array(q0, float), np.array(dq0, float), 0.0

    def advance(self, tau, dt):
        self.calls += 1
        ddq = tau - np.sin(self._q)
        self._q = self._q + dt * self._dq
        self._dq = self._dq + dt * ddq
        self._t += dt

    @property
    def q(self):
        return self._q

    @property
    def dq(self):
        return self._dq

    @property
    def t(self):
        return self._t


def test_a_user_plant_runs_in_the_loop(twolink) -> None:
    plant = Pendulums(twolink.joint_names)
    res = simulate(
        twolink, Zero(2), Sinusoid(amplitude=[0.0, 0.0]), 0.5, q0=[0.1, -0.2], plant=plant
    )
    assert plant.calls == 500 and res.t.size == 500
    # The loop recorded the user plant's own motion (small-angle pendulum, period 2π s).
    expected = np.array([0.1, -0.2]) * np.cos(0.499)
    np.testing.assert_allclose(res.q[-1], expected, atol=2e-3)


def test_a_user_plant_takes_no_default_plant_options(twolink) -> None:
    with pytest.raises(ConfigError) as info:
        simulate(
            twolink, Zero(2), Sinusoid(amplitude=[0.0, 0.0]), 0.1,
            plant=Pendulums(twolink.joint_names), uncertainty=Uncertainty(),
        )  # fmt: skip
    assert str(info.value) == (
        "uncertainty, integrator and substeps configure the default plant; "
        "give them to your plant instead"
    )


def test_a_plant_must_fit_the_robot(twolink) -> None:
    with pytest.raises(ConfigError, match="plant must have 2 joints like the robot, got 3"):
        simulate(twolink, Zero(2), Sinusoid(amplitude=[0, 0]), 0.1, plant=Pendulums("abc"))


class ListPlant(Pendulums):
    """A plant whose state is a list: refused before the first step."""

    @property
    def q(self):
        return list(self._q)


def test_a_plant_state_must_be_float_arrays(twolink) -> None:
    with pytest.raises(ConfigError) as info:
        simulate(twolink, Zero(2), Sinusoid(amplitude=[0, 0]), 0.1, plant=ListPlant("ab"))
    assert str(info.value) == "ListPlant.q must be a float64 array of shape (2,), got list"


def test_unknown_plant_name(twolink) -> None:
    with pytest.raises(ConfigError) as info:
        make_plant("bullet", twolink)
    assert str(info.value) == (
        "unknown plant 'bullet'; plants: pinocchio, mujoco, mujoco:KEY=VALUE,…, mujoco:franka, "
        "franka:HOST"
    )
    assert PLANTS == ("pinocchio", "mujoco")


def test_mujoco_specs_are_parsed_and_checked() -> None:
    from genfuzz.plants import mujoco_options, robot_conventions

    assert mujoco_options("pinocchio") is None and mujoco_options("mujoco") == {}
    assert mujoco_options("mujoco:integrator=euler,substeps=2") == {
        "integrator": "euler",
        "substeps": 2,
    }
    assert mujoco_options("mujoco:franka,substeps=2") == {
        "franka": True,
        "integrator": "implicitfast",  # franky-sim's
        "substeps": 2,
    }
    assert robot_conventions("mujoco:franka") and robot_conventions("franka:10.0.0.2")
    assert not robot_conventions("mujoco") and not robot_conventions("pinocchio")
    with pytest.raises(ConfigError) as info:
        mujoco_options("mujoco:timestep=2")
    assert str(info.value) == (
        "--plant mujoco: unknown option 'timestep=2'; options: integrator=VALUE, substeps=VALUE"
    )
    with pytest.raises(ConfigError) as info:
        mujoco_options("mujoco:substeps=x")
    assert str(info.value) == "--plant mujoco: substeps must be an integer, got 'x'"


# ------------------------------------------------------------------ MuJoCo
needs_mujoco = pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None, reason="mujoco (genfuzz[mujoco]) not installed"
)


def test_mujoco_missing_names_the_extra(monkeypatch, twolink) -> None:
    from genfuzz import PlantError

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(PlantError) as info:
        MuJoCoPlant(twolink)
    assert str(info.value) == "mujoco: not found, try: pip install 'genfuzz[mujoco]'"


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@needs_mujoco
def test_mujoco_and_pinocchio_agree_on_a_free_swing(ur5) -> None:
    q0 = ur5.home + 0.3
    plants = [PinocchioPlant(ur5), MuJoCoPlant(ur5)]
    for plant in plants:
        plant.reset(q0, np.zeros(ur5.n))
    zero = np.zeros(ur5.n)
    for _ in range(2000):
        for plant in plants:
            plant.advance(zero, 1e-3)
    assert np.max(np.abs(plants[0].q - q0)) > 1.0  # it did swing
    assert np.max(np.abs(plants[0].q - plants[1].q)) < FREE_SWING_TOLERANCE
    assert np.max(np.abs(plants[0].dq - plants[1].dq)) < 10 * FREE_SWING_TOLERANCE
    assert plants[1].t == pytest.approx(2.0)


@needs_mujoco
def test_mujoco_payload_and_friction_match_pinocchio(twolink) -> None:
    """The same uncertainty on both engines: a time-varying (and negative) payload, friction."""
    unc = Uncertainty(
        payloads=(
            Payload(0, times=[0.0, 0.1, 0.2], masses=[0.0, 0.0, 1.2], point=[1.0, 0, 0]),
            Payload(1, times=[0.0, 0.3], masses=[0.0, -0.4], point=[0.8, 0, 0]),
        ),
        friction=Friction(viscous=[0.5, 0.2], coulomb=0.0),
    )
    plants = [PinocchioPlant(twolink, unc), MuJoCoPlant(twolink, unc)]
    tau = np.array([25.0, 5.0])
    for plant in plants:
        plant.reset(np.array([0.5, -0.5]), np.zeros(2))
        for _ in range(500):
            plant.advance(tau, 1e-3)
    # Viscous friction is MuJoCo's damping; the payload its body inertia (measured 1.6e-10 rad).
    np.testing.assert_allclose(plants[0].q, plants[1].q, atol=1e-8)


@needs_mujoco
def test_mujoco_extras_change_the_motion(ur5) -> None:
    q0 = ur5.home
    free, damped = MuJoCoPlant(ur5), MuJoCoPlant(ur5, armature=0.1, damping=5.0, frictionloss=1.0)
    for plant in (free, damped):
        plant.reset(q0, np.zeros(ur5.n))
        for _ in range(300):
            plant.advance(np.zeros(ur5.n), 1e-3)
    assert np.linalg.norm(damped.dq) < 0.5 * np.linalg.norm(free.dq)


@needs_mujoco
def test_mujoco_derives_its_constants_with_the_armature(ur5) -> None:
    """dof_invweight0 (the dry-friction constraint's softness) is MuJoCo's with the armature.

    Set after compiling, the armature left it at the bare links' (an FR3's wrist: 555
    instead of 13, its friction 40× too soft against franky-sim's).
    """
    import mujoco

    plant = MuJoCoPlant(ur5, armature=0.5, frictionloss=1.0)
    bare = MuJoCoPlant(ur5)
    model = mujoco.MjModel.from_xml_string(plant.xml)
    model.dof_armature[:] = 0.5
    mujoco.mj_setConst(model, mujoco.MjData(model))  # what compiling with the armature gives
    np.testing.assert_allclose(plant.model.dof_invweight0, model.dof_invweight0, rtol=1e-9)
    assert plant.model.dof_invweight0[-1] < 0.1 * bare.model.dof_invweight0[-1]


@needs_mujoco
def test_mujoco_locks_joints_where_pinocchio_does() -> None:
    panda = load_robot("panda")  # fingers locked
    assert panda.locked
    plants = [PinocchioPlant(panda), MuJoCoPlant(panda)]
    for plant in plants:
        plant.reset(panda.home, np.zeros(panda.n))
        for _ in range(200):
            plant.advance(np.zeros(panda.n), 1e-3)
    np.testing.assert_allclose(plants[0].q, plants[1].q, atol=1e-8)
    assert "<visual" not in mujoco_urdf(panda) and "<collision" not in mujoco_urdf(panda)


@needs_mujoco
def test_mujoco_runs_the_closed_loop(ur5) -> None:
    ref = Sinusoid(amplitude=np.full(6, 0.1), offset=ur5.home)
    runs = [
        simulate(ur5, ComputedTorque(ur5), ref, 1.0, dq0=ref(0.0).dq, plant=plant)
        for plant in (MuJoCoPlant(ur5), None)
    ]
    assert np.max(np.abs(runs[0].e)) < 1e-4  # exact model: the zero-order hold's error only
    np.testing.assert_allclose(runs[0].q, runs[1].q, atol=1e-9)
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, atol=1e-6)


@needs_mujoco
def test_mujoco_contacts_keep_the_collision_meshes(ur5) -> None:
    off, on = MuJoCoPlant(ur5), MuJoCoPlant(ur5, contacts=True)
    assert off.model.ngeom == 0 and on.model.ngeom > 0  # meshes found through package_dirs
    on.reset(ur5.home, np.zeros(ur5.n))
    on.advance(np.zeros(ur5.n), 1e-3)
    assert np.all(np.isfinite(on.q))
