"""Cyclone DDS types generated at import from Preshape's .msg, .srv and .action files (msg/msg
for preshape_msgs, msg/standard/<pkg> for the standard ones): one IdlStruct dataclass per
message, named as ROS 2 names its DDS types (pkg::msg::dds_::Type_, pkg::srv::dds_::Type_Request_,
pkg::action::dds_::Type_Goal_...). An action's wrapper types (SendGoal, GetResult,
FeedbackMessage) are written out here from the ROS 2 action design."""

import pathlib
import re
import types
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

ROOT = pathlib.Path(__file__).resolve().parents[2] / "msg"
PRIM = {
    "bool": bool, "byte": t.uint8, "char": t.uint8, "uint8": t.uint8, "int8": t.int8,
    "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
    "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64,
    "string": str,
}
DEFAULTS = {bool: False, str: ""}


PARTS = {".msg": ("msg", [""]), ".srv": ("srv", ["_Request", "_Response"]),
         ".action": ("action", ["_Goal", "_Result", "_Feedback"])}


def _files():
    for f in sorted((ROOT / "msg").glob("*.msg")):
        yield "preshape_msgs", "msg", f.stem, f.read_text()
    for d in sorted((ROOT / "standard").iterdir()):
        if d.is_dir():
            for f in sorted(d.iterdir()):
                if f.suffix not in PARTS:
                    continue
                kind, parts = PARTS[f.suffix]
                # Parts are split by `---` lines; an empty request starts the file with one.
                sections = re.split(r"(?m)^---[ \t]*\n?", f.read_text())
                for part, text in zip(parts, sections):
                    yield d.name, kind, f.stem + part, text
                if kind == "action":
                    # The wrappers rcl_action builds around the goal, result and feedback.
                    n = f"{d.name}/{f.stem}"
                    yield d.name, "action", f.stem + "_SendGoal_Request", f"unique_identifier_msgs/UUID goal_id\n{n}_Goal goal"
                    yield d.name, "action", f.stem + "_SendGoal_Response", "bool accepted\nbuiltin_interfaces/Time stamp"
                    yield d.name, "action", f.stem + "_GetResult_Request", "unique_identifier_msgs/UUID goal_id"
                    yield d.name, "action", f.stem + "_GetResult_Response", f"int8 status\n{n}_Result result"
                    yield d.name, "action", f.stem + "_FeedbackMessage", f"unique_identifier_msgs/UUID goal_id\n{n}_Feedback feedback"


def _fields(pkg, text):
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ty, rest = line.split(None, 1)
        if "=" in rest:
            continue  # a constant
        name = rest.split()[0]
        # None: not an array; 0: a sequence (bounded ones are sequences on the wire); n: fixed.
        array = None
        base = ty
        if ty.endswith("]"):
            base, inner = ty[:-1].split("[", 1)
            array = int(inner) if inner and not inner.startswith("<=") else 0
        base = base.split("<=")[0]
        if base not in PRIM and "/" not in base:
            base = ("std_msgs/Header" if base == "Header" and pkg != "std_msgs" else f"{pkg}/{base}")
        out.append((name, base, array))
    return out


TYPES = {}
_SOURCES = {}
_KINDS = {}
for _p, _k, _n, _text in _files():
    _SOURCES[(_p, _n)] = _fields(_p, _text)
    _KINDS[(_p, _n)] = _k


def get(key):
    """The IdlStruct class of 'pkg/Type'."""
    if key in TYPES:
        return TYPES[key]
    pkg, name = key.split("/")
    ann, defaults = {}, {}
    for fname, base, array in _SOURCES[(pkg, name)]:
        inner = PRIM[base] if base in PRIM else get(base)
        if array is None:
            ann[fname] = inner
        elif array == 0:
            ann[fname] = t.sequence[inner]
        else:
            ann[fname] = t.array[inner, array]
        if array is not None:
            zero = DEFAULTS.get(inner, 0) if base in PRIM else None
            defaults[fname] = field(default_factory=(lambda n=array, z=zero, c=inner: [z if z is not None else c() for _ in range(n)]) if array else list)
        elif base in PRIM:
            defaults[fname] = DEFAULTS.get(inner, 0)
        else:
            defaults[fname] = field(default_factory=inner)

    def body(ns):
        ns["__annotations__"] = ann
        ns.update(defaults)

    kind = _KINDS[(pkg, name)]
    cls = types.new_class(name, (IdlStruct,), {"typename": f"{pkg}::{kind}::dds_::{name}_"}, body)
    TYPES[key] = dataclass(cls)
    return TYPES[key]


HEADERED = {}


def with_request_header(key):
    """'pkg/Type' with rmw_cyclonedds' request header in front (uint64 client guid, int64
    sequence number): how a client on rmw_cyclonedds writes a request, and reads a reply."""
    if key in HEADERED:
        return HEADERED[key]
    base = get(key)
    pkg, name = key.split("/")
    ann = {"rmw_client_guid": t.uint64, "rmw_sequence": t.int64, **base.__annotations__}

    def body(ns):
        ns["__annotations__"] = ann
        ns["rmw_client_guid"] = 0
        ns["rmw_sequence"] = 0
        for fname, f in base.__dataclass_fields__.items():
            ns[fname] = field(default_factory=f.default_factory) if f.default_factory is not dataclasses_missing() else f.default

    kind = _KINDS[(pkg, name)]
    cls = types.new_class(name, (IdlStruct,), {"typename": f"{pkg}::{kind}::dds_::{name}_"}, body)
    HEADERED[key] = dataclass(cls)
    return HEADERED[key]


def dataclasses_missing():
    import dataclasses
    return dataclasses.MISSING
