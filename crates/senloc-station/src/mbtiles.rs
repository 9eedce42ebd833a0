//! The map's offline base layer: an MBTiles file (SQLite: `tiles` and `metadata`, the
//! MBTiles 1.3 layout) opened read-only at the start with `--mbtiles`, its raster tiles
//! served at `/v1/tiles/{z}/{x}/{y}` (XYZ numbering; the file's rows are TMS, y flipped).

use std::path::Path;
use std::sync::Mutex;

use rusqlite::{Connection, OpenFlags, OptionalExtension};

/// The largest tile served (bytes): a raster tile is tens of KiB; one larger is refused
/// unread, so a hostile or broken file cannot make an answer large.
pub const MAX_TILE_BYTES: usize = 4 << 20;

/// The highest zoom a tile is asked at (Web Mercator tiles stop being useful past it).
pub const MAX_TILE_ZOOM: u32 = 24;

/// An MBTiles file, open for reads.
pub struct Mbtiles {
    conn: Mutex<Connection>,
    /// The tiles' media type (`image/png`, `image/jpeg`, `image/webp`).
    pub media_type: &'static str,
    /// The zoom levels the file holds (from its rows, else its metadata).
    pub min_zoom: u32,
    pub max_zoom: u32,
    /// `[west, south, east, north]` (degrees), when the metadata says.
    pub bounds: Option<[f64; 4]>,
    /// The metadata's name, if any.
    pub name: Option<String>,
}

/// Why a tile is not served.
#[derive(Debug, PartialEq, Eq)]
pub enum TileError {
    /// Outside the zoom range or the zoom's grid: the words say which.
    Bad(String),
    /// The file has no tile there.
    Missing,
    /// The file's tile is larger than [`MAX_TILE_BYTES`].
    TooLarge(usize),
    /// The file could not be read.
    Read(String),
}

fn meta(c: &Connection, key: &str) -> Option<String> {
    c.query_row("SELECT value FROM metadata WHERE name = ?1", [key], |r| {
        r.get::<_, String>(0)
    })
    .optional()
    .ok()
    .flatten()
}

