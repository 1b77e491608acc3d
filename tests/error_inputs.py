"""The bad inputs of docs/errors.md, by file name (created by tests/test_errors.py)."""

from __future__ import annotations

INERTIAL = (
    '<inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
)


def arm(joint_type: str = "revolute", inertial: str = INERTIAL, extra: str = "") -> str:
    return (
        f'<robot name="r"><link name="base"/><link name="l1">{inertial}</link>'
        f'<joint name="j1" type="{joint_type}"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
        f"{extra}</robot>"
    )


def two_joints(extra_j2: str = "", root: str = "") -> str:
    """A two-joint arm j1 → j2 (``extra_j2`` inside j2, e.g. a ``<mimic>``)."""
    limit = '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/>'
    return (
        f'<robot name="r"><link name="base"/><link name="l1">{INERTIAL}</link>'
        f'<link name="l2">{INERTIAL}</link>{root}'
        f'<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>{limit}</joint>'
        f'<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>{limit}'
        f"{extra_j2}</joint></robot>"
    )


FILES: dict[str, str | bytes] = {
    "bad_study.toml": 'robot = "twolink.urdf"\ndurration = 3\n',
    "bad_gain.toml": "[controllers.pdg]\nkq = 1\n",
    "bad_sensing.toml": 'robot = "twolink.urdf"\n[sensing]\nbits = 19\n',
    "bad_delay.toml": 'robot = "twolink.urdf"\n[actuation]\ndelay = -1\n',
    "empty.urdf": "",
    "binary.urdf": b"\x7fELF\x02\x01\x01\x00\x00\x00",
    "latin1.urdf": "<robot name='caf\xe9'/>".encode("latin-1"),
    "malformed.urdf": '<robot name="r"><link name="a">',
    "sdf.urdf": '<sdf version="1.6"><model name="m"/></sdf>',
    "fixed_only.urdf": (
        '<robot name="r"><link name="a"/><link name="b"/><joint name="weld" type="fixed">'
        '<parent link="a"/><child link="b"/></joint></robot>'
    ),
    "floating.urdf": arm("floating"),
    "planar.urdf": arm("planar"),
    "massless.urdf": arm(inertial=""),
    "nan_mass.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value="nan"')),
    "inf_inertia.urdf": arm(inertial=INERTIAL.replace('izz="0.01"', 'izz="inf"')),
    "text_number.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value="heavy"')),
    "missing_link.urdf": arm().replace('<child link="l1"/>', '<child link="ghost"/>'),
    "external_entity.urdf": (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/passwd">]>\n'
        '<robot name="&secret;"><link name="a"/></robot>'
    ),
    "billion_laughs.urdf": (
        '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
        + "".join(
            f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">'
            for i in range(1, 10)
        )
        + ']>\n<robot name="&lol9;"/>'
    ),
    "noname.urdf": arm().replace('<robot name="r">', "<robot>"),
    "mimic.urdf": two_joints('<mimic joint="j1" multiplier="0.5"/>'),
    "mimic_orphan.urdf": two_joints('<mimic joint="nope"/>'),
    "mimic_first.urdf": (
        '<robot name="r"><link name="base"/>'
        f'<link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>'
        '<joint name="ja" type="revolute"><parent link="base"/><child link="a"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/>'
        '<mimic joint="jb"/></joint>'
        '<joint name="jb" type="revolute"><parent link="base"/><child link="b"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
        "</robot>"
    ),
    "floating_arm.urdf": two_joints(
        root='<link name="world"/>'
        '<joint name="root" type="floating"><parent link="world"/><child link="base"/></joint>'
    ).replace('<link name="base"/>', f'<link name="base">{INERTIAL}</link>'),
    "nan.csv": "t,joint1,joint2\n0,0,0\n1,nan,0\n",
    "columns.csv": "t,joint1,joint2\n0,0,0\n1,0\n",
    "backwards.csv": "t,joint1,joint2\n0,0,0\n2,0,0\n1,0,0\n",
    "one_joint.csv": "t,joint1\n0,0\n1,0\n",
    "mc_no_table.toml": 'robot = "twolink"\n',
    "mc_no_robot.toml": "[study]\nsamples = 2\n",
    "mc_ok.toml": 'robot = "twolink"\nduration = 0.1\n[controllers.ctc]\n[study]\nsamples = 1\n',
    "mc_key.toml": 'robot = "twolink"\n[study]\n[study.payload]\nweight = 1\n',
    "mc_distribution.toml": (
        'robot = "twolink"\n[study]\n[study.payload]\nmass = { gauss = [0, 1] }\n'
    ),
    "mc_range.toml": 'robot = "twolink"\n[study]\n[study.friction]\nscale = { normal = [1, 1] }\n',
    "bad_gains.toml": 'robot = "ur5"\n[controllers.ctc]\nkp = 1\n',
    # h23net: studies, tuning, rows, journals
    "mc_late_pickup.toml": (
        'robot = "twolink"\nduration = 2.0\n[controllers.ctc]\n[study]\nsamples = 1\n'
        "[study.payload]\nmass = 1.0\ntime = { uniform = [1.0, 3.0] }\n"
    ),
    "mc_span.toml": (
        'robot = "twolink"\n[study]\n[study.payload]\nmass = { uniform = [-1.7e308, 1.7e308] }\n'
    ),
    "gain_robot.toml": 'robot = "twolink"\n[controllers.afismc]\nrobot = 1\n',
    "badrows/rows.jsonl": (
        '{"robot":"twolink","controller":"ctc","sample":"0","hash":"h","diverged":false}\n'
    ),
    "badtune/optuna.journal": '{"worker_id": "w"}\n',
}

