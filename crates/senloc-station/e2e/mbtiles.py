"""A small MBTiles file for the map's test: solid-colour 256 px PNG tiles at zoom 12 around
the test field's origin (47.0 N, 8.0 E), a 3 x 3 block, each tile's colour its own (the
test reads the colour back from the page's tile images)."""
import math, sqlite3, struct, sys, zlib

LAT, LON, Z = 47.0, 8.0, 12


def png(rgb):
    raw = b"".join(b"\x00" + bytes(rgb) * 256 for _ in range(256))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 256, 256, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


n = 2 ** Z
tx = int((LON + 180) / 360 * n)
r = math.radians(LAT)
ty = int((1 - math.log(math.tan(r) + 1 / math.cos(r)) / math.pi) / 2 * n)
db = sqlite3.connect(sys.argv[1])
db.executescript("""
CREATE TABLE metadata (name TEXT, value TEXT);
CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB);
CREATE UNIQUE INDEX tile_index ON tiles (zoom_level, tile_column, tile_row);
""")
db.executemany("INSERT INTO metadata VALUES (?, ?)", [
    ("name", "test field"), ("format", "png"), ("minzoom", str(Z)), ("maxzoom", str(Z)),
    ("bounds", "7.9,46.9,8.1,47.1")])
for dx in (-1, 0, 1):
    for dy in (-1, 0, 1):
        x, y = tx + dx, ty + dy
        # XYZ y to the file's TMS row.
        db.execute("INSERT INTO tiles VALUES (?, ?, ?, ?)", (Z, x, n - 1 - y, png((200, 220 + dx * 10, 180 + dy * 10))))
db.commit()
print(f"mbtiles: zoom {Z}, tiles {tx - 1}..{tx + 1} x {ty - 1}..{ty + 1}")