impl Mbtiles {
    /// Opens `path` read-only and reads what the map needs of it; an error names what is
    /// wrong (not SQLite, no `tiles` table, vector tiles).
    pub fn open(path: &Path) -> Result<Mbtiles, String> {
        let what = |e: rusqlite::Error| format!("the MBTiles file {}: {e}", path.display());
        if !path.is_file() {
            return Err(format!("the MBTiles file {}: no such file", path.display()));
        }
        let c = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(what)?;
        let zooms: (Option<i64>, Option<i64>) = c
            .query_row(
                "SELECT MIN(zoom_level), MAX(zoom_level) FROM tiles",
                [],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .map_err(|e| {
                format!(
                    "the MBTiles file {} has no table `tiles` it can read ({e})",
                    path.display()
                )
            })?;
        let format = meta(&c, "format").unwrap_or_else(|| "png".into());
        let media_type = match format.to_ascii_lowercase().as_str() {
            "png" => "image/png",
            "jpg" | "jpeg" => "image/jpeg",
            "webp" => "image/webp",
            other => {
                return Err(format!(
                    "the MBTiles file {} holds `{other}` tiles: the map draws raster tiles \
                     (png, jpg, webp) only",
                    path.display()
                ));
            }
        };
        let clamp = |z: Option<i64>, d: u32| {
            z.and_then(|z| u32::try_from(z).ok())
                .map_or(d, |z| z.min(MAX_TILE_ZOOM))
        };
        let parse_zoom = |k: &str| meta(&c, k).and_then(|v| v.trim().parse::<i64>().ok());
        let min_zoom = clamp(zooms.0.or_else(|| parse_zoom("minzoom")), 0);
        let max_zoom = clamp(zooms.1.or_else(|| parse_zoom("maxzoom")), MAX_TILE_ZOOM);
        let bounds = meta(&c, "bounds").and_then(|b| {
            let v: Vec<f64> = b
                .split(',')
                .filter_map(|t| t.trim().parse::<f64>().ok())
                .collect();
            let ok = v.len() == 4
                && v.iter().all(|x| x.is_finite())
                && (-180.0..=180.0).contains(&v[0])
                && (-180.0..=180.0).contains(&v[2])
                && (-90.0..=90.0).contains(&v[1])
                && (-90.0..=90.0).contains(&v[3]);
            ok.then(|| [v[0], v[1], v[2], v[3]])
        });
        let name = meta(&c, "name").map(|n| n.chars().take(200).collect());
        Ok(Mbtiles {
            conn: Mutex::new(c),
            media_type,
            min_zoom,
            max_zoom: max_zoom.max(min_zoom),
            bounds,
            name,
        })
    }

    /// The tile at `z/x/y` (XYZ, y down from the north), its bytes.
    pub fn tile(&self, z: u32, x: u64, y: u64) -> Result<Vec<u8>, TileError> {
        if z > MAX_TILE_ZOOM {
            return Err(TileError::Bad(format!("zoom {z}: at most {MAX_TILE_ZOOM}")));
        }
        let n = 1u64 << z;
        if x >= n || y >= n {
            return Err(TileError::Bad(format!(
                "tile {x}/{y} at zoom {z}: x and y are below {n} there"
            )));
        }
        if z < self.min_zoom || z > self.max_zoom {
            return Err(TileError::Missing);
        }
        let row = n - 1 - y;
        let c = self.conn.lock().unwrap_or_else(|e| e.into_inner());
        let read = |e: rusqlite::Error| TileError::Read(e.to_string());
        // The length first: a tile too large is never read into memory.
        let found: Option<(i64, i64)> = c
            .query_row(
                "SELECT rowid, length(tile_data) FROM tiles
                 WHERE zoom_level = ?1 AND tile_column = ?2 AND tile_row = ?3",
                rusqlite::params![z, x as i64, row as i64],
                |r| Ok((r.get(0)?, r.get::<_, Option<i64>>(1)?.unwrap_or(0))),
            )
            .optional()
            .map_err(read)?;
        let Some((rowid, len)) = found else {
            return Err(TileError::Missing);
        };
        let len = usize::try_from(len).unwrap_or(usize::MAX);
        if len > MAX_TILE_BYTES {
            return Err(TileError::TooLarge(len));
        }
        c.query_row(
            "SELECT tile_data FROM tiles WHERE rowid = ?1",
            [rowid],
            |r| r.get::<_, Vec<u8>>(0),
        )
        .map_err(read)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(dir: &Path, format: &str) -> std::path::PathBuf {
        let p = dir.join("t.mbtiles");
        let c = Connection::open(&p).unwrap();
        c.execute_batch(
            "CREATE TABLE metadata (name TEXT, value TEXT);
             CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER,
                                 tile_data BLOB);",
        )
        .unwrap();
        c.execute(
            "INSERT INTO metadata VALUES ('format', ?1), ('bounds', '-1,-2,3,4')",
            [format],
        )
        .unwrap();
        // Zoom 1: the north-west tile (x 0, y 0) is TMS row 1.
        c.execute(
            "INSERT INTO tiles VALUES (1, 0, 1, x'0102'), (1, 1, 0, zeroblob(?1))",
            [MAX_TILE_BYTES as i64 + 1],
        )
        .unwrap();
        p
    }

    #[test]
    fn tiles_are_read_in_xyz_numbering_and_bounded() {
        let d = tempfile::tempdir().unwrap();
        let m = Mbtiles::open(&file(d.path(), "png")).unwrap();
        assert_eq!(m.media_type, "image/png");
        assert_eq!((m.min_zoom, m.max_zoom), (1, 1));
        assert_eq!(m.bounds, Some([-1.0, -2.0, 3.0, 4.0]));
        assert_eq!(m.tile(1, 0, 0), Ok(vec![1, 2]));
        // The same tile in TMS numbering is another one (missing).
        assert_eq!(m.tile(1, 0, 1), Err(TileError::Missing));
        assert_eq!(
            m.tile(1, 1, 1),
            Err(TileError::TooLarge(MAX_TILE_BYTES + 1))
        );
        assert!(matches!(m.tile(1, 2, 0), Err(TileError::Bad(_))));
        assert!(matches!(
            m.tile(MAX_TILE_ZOOM + 1, 0, 0),
            Err(TileError::Bad(_))
        ));
        assert_eq!(m.tile(0, 0, 0), Err(TileError::Missing));
    }

    #[test]
    fn vector_tiles_and_other_files_are_refused_at_open() {
        let d = tempfile::tempdir().unwrap();
        let e = Mbtiles::open(&file(d.path(), "pbf")).err().unwrap();
        assert!(e.contains("raster"), "{e}");
        let other = d.path().join("x.sqlite");
        Connection::open(&other)
            .unwrap()
            .execute_batch("CREATE TABLE a (b)")
            .unwrap();
        let e = Mbtiles::open(&other).err().unwrap();
        assert!(e.contains("tiles"), "{e}");
        let e = Mbtiles::open(&d.path().join("none")).err().unwrap();
        assert!(e.contains("no such file"), "{e}");
    }
}
