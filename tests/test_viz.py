"""genfuzz.viz: shapes from URDF visuals, the HTML replay, the live viewer, in a real browser."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import genfuzz
from genfuzz import Robot
from genfuzz.cli import main
from genfuzz.exceptions import MeshcatNotFound, VizError, VizWarning
from genfuzz.robots import load_robot
from genfuzz.viz import RobotDrawing, load_run, replay_html, resolve_mesh, robot_shapes
from tests.conftest import ROOT, TWOLINK, chain_urdf, loaded_after

MISSING_MESH_URDF = """<?xml version="1.0"?>
<robot name="meshless">
  <link name="base"/>
  <joint name="j0" type="revolute">
    <parent link="base"/><child link="l0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="l0">
    <inertial><origin xyz="0.3 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/meshes/l0.stl"/></geometry></visual>
  </link>
  <joint name="tip" type="fixed"><parent link="l0"/><child link="t"/>
    <origin xyz="0.5 0 0"/></joint>
  <link name="t"/>
</robot>
"""


def short_run(robot: Robot, duration: float = 1.0, names=("afismc", "ctc")):
    """Results of a short run of the default scenario on ``robot``."""
    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.scenarios import default_scenario

    scenario = default_scenario(robot).with_(duration=duration)
    plant_robot = robot.with_gravity(scenario.gravity)
    out = []
    for name in names:
        controller = CONTROLLERS[name](plant_robot, scenario)
        out.append(
            genfuzz.simulate(
                plant_robot,
                controller,
                scenario.reference,
                scenario.duration,
                dt=scenario.dt,
                q0=scenario.q0,
                uncertainty=scenario.uncertainty,
                torque_limit=scenario.torque_limit,
                name=name,
            )
        )
    return out


# ------------------------------------------------------------------ shapes
def test_twolink_shapes_are_its_urdf_visuals(twolink) -> None:
    shapes = robot_shapes(twolink)
    assert [(s.link, s.kind) for s in shapes] == [
        ("base", "box"),
        ("link1", "cylinder"),
        ("link1", "sphere"),
        ("link2", "cylinder"),
        ("link2", "sphere"),
    ]
    assert shapes[1].size == (0.025, 1.0)
    assert shapes[2].rgba == (0.95, 0.45, 0.1, 1.0)
    np.testing.assert_allclose(shapes[2].origin[:3, 3], [1.0, 0.0, 0.0])


def test_drawing_places_links_and_end_effector(twolink) -> None:
    drawing = RobotDrawing(twolink)
    assert drawing.ee_frame == "tool"
    assert drawing.moving == ["link1", "link2"]
    links, ee = drawing.placements(np.array([0.0, np.pi / 2]))
    np.testing.assert_allclose(ee, [1.0, 0.0, 0.8], atol=1e-12)
    np.testing.assert_allclose(links["link2"][:3, 3], [1.0, 0.0, 0.0], atol=1e-12)


def test_ur5_meshes_load_without_warning() -> None:
    robot = load_robot("ur5")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        shapes = robot_shapes(robot)
    assert {s.kind for s in shapes} == {"mesh"}
    assert {s.link for s in shapes} >= {"base_link", "upper_arm_link", "wrist_3_link"}
    upper = [s for s in shapes if s.link == "upper_arm_link"]
    extent = np.ptp(np.vstack([s.vertices for s in upper]), axis=0)
    assert 0.4 < extent.max() < 0.6  # the UR5 upper arm is 0.425 m: metres, not millimetres


def test_missing_mesh_is_a_primitive_with_a_warning(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(MISSING_MESH_URDF))
    with pytest.warns(VizWarning) as record:
        shapes = robot_shapes(robot)
    assert [str(w.message) for w in record] == [
        "mesh 'package://nowhere/meshes/l0.stl' of link 'l0' not found; drawn as a primitive"
    ]
    assert [(s.link, s.kind) for s in shapes] == [("l0", "sphere"), ("l0", "cylinder")]
    assert shapes[1].size[1] == pytest.approx(0.5)  # a stick to the child joint


def test_cli_prints_the_mesh_warning_as_one_line(write_urdf, tmp_path, capsys) -> None:
    urdf = write_urdf(MISSING_MESH_URDF)
    page = tmp_path / "m.html"
    argv = ["run", str(urdf), "--duration", "0.2", "--controller", "ctc", "--no-figures"]
    assert main([*argv, "--quiet", "--out", str(tmp_path / "o"), "--html", str(page)]) == 0
    assert capsys.readouterr().err == (
        "note: meshless: home neutral (0, or mid-range): gravity and the 0.12 kg payload need "
        "up to 0 % of the effort limit of joint 'j0' along the reference\n"  # tests/test_home.py
        "genfuzz: warning: mesh 'package://nowhere/meshes/l0.stl' of link 'l0' not found; "
        "drawn as a primitive\n"
    )
    assert page.exists()


def test_robot_without_visuals_is_drawn_as_sticks(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute", "revolute"]))
    robot = Robot.from_urdf(path)
    with pytest.warns(VizWarning, match="no visual geometry; links drawn as primitives"):
        shapes = robot_shapes(robot)
    assert {s.kind for s in shapes} == {"sphere", "cylinder"}
    assert {s.link for s in shapes} == {"base", "l0", "l1"}


def test_link_named_like_a_joint_is_drawn(write_urdf) -> None:
    text = MISSING_MESH_URDF.replace('name="tip"', 'name="t"').replace(
        '<link name="t"/>',
        '<link name="t"><visual><geometry><sphere radius="0.1"/></geometry></visual></link>',
    )
    robot = Robot.from_urdf(write_urdf(text))
    with pytest.warns(VizWarning):
        drawing = RobotDrawing(robot)
    assert drawing.links == ["l0", "t"]
    np.testing.assert_allclose(drawing.placements(np.zeros(1))[0]["t"][:3, 3], [0.5, 0, 0])


def test_resolve_mesh(tmp_path) -> None:
    mesh = tmp_path / "pkg" / "meshes" / "a.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_bytes(b"solid a\nendsolid a\n")
    urdf_dir = tmp_path / "pkg" / "urdf"
    urdf_dir.mkdir()
    assert resolve_mesh("package://pkg/meshes/a.stl", urdf_dir, []) == mesh
    assert resolve_mesh("package://pkg/meshes/a.stl", Path("/"), [str(tmp_path)]) == mesh
    assert resolve_mesh(f"file://{mesh}", tmp_path, []) == mesh
    assert resolve_mesh("package://pkg/meshes/b.stl", urdf_dir, []) is None
    # Never outside the URDF's folder and its package folders.
    assert resolve_mesh("../meshes/a.stl", urdf_dir, []) is None
    assert (
        resolve_mesh("../meshes/a.stl", urdf_dir, [str(tmp_path)]) == urdf_dir / "../meshes/a.stl"
    )
    assert resolve_mesh(f"file://{mesh}", urdf_dir, []) is None
    assert resolve_mesh("/etc/passwd", urdf_dir, []) is None
    assert resolve_mesh("package://pkg/../../../../etc/passwd", urdf_dir, [str(tmp_path)]) is None
    (urdf_dir / "link.stl").symlink_to("/etc/hostname")
    assert resolve_mesh("link.stl", urdf_dir, []) is None


def test_mesh_outside_the_urdf_folder_is_refused_with_a_warning(write_urdf) -> None:
    from tests.conftest import chain_urdf

    text = chain_urdf(["revolute"]).replace(
        "</inertial>",
        '</inertial><visual><geometry><mesh filename="/etc/passwd"/></geometry></visual>',
    )
    robot = Robot.from_urdf(write_urdf(text))
    with pytest.warns(VizWarning, match="is outside the URDF's folder and its package folders"):
        RobotDrawing(robot)


# ------------------------------------------------------------------ replay
def test_replay_is_self_contained(twolink) -> None:
    results = short_run(twolink, 0.5)
    page = replay_html(twolink, results)
    assert not re.search(r"""<(script|link|img|iframe)[^>]+(src|href)=""", page)
    assert "fetch(" not in page.split("</script>")[-2]  # our script: no fetch, no XHR
    assert "XMLHttpRequest" not in page.split("</script>")[-2]
    assert page.count("MeshCat.Viewer") >= 1 and "set_animation" in page


def test_replay_errors(twolink) -> None:
    with pytest.raises(VizError, match="^nothing to replay: no result given$"):
        replay_html(twolink, [])
    results = short_run(twolink, 0.2, ("ctc",))
    results[0].joint_names = ["a", "b"]
    with pytest.raises(VizError) as err:
        replay_html(twolink, results)
    assert str(err.value) == "ctc: joints a, b are not joints of twolink (joint1, joint2)"


def test_replay_command_rebuilds_a_run(tmp_path) -> None:
    out = tmp_path / "run"
    assert main(["run", str(TWOLINK), "--duration", "0.5", "--no-figures", "--out", str(out)]) == 0
    robot, results = load_run(out)
    assert robot.name == "twolink" and [r.controller for r in results] == ["afismc", "ctc"]
    assert results[0].q.shape == (500, 2)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controllers"]["ctc"]["diverged"] is False
    page = tmp_path / "replay.html"
    assert main(["replay", str(out), "--html", str(page)]) == 0
    assert page.stat().st_size > 850_000  # the viewer script (0.85 MB) and the scene are inlined
    assert oct(page.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def test_replay_of_a_folder_that_is_no_run(tmp_path, capsys) -> None:
    assert main(["replay", str(tmp_path), "--html", str(tmp_path / "x.html")]) == 1
    assert capsys.readouterr().err == (
        f"genfuzz: error: {tmp_path}: not a run folder (no summary.json)\n"
    )


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# ------------------------------------------------------------ missing meshcat
@pytest.mark.parametrize("flag", [["--viz"], ["--html", "x.html"]])
def test_missing_meshcat_says_how_to_install(monkeypatch, capsys, tmp_path, flag) -> None:
    monkeypatch.setitem(sys.modules, "meshcat", None)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(TWOLINK), "--duration", "0.1", "--out", "o", *flag]) == 1
    assert capsys.readouterr().err == (
        "genfuzz: error: meshcat not found, try: pip install 'genfuzz[viz]'\n"
    )
    assert not (tmp_path / "o").exists()  # said before simulating, not after


def test_meshcat_not_found_message() -> None:
    assert str(MeshcatNotFound()) == "meshcat not found, try: pip install 'genfuzz[viz]'"


def test_speed_needs_viz(capsys) -> None:
    assert main(["run", str(TWOLINK), "--speed", "2"]) == 2
    assert capsys.readouterr().err == "genfuzz: error: --speed needs --viz\n"


# ------------------------------------------------------------------ layering
def test_simulation_knows_nothing_of_viz() -> None:
    imports = "genfuzz, genfuzz.sim, genfuzz.runner, genfuzz.controllers"
    assert loaded_after(imports, ("genfuzz.viz", "meshcat")) == []
    package = Path(genfuzz.__file__).parent  # the installed one when tested from a wheel
    for path in [*(package / "sim").glob("*.py"), *(package / "controllers").glob("*.py")]:
        assert "viz" not in path.read_text(), path


def test_observer_sees_every_sample(twolink) -> None:
    seen: list[tuple[float, np.ndarray, np.ndarray]] = []
    result = genfuzz.simulate(
        twolink,
        genfuzz.paper_computed_torque(twolink),
        genfuzz.paper_reference(),
        0.05,
        observer=lambda t, q, q_des: seen.append((t, q.copy(), q_des.copy())),
    )
    assert len(seen) == result.t.size == 50
    np.testing.assert_array_equal([s[0] for s in seen], result.t)
    np.testing.assert_array_equal(np.array([s[1] for s in seen]), result.q)
    np.testing.assert_array_equal(np.array([s[2] for s in seen]), result.q_des)


# ------------------------------------------------------------------ browser
@pytest.fixture(scope="module")
def browser():
    from tests.browser import Browser, chromium_path

    binary = chromium_path()
    if binary is None:
        pytest.skip("chromium is not installed and cannot be installed (apt-get)")
    with Browser(binary) as b:
        yield b


def _visible_robot(
    browser, url: str, path: list[str], out: Path, stem: str, times=(), drawn: float = 0.003
):
    """Screenshots of the page with the scene under ``path`` shown and hidden.

    At least ``drawn`` of the pixels differ where the robot is shown.
    """
    from tests.browser import drawn_fraction

    node = f"viewer.scene_tree.find({json.dumps(path)})"
    shots = []
    for t in times or [None]:
        if t is not None:
            browser.evaluate(f"genfuzzSeek({t})")
        time.sleep(0.3)
        shots.append(browser.screenshot(out / f"{stem}_{t}.png"))
    browser.evaluate(f"{node}.object.visible = false; viewer.set_dirty()")
    time.sleep(0.3)
    hidden = browser.screenshot(out / f"{stem}_hidden.png")
    browser.evaluate(f"{node}.object.visible = true; viewer.set_dirty()")
    for shot in shots:
        assert drawn_fraction(shot) > 0.01  # not a blank page
        assert _changed(shot, hidden) > drawn, "the robot is not drawn"
    return shots


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.max(np.abs(a.astype(int) - b.astype(int)), axis=2) > 40))


@pytest.mark.browser
@pytest.mark.parametrize(
    ("robot", "args"),
    [
        ("twolink", ["--duration", "2"]),
        ("ur5", ["--duration", "1.5", "--controller", "afismc,ctc"]),
    ],
)
def test_replay_in_a_browser(browser, tmp_path, robot, args) -> None:
    from tests.browser import remote_requests

    page = tmp_path / f"{robot}.html"
    target = str(TWOLINK) if robot == "twolink" else robot
    argv = ["run", target, *args, "--no-figures", "--quiet", "--out", str(tmp_path / "o")]
    assert main([*argv, "--html", str(page)]) == 0
    browser.requests.clear()
    browser.navigate(page.as_uri() + "#t=0.2")
    browser.wait_for("window.genfuzzReady === true")
    assert browser.evaluate("viewer.animator.duration") == pytest.approx(
        float(args[1]) - 0.001, abs=0.04
    )
    early, late = _visible_robot(
        browser, page.as_uri(), ["meshcat", "genfuzz"], tmp_path, robot, times=(0.2, 1.4)
    )
    assert _changed(early, late) > 0.001, "the same pose at two animation times"
    assert browser.requests and remote_requests(browser.requests) == []
    assert all(url.startswith(("file:", "data:")) for url in browser.requests)  # not even loopback


@pytest.mark.browser
def test_live_page_on_loopback(browser, tmp_path) -> None:
    from tests.browser import remote_requests

    out = tmp_path / "run"
    proc = subprocess.Popen(
        # 6 s per controller at real time: the page (slow under swiftshader on a
        # loaded machine) must see the arm move before the run ends.
        [sys.executable, "-m", "genfuzz", "run", str(TWOLINK), "--duration", "6", "--viz"]
        + ["--quiet", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"},
    )
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        match = re.fullmatch(r"meshcat: (http://127\.0\.0\.1:(\d+)/static/)\n", first)
        assert match, first
        url, port = match.group(1), int(match.group(2))
        sockets = _listening(proc.pid) + [s for c in _children(proc.pid) for s in _listening(c)]
        assert sockets and all(host == "127.0.0.1" for host, _ in sockets), sockets
        assert port in {p for _, p in sockets}
        browser.requests.clear()
        browser.navigate(url)
        robot_node = ["meshcat", "genfuzz", "live", "robot"]
        browser.wait_for(
            f"window.viewer && Object.keys(viewer.scene_tree.find({json.dumps(robot_node)})"
            ".children).length >= 3"
        )
        pose = (
            "JSON.stringify(viewer.scene_tree.find(['meshcat','genfuzz','live','robot','link2'])"
            ".object.matrix.elements)"
        )
        before = after = browser.evaluate(pose)
        # The paper's arm is thin: 0.45 % of the pixels are its, 0.19 % at some
        # poses of the run (1 431 pixels), where a hidden arm changes none.
        _visible_robot(browser, url, robot_node, tmp_path, "live", drawn=0.001)
        # The arm must move while the run lasts (the screenshots above are slow
        # under swiftshader on a loaded machine): looked for up to 10 s.
        deadline = time.monotonic() + 10.0
        while after == before and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
            after = browser.evaluate(pose)
        assert before != after, "the live robot does not move"
        assert remote_requests(browser.requests) == []
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert "meshcat: playing" in stdout
    assert (out / "summary.json").exists() and (out / "afismc.csv").exists()
    assert (out / "ctc.csv").exists() and (out / "errors.png").exists()


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(c) for c in text]
    return out


def _listening(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every listening TCP socket of process ``pid``."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:  # 0A: LISTEN
                continue
            address, port = local.split(":")
            if width == 8:
                host = ".".join(str(b) for b in reversed(bytes.fromhex(address)))
            else:
                host = "::" if int(address, 16) == 0 else address
            found.append((host, int(port, 16)))
    return found


# ------------------------------------------------------------------ live API
def test_live_viewer_plays_and_closes(twolink) -> None:
    results = short_run(twolink, 0.5)
    viewer = genfuzz.viz.show(twolink, np.array([0.3, -0.2]), speed=10.0)
    try:
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", viewer.url)
        assert viewer.server.running
        sockets = _listening(viewer.server.pid)
        assert len(sockets) == 2 and {h for h, _ in sockets} == {"127.0.0.1"}
        start = time.monotonic()
        genfuzz.viz.play(twolink, results, viewer=viewer)  # 2 × 0.5 s at 10× real time
        assert 0.08 < time.monotonic() - start < 5.0
        viewer.play(results * 20, wait=False)  # 20 s of frames buffered
    finally:
        start = time.monotonic()
        viewer.close()
    assert time.monotonic() - start < 3.0  # buffered frames are dropped, not waited for
    assert not viewer.server.running


def test_live_viewer_speed_must_be_positive(twolink) -> None:
    with pytest.raises(genfuzz.ConfigError, match="^speed must be > 0, got 0$"):
        genfuzz.viz.LiveViewer(twolink, speed=0)


def test_the_meshcat_bridge_dies_with_its_parent() -> None:
    pytest.importorskip("meshcat")
    code = (
        "import time\nfrom genfuzz.viz.server import MeshcatServer\n"
        "server = MeshcatServer()\nprint(server.pid, flush=True)\ntime.sleep(600)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.stdout is not None
    bridge = int(proc.stdout.readline())
    assert os.path.exists(f"/proc/{bridge}")
    proc.kill()  # SIGKILL: the parent cannot stop the bridge itself
    proc.wait()
    assert _ended(bridge)


def _ended(pid: int, within: float = 5.0) -> bool:
    """Whether ``pid`` is gone (or a zombie awaiting its new parent) within ``within`` s."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


def test_a_mesh_over_the_size_limit_is_drawn_as_a_primitive(tmp_path, monkeypatch) -> None:
    mesh = tmp_path / "meshes" / "l0.stl"
    mesh.parent.mkdir()
    mesh.write_bytes(b"solid x\nendsolid x\n" + b" " * 4000)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(MISSING_MESH_URDF.replace("package://nowhere/meshes/l0.stl", "meshes/l0.stl"))
    monkeypatch.setenv("GENFUZZ_MAX_MESH_MB", "0.001")
    robot = Robot.from_urdf(urdf)
    with pytest.warns(VizWarning) as record:
        shapes = robot_shapes(robot)
    assert str(record[0].message) == (
        "mesh 'meshes/l0.stl' of link 'l0' is larger than the limit of 0.001 MB "
        "(set GENFUZZ_MAX_MESH_MB to raise it); drawn as a primitive"
    )
    assert all(s.kind != "mesh" for s in shapes)
