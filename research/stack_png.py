#!/usr/bin/env python3
# Stacks PNGs top to bottom into one: the figures `distinct` writes (8-bit palette, one
# palette for all, rows unfiltered: cli/plot.cpp), e.g. `eval --budgets` on two databases
# as one figure. Standard library only (zlib, struct).
#   python3 research/stack_png.py OUT.png A.png B.png ...
import struct
import sys
import zlib


def chunks(data, path):
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        sys.exit('%s: not a PNG' % path)
    at = 8
    while at < len(data):
        (n,) = struct.unpack('>I', data[at:at + 4])
        yield data[at + 4:at + 8], data[at + 8:at + 8 + n]
        at += 12 + n


def read(path):
    with open(path, 'rb') as f:
        data = f.read()
    head, palette, idat = None, None, b''
    for kind, body in chunks(data, path):
        if kind == b'IHDR':
            head = body
        elif kind == b'PLTE':
            palette = body
        elif kind == b'IDAT':
            idat += body
    width, height, depth, colour = struct.unpack('>IIBB', head[:10])
    if depth != 8 or colour != 3 or palette is None:
        sys.exit('%s: not an 8-bit palette PNG (what distinct writes)' % path)
    raw = zlib.decompress(idat)
    rows = []
    for y in range(height):
        row = raw[y * (width + 1):(y + 1) * (width + 1)]
        if row[0] != 0:
            sys.exit('%s: row %d is filtered (distinct writes unfiltered rows)' % (path, y))
        rows.append(row)
    return width, palette, rows


def chunk(kind, body):
    return struct.pack('>I', len(body)) + kind + body + struct.pack('>I', zlib.crc32(kind + body) & 0xffffffff)


def main():
    if len(sys.argv) < 3:
        sys.exit('usage: stack_png.py OUT.png A.png [B.png ...]')
    width, palette, rows = read(sys.argv[2])
    for path in sys.argv[3:]:
        w, p, r = read(path)
        if w != width or p != palette:
            sys.exit('%s: another width or palette than %s' % (path, sys.argv[2]))
        rows += r
    head = struct.pack('>IIBBBBB', width, len(rows), 8, 3, 0, 0, 0)
    out = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', head) + chunk(b'PLTE', palette)
    out += chunk(b'IDAT', zlib.compress(b''.join(rows), 9)) + chunk(b'IEND', b'')
    with open(sys.argv[1], 'wb') as f:
        f.write(out)
    print('%s: %d x %d, %d images' % (sys.argv[1], width, len(rows), len(sys.argv) - 2))


if __name__ == '__main__':
    main()
