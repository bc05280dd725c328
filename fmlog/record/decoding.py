"""Messages decoded by the schema they were written with, then read as fmlog's arrays and attrs.

Every reader of fmlog's MCAP files goes through `FileDecoders`. It holds mcap-protobuf's
`DecoderFactory` over one file's schema records: each payload is parsed by the protobuf classes
generated from the FileDescriptorSet that the file itself carries, not by this checkout's copy of
the schema. `fields` then turns the parsed message into fmlog's view of it:
- `fmlog.ArrayBundle`: (run, problem_id, attrs, arrays);
- `fmlog.Metrics`: (run, problem_id, stage, values);
- `foxglove.*`: (arrays, attrs).
"""

from __future__ import annotations

from mcap_protobuf.decoder import DecoderFactory

from fmlog.record import schema as own


def is_fmlog_schema(schema_name: str) -> bool:
    """Is `schema_name` one fmlog writes (and so one verify parses every message of)?"""
    return schema_name.startswith(("fmlog.", "foxglove."))


class FileDecoders:
    """The decoders of one MCAP file's channels (mcap-protobuf's `DecoderFactory` caches each schema's
    generated class by schema id, so one instance serves one file)."""

    def __init__(self) -> None:
        self._factory = DecoderFactory()
        self._by_channel: dict[int, object] = {}

    def message(self, schema, channel, data: bytes):
        """The protobuf message of `data` on `channel`, parsed by `schema` (an mcap `Schema` record).
        Raises ValueError for a channel that is not protobuf, and protobuf's DecodeError for damage."""
        decoder = self._by_channel.get(channel.id)
        if decoder is None:
            decoder = self._factory.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise ValueError(f"channel {channel.topic}: message encoding {channel.message_encoding!r} with "
                                 f"schema {getattr(schema, 'encoding', None)!r}; fmlog reads protobuf only")
            self._by_channel[channel.id] = decoder
        return decoder(data)

    def fields(self, schema, channel, data: bytes):
        """fmlog's view of one payload (see the module docstring); raises if it does not parse."""
        return fields(schema.name if schema is not None else "", self.message(schema, channel, data))


def fields(schema_name: str, msg):
    """fmlog's view of a parsed message of `schema_name`."""
    if schema_name == own.ARRAY_BUNDLE:
        return own.bundle_fields(msg)
    if schema_name == own.METRICS:
        return own.metrics_fields(msg)
    if schema_name.startswith("foxglove."):
        from fmlog.record import foxglove as fx

        return fx.fields(schema_name, msg)
    raise ValueError(f"schema {schema_name!r} is not one fmlog writes")
