"""The probdet mark: how a file says that probdet wrote it, so that only such a file is ever replaced.

A picture or a camera file is an ordinary file a user may own (a photo, a hand-made camera
model). The output guard (:mod:`probdet.io.outputs`) replaces an existing file of these kinds only
when it carries the mark written here:

- PNG: a ``tEXt`` chunk ``Software=probdet`` right after the header chunk;
- JPEG: a comment segment ``written by probdet`` right after the start-of-image marker;
- GIF: a comment extension ``written by probdet`` after the header and colour table;
- YAML (camera and unified-model files): a first comment line ``# written by probdet ...``.

BMP and TIFF carry no mark: an existing one is never replaced. CSV results are recognised by
their exact header instead (:func:`probdet.io.outputs.csv_header`).
"""

from __future__ import annotations

import struct
import zlib

__all__ = ["MARK", "PNG_SIGNATURE", "mark_image", "is_marked_image", "yaml_mark"]

MARK = b"written by probdet"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_TEXT = b"Software\x00probdet"
_JPEG = b"\xff\xd8"
_GIFS = (b"GIF87a", b"GIF89a")


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def mark_image(data: bytes) -> bytes:
    """``data`` (an encoded PNG, JPEG or GIF) with the probdet mark added; other formats unchanged.

    Parameters
    ----------
    data : bytes
        The whole encoded file.
    """
    if data.startswith(PNG_SIGNATURE) and data[12:16] == b"IHDR":
        end = 8 + 12 + struct.unpack(">I", data[8:12])[0]  # signature, then IHDR: length, type, data, CRC
        return data[:end] + _png_chunk(b"tEXt", _PNG_TEXT) + data[end:]
    if data.startswith(_JPEG):
        return data[:2] + b"\xff\xfe" + struct.pack(">H", len(MARK) + 2) + MARK + data[2:]
    if data.startswith(_GIFS) and len(data) >= 13:
        flags = data[10]
        end = 13 + (3 * 2 ** ((flags & 7) + 1) if flags & 0x80 else 0)
        return data[:end] + b"\x21\xfe" + bytes([len(MARK)]) + MARK + b"\x00" + data[end:]
    return data


def is_marked_image(head: bytes) -> bool:
    """Whether the first bytes of a file are a PNG, JPEG or GIF with the mark of :func:`mark_image`."""
    if head.startswith(PNG_SIGNATURE):
        return _png_chunk(b"tEXt", _PNG_TEXT) in head
    if head.startswith(_JPEG):
        return b"\xff\xfe" + struct.pack(">H", len(MARK) + 2) + MARK in head
    if head.startswith(_GIFS):
        return b"\x21\xfe" + bytes([len(MARK)]) + MARK + b"\x00" in head
    return False


def yaml_mark(command: str, note: str | None = None) -> str:
    """The comment a YAML result begins with: ``written by probdet COMMAND`` (and ``note`` below it).

    Give it as the ``comment`` of a YAML writer (which prefixes each line with ``# ``).
    """
    line = f"{MARK.decode()} {command}"
    return line if not note else f"{line}\n{note}"
