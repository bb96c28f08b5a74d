"""An MCAP recording read with the standard readers only (mcap + google.protobuf), as an
independent reference for tests of code that reads recordings through cosim.recording."""

from __future__ import annotations

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader


def _leaves(message, prefix: str = "") -> dict[str, float]:
    """Every leaf of ``message`` by dotted name (nested messages flattened), zeros included."""
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        if field.message_type is not None:
            out.update(_leaves(value, f"{prefix}{field.name}."))
        else:
            out[f"{prefix}{field.name}"] = value
    return out


def topics(path, skip: tuple[str, ...] = ("/scene",)) -> dict[str, dict[str, np.ndarray]]:
    """{topic: {"log_time": (n,) int64 ns, "sequence": (n,) int64, port: (n,) float64}} of
    the signal topics (``skip``: topics left out, by default the drawing of the robot)."""
    classes, rows = {}, {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.topic in skip:
                continue
            if schema.id not in classes:
                pool = descriptor_pool.DescriptorPool()
                for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                    pool.Add(file)
                classes[schema.id] = message_factory.GetMessageClass(
                    pool.FindMessageTypeByName(schema.name))
            decoded = classes[schema.id].FromString(message.data)
            row = {"log_time": message.log_time, "sequence": message.sequence, **_leaves(decoded)}
            rows.setdefault(channel.topic, []).append(row)
    return {topic: {k: np.array([r[k] for r in rs]) for k in rs[0]} for topic, rs in rows.items()}


def field_types(path) -> dict[str, dict[str, str]]:
    """{topic: {dotted port: protobuf field type name ("double", "sfixed32", "bool", …)}} from
    the schemas of the file's channels, read with mcap's reader and protobuf's descriptors."""
    from google.protobuf.descriptor import FieldDescriptor
    names = {v: k[len("TYPE_"):].lower() for k, v in vars(FieldDescriptor).items()
             if k.startswith("TYPE_") and isinstance(v, int)}

    def leaves(descriptor, prefix=""):
        out = {}
        for field in descriptor.fields:
            if field.message_type is not None:
                out.update(leaves(field.message_type, f"{prefix}{field.name}."))
            else:
                out[f"{prefix}{field.name}"] = names[field.type]
        return out

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    out = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        pool = descriptor_pool.DescriptorPool()
        for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(file)
        out[channel.topic] = leaves(pool.FindMessageTypeByName(schema.name))
    return out
