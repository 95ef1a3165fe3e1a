//! sensor_msgs/PointCloud2 as data: building one from a scan, and reading x, y, z (and an
//! optional `label`) out of any PointCloud2 with every layout error caught and named.
//!
//! The types are the generated sensor_msgs ones (see [`crate::wire::msgs`]).

pub use crate::wire::msgs::sensor_msgs::msg::{PointCloud2, PointField};
pub use crate::wire::msgs::std_msgs::msg::Header;

/// Points read from a cloud: row-major, NaN where there is no return.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudPoints {
    /// Points per row (the point count for an unorganized cloud).
    pub width: usize,
    /// Rows (1 for an unorganized cloud).
    pub height: usize,
    /// x, y, z in the cloud's frame, m; NaN where there is no return.
    pub points: Vec<[f32; 3]>,
    /// The `label` field, when the cloud has one.
    pub labels: Option<Vec<u32>>,
    /// Points with a non-finite coordinate (kept as NaN).
    pub non_finite: usize,
}

/// Why a PointCloud2 cannot be read as points; each says which field or size.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    /// A field (x, y or z) is missing.
    #[error("field {0} is missing")]
    MissingField(&'static str),
    /// x, y or z of a type other than float32/float64 with count 1.
    #[error("field {name} has datatype {datatype} (count {count}); x, y and z must be float32 or float64 with count 1")]
    BadFieldType {
        /// The field.
        name: String,
        /// Its PointField datatype.
        datatype: u8,
        /// Its count.
        count: u32,
    },
    /// Big-endian data.
    #[error("big-endian clouds are not supported")]
    BigEndian,
    /// A field that runs past the point's end.
    #[error("field {name} at offset {offset} runs past point_step {point_step}")]
    FieldOutsidePoint {
        /// The field.
        name: String,
        /// Its offset, bytes.
        offset: u32,
        /// The point's size, bytes.
        point_step: u32,
    },
    /// A row shorter than its points.
    #[error("row_step {row_step} is less than width {width} × point_step {point_step}")]
    RowStep {
        /// The row's size, bytes.
        row_step: u32,
        /// Points per row.
        width: u32,
        /// The point's size, bytes.
        point_step: u32,
    },
    /// A width × height that overflows.
    #[error("width × height = {width} × {height} overflows")]
    Overflow {
        /// The cloud's width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// Data shorter than height × row_step.
    #[error("data holds {len} bytes, height {height} × row_step {row_step} needs {need}")]
    DataLength {
        /// Bytes of data.
        len: usize,
        /// Rows.
        height: u32,
        /// The row's size, bytes.
        row_step: u32,
        /// Bytes needed.
        need: u64,
    },
    /// More points than `max_points`.
    #[error("{points} points exceed max_points = {max}")]
    TooManyPoints {
        /// The cloud's points.
        points: u64,
        /// `max_points`.
        max: u64,
    },
}

fn field_size(datatype: u8) -> Option<u32> {
    Some(match datatype {
        PointField::INT8 | PointField::UINT8 => 1,
        PointField::INT16 | PointField::UINT16 => 2,
        PointField::INT32 | PointField::UINT32 | PointField::FLOAT32 => 4,
        PointField::FLOAT64 => 8,
        _ => return None,
    })
}

/// A cloud of x, y, z float32 and a uint32 `label` per point.
pub fn build(
    header: Header,
    width: usize,
    height: usize,
    points: &[[f32; 3]],
    labels: &[u32],
) -> PointCloud2 {
    assert_eq!(
        points.len(),
        width * height,
        "points must fill width × height"
    );
    assert_eq!(labels.len(), points.len());
    let mut data = Vec::with_capacity(points.len() * 16);
    for (p, l) in points.iter().zip(labels) {
        for c in p {
            data.extend_from_slice(&c.to_le_bytes());
        }
        data.extend_from_slice(&l.to_le_bytes());
    }
    let field = |name: &str, offset, datatype| PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    };
    PointCloud2 {
        header,
        height: height as u32,
        width: width as u32,
        fields: vec![
            field("x", 0, PointField::FLOAT32),
            field("y", 4, PointField::FLOAT32),
            field("z", 8, PointField::FLOAT32),
            field("label", 12, PointField::UINT32),
        ],
        is_bigendian: false,
        point_step: 16,
        row_step: 16 * width as u32,
        data,
        is_dense: points.iter().all(|p| p.iter().all(|c| c.is_finite())),
    }
}

/// The offsets and types of x, y, z and of a 32-bit `label`, once every layout check passed.
pub struct Layout {
    xyz: [(u32, u8); 3],
    label: Option<u32>,
}

