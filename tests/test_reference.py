from __future__ import annotations

import numpy as np
import pytest

from genfuzz import ConfigError, Sinusoid
from genfuzz.exceptions import ReferenceFileError
from genfuzz.reference import CsvReference


def _numeric_derivative(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_sinusoid_derivatives() -> None:
    ref = Sinusoid(amplitude=[1.0, 0.3], omega=[1.0, 2.0], phase=[0.1, 1.0], offset=[0.5, -1])
    for t in np.linspace(0.1, 10, 20):
        np.testing.assert_allclose(_numeric_derivative(lambda s: ref(s).q, t), ref(t).dq, atol=1e-8)
        np.testing.assert_allclose(
            _numeric_derivative(lambda s: ref(s).dq, t), ref(t).ddq, atol=1e-7
        )


def test_ramped_sinusoid_starts_at_rest_and_is_smooth() -> None:
    ref = Sinusoid(amplitude=[0.5, 0.4], phase=[0.3, 2.0], offset=[1.0, -0.5], ramp=2.0)
    start = ref(0.0)
    np.testing.assert_allclose(start.q, [1.0, -0.5])
    np.testing.assert_allclose(start.dq, 0.0)
    np.testing.assert_allclose(start.ddq, 0.0)
    for t in np.concatenate((np.linspace(0.05, 1.95, 15), [2.5, 4.0])):
        np.testing.assert_allclose(_numeric_derivative(lambda s: ref(s).q, t), ref(t).dq, atol=1e-8)
        np.testing.assert_allclose(
            _numeric_derivative(lambda s: ref(s).dq, t), ref(t).ddq, atol=1e-6
        )
    # Continuous at the end of the ramp.
    a, b = ref(2.0 - 1e-9), ref(2.0 + 1e-9)
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    np.testing.assert_allclose(a.dq, b.dq, atol=1e-7)


def test_sinusoid_rejects_bad_values() -> None:
    with pytest.raises(ConfigError, match="ramp must be >= 0"):
        Sinusoid(amplitude=[1.0], ramp=-1.0)


def _write(tmp_path, text, name="ref.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_reference_follows_a_sampled_sinusoid(tmp_path) -> None:
    t = np.linspace(0, 10, 1001)
    rows = "\n".join(f"{a:.10f},{np.sin(a):.10f},{0.5 * np.cos(a):.10f}" for a in t)
    ref = CsvReference(_write(tmp_path, "t,j1,j2\n" + rows + "\n"))
    assert ref.n == 2 and ref.columns == ["j1", "j2"]
    for s in np.linspace(1, 9, 17):
        sample = ref(s)
        np.testing.assert_allclose(sample.q, [np.sin(s), 0.5 * np.cos(s)], atol=1e-6)
        np.testing.assert_allclose(sample.dq, [np.cos(s), -0.5 * np.sin(s)], atol=1e-4)
        np.testing.assert_allclose(sample.ddq, [-np.sin(s), -0.5 * np.cos(s)], atol=1e-2)
    # Held at rest beyond the samples.
    end = ref(20.0)
    np.testing.assert_allclose(end.q, [np.sin(10), 0.5 * np.cos(10)], atol=1e-9)
    np.testing.assert_array_equal(end.dq, 0.0)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("", "file is empty"),
        ("time,a\n0,1\n1,2\n", "header must be 't' then one column per joint, got 'time,a'"),
        ("t,a\n0,1\n1,nan\n", "row 3, column 'a' is not finite"),
        ("t,a\n0,1\n1,x\n", "row 3 holds a value that is not a number"),
        ("t,a,b\n0,1,2\n1,2\n", "row 3 has 2 columns, the header has 3"),
        ("t,a\n0,1\n1,2\n1,3\n", "time is not strictly increasing at row 4"),
        ("t,a\n0,1\n", "needs at least two rows of samples"),
    ],
)
def test_csv_reference_errors(tmp_path, text, reason) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ReferenceFileError) as info:
        CsvReference(path)
    assert str(info.value) == f"{path}: {reason}"


def test_csv_reference_missing(tmp_path) -> None:
    with pytest.raises(ReferenceFileError, match="nope.csv: file not found"):
        CsvReference(tmp_path / "nope.csv")


def test_a_utf8_byte_order_mark_is_accepted(tmp_path) -> None:
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufefft,joint1,joint2\n0,0,0\n1,0.5,0\n".encode())
    reference = CsvReference(path)
    assert reference.columns == ["joint1", "joint2"] and reference.t_end == 1.0


