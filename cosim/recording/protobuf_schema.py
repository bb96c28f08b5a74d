"""Protobuf schemas for recorded units: one message per unit, one field per port, typed.

A dotted port name becomes a nested message, so port ``lie.xi_q_2`` of unit ``plant`` is the
Foxglove message path ``/plant.lie.xi_q_2``. Every field is always written (zeros too), so the
encoding of a unit's message is a fixed byte template with one little-endian slot per port.
So that the slots keep their width whatever the value, the field types are the fixed-width
ones (:data:`FIELD_TYPES`): float64 → ``double``, float32 → ``float``, int8…int32 →
``sfixed32``, uint8…uint32 → ``fixed32``, int64 → ``sfixed64``, uint64 → ``fixed64``,
an enumeration → ``sfixed32`` (``sfixed64`` if an item's value needs it), bool → ``bool``
(a one-byte varint, 0 or 1). Foxglove shows each as an integer, a float or a Boolean.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.descriptor import Descriptor, FieldDescriptor

from cosim.core.schema import IDENTIFIER

PACKAGE = "flexcosim"
_IDENTIFIER = re.compile(IDENTIFIER + r"\Z")  # unit names are checked by the same rule

#: A message tree: (field name, field number, subtree, or a FieldDescriptor TYPE_* for a
#: leaf) per field.
Tree = list[tuple[str, int, "Tree | int"]]

_F = FieldDescriptor
#: Per leaf field type: (wire type, bytes of the value, numpy dtype of the value).
WIRE = {_F.TYPE_DOUBLE: (1, 8, "<f8"), _F.TYPE_FLOAT: (5, 4, "<f4"),
        _F.TYPE_SFIXED32: (5, 4, "<i4"), _F.TYPE_FIXED32: (5, 4, "<u4"),
        _F.TYPE_SFIXED64: (1, 8, "<i8"), _F.TYPE_FIXED64: (1, 8, "<u8"),
        _F.TYPE_BOOL: (0, 1, "u1")}
#: The field type of each port type (cosim.core.port_types names; enum: :func:`field_type`).
FIELD_TYPES = {"float64": _F.TYPE_DOUBLE, "float32": _F.TYPE_FLOAT, "bool": _F.TYPE_BOOL,
               **{f"int{b}": _F.TYPE_SFIXED32 for b in (8, 16, 32)},
               **{f"uint{b}": _F.TYPE_FIXED32 for b in (8, 16, 32)},
               "int64": _F.TYPE_SFIXED64, "uint64": _F.TYPE_FIXED64}


def field_type(port_type) -> int:
    """The FieldDescriptor TYPE_* recording a port of cosim.core.port_types ``port_type``."""
    if port_type.kind == "enum":
        small = port_type.items and all(-2**31 <= v < 2**31 for _, v in port_type.items)
        return _F.TYPE_SFIXED32 if small else _F.TYPE_SFIXED64
    return FIELD_TYPES[port_type.name]


@dataclass(frozen=True, eq=False)
class Layout:
    """Fixed encoding of one message type.

    ``ports``: dotted leaf names in encoding order; ``template``: the encoded message with all
    values 0; ``slots``: (len(ports),) int64 byte offset of each leaf's value in ``template``;
    ``dtypes``: each value's numpy dtype ("<f8", "<i4", "u1", …, :data:`WIRE`).
    """

    name: str
    ports: tuple[str, ...]
    template: bytes
    slots: np.ndarray
    dtypes: tuple[str, ...]

    @property
    def sizes(self) -> np.ndarray:
        """(len(ports),) int64 bytes of each value."""
        return np.array([np.dtype(d).itemsize for d in self.dtypes], np.int64)


def build_schema(unit: str, ports: tuple[str, ...],
                 types: tuple[int, ...] | None = None) -> tuple[bytes, Layout]:
    """Serialized FileDescriptorSet and layout of message ``flexcosim.<unit>`` with ``ports``
    of field ``types`` (FieldDescriptor TYPE_* per port; None: every one ``double``)."""
    _check_identifier(unit)
    tree = _tree_of_ports(ports, types or (_F.TYPE_DOUBLE,) * len(ports))
    file = descriptor_pb2.FileDescriptorProto(
        name=f"{PACKAGE}/{unit}.proto", package=PACKAGE, syntax="proto3"
    )
    file.message_type.append(_descriptor_proto(unit, tree, f".{PACKAGE}.{unit}"))
    data = descriptor_pb2.FileDescriptorSet(file=[file]).SerializeToString()
    return data, _layout(f"{PACKAGE}.{unit}", tree)


def message_descriptor(name: str, data: bytes) -> Descriptor:
    """Descriptor of message ``name`` (fully qualified) in serialized FileDescriptorSet ``data``."""
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(data).file:
        pool.Add(file)
    return pool.FindMessageTypeByName(name)


def message_class(descriptor: Descriptor) -> type:
    """Dynamic protobuf message class of ``descriptor``."""
    return message_factory.GetMessageClass(descriptor)


def layout_of(descriptor: Descriptor) -> Layout:
    """Layout of a message whose fields are all singular fields of the :data:`WIRE` types or
    such nested messages."""
    return _layout(descriptor.full_name, _tree_of_descriptor(descriptor))


def _layout(name: str, tree: Tree) -> Layout:
    template, slots = _encode(tree)
    return Layout(name, tuple(p for p, _, _ in slots), template,
                  np.array([o for _, o, _ in slots], np.int64), tuple(d for _, _, d in slots))


def _check_identifier(name: str) -> None:
    if not _IDENTIFIER.match(name):
        raise ValueError(f"{name!r} is not a protobuf identifier ({IDENTIFIER})")


def _tree_of_ports(ports: tuple[str, ...], types: tuple[int, ...]) -> Tree:
    """Nested tree of dotted port names (leaves: their field ``types``), fields numbered 1,
    2, ... in order of first appearance."""
    root: dict = {}
    for port, kind in zip(ports, types):
        *groups, leaf = port.split(".")
        node = root
        for group in groups:
            _check_identifier(group)
            node = node.setdefault(group, {})
            if not isinstance(node, dict):
                raise ValueError(f"port {port!r}: {group!r} is both a port and a group")
        _check_identifier(leaf)
        if leaf in node:
            raise ValueError(f"port {port!r} is duplicated or is also a group")
        node[leaf] = kind

    def numbered(node: dict) -> Tree:
        return [(k, i + 1, numbered(v) if isinstance(v, dict) else v)
                for i, (k, v) in enumerate(node.items())]

    return numbered(root)


def _tree_of_descriptor(descriptor: Descriptor) -> Tree:
    tree: Tree = []
    for field in descriptor.fields:
        if field.is_repeated:
            raise ValueError(f"{field.full_name}: repeated fields are not supported")
        if field.type in WIRE:
            tree.append((field.name, field.number, field.type))
        elif field.type == FieldDescriptor.TYPE_MESSAGE:
            tree.append((field.name, field.number, _tree_of_descriptor(field.message_type)))
        else:
            raise ValueError(f"{field.full_name}: only double, float, (s)fixed32/64, bool and "
                             "message fields are supported")
    return tree


def _descriptor_proto(name: str, tree: Tree, scope: str) -> descriptor_pb2.DescriptorProto:
    """DescriptorProto of ``tree``; nested message types are named after their field + "Msg"."""
    message = descriptor_pb2.DescriptorProto(name=name)
    for field_name, number, subtree in tree:
        field = message.field.add(
            name=field_name, number=number, label=FieldDescriptor.LABEL_OPTIONAL
        )
        if not isinstance(subtree, list):
            field.type = subtree
        else:
            type_name = f"{field_name[0].upper()}{field_name[1:]}Msg"
            message.nested_type.append(
                _descriptor_proto(type_name, subtree, f"{scope}.{type_name}")
            )
            field.type = FieldDescriptor.TYPE_MESSAGE
            field.type_name = f"{scope}.{type_name}"
    return message


def _encode(tree: Tree) -> tuple[bytes, list[tuple[str, int, str]]]:
    """Protobuf encoding of ``tree`` with every value 0, and (dotted leaf, byte offset, numpy
    dtype) triples."""
    out = bytearray()
    slots: list[tuple[str, int, str]] = []
    for name, number, subtree in sorted(tree, key=lambda f: f[1]):
        if not isinstance(subtree, list):
            wire, size, dtype = WIRE[subtree]  # 1: 64-bit, 5: 32-bit, 0: varint (bool 0/1)
            out += varint(number << 3 | wire)
            slots.append((name, len(out), dtype))
            out += bytes(size)
        else:
            body, inner = _encode(subtree)
            out += varint(number << 3 | 2) + varint(len(body))  # wire type 2: length-delimited
            slots += [(f"{name}.{leaf}", len(out) + offset, dtype)
                      for leaf, offset, dtype in inner]
            out += body
    return bytes(out), slots


def varint(value: int) -> bytes:
    """Protobuf base-128 varint of a non-negative int."""
    out = bytearray()
    while value > 0x7F:
        out.append(value & 0x7F | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)
