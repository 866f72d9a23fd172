"""Protobuf schema of the MCAP sample blocks, and a fast numpy codec for it.

The schema (proto3, package ``workbench``), embedded in every file as a ``FileDescriptorSet``::

    message Series {
      string channel = 1;          // channel name, e.g. "V2.P1"
      string unit = 2;             // its unit (SI), "" if none
      repeated float values = 3;   // packed float32, one per time stamp; NaN = missing
    }
    message SampleBlock {
      repeated double t_s = 1;     // packed float64 time stamps, file time base [s]
      repeated Series series = 2;  // one per channel, same length as t_s
    }

Any protobuf reader (``mcap_protobuf.decoder``, Foxglove) decodes these messages from the
embedded schema. The per-sample layout (:func:`samples_schema`) has one flat message per
section, ``message V2 { double t_s = 1; float P1 = 2; ... }``, one message per sample, which
plotting tools (Foxglove, PlotJuggler, ``rerun mcap convert``) show as time series.
This module encodes and decodes the same bytes directly with numpy: protobuf's
wire format for a length-delimited field is ``tag varint, length varint, payload``, with
``tag = field_number << 3 | 2`` and packed floats/doubles as raw little-endian arrays.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

__all__ = [
    "SCHEMA_NAME",
    "SCHEMA_ENCODING",
    "file_descriptor_set",
    "encode_block",
    "decode_block",
    "DecodedBlock",
    "SAMPLES_PREFIX",
    "samples_schema",
    "encode_samples",
    "decode_samples",
    "proto_ident",
]

SCHEMA_NAME = "workbench.SampleBlock"
SCHEMA_ENCODING = "protobuf"

_WIRE_VARINT = 0
_WIRE_I64 = 1
_WIRE_LEN = 2
_WIRE_I32 = 5


def file_descriptor_set() -> bytes:
    """The serialised ``FileDescriptorSet`` holding ``workbench.Series`` and ``SampleBlock``."""
    from google.protobuf import descriptor_pb2

    F = descriptor_pb2.FieldDescriptorProto
    fds = descriptor_pb2.FileDescriptorSet()
    f = fds.file.add()
    f.name = "workbench/sample_block.proto"
    f.package = "workbench"
    f.syntax = "proto3"

    series = f.message_type.add()
    series.name = "Series"
    for number, name, ftype, label in (
        (1, "channel", F.TYPE_STRING, F.LABEL_OPTIONAL),
        (2, "unit", F.TYPE_STRING, F.LABEL_OPTIONAL),
        (3, "values", F.TYPE_FLOAT, F.LABEL_REPEATED),
    ):
        series.field.add(name=name, number=number, type=ftype, label=label, json_name=name)

    block = f.message_type.add()
    block.name = "SampleBlock"
    block.field.add(
        name="t_s", number=1, type=F.TYPE_DOUBLE, label=F.LABEL_REPEATED, json_name="tS"
    )
    block.field.add(
        name="series",
        number=2,
        type=F.TYPE_MESSAGE,
        label=F.LABEL_REPEATED,
        type_name=".workbench.Series",
        json_name="series",
    )
    return fds.SerializeToString()


# --- wire format -------------------------------------------------------------------------------


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _field(number: int, payload: bytes) -> bytes:
    """A length-delimited field: tag, length, payload."""
    return _varint(number << 3 | _WIRE_LEN) + _varint(len(payload)) + payload


def encode_block(t_s: np.ndarray, series: list[tuple[str, str, np.ndarray]]) -> bytes:
    """``SampleBlock`` bytes: ``t_s`` as float64, each ``(channel, unit, values)`` as float32."""
    parts = [_field(1, np.ascontiguousarray(t_s, dtype="<f8").tobytes())]
    for channel, unit, values in series:
        sub = _field(1, channel.encode("utf-8"))
        if unit:
            sub += _field(2, unit.encode("utf-8"))
        sub += _field(3, np.ascontiguousarray(values, dtype="<f4").tobytes())
        parts.append(_field(2, sub))
    return b"".join(parts)


class WireError(ValueError):
    """The bytes are not a valid ``SampleBlock`` message."""


def _read_varint(buf: bytes, pos: int, end: int) -> tuple[int, int]:
    value = 0
    shift = 0
    while True:
        if pos >= end:
            raise WireError("truncated varint")
        byte = buf[pos]
        pos += 1
        value |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return value, pos
        shift += 7
        if shift > 63:
            raise WireError("varint too long")


def _fields(buf: bytes, pos: int, end: int) -> Iterator[tuple[int, int, int, int]]:
    """Yield ``(field_number, wire_type, start, stop)``; non-LEN payloads are skipped over."""
    while pos < end:
        tag, pos = _read_varint(buf, pos, end)
        number, wire = tag >> 3, tag & 7
        if wire == _WIRE_LEN:
            length, pos = _read_varint(buf, pos, end)
            stop = pos + length
        elif wire == _WIRE_VARINT:
            _, stop = _read_varint(buf, pos, end)
        elif wire == _WIRE_I64:
            stop = pos + 8
        elif wire == _WIRE_I32:
            stop = pos + 4
        else:
            raise WireError(f"unsupported wire type {wire}")
        if stop > end:
            raise WireError("field runs past the end of the message")
        yield number, wire, pos, stop
        pos = stop


@dataclass
class DecodedBlock:
    """One decoded ``SampleBlock``: views into the message bytes (no copy)."""

    t_s: np.ndarray
    series: list[tuple[str, str, np.ndarray]]


def decode_block(buf: bytes) -> DecodedBlock:
    """Decode ``SampleBlock`` bytes (packed fields as numpy views); raises :class:`WireError`."""
    t_s = np.empty(0)
    t_parts: list[np.ndarray] = []
    series: list[tuple[str, str, np.ndarray]] = []
    for number, wire, start, stop in _fields(buf, 0, len(buf)):
        if number == 1:
            if wire == _WIRE_LEN:
                if (stop - start) % 8:
                    raise WireError("t_s payload is not a whole number of doubles")
                t_parts.append(np.frombuffer(buf, "<f8", (stop - start) // 8, start))
            elif wire == _WIRE_I64:  # unpacked element (legal protobuf)
                t_parts.append(np.frombuffer(buf, "<f8", 1, start))
        elif number == 2 and wire == _WIRE_LEN:
            series.append(_decode_series(buf, start, stop))
    if t_parts:
        t_s = t_parts[0] if len(t_parts) == 1 else np.concatenate(t_parts)
    return DecodedBlock(t_s=t_s, series=series)


def _decode_series(buf: bytes, pos: int, end: int) -> tuple[str, str, np.ndarray]:
    channel = unit = ""
    parts: list[np.ndarray] = []
    for number, wire, start, stop in _fields(buf, pos, end):
        if number == 1 and wire == _WIRE_LEN:
            channel = _text(buf, start, stop)
        elif number == 2 and wire == _WIRE_LEN:
            unit = _text(buf, start, stop)
        elif number == 3:
            if wire == _WIRE_LEN:
                if (stop - start) % 4:
                    raise WireError("values payload is not a whole number of floats")
                parts.append(np.frombuffer(buf, "<f4", (stop - start) // 4, start))
            elif wire == _WIRE_I32:
                parts.append(np.frombuffer(buf, "<f4", 1, start))
    if not channel:
        raise WireError("a series without a channel name")
    if not parts:
        values = np.empty(0, dtype="<f4")
    else:
        values = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return channel, unit, values


def _text(buf: bytes, start: int, stop: int) -> str:
    try:
        return bytes(buf[start:stop]).decode("utf-8")
    except UnicodeDecodeError:
        raise WireError("a string field is not UTF-8") from None


# --- per-sample layout: one flat message per sample and section --------------------------------

SAMPLES_PREFIX = "workbench.samples."
_IDENT = re.compile(r"[^A-Za-z0-9_]")


def proto_ident(name: str) -> str:
    """``name`` as a protobuf identifier (``T_in`` stays, ``P-1`` -> ``P_1``, ``2x`` -> ``_2x``)."""
    ident = _IDENT.sub("_", name) or "_"
    return "_" + ident if ident[0].isdigit() else ident


def samples_schema(message: str, fields: list[str]) -> bytes:
    """``FileDescriptorSet`` of the flat message ``workbench.samples.<message>``::

        message V2 { double t_s = 1; float P1 = 2; float P2 = 3; ... }

    ``t_s`` is the file time base [s]; every other field is one channel's float32 sample
    (NaN = missing), in the order of ``fields`` (protobuf identifiers)."""
    from google.protobuf import descriptor_pb2

    F = descriptor_pb2.FieldDescriptorProto
    fds = descriptor_pb2.FileDescriptorSet()
    f = fds.file.add()
    f.name = f"workbench/samples/{message}.proto"
    f.package = SAMPLES_PREFIX.rstrip(".")
    f.syntax = "proto3"
    msg = f.message_type.add()
    msg.name = message
    msg.field.add(name="t_s", number=1, type=F.TYPE_DOUBLE, label=F.LABEL_OPTIONAL)
    for k, name in enumerate(fields):
        msg.field.add(name=name, number=k + 2, type=F.TYPE_FLOAT, label=F.LABEL_OPTIONAL)
    return fds.SerializeToString()


def _sample_layout(n_fields: int) -> tuple[list[bytes], list[int], int]:
    """Tag bytes, payload offsets and length of one sample message (every field written)."""
    tags = [_varint(1 << 3 | _WIRE_I64)] + [
        _varint((k + 2) << 3 | _WIRE_I32) for k in range(n_fields)
    ]
    offsets, pos = [], 0
    for k, tag in enumerate(tags):
        pos += len(tag)
        offsets.append(pos)
        pos += 8 if k == 0 else 4
    return tags, offsets, pos


def encode_samples(t_s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Per-sample messages as rows of a ``(n, length)`` uint8 array: ``t_s`` (n,) float64 and
    ``values`` (fields, n) float32, every field written (also 0.0, which proto3 allows)."""
    n_fields, n = values.shape
    tags, offsets, length = _sample_layout(n_fields)
    out = np.empty((n, length), dtype=np.uint8)
    for k, (tag, at) in enumerate(zip(tags, offsets, strict=True)):
        out[:, at - len(tag) : at] = np.frombuffer(tag, dtype=np.uint8)
        if k == 0:
            column = np.ascontiguousarray(t_s, dtype="<f8")
            out[:, at : at + 8] = column.view(np.uint8).reshape(n, 8)
        else:
            column = np.ascontiguousarray(values[k - 1], dtype="<f4")
            out[:, at : at + 4] = column.view(np.uint8).reshape(n, 4)
    return out


