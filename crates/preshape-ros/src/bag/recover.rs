//! `preshape bag recover`, like `ros2 bag reindex`: a bag whose recorder was killed mid-run has
//! no summary, so seeking readers refuse it; rewriting every whole message into a new bag gives
//! it one.

use crate::bag::{BagError, BagReader, BagWriter};
use std::path::Path;

/// What recovery kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// Whole messages written to the new bag.
    pub messages: usize,
    /// Where reading stopped early (the damaged or truncated tail), if it did.
    pub stopped: Option<String>,
}

/// Rewrites `input`'s whole messages, in order, into a new bag at `output` with a summary.
/// `output` may not be `input` (creating it would truncate the bag being read).
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, BagError> {
    if same_file(input, output) {
        return Err(BagError::SameFile {
            path: output.display().to_string(),
        });
    }
    let reader = BagReader::open(input)?;
    let mut w = BagWriter::create(output)?;
    let mut kept = Recovered {
        messages: 0,
        stopped: None,
    };
    for m in reader.messages() {
        match m {
            Ok(m) => {
                w.write_raw(&m)?;
                kept.messages += 1;
            }
            Err(e) => {
                kept.stopped = Some(e.to_string());
                break;
            }
        }
    }
    w.finish()?;
    Ok(kept)
}

/// Whether two paths name the same file (device and inode), for paths that exist.
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}
