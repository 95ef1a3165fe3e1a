//! Reading the files a user names (configurations, parameter files, meshes, point clouds) with a
//! bound: only regular files, and no larger than what such a file can sensibly be, so that
//! `/dev/zero`, a FIFO or a mistaken multi-gigabyte path is refused with the reason instead of
//! being read until memory runs out.

use std::io::Read;
use std::path::Path;

/// A configuration or parameter file: 1 MiB.
pub const MAX_TEXT_FILE: u64 = 1 << 20;
/// A mesh or point-cloud file: 256 MiB.
pub const MAX_DATA_FILE: u64 = 256 << 20;

/// A file that was not read, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {why}")]
pub struct ReadError {
    /// The file as given.
    pub path: String,
    /// What is wrong with it.
    pub why: String,
}

/// Checks that `path` is a regular file of at most `limit` bytes.
pub fn check(path: &Path, limit: u64) -> Result<(), ReadError> {
    let err = |why: String| ReadError {
        path: path.display().to_string(),
        why,
    };
    let meta = std::fs::metadata(path).map_err(|e| err(e.to_string()))?;
    if !meta.is_file() {
        return Err(err("not a regular file".into()));
    }
    if meta.len() > limit {
        return Err(err(format!(
            "{} bytes, over the {limit} bytes such a file may have",
            meta.len()
        )));
    }
    Ok(())
}

/// The file's bytes: a regular file of at most `limit` bytes (read no further than that, should
/// it grow meanwhile).
pub fn read(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    check(path, limit)?;
    let err = |why: String| ReadError {
        path: path.display().to_string(),
        why,
    };
    let f = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
    let mut bytes = Vec::new();
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| err(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(err(format!("over the {limit} bytes such a file may have")));
    }
    Ok(bytes)
}

/// A text file (UTF-8) of at most `limit` bytes.
pub fn read_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    String::from_utf8(read(path, limit)?).map_err(|_| ReadError {
        path: path.display().to_string(),
        why: "not UTF-8 text".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_devices_directories_and_large_files() {
        let zero = read(Path::new("/dev/zero"), MAX_TEXT_FILE).unwrap_err();
        assert_eq!(zero.why, "not a regular file");
        assert!(read(Path::new("/"), MAX_TEXT_FILE).is_err());
        let dir = std::env::temp_dir().join(format!("preshape-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("big.yaml");
        std::fs::write(&f, vec![b'a'; 2000]).unwrap();
        assert!(read_text(&f, 1000).unwrap_err().why.contains("2000 bytes"));
        assert_eq!(read_text(&f, 2000).unwrap().len(), 2000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
