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


FILES: dict[str, str | bytes] = {
    "bad_study.toml": 'robot = "twolink.urdf"\ndurration = 3\n',
    "bad_gain.toml": "[controllers.pdg]\nkq = 1\n",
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
}