LINK_B = (
    '<link name="l2"><inertial><mass value="1"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
)


def joint(name: str, parent: str, child: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
    )


def chain(n: int) -> str:
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        for i in range(1, n + 1)
    )
    joints = "".join(
        joint(f"j{i}", "base" if i == 1 else f"l{i - 1}", f"l{i}") for i in range(1, n + 1)
    )
    return f'<robot name="chain"><link name="base"/>{links}{joints}</robot>'


FILES.update(
    {
        # The tree, before Pinocchio (which crashes or misreads these).
        "loop.urdf": arm(extra=LINK_B + joint("j2", "l1", "l2") + joint("j3", "base", "l2")),
        "cycle.urdf": arm(
            extra=LINK_B + '<link name="l3"/>' + joint("j2", "l2", "l3") + joint("j3", "l3", "l2")
        ),
        "two_roots.urdf": arm(extra=LINK_B),
        "self_joint.urdf": arm(extra=joint("j2", "l1", "l1")),
        "long_chain.urdf": chain(200),
        # Numbers as urdfdom reads them (it would drop the <inertial>: a massless link).
        "spaced_mass.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value=" 5.0 "')),
        "underscore_mass.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value="1_0"')),
        "two_masses.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value="5 6"')),
        "short_vector.urdf": arm(inertial=INERTIAL.replace('xyz="0.5 0 0"', 'xyz="0.5 0"')),
        "tab_vector.urdf": arm(inertial=INERTIAL.replace('xyz="0.5 0 0"', 'xyz="0.5&#9;0 0"')),
        "newline_vector.urdf": arm(inertial=INERTIAL.replace('xyz="0.5 0 0"', 'xyz="0.5 0 0\n"')),
        "overflow_mass.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value="1e400"')),
        "namespaced.urdf": arm(
            inertial=INERTIAL.replace("<inertial>", "<x:inertial>").replace(
                "</inertial>", "</x:inertial>"
            )
        ).replace('<robot name="r">', '<robot name="r" xmlns:x="urn:x">'),
        "capital_tag.urdf": arm(
            inertial=INERTIAL.replace("<inertial>", "<Inertial>").replace(
                "</inertial>", "</Inertial>"
            )
        ),
        "capital_attribute.urdf": arm(inertial=INERTIAL.replace('xyz="0.5', 'XYZ="0.5')),
        "no_inertia.urdf": arm(inertial='<inertial><mass value="1"/></inertial>'),
        # Values that are numbers but not physics.
        "negative_mass.urdf": arm(inertial=INERTIAL.replace('value="1"', 'value="-1"')),
        "not_psd.urdf": arm(inertial=INERTIAL.replace('ixx="0.01"', 'ixx="-1"')),
        "triangle.urdf": arm(inertial=INERTIAL.replace('izz="0.01"', 'izz="1"')),
        "inverted_limits.urdf": arm().replace('lower="-1" upper="1"', 'lower="1" upper="-1"'),
        "zero_axis.urdf": arm().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'),
        "empty_joint_name.urdf": arm().replace('<joint name="j1"', '<joint name=""'),
        "no_robot_name.urdf": arm().replace('<robot name="r">', "<robot>"),
        # Reference CSVs.
        "underscore.csv": "t,joint1,joint2\n0,0,0\n1,1_0,0\n",
        "latin1.csv": "t,joint1,joint2\n0,0,0\n1,0,0 # caf\xe9\n".encode("latin-1"),
        "semicolons.csv": "t;joint1;joint2\n0;0;0\n1;0;0\n",
        "far.csv": "t,joint1,joint2\n0,0,0\n1e9,0,0\n",
        # Study files.
        "latin1.toml": "# caf\xe9\nduration = 1\n".encode("latin-1"),
        "nested.toml": "x = " + "[" * 5000 + "]" * 5000 + "\n",
        "string_duration.toml": 'robot = "twolink.urdf"\nduration = "10"\n',
        "many_robots.toml": "robot = [" + ", ".join(['"twolink"'] * 1001) + "]\n",
        # Run folders.
        "badrun/summary.json": '{"robot": {"name": "twolink", "n": "two"}}',
        "notes/readme.txt": "the user's notes",
    }
)

