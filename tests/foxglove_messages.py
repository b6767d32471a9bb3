"""An MCAP's messages decoded and validated by the schemas the file carries (tests of gaitfix.visuals).

A protobuf channel's schema (a FileDescriptorSet) must describe exactly the message of the same name in
``foxglove-schemas-protobuf`` (Foxglove's published schemas); each message is parsed by a class built
from the file's own schema and must leave no unknown fields. A JSON channel's messages are checked
against the channel's JSON Schema.
"""

from __future__ import annotations

import json
from collections import defaultdict
from functools import lru_cache

import jsonschema
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.unknown_fields import UnknownFieldSet
from mcap.reader import make_reader


@lru_cache(maxsize=32)
def _protobuf_class(name: str, data: bytes):
    files = descriptor_pb2.FileDescriptorSet.FromString(data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    descriptor = pool.FindMessageTypeByName(name)
    published = _published(name)
    mine, theirs = descriptor_pb2.DescriptorProto(), descriptor_pb2.DescriptorProto()
    descriptor.CopyToProto(mine)
    published.DESCRIPTOR.CopyToProto(theirs)
    if mine != theirs:
        raise AssertionError(f"the file's {name} schema is not foxglove-schemas-protobuf's")
    return message_factory.GetMessageClass(descriptor)


def _published(name: str):
    """The class of ``foxglove.X`` from foxglove-schemas-protobuf."""
    short = name.split(".")[-1]
    module = __import__(f"foxglove_schemas_protobuf.{short}_pb2", fromlist=[short])
    return getattr(module, short)


def _no_unknown_fields(message, where: str) -> None:
    if len(UnknownFieldSet(message)):
        raise AssertionError(f"{where}: fields the schema does not have")
    for field, value in message.ListFields():
        if field.message_type is None:
            continue
        for item in (value if field.is_repeated else [value]):
            _no_unknown_fields(item, f"{where}.{field.name}")


def decoded_messages(path) -> dict[str, list[tuple[int, object]]]:
    """Topic to its (log time [ns], decoded message) in file order, every message validated (module docstring)."""
    out = defaultdict(list)
    validators = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            where = f"{channel.topic} message {message.sequence}"
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf"
                decoded = _protobuf_class(schema.name, schema.data).FromString(message.data)
                _no_unknown_fields(decoded, where)
                decoded = _published(schema.name).FromString(message.data)
            else:
                assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
                if schema.id not in validators:
                    schema_dict = json.loads(schema.data)
                    cls = jsonschema.validators.validator_for(schema_dict, default=jsonschema.Draft202012Validator)
                    cls.check_schema(schema_dict)
                    validators[schema.id] = cls(schema_dict)
                decoded = json.loads(message.data)
                validators[schema.id].validate(decoded)
            assert message.publish_time == message.log_time, where
            out[channel.topic].append((message.log_time, decoded))
    return dict(out)
