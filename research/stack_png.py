#!/usr/bin/env python3
# Stacks PNGs top to bottom into one: the figures `distinct` writes (8-bit RGB by libpng, or
# 8-bit palette as it wrote them before), e.g. `eval --budgets` on two databases as one figure.
# Reads the five PNG row filters (ISO/IEC 15948, Sec. 9); writes 8-bit RGB. Standard library
# only (zlib, struct).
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


def unfilter(kind, line, prev, bpp):
    for x in range(len(line)):
        a = line[x - bpp] if x >= bpp else 0
        b = prev[x]
        c = prev[x - bpp] if x >= bpp else 0
        if kind == 1:
            line[x] = (line[x] + a) & 255
        elif kind == 2:
            line[x] = (line[x] + b) & 255
        elif kind == 3:
            line[x] = (line[x] + (a + b) // 2) & 255
        elif kind == 4:
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255


def read(path):
    """(width, rows of RGB bytes)."""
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
    width, height, depth, colour, _, _, interlace = struct.unpack('>IIBBBBB', head[:13])
    if depth != 8 or colour not in (2, 3) or interlace != 0 or (colour == 3 and palette is None):
        sys.exit('%s: not an 8-bit RGB or palette PNG, not interlaced (what distinct writes)' % path)
    bpp = 3 if colour == 2 else 1
    stride = width * bpp
    raw = zlib.decompress(idat)
    rows, prev = [], bytearray(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        if kind > 4:
            sys.exit('%s: row %d has an unknown filter %d' % (path, y, kind))
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        unfilter(kind, line, prev, bpp)
        prev = line
        rows.append(bytes(line) if colour == 2 else b''.join(palette[3 * v:3 * v + 3] for v in line))
    return width, rows


def chunk(kind, body):
    return struct.pack('>I', len(body)) + kind + body + struct.pack('>I', zlib.crc32(kind + body) & 0xffffffff)


def main():
    if len(sys.argv) < 3:
        sys.exit('usage: stack_png.py OUT.png A.png [B.png ...]')
    width, rows = read(sys.argv[2])
    for path in sys.argv[3:]:
        w, r = read(path)
        if w != width:
            sys.exit('%s: another width than %s' % (path, sys.argv[2]))
        rows += r
    head = struct.pack('>IIBBBBB', width, len(rows), 8, 2, 0, 0, 0)
    out = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', head)
    out += chunk(b'IDAT', zlib.compress(b''.join(b'\x00' + r for r in rows), 9)) + chunk(b'IEND', b'')
    with open(sys.argv[1], 'wb') as f:
        f.write(out)
    print('%s: %d x %d, %d images' % (sys.argv[1], width, len(rows), len(sys.argv) - 2))


if __name__ == '__main__':
    main()