/// Checks a cloud's layout without reading its points.
pub fn validate(c: &PointCloud2, max_points: u64) -> Result<Layout, CloudError> {
    if c.is_bigendian {
        return Err(CloudError::BigEndian);
    }
    let n = (c.width as u64)
        .checked_mul(c.height as u64)
        .filter(|n| *n <= usize::MAX as u64 / 64)
        .ok_or(CloudError::Overflow {
            width: c.width,
            height: c.height,
        })?;
    if n > max_points {
        return Err(CloudError::TooManyPoints {
            points: n,
            max: max_points,
        });
    }
    let find = |name: &'static str| {
        c.fields
            .iter()
            .find(|f| f.name == name)
            .ok_or(CloudError::MissingField(name))
    };
    let coord = |name: &'static str| -> Result<(u32, u8), CloudError> {
        let f = find(name)?;
        if !(f.datatype == PointField::FLOAT32 || f.datatype == PointField::FLOAT64) || f.count != 1
        {
            return Err(CloudError::BadFieldType {
                name: f.name.clone(),
                datatype: f.datatype,
                count: f.count,
            });
        }
        Ok((f.offset, f.datatype))
    };
    let xyz = [coord("x")?, coord("y")?, coord("z")?];
    let label = c.fields.iter().find(|f| {
        f.name == "label"
            && (f.datatype == PointField::UINT32 || f.datatype == PointField::INT32)
            && f.count == 1
    });
    for f in &c.fields {
        let size = field_size(f.datatype).unwrap_or(1) as u64 * f.count.max(1) as u64;
        if f.offset as u64 + size > c.point_step as u64 {
            return Err(CloudError::FieldOutsidePoint {
                name: f.name.clone(),
                offset: f.offset,
                point_step: c.point_step,
            });
        }
    }
    if (c.row_step as u64) < c.width as u64 * c.point_step as u64 {
        return Err(CloudError::RowStep {
            row_step: c.row_step,
            width: c.width,
            point_step: c.point_step,
        });
    }
    let need = c.height as u64 * c.row_step as u64;
    if (c.data.len() as u64) < need {
        return Err(CloudError::DataLength {
            len: c.data.len(),
            height: c.height,
            row_step: c.row_step,
            need,
        });
    }
    Ok(Layout {
        xyz,
        label: label.map(|f| f.offset),
    })
}

/// Reads x, y, z (and `label` when present as a 32-bit integer field) with every layout check.
pub fn read(c: &PointCloud2, max_points: u64) -> Result<CloudPoints, CloudError> {
    let Layout { xyz, label } = validate(c, max_points)?;
    let (w, h) = (c.width as usize, c.height as usize);
    let mut points = Vec::with_capacity(w * h);
    let mut labels = label.map(|_| Vec::with_capacity(w * h));
    let mut non_finite = 0;
    for row in 0..h {
        for col in 0..w {
            let base = row * c.row_step as usize + col * c.point_step as usize;
            let get = |(off, dt): (u32, u8)| -> f32 {
                let i = base + off as usize;
                if dt == PointField::FLOAT32 {
                    f32::from_le_bytes(c.data[i..i + 4].try_into().expect("4 bytes"))
                } else {
                    f64::from_le_bytes(c.data[i..i + 8].try_into().expect("8 bytes")) as f32
                }
            };
            let mut p = xyz.map(get);
            if !p.iter().all(|v| v.is_finite()) {
                non_finite += 1;
                p = [f32::NAN; 3];
            }
            points.push(p);
            if let (Some(ls), Some(off)) = (labels.as_mut(), label) {
                let i = base + off as usize;
                ls.push(u32::from_le_bytes(
                    c.data[i..i + 4].try_into().expect("4 bytes"),
                ));
            }
        }
    }
    Ok(CloudPoints {
        width: w,
        height: h,
        points,
        labels,
        non_finite,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> PointCloud2 {
        let pts = [
            [0.0, 0.1, 0.3],
            [f32::NAN, 0.0, 0.0],
            [0.2, 0.3, 0.4],
            [0.5, 0.6, f32::INFINITY],
        ];
        build(Header::default(), 2, 2, &pts, &[1, 0, 2, 3])
    }

    #[test]
    fn round_trip_and_layout() {
        let c = cloud();
        assert_eq!((c.point_step, c.row_step, c.data.len()), (16, 32, 64));
        let r = read(&c, 100).unwrap();
        assert_eq!(r.points[2], [0.2, 0.3, 0.4]);
        assert!(r.points[1][0].is_nan() && r.points[3][2].is_nan());
        assert_eq!(r.non_finite, 2);
        assert_eq!(r.labels.unwrap(), vec![1, 0, 2, 3]);
    }

    #[test]
    fn every_malformed_layout_is_named() {
        let mut c = cloud();
        c.fields.retain(|f| f.name != "y");
        assert_eq!(read(&c, 100).unwrap_err(), CloudError::MissingField("y"));
        let mut c = cloud();
        c.fields[2].datatype = PointField::UINT16;
        assert!(matches!(
            read(&c, 100).unwrap_err(),
            CloudError::BadFieldType { .. }
        ));
        let mut c = cloud();
        c.is_bigendian = true;
        assert_eq!(read(&c, 100).unwrap_err(), CloudError::BigEndian);
        let mut c = cloud();
        c.point_step = 10;
        assert!(matches!(
            read(&c, 100).unwrap_err(),
            CloudError::FieldOutsidePoint { .. }
        ));
        let mut c = cloud();
        c.row_step = 16;
        assert!(matches!(
            read(&c, 100).unwrap_err(),
            CloudError::RowStep { .. }
        ));
        let mut c = cloud();
        c.data.truncate(60);
        assert!(matches!(
            read(&c, 100).unwrap_err(),
            CloudError::DataLength { .. }
        ));
        let mut c = cloud();
        c.width = u32::MAX;
        c.height = u32::MAX;
        assert!(matches!(
            read(&c, u64::MAX).unwrap_err(),
            CloudError::Overflow { .. }
        ));
        assert!(matches!(
            read(&cloud(), 3).unwrap_err(),
            CloudError::TooManyPoints { points: 4, max: 3 }
        ));
    }
}