def decode_samples(messages: list[bytes], n_fields: int) -> tuple[np.ndarray, np.ndarray]:
    """``(t_s, values (fields, n))`` from per-sample messages; fields a message omits (a
    proto3 writer drops zeros) are 0.0, unknown fields are skipped. Raises :class:`WireError`."""
    tags, offsets, length = _sample_layout(n_fields)
    n = len(messages)
    if n and all(len(m) == length for m in messages):  # the workbench's own, fixed layout
        raw = np.frombuffer(b"".join(messages), dtype=np.uint8).reshape(n, length)
        if all(
            np.all(raw[:, at - len(tag) : at] == np.frombuffer(tag, dtype=np.uint8))
            for tag, at in zip(tags, offsets, strict=True)
        ):
            t = np.ascontiguousarray(raw[:, offsets[0] : offsets[0] + 8]).view("<f8")[:, 0]
            values = np.empty((n_fields, n), dtype=np.float32)
            for k in range(n_fields):
                at = offsets[k + 1]
                values[k] = np.ascontiguousarray(raw[:, at : at + 4]).view("<f4")[:, 0]
            return t.astype(np.float64), values
    t = np.zeros(n)
    values = np.zeros((n_fields, n), dtype=np.float32)
    for i, buf in enumerate(messages):
        for number, wire, start, _stop in _fields(buf, 0, len(buf)):
            if number == 1 and wire == _WIRE_I64:
                t[i] = np.frombuffer(buf, "<f8", 1, start)[0]
            elif 2 <= number < n_fields + 2 and wire == _WIRE_I32:
                values[number - 2, i] = np.frombuffer(buf, "<f4", 1, start)[0]
    return t, values