def test_a_reference_over_the_row_limit_stops_being_read(tmp_path, monkeypatch) -> None:
    path = tmp_path / "long.csv"
    path.write_text("t,j\n" + "".join(f"{i},0\n" for i in range(50)))
    monkeypatch.setenv("GENFUZZ_MAX_CSV_ROWS", "10")
    with pytest.raises(ReferenceFileError) as info:
        CsvReference(path)
    assert str(info.value) == (
        f"{path}: more than 10 rows: over the limit of 10 rows (set GENFUZZ_MAX_CSV_ROWS to "
        "raise it)"
    )


def test_a_reference_over_the_size_limit_is_not_opened(tmp_path, monkeypatch) -> None:
    path = tmp_path / "big.csv"
    path.write_text("t,j\n" + "0,0\n" * 2000)
    monkeypatch.setenv("GENFUZZ_MAX_CSV_MB", "0.001")
    monkeypatch.setattr("builtins.open", lambda *a, **k: pytest.fail("opened"))
    with pytest.raises(ReferenceFileError) as info:
        CsvReference(path)
    assert str(info.value) == (
        f"{path}: file is larger than the limit of 0.001 MB (set GENFUZZ_MAX_CSV_MB to raise it)"
    )


@pytest.mark.parametrize("cell", ["1_0", "٥", "0x10", "1e", "--1"])
def test_numbers_python_would_take_are_refused(tmp_path, cell) -> None:
    path = tmp_path / "r.csv"
    path.write_text(f"t,j\n0,0\n1,{cell}\n", encoding="utf-8")
    with pytest.raises(ReferenceFileError) as info:
        CsvReference(path)
    assert str(info.value) == f"{path}: row 3 holds a value that is not a number"


def test_positions_too_large_to_interpolate(tmp_path) -> None:
    path = tmp_path / "r.csv"
    path.write_text("t,j\n0,0\n0.001,1e308\n0.002,-1e308\n")
    with pytest.raises(ReferenceFileError) as info:
        CsvReference(path)
    assert str(info.value) == (
        f"{path}: positions too large or too steep to interpolate (|q_d| up to 1e+308, "
        "time steps down to 0.001 s)"
    )


def test_a_reference_too_wide_to_interpolate_stops_being_read(tmp_path, monkeypatch) -> None:
    path = tmp_path / "wide.csv"
    path.write_text(
        "t,"
        + ",".join(f"j{i}" for i in range(99))
        + "\n"
        + "".join(f"{i}," + ",".join(["0"] * 99) + "\n" for i in range(20))
    )
    monkeypatch.setenv("GENFUZZ_MAX_RUN_MB", "0.1")  # 100 columns × 80 bytes: 12 rows
    with pytest.raises(ReferenceFileError) as info:
        CsvReference(path)
    assert str(info.value) == (
        f"{path}: 13 rows × 100 columns would take 0.104 MB to interpolate, over the limit "
        "of 0.1 MB (set GENFUZZ_MAX_RUN_MB to raise it)"
    )


def _check_sample(ref, ts) -> None:
    block = ref.sample(ts)
    for k, t in enumerate(ts):
        one = ref(float(t))
        for i in range(3):  # the same numbers, bit for bit: the loop reads blocks
            np.testing.assert_array_equal(block[i][k], one[i])


def test_sample_equals_calls_sinusoid() -> None:
    ts = np.arange(-3, 2500) * 1e-3
    _check_sample(Sinusoid(np.array([1.0, 0.8]), omega=1.0, phase=np.array([0.0, np.pi / 2])), ts)
    ramped = Sinusoid(np.array([0.3, 0.2, 0.1]), omega=np.array([1.0, 2.0, 0.5]), ramp=1.5)
    _check_sample(ramped, ts)
    assert ramped.sample(np.empty(0)).q.shape == (0, 3)


def test_sample_equals_calls_csv_and_the_default(tmp_path) -> None:
    t = np.linspace(0.0, 2.0, 21)
    path = tmp_path / "ref.csv"
    np.savetxt(path, np.column_stack([t, np.sin(t), np.cos(2 * t)]), delimiter=",",
               header="t,a,b", comments="")  # fmt: skip
    ref = CsvReference(path)
    ts = np.arange(-5, 2100) * 1e-3
    _check_sample(ref, ts)

    class Plain(CsvReference):  # the base's sample: one call per time
        sample = CsvReference.__mro__[1].sample

    _check_sample(Plain(path), ts[::50])
