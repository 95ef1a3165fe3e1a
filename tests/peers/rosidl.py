"""Cyclone DDS types generated at import from Preshape's .msg files (msg/msg for preshape_msgs,
msg/standard/<pkg> for the standard ones): one IdlStruct dataclass per message, named as ROS 2
names its DDS types (pkg::msg::dds_::Type_)."""

import pathlib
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


def _files():
    for f in sorted((ROOT / "msg").glob("*.msg")):
        yield "preshape_msgs", f.stem, f.read_text()
    for d in sorted((ROOT / "standard").iterdir()):
        if d.is_dir():
            for f in sorted(d.glob("*.msg")):
                yield d.name, f.stem, f.read_text()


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
        array = ty.endswith("]")
        base = ty[: ty.index("[")] if array else ty
        if base not in PRIM and "/" not in base:
            base = ("std_msgs/Header" if base == "Header" and pkg != "std_msgs" else f"{pkg}/{base}")
        out.append((name, base, array))
    return out


TYPES = {}
_SOURCES = {(p, n): _fields(p, text) for p, n, text in _files()}


def get(key):
    """The IdlStruct class of 'pkg/Type'."""
    if key in TYPES:
        return TYPES[key]
    pkg, name = key.split("/")
    ann, defaults = {}, {}
    for fname, base, array in _SOURCES[(pkg, name)]:
        inner = PRIM[base] if base in PRIM else get(base)
        ann[fname] = t.sequence[inner] if array else inner
        if array:
            defaults[fname] = field(default_factory=list)
        elif base in PRIM:
            defaults[fname] = DEFAULTS.get(inner, 0)
        else:
            defaults[fname] = field(default_factory=inner)

    def body(ns):
        ns["__annotations__"] = ann
        ns.update(defaults)

    cls = types.new_class(name, (IdlStruct,), {"typename": f"{pkg}::msg::dds_::{name}_"}, body)
    TYPES[key] = dataclass(cls)
    return TYPES[key]
