#!/usr/bin/env python3
"""Reads an rgmt weights file (docs/weights_format.md, format version 1).

Python 3 standard library only. As a script:

    read_weights.py [--sums] [--tensor BLOCK/NAME] FILE

prints the format, the checksum status, the embedded policy config, the scalars, every block
and its tensors (with --sums, each tensor's sum; with --tensor, that tensor's values, one row
per line). As a module:

    w = load(path)                    # dict: version, config (str), scalars, blocks
    blk = w["blocks"]["actor"]        # dict: data (array of float32), tensors (list)
    t = blk["tensors"][0]             # dict: name, offset, rows, cols
    m = matrix(blk, t)                # rows x cols nested lists (m[r][c])

A tensor is stored column-major: element (r, c) is data[offset + r + c * rows]. For numpy,
np.frombuffer(...).reshape(cols, rows).T gives the rows x cols matrix (a Linear layer's weight
is out x in, as torch.nn.Linear.weight).
"""

import argparse
import struct
import sys
import zlib
from array import array

MAGIC = b"RGMTWGT\x00"
PREFIX = 32  # magic, version, flags, file_size, header_size
INT, DOUBLE = 1, 2


class FormatError(Exception):
    pass


class _Reader:
    def __init__(self, data, pos, end):
        self.data, self.pos, self.end = data, pos, end

    def take(self, fmt):
        size = struct.calcsize(fmt)
        if self.pos + size > self.end:
            raise FormatError(f"header ends early at byte {self.pos}")
        (value,) = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return value

    def string(self):
        n = self.take("<I")
        if self.pos + n > self.end:
            raise FormatError(f"header ends inside a string at byte {self.pos}")
        s = self.data[self.pos:self.pos + n].decode("utf-8")
        self.pos += n
        return s


def load(path):
    """Parses and verifies the file at `path`; raises FormatError on a bad file."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < PREFIX + 4:
        raise FormatError(f"{path}: truncated: {len(data)} bytes")
    if data[:8] != MAGIC:
        raise FormatError(f"{path}: not an rgmt weights file (bad magic)")
    version, _flags, file_size, header_size = struct.unpack_from("<IIQQ", data, 8)
    if version != 1:
        raise FormatError(f"{path}: format version {version}, this reader reads 1")
    if len(data) != file_size:
        raise FormatError(f"{path}: the header says {file_size} bytes, the file has {len(data)}")
    (stored_crc,) = struct.unpack_from("<I", data, file_size - 4)
    if zlib.crc32(data[:file_size - 4]) != stored_crc:
        raise FormatError(f"{path}: checksum mismatch: the file is corrupted")
    r = _Reader(data, PREFIX, PREFIX + header_size)
    config = r.string()
    scalars = {}
    for _ in range(r.take("<I")):
        key = r.string()
        kind = r.take("<B")
        if kind == INT:
            scalars[key] = r.take("<q")
        elif kind == DOUBLE:
            scalars[key] = r.take("<d")
        else:
            raise FormatError(f"{path}: scalar {key} has unknown type {kind}")
    blocks = {}
    for _ in range(r.take("<I")):
        name = r.string()
        offset = r.take("<Q")
        count = r.take("<Q")
        tensors = []
        for _ in range(r.take("<I")):
            tensors.append({"name": r.string(), "offset": r.take("<Q"),
                            "rows": r.take("<I"), "cols": r.take("<I")})
        if offset + 4 * count > file_size - 4:
            raise FormatError(f"{path}: block {name} lies outside the file")
        values = array("f")
        values.frombytes(data[offset:offset + 4 * count])
        if sys.byteorder == "big":
            values.byteswap()
        blocks[name] = {"offset": offset, "data": values, "tensors": tensors}
    return {"version": version, "file_size": file_size, "config": config,
            "scalars": scalars, "blocks": blocks}


def matrix(block, tensor):
    """The tensor as rows x cols nested lists, m[r][c]."""
    d, off, rows = block["data"], tensor["offset"], tensor["rows"]
    return [[d[off + r + c * rows] for c in range(tensor["cols"])] for r in range(rows)]


def main():
    parser = argparse.ArgumentParser(description="Prints an rgmt weights file.")
    parser.add_argument("file")
    parser.add_argument("--sums", action="store_true", help="print each tensor's sum")
    parser.add_argument("--tensor", help="print the values of BLOCK/NAME")
    args = parser.parse_args()
    try:
        w = load(args.file)
    except (FormatError, OSError) as e:
        print(e, file=sys.stderr)
        return 1
    print(f"format {w['version']}, {w['file_size']} bytes, crc ok")
    print("config:")
    for line in w["config"].splitlines():
        print("  " + line)
    for key, value in w["scalars"].items():
        kind = "int" if isinstance(value, int) else "double"
        print(f"scalar {key} {kind} {value!r}")
    for name, block in w["blocks"].items():
        print(f"block {name} {len(block['data'])} floats at byte {block['offset']}")
        for t in block["tensors"]:
            line = f"tensor {name} {t['name']} {t['rows']} {t['cols']}"
            if args.sums:
                total = 0.0
                d = block["data"]
                for i in range(t["offset"], t["offset"] + t["rows"] * t["cols"]):
                    total += d[i]
                line += f" {total!r}"
            print(line)
    if args.tensor:
        block_name, _, tensor_name = args.tensor.rpartition("/")
        block = w["blocks"].get(block_name)
        found = [t for t in block["tensors"] if t["name"] == tensor_name] if block else []
        if not found:
            print(f"no tensor {args.tensor}", file=sys.stderr)
            return 1
        for row in matrix(block, found[0]):
            print(" ".join(repr(v) for v in row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
