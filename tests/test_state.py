"""Saving and loading an adaptive controller's learned state (genfuzz.controllers.state)."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from genfuzz import AdaptiveFuzzyISMC, load_robot
from genfuzz.controllers import state
from genfuzz.exceptions import StateFileError
from genfuzz.scenarios import arm_reference


def _trained(robot, steps: int = 300, **kw) -> AdaptiveFuzzyISMC:
    ref = arm_reference(robot)
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, ref, 10.0, **kw)
    rng = np.random.default_rng(0)
    for k in range(steps):
        r = ref(k * 1e-3)
        q = r.q + 0.02 * rng.normal(size=robot.n)
        ctrl.step(q, r.dq + 0.05 * rng.normal(size=robot.n), r.q, r.dq, r.ddq, 1e-3)
    return ctrl


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.mark.parametrize("prior", [False, True])
def test_save_load_step_gives_the_same_torque(ur5, tmp_path, prior: bool) -> None:
    # The loop's guards (D18's ring scale, D20's noise cap, which this noise trips) are
    # not learned state (docs/state.md): off here, so the torques compare.
    ctrl = _trained(ur5, prior=prior, ring_decay=0.0)
    path = ctrl.save(tmp_path / "ctrl.npz")
    again = AdaptiveFuzzyISMC.for_robot(ur5, arm_reference(ur5), 10.0, prior=prior, ring_decay=0.0)
    again.load(path)
    np.testing.assert_array_equal(again.rho, ctrl.rho)
    np.testing.assert_array_equal(again._ie, ctrl._ie)
    ref = arm_reference(ur5)
    rng = np.random.default_rng(1)
    for k in range(300, 400):
        r = ref(k * 1e-3)
        q, dq = r.q + 0.03 * rng.normal(size=6), r.dq
        np.testing.assert_allclose(
            again.step(q, dq, r.q, r.dq, r.ddq, 1e-3),
            ctrl.step(q, dq, r.q, r.dq, r.ddq, 1e-3),
            rtol=0,
            atol=1e-12,
        )
    # reset() (what simulate calls first) returns to the loaded state, not to zero.
    again.reset()
    assert again.f_hat.max_abs() > 0


def test_file_holds_only_visited_rules(ur5, tmp_path) -> None:
    ref = arm_reference(ur5)
    ctrl = AdaptiveFuzzyISMC.for_robot(ur5, ref, 10.0)
    for k in range(200):  # a smooth path: a few cells
        r = ref(k * 1e-3)
        ctrl.step(r.q + 0.01, r.dq, r.q, r.dq, r.ddq, 1e-3)
    path = ctrl.save(tmp_path / "ctrl.npz")
    assert path.stat().st_size < ctrl.f_hat.nbytes / 10
    meta, data = state.read(path)
    assert meta["format"] == state.FORMAT and meta["version"] == state.VERSION
    assert meta["joint_names"] == ur5.joint_names and meta["structure"]["name"] == "full"


def test_other_arm_structure_or_prior_is_refused(ur5, tmp_path) -> None:
    path = _trained(ur5, steps=20).save(tmp_path / "ctrl.npz")
    panda = load_robot("panda")
    with pytest.raises(StateFileError) as info:
        AdaptiveFuzzyISMC.for_robot(panda).load(path)
    assert str(info.value) == f"{path}: learned with another joint count (6), this controller has 7"
    with pytest.raises(StateFileError) as info:
        AdaptiveFuzzyISMC.for_robot(ur5, arm_reference(ur5), 10.0, prior=True).load(path)
    assert str(info.value) == (
        f"{path}: learned with another model prior (False), this controller has True"
    )
    local = AdaptiveFuzzyISMC.for_robot(ur5, arm_reference(ur5), 10.0, structure="local")
    with pytest.raises(StateFileError) as info:
        local.load(path)
    assert str(info.value) == (
        f"{path}: learned with another fuzzy structure (full), this controller has local "
        f"r = {local.structure.radius}"
    )


def test_corrupt_files_are_refused(ur5, tmp_path) -> None:
    ctrl = _trained(ur5, steps=20)
    path = ctrl.save(tmp_path / "ctrl.npz")
    # A flipped byte in the data: the zip's CRC.
    blob = bytearray(path.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    bad = tmp_path / "flipped.npz"
    bad.write_bytes(bytes(blob))
    with pytest.raises(StateFileError, match="corrupt state file"):
        ctrl.load(bad)
    # An edited value with an intact zip: the checksum.
    meta, data = state.read(path)
    data["rho"] = data["rho"] + 1.0
    edited = tmp_path / "edited.npz"
    with open(edited, "wb") as fh:
        np.savez(fh, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **data)
    with pytest.raises(StateFileError) as info:
        ctrl.load(edited)
    assert str(info.value) == f"{edited}: corrupt state file (checksum does not match)"
    # Not a state file at all, and another version.
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(StateFileError, match="not a genfuzz controller state file"):
        ctrl.load(text)
    meta["version"] = 99
    newer = tmp_path / "newer.npz"
    with zipfile.ZipFile(path) as z, zipfile.ZipFile(newer, "w") as out:
        for item in z.namelist():
            out.writestr(item, z.read(item))
    with open(newer, "wb") as fh:
        np.savez(fh, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **data)
    with pytest.raises(StateFileError) as info:
        ctrl.load(newer)
    assert str(info.value) == f"{newer}: state format version 99, this genfuzz reads 2"
    with pytest.raises(StateFileError) as info:
        ctrl.load(tmp_path / "missing.npz")
    assert str(info.value) == f"{tmp_path / 'missing.npz'}: no controller state file there"
