//! Depth images as many camera drivers publish them by default (sensor_msgs/Image, `16UC1` in
//! millimetres or `32FC1` in metres, with its sensor_msgs/CameraInfo) turned into the organized
//! PointCloud2 the rest of the node reads, as depth_image_proc's `point_cloud_xyz` does: pixel
//! (u, v) at depth z goes to ((u − cx) z / fx, (v − cy) z / fy, z) in the image's optical frame,
//! with the rectified projection matrix P (K where P is unset). Pixels with no depth (0, NaN,
//! ±∞) become NaN points. Every layout is checked before a byte is read; a refusal says why.

use crate::wire::msgs::sensor_msgs::msg::{CameraInfo, Image, PointCloud2};

/// Why a depth image was not turned into a cloud.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DepthError {
    /// No camera info has come yet on the image's sibling topic.
    #[error("no sensor_msgs/CameraInfo yet on {topic}")]
    NoCameraInfo {
        /// The camera info topic.
        topic: String,
    },
    /// An encoding that is not a depth image's.
    #[error("depth encoding {0:?} is not one of 16UC1, mono16 (mm) or 32FC1 (m)")]
    Encoding(String),
    /// Camera info and image of different sizes: not this image's calibration.
    #[error("camera info is {info_w} × {info_h} but the image {image_w} × {image_h}")]
    Size {
        /// The camera info's width, pixels.
        info_w: u32,
        /// Its height.
        info_h: u32,
        /// The image's width.
        image_w: u32,
        /// Its height.
        image_h: u32,
    },
    /// Focal lengths that are zero, negative or not finite.
    #[error("camera info focal lengths fx = {fx}, fy = {fy}: both must be finite and positive")]
    Focal {
        /// fx, pixels.
        fx: f64,
        /// fy, pixels.
        fy: f64,
    },
    /// A principal point that is not finite.
    #[error("camera info principal point ({cx}, {cy}) is not finite")]
    Centre {
        /// cx, pixels.
        cx: f64,
        /// cy, pixels.
        cy: f64,
    },
    /// Binning or a region of interest, which this conversion does not undo.
    #[error("camera info binning {x} × {y} or a region of interest: not supported")]
    Binning {
        /// binning_x.
        x: u32,
        /// binning_y.
        y: u32,
    },
    /// Rows shorter than their pixels.
    #[error("image step {step} is less than its {width} pixels × {bytes} bytes")]
    Step {
        /// The image's row length, bytes.
        step: u32,
        /// Its width, pixels.
        width: u32,
        /// Bytes per pixel of its encoding.
        bytes: u32,
    },
    /// Data shorter than its rows.
    #[error("image data holds {len} bytes, not the {need} its {height} rows of {step} need")]
    Data {
        /// Bytes present.
        len: usize,
        /// Bytes its layout needs.
        need: u64,
        /// Rows.
        height: u32,
        /// Row length, bytes.
        step: u32,
    },
    /// More pixels than the node takes points.
    #[error("image of {pixels} pixels: more than max_points = {max}")]
    TooLarge {
        /// width × height.
        pixels: u64,
        /// The node's `max_points`.
        max: u64,
    },
}

/// A pixel's raw bytes (the first 2 or 4 used) and whether they are big-endian → its depth, m
/// (NaN: no return).
type Depth = fn([u8; 4], bool) -> f32;

/// Pinhole intrinsics of the rectified image: fx, fy, cx, cy in pixels.
fn intrinsics(info: &CameraInfo) -> Result<[f64; 4], DepthError> {
    // P is what rectified depth images (`image_rect_raw`) are projected with; some drivers
    // leave it zero and fill only K.
    let p = &info.p;
    let [fx, fy, cx, cy] = if p[0] != 0.0 || p[5] != 0.0 {
        [p[0], p[5], p[2], p[6]]
    } else {
        [info.k[0], info.k[4], info.k[2], info.k[5]]
    };
    if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
        return Err(DepthError::Focal { fx, fy });
    }
    if !(cx.is_finite() && cy.is_finite()) {
        return Err(DepthError::Centre { cx, cy });
    }
    Ok([fx, fy, cx, cy])
}

