//! Reading a `"velocity"` face's table file: CSV rows `x, y, z, u, v, w` (m, m/s) with an optional
//! header line and `#` comments, on a tensor grid of the face's two in-plane coordinates (the
//! normal coordinate is dropped), as the core's [`VelocityTable`]. The path was made relative to
//! the scene file's directory when the scene was loaded ([`crate::resolve_table_paths`]); the
//! file is bounded in size before it is read, and every error names the key, the file and the
//! line.

use super::{err, keys};
use crate::{Invalid, Seg};
use fiberflow_core::grid::VelocityTable;

/// Largest table file accepted (bytes).
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// The table in `file` for a face of normal axis `axis`.
pub fn read(file: &str, axis: usize, path: &[Seg]) -> Result<VelocityTable, Invalid> {
    let at = keys(path, &["table"]);
    let meta = std::fs::metadata(file).map_err(|e| Invalid::new(at.clone(), format!("cannot read {file}: {e}")))?;
    if meta.len() > MAX_TABLE_BYTES {
        return err(at, format!("{file} is over {} MiB", MAX_TABLE_BYTES >> 20));
    }
    let bytes = std::fs::read(file).map_err(|e| Invalid::new(at.clone(), format!("cannot read {file}: {e}")))?;
    let Ok(text) = String::from_utf8(bytes) else {
        return err(at, format!("{file} is not UTF-8 text"));
    };
    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = cols.iter().map(|c| c.parse::<f64>()).collect();
        match nums {
            Ok(v) if v.len() == 6 && v.iter().all(|x| x.is_finite()) => rows.push([v[a1], v[a2], v[3], v[4], v[5]]),
            Err(_) if rows.is_empty() && cols.len() == 6 => {} // the header
            _ => {
                return err(
                    at,
                    format!(
                        "{file}:{}: expected 6 finite numbers x, y, z, u, v, w (got {line:?})",
                        n + 1
                    ),
                )
            }
        }
    }
    VelocityTable::from_rows(&rows).map_err(|e| Invalid::new(at, format!("{file}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_file_keeps_the_in_plane_coordinates_and_names_bad_lines() {
        let dir = std::env::temp_dir().join(format!("ff-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("inlet.csv");
        // A y face: in-plane coordinates (z, x).
        std::fs::write(
            &f,
            "x,y,z,u,v,w\n0,0,0,1,2,3\n1,0,0,1,2,3\n# comment\n0,0,1,4,5,6\n1,0,1,4,5,6\n",
        )
        .unwrap();
        let path = [Seg::Key("boundaries".into()), Seg::Key("y_min".into())];
        let t = read(f.to_str().unwrap(), 1, &path).unwrap();
        assert_eq!((t.s.clone(), t.t.clone()), (vec![0.0, 1.0], vec![0.0, 1.0]));
        // Half way in z: half way between the two rows of values.
        assert_eq!(t.at(0.5, 0.3), [2.5, 3.5, 4.5]);
        std::fs::write(&f, "0,0,0,1,2,3\n0,0,1,nan,2,3\n").unwrap();
        let e = read(f.to_str().unwrap(), 1, &path).unwrap_err();
        assert!(e.message.contains("inlet.csv:2:"), "{}", e.message);
        assert!(read(dir.join("missing.csv").to_str().unwrap(), 1, &path).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
