"""MCAP records (the mcap specification): opcodes, and walking, decompressing and checking record bytes.

The reader, the index checks and salvage read the file as bytes through these; a cut or corrupt record
raises one of :data:`CUT`.
"""
from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator

import yaml

__all__ = ['MAGIC', 'CUT', 'read_str', 'read_map', 'records', 'decompress', 'chunk_bounds', 'next_chunk']

MAGIC = b'\x89MCAP0\r\n'
# MCAP record opcodes (mcap specification).
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX = 1, 2, 3, 4, 5, 6, 7
CHUNK_INDEX, METADATA, DATA_END = 0x08, 0x0C, 0x0F
FOOTER_LEN = 1 + 8 + 20 + len(MAGIC)
MSG_HEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log and publish time
MSG_FIELDS = 2 + 4 + 8 + 8
# What a cut or corrupt record raises while it is read.
CUT = (EOFError, struct.error, ValueError, UnicodeDecodeError, yaml.YAMLError, StopIteration)


def read_str(buf: bytes | memoryview, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, p)
    return bytes(buf[p + 4:p + 4 + n]).decode('utf-8'), p + 4 + n


def read_map(buf: bytes | memoryview, p: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from('<I', buf, p)
    end, p, out = p + 4 + n, p + 4, {}
    while p < end:
        k, p = read_str(buf, p)
        out[k], p = read_str(buf, p)
    return out, end


def records(buf: bytes | memoryview, p: int, end: int) -> Iterator[tuple[int, int, int]]:
    """(opcode, body start, body end) of each record in ``buf[p:end]``; raises EOFError on a cut record."""
    while p < end:
        if p + 9 > end:
            raise EOFError(p)
        op, n = buf[p], struct.unpack_from('<Q', buf, p + 1)[0]
        body = p + 9
        if body + n > end:
            raise EOFError(p)
        yield op, body, body + n
        p = body + n


def decompress(compression: str, data: bytes | memoryview, size: int) -> bytes:
    """Chunk records of ``size`` bytes; raises ValueError for an unknown compression or bad data."""
    try:
        if compression == '':
            return bytes(data)
        if compression == 'zstd':
            import zstandard
            return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.decompress(bytes(data))
    except Exception as exc:  # zstandard.ZstdError, lz4's RuntimeError: a corrupt chunk
        raise ValueError(f'cannot decompress {compression} chunk: {exc}') from None
    raise ValueError(f'unsupported chunk compression {compression!r}')


def chunk_bounds(buf: bytes | memoryview, b: int, e: int) -> tuple[str, int, int, int]:
    """(compression, records start, records end, uncompressed size) of the Chunk record body ``buf[b:e]``."""
    size = struct.unpack_from('<Q', buf, b + 16)[0]
    compression, p = read_str(buf, b + 28)
    (n,) = struct.unpack_from('<Q', buf, p)
    if p + 8 + n > e:
        raise EOFError(b - 9)      # the chunk record's start
    return compression, p + 8, p + 8 + n, size


def next_chunk(buf: bytes, p: int) -> int | None:
    """The offset of the next valid Chunk record at or after ``p`` (its CRC checked), or None."""
    while (q := buf.find(bytes([CHUNK]), p)) >= 0:
        p = q + 1
        try:
            _, b, e = next(records(buf, q, len(buf)))
            crc = struct.unpack_from('<I', buf, b + 24)[0]
            compression, rb, re_, size = chunk_bounds(buf, b, e)
            if not crc or zlib.crc32(decompress(compression, memoryview(buf)[rb:re_], size)) == crc:
                return q
        except CUT:
            continue
    return None