/// The organized cloud of `image` through `info`, in the image's frame and stamp, at most
/// `max_points` pixels. The camera info must be the image's (same size; the node pairs them by
/// stamp, and takes the latest when the driver stamps it apart).
pub fn cloud(image: &Image, info: &CameraInfo, max_points: u64) -> Result<PointCloud2, DepthError> {
    let (w, h) = (image.width, image.height);
    check_info(image, info)?;
    let [fx, fy, cx, cy] = intrinsics(info)?;
    let (bytes, metres) = depth_of(&image.encoding)?;
    check_layout(image, bytes, max_points)?;
    let be = image.is_bigendian != 0;
    let (wu, hu, step, b) = (w as usize, h as usize, image.step as usize, bytes as usize);
    let mut points = Vec::with_capacity(wu * hu);
    for v in 0..hu {
        let row = &image.data[v * step..v * step + wu * b];
        for u in 0..wu {
            let mut raw = [0u8; 4];
            raw[..b].copy_from_slice(&row[u * b..u * b + b]);
            let z = f64::from(metres(raw, be));
            points.push([
                ((u as f64 - cx) * z / fx) as f32,
                ((v as f64 - cy) * z / fy) as f32,
                z as f32,
            ]);
        }
    }
    let labels = vec![0u32; points.len()];
    Ok(crate::wire::pointcloud::build(
        image.header.clone(),
        wu,
        hu,
        &points,
        &labels,
    ))
}

/// A camera info that describes the image: the same size, no binning, no region of interest.
fn check_info(image: &Image, info: &CameraInfo) -> Result<(), DepthError> {
    let (w, h) = (image.width, image.height);
    if (info.width, info.height) != (w, h) {
        return Err(DepthError::Size {
            info_w: info.width,
            info_h: info.height,
            image_w: w,
            image_h: h,
        });
    }
    let binned = |b: u32| b > 1;
    let roi = &info.roi;
    let roi_set = roi.width != 0 && (roi.width, roi.height) != (w, h);
    if binned(info.binning_x) || binned(info.binning_y) || roi_set {
        return Err(DepthError::Binning {
            x: info.binning_x,
            y: info.binning_y,
        });
    }
    Ok(())
}

/// The encoding's bytes per pixel and its depth in metres (NaN for no return).
fn depth_of(encoding: &str) -> Result<(u32, Depth), DepthError> {
    let (bytes, metres): (u32, Depth) = match encoding {
        "16UC1" | "mono16" => (2, |b, be| {
            let mm = if be {
                u16::from_be_bytes([b[0], b[1]])
            } else {
                u16::from_le_bytes([b[0], b[1]])
            };
            // 0: no return.
            if mm == 0 {
                f32::NAN
            } else {
                f32::from(mm) * 1e-3
            }
        }),
        "32FC1" => (4, |b, be| {
            let z = if be {
                f32::from_be_bytes(b)
            } else {
                f32::from_le_bytes(b)
            };
            if z.is_finite() && z > 0.0 {
                z
            } else {
                f32::NAN
            }
        }),
        other => return Err(DepthError::Encoding(other.into())),
    };
    Ok((bytes, metres))
}

