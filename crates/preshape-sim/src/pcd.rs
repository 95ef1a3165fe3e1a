//! Saving and loading scans as PCD files (the Point Cloud Library's format, v0.7, binary), with
//! the sensor pose in the standard VIEWPOINT field. Shell code: files, not pipeline stages.

use crate::RangeScan;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::io::{BufRead, Write};

/// Writes x, y, z (float32) and label (uint32), organized, with the sensor pose as VIEWPOINT.
pub fn write(scan: &RangeScan, out: &mut impl Write) -> std::io::Result<()> {
    let t = scan.sensor_pose.translation.vector;
    let q = scan.sensor_pose.rotation.quaternion();
    write!(
        out,
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH {}\nHEIGHT {}\nVIEWPOINT {} {} {} {} {} {} {}\nPOINTS {}\nDATA binary\n",
        scan.width, scan.height, t.x, t.y, t.z, q.w, q.i, q.j, q.k, scan.points.len()
    )?;
    let mut buf = Vec::with_capacity(scan.points.len() * 16);
    for (p, l) in scan.points.iter().zip(&scan.labels) {
        for c in p {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        buf.extend_from_slice(&l.to_le_bytes());
    }
    out.write_all(&buf)
}

/// What `read` returns: organized points, labels and the sensor pose.
#[derive(Debug, Clone)]
pub struct PcdScan {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// x, y, z in the sensor frame, m; NaN where there is no return.
    pub points: Vec<[f32; 3]>,
    /// The `label` field.
    pub labels: Vec<u32>,
    /// From the VIEWPOINT field.
    pub sensor_pose: Isometry3<f64>,
}

/// Reads a file written by [`write`] (binary x y z label, VIEWPOINT).
pub fn read(input: &mut impl BufRead) -> Result<PcdScan, crate::SimError> {
    let (mut w, mut h, mut pose) = (0usize, 0usize, Isometry3::identity());
    loop {
        let mut line = String::new();
        if input
            .read_line(&mut line)
            .map_err(|e| crate::SimError::File(e.to_string()))?
            == 0
        {
            return Err(crate::SimError::File("PCD header ends before DATA".into()));
        }
        let mut it = line.split_whitespace();
        match it.next() {
            Some("FIELDS")
                if line.split_whitespace().skip(1).collect::<Vec<_>>()
                    != ["x", "y", "z", "label"] =>
            {
                return Err(crate::SimError::File(format!(
                    "PCD fields must be x y z label, not: {}",
                    line.trim()
                )));
            }
            Some("WIDTH") => {
                w = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| crate::SimError::File("bad WIDTH".into()))?
            }
            Some("HEIGHT") => {
                h = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| crate::SimError::File("bad HEIGHT".into()))?
            }
            Some("VIEWPOINT") => pose = viewpoint(it, &line)?,
            Some("DATA") => {
                if it.next() != Some("binary") {
                    return Err(crate::SimError::File(
                        "only DATA binary is supported".into(),
                    ));
                }
                break;
            }
            _ => {}
        }
    }
    let n = w
        .checked_mul(h)
        .filter(|n| *n <= 64 << 20)
        .ok_or_else(|| crate::SimError::File("WIDTH × HEIGHT too large".into()))?;
    let (points, labels) = binary_data(input, n)?;
    Ok(PcdScan {
        width: w,
        height: h,
        points,
        labels,
        sensor_pose: pose,
    })
}

/// The sensor pose of a `VIEWPOINT tx ty tz qw qx qy qz` line: any non-zero quaternion is
/// normalised; a zero one is no rotation at all.
fn viewpoint<'a>(
    values: impl Iterator<Item = &'a str>,
    line: &str,
) -> Result<Isometry3<f64>, crate::SimError> {
    let v: Vec<f64> = values.filter_map(|s| s.parse().ok()).collect();
    if v.len() != 7 || v.iter().any(|c| !c.is_finite()) {
        return Err(crate::SimError::File(
            "VIEWPOINT needs 7 finite numbers".into(),
        ));
    }
    let q = Quaternion::new(v[3], v[4], v[5], v[6]);
    if q.norm() < 1e-6 {
        return Err(crate::SimError::File(format!(
            "VIEWPOINT rotation (w x y z) is zero: {}",
            line.trim()
        )));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// `n` points of binary data: x, y, z as little-endian f32 and the label as u32.
#[allow(clippy::type_complexity)]
fn binary_data(
    input: &mut impl BufRead,
    n: usize,
) -> Result<(Vec<[f32; 3]>, Vec<u32>), crate::SimError> {
    let mut buf = vec![0u8; n * 16];
    input
        .read_exact(&mut buf)
        .map_err(|e| crate::SimError::File(format!("PCD data truncated: {e}")))?;
    let f = |i: usize| f32::from_le_bytes(buf[i..i + 4].try_into().expect("4 bytes"));
    let points = (0..n)
        .map(|k| [f(16 * k), f(16 * k + 4), f(16 * k + 8)])
        .collect();
    let labels = (0..n)
        .map(|k| u32::from_le_bytes(buf[16 * k + 12..16 * k + 16].try_into().expect("4 bytes")))
        .collect();
    Ok((points, labels))
}
