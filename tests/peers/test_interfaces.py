"""The standard message definitions under msg/standard/ against an independent copy: rosbags'
ROS 2 Jazzy type store (generated from the official packages). For every type the store knows,
the fields must be the same, in the same order, with the same types and array kinds, and the
constants the same, so the CDR on the wire is the same. (moveit_msgs and grasping_msgs are not in
the store; their encoding is checked by the Cyclone peer in test_planning.py.)"""

import pathlib

from rosbags.typesys import Stores, get_typestore

import rosidl

ROOT = pathlib.Path(__file__).resolve().parents[2] / "msg" / "standard"
STORE = get_typestore(Stores.ROS2_JAZZY)


def store_fields(full):
    consts, fields = STORE.fielddefs[full]
    out = []
    for name, (kind, detail) in fields:
        kind = kind.name
        if kind == "BASE":
            out.append((name, detail[0], None))
        elif kind == "NAME":
            out.append((name, detail.replace("/msg/", "/"), None))
        else:
            (ik, idetail), size = detail
            base = idetail[0] if ik.name == "BASE" else idetail.replace("/msg/", "/")
            # rosidl.py: None no array, 0 a sequence (bounded or not), n a fixed array.
            out.append((name, base, size if kind == "ARRAY" else 0))
    return out, sorted((n, t, v) for n, t, v in consts)


def our_constants(pkg, name):
    text = (ROOT / pkg / f"{name}.msg").read_text()
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line and "=" in line.split(None, 1)[1]:
            ty, rest = line.split(None, 1)
            cname, value = (x.strip() for x in rest.split("=", 1))
            out.append((cname, ty, int(value) if ty not in ("float32", "float64", "string") else value))
    return sorted(out)


def test_standard_messages_match_the_jazzy_definitions():
    compared = []
    for f in sorted(ROOT.glob("*/*.msg")):
        pkg, name = f.parent.name, f.stem
        full = f"{pkg}/msg/{name}"
        if full not in STORE.fielddefs:
            continue
        fields, consts = store_fields(full)
        ours = [(n, "std_msgs/Header" if b == "std_msgs/Header" else b, a)
                for n, b, a in rosidl._SOURCES[(pkg, name)]]
        assert ours == fields, full
        assert our_constants(pkg, name) == [(n, t, v) for n, t, v in consts], full
        compared.append(full)
    # Every standard package but moveit_msgs and grasping_msgs is in the store.
    assert {c.split("/")[0] for c in compared} >= {
        "builtin_interfaces", "geometry_msgs", "sensor_msgs", "shape_msgs", "std_msgs", "tf2_msgs",
        "trajectory_msgs", "visualization_msgs"}
    assert len(compared) >= 25