#: Special files the fixture makes (not text): name → kind.
SPECIAL = {"pipe.urdf": "fifo", "pipe.csv": "fifo", "pipe.toml": "fifo"}


# -- Files, learned state and numeric guards (issue 23, h23files) -----------------------
def _states() -> dict[str, bytes]:
    """Learned states of the paper's arm: a good one, and three tampered (docs/state.md)."""
    import io
    import json
    import struct
    import zipfile

    import numpy as np

    from genfuzz import paper_controller
    from genfuzz.controllers.state import dumps

    ctrl = paper_controller()
    ctrl.joint_names, ctrl.robot_name = ["joint1", "joint2"], "twolink"
    good = dumps(ctrl)
    with zipfile.ZipFile(io.BytesIO(good)) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}

    def archive_of(changes: dict[str, bytes], method: int = zipfile.ZIP_STORED) -> bytes:
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", method) as out:
            for name, data in {**members, **changes}.items():
                out.writestr(name, data)
        return buffer.getvalue()

    def npy(array: np.ndarray) -> bytes:
        buffer = io.BytesIO()
        np.lib.format.write_array(buffer, array)
        return buffer.getvalue()

    raw = npy(np.zeros(3))
    huge = raw.replace(b"(3,), }", b"(1000000000000,), }").replace(b" " * 12 + b"\n", b"\n", 1)
    deep = npy(np.frombuffer(("[" * 3000 + "]" * 3000).encode(), dtype=np.uint8))
    bomb = bytearray(archive_of({"theta_m.npy": b"\0" * 1000}, zipfile.ZIP_DEFLATED))
    struct.pack_into("<I", bomb, bomb.rindex(b"PK\x01\x02") + 24, 2_400_000_000)
    assert json.loads(np.load(io.BytesIO(members["meta.npy"])).tobytes())["robot"] == "twolink"
    return {
        "warm_twolink/afismc.state.npz": good,
        "warm_huge/afismc.state.npz": archive_of({"theta_f.npy": huge}),
        "warm_deep/afismc.state.npz": archive_of({"meta.npy": deep}),
        "warm_bomb/afismc.state.npz": bytes(bomb),
    }


FILES.update(_states())
FILES["warm_empty/readme.txt"] = "a folder with no learned state"
SPECIAL["pipe_gains.toml"] = "fifo"
SPECIAL["pipe_arm.urdf"] = "fifo"
