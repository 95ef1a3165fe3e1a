//! Which objects to plan and how they are told apart: the `objects.*` parameters.

use crate::param::ParamError;
use serde::{Deserialize, Serialize};

/// Which objects the planner plans (the node's `objects.selection`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// Every object; the grasps of all of them ranked together by quality.
    All,
    /// The object with the most measured points.
    Largest,
    /// The object whose centroid is nearest `objects.point`.
    Nearest,
}

/// How the points above the support become objects, and which are planned (`objects.*`), SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectParams {
    /// Which objects to plan.
    pub selection: Selection,
    /// The point `nearest` measures from, planning frame, m.
    pub point: [f64; 3],
    /// Objects further apart than this are always told apart, m; points closer than a
    /// 2√3-th of it are always one object.
    pub separation: f64,
    /// Points less than this above the support belong to it, not to an object, m.
    pub min_height: f64,
    /// Give a box-like object the sides no view saw (`hidden.rs`): one camera can then grasp a
    /// box. A grasp on them rests on the box hypothesis, not on measurement; the seen-space
    /// check still keeps the hand out of space hidden by anything but the box's own faces.
    pub hidden_faces: bool,
    /// Two sides facing away from each other with nothing measured between them, at most this
    /// far apart, are one object whose top no view saw (`back_to_back.rs`), m; 0: never.
    pub max_hidden_width: f64,
    /// An object whose patches give no grasp is planned again on pieces of its measured
    /// surface (`pieces.rs`): graph quadrics over discs of this radius, m; 0: never.
    pub piece_radius: f64,
    /// A piece fits its points to this RMS, m (its largest residual to four times this).
    pub piece_max_rms: f64,
}

impl Default for ObjectParams {
    fn default() -> Self {
        ObjectParams {
            selection: Selection::All,
            point: [0.0; 3],
            separation: 0.030,
            min_height: 0.006,
            hidden_faces: true,
            max_hidden_width: 0.12,
            piece_radius: 0.02,
            piece_max_rms: 0.0005,
        }
    }
}

impl ObjectParams {
    /// Every parameter usable: finite, and the separation large enough that a 1 mm-sampled
    /// surface stays one object and small enough that the grid stays small.
    pub fn validate(&self) -> Result<(), ParamError> {
        let bad = |name, value, why| {
            Err(ParamError {
                section: "objects",
                name,
                value,
                why,
            })
        };
        if !(self.separation.is_finite() && (0.005..=1.0).contains(&self.separation)) {
            return bad("separation", self.separation, "must be 0.005 to 1 m");
        }
        if !(self.min_height.is_finite() && (0.0..=0.5).contains(&self.min_height)) {
            return bad("min_height", self.min_height, "must be 0 to 0.5 m");
        }
        if !(self.max_hidden_width.is_finite() && (0.0..=1.0).contains(&self.max_hidden_width)) {
            return bad(
                "max_hidden_width",
                self.max_hidden_width,
                "must be 0 to 1 m",
            );
        }
        if !(self.piece_radius.is_finite()
            && (self.piece_radius == 0.0 || (0.005..=0.05).contains(&self.piece_radius)))
        {
            return bad(
                "piece_radius",
                self.piece_radius,
                "must be 0 or 0.005 to 0.05 m",
            );
        }
        if !(self.piece_max_rms.is_finite() && (1e-5..=0.005).contains(&self.piece_max_rms)) {
            return bad(
                "piece_max_rms",
                self.piece_max_rms,
                "must be 1e-5 to 0.005 m",
            );
        }
        if let Some(v) = self.point.iter().find(|v| !v.is_finite()) {
            return bad("point", *v, "must be finite");
        }
        Ok(())
    }
}
