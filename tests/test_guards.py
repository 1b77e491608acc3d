"""Numeric guards at the controller API: what would overflow, be cast or be allocated is refused."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import genfuzz
from genfuzz import (
    Actuation,
    AdaptiveFuzzyISMC,
    ConfigError,
    Sensing,
    _checks,
    load_robot,
    paper_controller,
)
from genfuzz.scenarios import arm_reference

Z = np.zeros(2)


@pytest.fixture(scope="module")
def twolink():
    return load_robot("twolink")


@pytest.mark.parametrize("gain", ["gamma_f", "gamma_m", "gamma_rho", "bound_f", "c"])
def test_a_gain_whose_products_overflow_is_refused(gain) -> None:
    with pytest.raises(ConfigError) as info:
        paper_controller(**{gain: 1e154})
    assert str(info.value) == (
        f"{gain} must be <= 1e+12 (larger gains overflow the adaptive laws), got 1e+154"
    )
    paper_controller(**{gain: 1e12})


@pytest.mark.parametrize("dt", [True, 1e308, 1.5, np.bool_(True)])
def test_dt_is_a_real_period(dt) -> None:
    with pytest.raises(ConfigError) as info:
        paper_controller().step(Z, Z, Z, Z, Z, dt)
    assert str(info.value) == f"dt must be a finite number > 0 and <= 1 s, got {dt!r}"


def test_the_longest_step_leaves_afismc_prior_finite(twolink) -> None:
    ctrl = AdaptiveFuzzyISMC.for_robot(twolink, prior=True)
    for _ in range(200):
        tau = ctrl.step(Z + 3.0, Z + 50.0, Z, Z, Z, 1.0)
    arrays = (tau, ctrl.rho, ctrl._ie, ctrl.f_hat.values, ctrl.m_hat.values)
    assert all(np.isfinite(a).all() for a in arrays)


def test_complex_and_bool_states_are_refused_not_cast() -> None:
    ctrl = paper_controller()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ConfigError) as info:
            ctrl.step(Z + 1j, Z, Z, Z, Z, 1e-3)
        assert str(info.value) == "q must be real, not complex, got array([0.+1.j, 0.+1.j])"
        with pytest.raises(ConfigError) as info:
            ctrl.step(Z, [True, False], Z, Z, Z, 1e-3)
        assert str(info.value) == "dq must be a number, got [True, False]"


@pytest.mark.parametrize(
    "value, message",
    [
        (True, "x must be a number, got True"),
        ([1.0, [True]], "x must be a number, got [1.0, [True]]"),
        (1 + 2j, "x must be real, not complex, got (1+2j)"),
        (np.array([1j]), "x must be real, not complex, got array([0.+1.j])"),
        ("1", "x must be numeric, got '1'"),
    ],
)
def test_bools_and_complex_numbers_are_not_numbers(value, message) -> None:
    with pytest.raises(ConfigError) as info:
        _checks.real_array("x", value)
    assert str(info.value) == message
    if isinstance(value, (bool, complex)):
        with pytest.raises(ConfigError) as info:
            _checks.finite("x", value)
        assert str(info.value) == message


@pytest.mark.parametrize("prior", ["yes", 1, None])
def test_prior_is_true_or_false(twolink, prior) -> None:
    with pytest.raises(ConfigError) as info:
        AdaptiveFuzzyISMC.for_robot(twolink, prior=prior)
    assert str(info.value) == f"prior must be True or False, got {prior!r}"


def test_delay_lines_that_cannot_fit_are_refused_before_allocating(twolink) -> None:
    with pytest.raises(ConfigError) as info:
        Sensing(delay=10**12).sensor(twolink, 1e-3)
    assert str(info.value) == (
        "a delay line of 1000000000001 samples × 2 joints would take 3.2e+07 MB, over the "
        "limit of 1024 MB (set GENFUZZ_MAX_RUN_MB to raise it)"
    )
    with pytest.raises(ConfigError) as info:
        Actuation(delay=10**12).actuator(2, 1e-3)
    assert str(info.value) == (
        "a delay line of 1000000000001 samples × 2 joints would take 1.6e+07 MB, over the "
        "limit of 1024 MB (set GENFUZZ_MAX_RUN_MB to raise it)"
    )


@pytest.mark.parametrize(
    "duration, dt, shown",
    [(1e12, 1e-3, "1e+15 steps (duration 1e+12 s / dt 0.001 s)"),
     (1e300, 1e-300, "inf steps (duration 1e+300 s / dt 1e-300 s)")],
)  # fmt: skip
def test_simulate_refuses_a_run_that_cannot_fit(twolink, duration, dt, shown) -> None:
    with pytest.raises(ConfigError) as info:
        genfuzz.simulate(
            twolink, paper_controller(), arm_reference(twolink), duration=duration, dt=dt
        )
    assert str(info.value) == (
        f"a run of {shown} exceeds the limit of 1e+08 steps (set GENFUZZ_MAX_STEPS to raise it)"
    )


def test_mujocos_warnings_are_genfuzz_warnings() -> None:
    pytest.importorskip("mujoco")
    from genfuzz.exceptions import PlantWarning
    from genfuzz.plants.mujoco_plant import _mujoco

    mujoco = _mujoco()
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint type="hinge"/><geom size="0.1"/></body>'
        "</worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    data.qfrc_applied[0] = np.nan
    with pytest.warns(PlantWarning) as caught:
        mujoco.mj_step(model, data)
    assert str(caught[0].message) == (
        "MuJoCo: Nan, Inf or huge value in QACC at DOF 0. The simulation is unstable. "
        "Time = 0.0000."
    )


@pytest.mark.parametrize("value", ["1_0", "٣", "0x10", "1e5e5", "１"])
def test_one_number_parser_for_the_cli(capsys, value) -> None:
    from genfuzz.cli import main

    assert main(["info", "twolink", "--lock", f"joint1={value}"]) == 2
    assert capsys.readouterr().err == (
        f"genfuzz: error: --lock: value of 'joint1' is not a number: {value!r}\n"
    )
    with pytest.raises(SystemExit):
        main(["make-arm", "1_0", "--out", "never.urdf"])
    assert "'1_0' is not an integer" in capsys.readouterr().err


def test_make_arm_refuses_lengths_that_overflow(tmp_path, capsys) -> None:
    from genfuzz.cli import main

    out = tmp_path / "arm.urdf"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(["make-arm", "2", "--lengths", "1e308,1e308", "--out", str(out)])
    assert code == 2
    assert capsys.readouterr().err == (
        "genfuzz: error: lengths and masses overflow: the arm's holding torque is not a finite "
        "number (give lengths [m] and masses [kg] of an arm)\n"
    )
    assert not out.exists()


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    from genfuzz.cli import main

    out = tmp_path_factory.mktemp("replay") / "run"
    argv = ["run", "twolink", "--controller", "ctc", "--duration", "0.01", "--out", str(out)]
    assert main([*argv, "--quiet", "--no-figures"]) == 0
    return out


def _edited(run_folder, tmp_path, edit):
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    lines = (folder / "ctc.csv").read_text().splitlines()
    (folder / "ctc.csv").write_text("\n".join(edit(lines)) + "\n")
    return folder


def _cell(lines, row, value):
    cells = lines[row - 1].split(",")
    cells[0] = value
    return [*lines[: row - 1], ",".join(cells), *lines[row:]]


@pytest.mark.parametrize(
    "edit, reason",
    [
        (lambda lines: _cell(lines, 4, "nan"), "time is not finite on row 4"),
        (lambda lines: _cell(lines, 2, "-1"), "time is negative on row 2"),
        (lambda lines: _cell(lines, 5, "0"), "time does not increase on row 5"),
    ],
)
def test_replay_refuses_times_it_cannot_play(run_folder, tmp_path, capsys, edit, reason) -> None:
    from genfuzz.cli import main

    folder = _edited(run_folder, tmp_path, edit)
    assert main(["replay", str(folder), "--html", str(tmp_path / "r.html")]) == 1
    assert capsys.readouterr().err == f"genfuzz: error: {folder / 'ctc.csv'}: {reason}\n"
    assert not (tmp_path / "r.html").exists()


def test_replay_of_an_empty_csv_is_one_line_and_no_warning(run_folder, tmp_path, capsys) -> None:
    from genfuzz.cli import main

    folder = _edited(run_folder, tmp_path, lambda lines: lines[:1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["replay", str(folder), "--html", str(tmp_path / "r.html")]) == 1
    assert capsys.readouterr().err == "genfuzz: error: ctc: the result has no sample to replay\n"


def test_replay_html_refuses_a_fifo(run_folder, tmp_path, capsys) -> None:
    import os

    from genfuzz.cli import main

    fifo = tmp_path / "r.html"
    os.mkfifo(fifo)
    assert main(["replay", str(run_folder), "--html", str(fifo)]) == 1
    assert capsys.readouterr().err == (
        f"genfuzz: error: {fifo}: is a FIFO (named pipe), not a regular file; "
        "genfuzz replaces only files\n"
    )
    assert fifo.is_fifo()