/// At most `max_points` pixels, rows at least as long as the width, and data for every row.
fn check_layout(image: &Image, bytes: u32, max_points: u64) -> Result<(), DepthError> {
    let (w, h) = (image.width, image.height);
    let pixels = u64::from(w) * u64::from(h);
    if pixels > max_points {
        return Err(DepthError::TooLarge {
            pixels,
            max: max_points,
        });
    }
    if u64::from(image.step) < u64::from(w) * u64::from(bytes) {
        return Err(DepthError::Step {
            step: image.step,
            width: w,
            bytes,
        });
    }
    let need = u64::from(image.step) * u64::from(h);
    if (image.data.len() as u64) < need {
        return Err(DepthError::Data {
            len: image.data.len(),
            need,
            height: h,
            step: image.step,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::builtin_interfaces::msg::Time;
    use crate::wire::msgs::std_msgs::msg::Header;

    fn info(w: u32, h: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> CameraInfo {
        CameraInfo {
            header: Header {
                stamp: Time { sec: 1, nanosec: 0 },
                frame_id: "cam_depth_optical_frame".into(),
            },
            width: w,
            height: h,
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            ..Default::default()
        }
    }

    fn image16(w: u32, h: u32, mm: &[u16]) -> Image {
        Image {
            header: Header {
                stamp: Time { sec: 1, nanosec: 0 },
                frame_id: "cam_depth_optical_frame".into(),
            },
            width: w,
            height: h,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: 2 * w,
            data: mm.iter().flat_map(|d| d.to_le_bytes()).collect(),
        }
    }

    fn xyz(c: &PointCloud2, i: usize) -> [f32; 3] {
        let at = |k: usize| {
            let o = i * 16 + 4 * k;
            f32::from_le_bytes(c.data[o..o + 4].try_into().unwrap())
        };
        [at(0), at(1), at(2)]
    }

    #[test]
    fn pixels_back_project_through_the_pinhole() {
        // 3 × 2 image, fx 500, fy 400, principal point (1, 0.5): pixel (u, v) at z goes to
        // ((u − 1) z / 500, (v − 0.5) z / 400, z), worked out by hand below.
        let img = image16(3, 2, &[1000, 0, 2000, 500, 1500, 250]);
        let c = cloud(&img, &info(3, 2, 500.0, 400.0, 1.0, 0.5), 100).unwrap();
        assert_eq!((c.width, c.height), (3, 2));
        assert_eq!(c.header.frame_id, "cam_depth_optical_frame");
        let close = |a: [f32; 3], b: [f64; 3]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| (f64::from(*x) - y).abs() < 1e-6)
        };
        assert!(close(xyz(&c, 0), [-0.002, -0.00125, 1.0]));
        assert!(xyz(&c, 1).iter().all(|v| v.is_nan()), "0 mm is no return");
        assert!(close(xyz(&c, 2), [0.004, -0.0025, 2.0]));
        assert!(close(xyz(&c, 3), [-0.001, 0.000625, 0.5]));
        assert!(close(xyz(&c, 4), [0.0, 0.001875, 1.5]));
        assert!(close(xyz(&c, 5), [0.0005, 0.0003125, 0.25]));
        assert!(!c.is_dense);
        // 32FC1 metres, big-endian, with a padded step: the same points.
        let mut f = img.clone();
        f.encoding = "32FC1".into();
        f.is_bigendian = 1;
        f.step = 16;
        f.data = [1.0f32, f32::NAN, 2.0, 0.5, 1.5, 0.25]
            .chunks(3)
            .flat_map(|row| {
                let mut r: Vec<u8> = row.iter().flat_map(|z| z.to_be_bytes()).collect();
                r.resize(16, 0xff);
                r
            })
            .collect();
        let g = cloud(&f, &info(3, 2, 500.0, 400.0, 1.0, 0.5), 100).unwrap();
        for i in [0, 2, 3, 4, 5] {
            let (a, b) = (xyz(&g, i), xyz(&c, i));
            assert!(
                a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6),
                "{a:?} {b:?}"
            );
        }
        assert!(xyz(&g, 1)[2].is_nan());
    }

    #[test]
    fn bad_intrinsics_and_layouts_are_refused_with_the_reason() {
        let img = image16(3, 2, &[1000; 6]);
        let ok = info(3, 2, 500.0, 400.0, 1.0, 0.5);
        let why = |i: &Image, c: &CameraInfo| cloud(i, c, 100).unwrap_err().to_string();
        assert!(
            why(&img, &info(4, 2, 500.0, 400.0, 1.0, 0.5)).contains("4 × 2 but the image 3 × 2")
        );
        assert!(why(&img, &info(3, 2, 0.0, 400.0, 1.0, 0.5)).contains("fx = 0"));
        assert!(why(&img, &info(3, 2, 500.0, f64::NAN, 1.0, 0.5)).contains("fy = NaN"));
        let mut rgb = img.clone();
        rgb.encoding = "rgb8".into();
        assert!(why(&rgb, &ok).contains("\"rgb8\" is not one of"));
        let mut short = img.clone();
        short.data.truncate(10);
        assert!(why(&short, &ok).contains("holds 10 bytes, not the 12"));
        let mut narrow = img.clone();
        narrow.step = 4;
        assert!(why(&narrow, &ok).contains("step 4 is less than its 3 pixels × 2 bytes"));
        let mut binned = ok.clone();
        binned.binning_x = 2;
        assert!(why(&img, &binned).contains("binning 2 × 0"));
        assert!(cloud(&img, &ok, 5)
            .unwrap_err()
            .to_string()
            .contains("max_points = 5"));
        // P unset: K is used.
        let mut k_only = ok.clone();
        k_only.p = [0.0; 12];
        assert_eq!(
            cloud(&img, &k_only, 100).unwrap().data,
            cloud(&img, &ok, 100).unwrap().data
        );
    }
}
