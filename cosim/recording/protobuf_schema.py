"""Protobuf schemas for recorded units: one message of ``double`` fields per unit.

A dotted port name becomes a nested message, so port ``lie.xi_q_2`` of unit ``plant`` is the
Foxglove message path ``/plant.lie.xi_q_2``. Every field is always written (zeros too), so the
encoding of a unit's message is a fixed byte template with one 8-byte little-endian slot per port.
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

#: A message tree: (field name, field number, subtree or None for a ``double`` leaf) per field.
Tree = list[tuple[str, int, "Tree | None"]]


@dataclass(frozen=True, eq=False)
class Layout:
    """Fixed encoding of one message type.

    ``ports``: dotted leaf names in encoding order; ``template``: the encoded message with all
    values 0.0; ``slots``: (len(ports),) int64 byte offset of each leaf's double in ``template``.
    """

    name: str
    ports: tuple[str, ...]
    template: bytes
    slots: np.ndarray


def build_schema(unit: str, ports: tuple[str, ...]) -> tuple[bytes, Layout]:
    """Serialized FileDescriptorSet and layout of message ``flexcosim.<unit>`` with ``ports``."""
    _check_identifier(unit)
    tree = _tree_of_ports(ports)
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
    """Layout of a message whose fields are all singular ``double`` or such nested messages."""
    return _layout(descriptor.full_name, _tree_of_descriptor(descriptor))


def _layout(name: str, tree: Tree) -> Layout:
    template, slots = _encode(tree)
    return Layout(
        name, tuple(p for p, _ in slots), template, np.array([o for _, o in slots], np.int64)
    )


def _check_identifier(name: str) -> None:
    if not _IDENTIFIER.match(name):
        raise ValueError(f"{name!r} is not a protobuf identifier ({IDENTIFIER})")


def _tree_of_ports(ports: tuple[str, ...]) -> Tree:
    """Nested tree of dotted port names, fields numbered 1, 2, ... in order of first appearance."""
    root: dict = {}
    for port in ports:
        *groups, leaf = port.split(".")
        node = root
        for group in groups:
            _check_identifier(group)
            node = node.setdefault(group, {})
            if node is None:
                raise ValueError(f"port {port!r}: {group!r} is both a port and a group")
        _check_identifier(leaf)
        if leaf in node:
            raise ValueError(f"port {port!r} is duplicated or is also a group")
        node[leaf] = None

    def numbered(node: dict) -> Tree:
        return [
            (k, i + 1, None if v is None else numbered(v)) for i, (k, v) in enumerate(node.items())
        ]

    return numbered(root)


def _tree_of_descriptor(descriptor: Descriptor) -> Tree:
    tree: Tree = []
    for field in descriptor.fields:
        if field.is_repeated:
            raise ValueError(f"{field.full_name}: repeated fields are not supported")
        if field.type == FieldDescriptor.TYPE_DOUBLE:
            tree.append((field.name, field.number, None))
        elif field.type == FieldDescriptor.TYPE_MESSAGE:
            tree.append((field.name, field.number, _tree_of_descriptor(field.message_type)))
        else:
            raise ValueError(f"{field.full_name}: only double and message fields are supported")
    return tree


def _descriptor_proto(name: str, tree: Tree, scope: str) -> descriptor_pb2.DescriptorProto:
    """DescriptorProto of ``tree``; nested message types are named after their field + "Msg"."""
    message = descriptor_pb2.DescriptorProto(name=name)
    for field_name, number, subtree in tree:
        field = message.field.add(
            name=field_name, number=number, label=FieldDescriptor.LABEL_OPTIONAL
        )
        if subtree is None:
            field.type = FieldDescriptor.TYPE_DOUBLE
        else:
            type_name = f"{field_name[0].upper()}{field_name[1:]}Msg"
            message.nested_type.append(
                _descriptor_proto(type_name, subtree, f"{scope}.{type_name}")
            )
            field.type = FieldDescriptor.TYPE_MESSAGE
            field.type_name = f"{scope}.{type_name}"
    return message


def _encode(tree: Tree) -> tuple[bytes, list[tuple[str, int]]]:
    """Protobuf encoding of ``tree`` with every double 0.0, and (dotted leaf, byte offset) pairs."""
    out = bytearray()
    slots: list[tuple[str, int]] = []
    for name, number, subtree in sorted(tree, key=lambda f: f[1]):
        if subtree is None:
            out += varint(number << 3 | 1)  # wire type 1: 64-bit
            slots.append((name, len(out)))
            out += bytes(8)
        else:
            body, inner = _encode(subtree)
            out += varint(number << 3 | 2) + varint(len(body))  # wire type 2: length-delimited
            slots += [(f"{name}.{leaf}", len(out) + offset) for leaf, offset in inner]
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
