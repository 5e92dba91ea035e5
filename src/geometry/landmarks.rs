//! The iBUG 68-point landmark convention (0-based indices here; the iBUG docs count from 1).

use super::Shape;
use std::ops::Range;

pub(crate) const JAW: Range<usize> = 0..17;
pub(crate) const RIGHT_BROW: Range<usize> = 17..22;
pub(crate) const LEFT_BROW: Range<usize> = 22..27;
/// The nose bridge and base, 9 points.
pub const NOSE: Range<usize> = 27..36;
/// The right eye (the subject's right, on the image's left), 6 points.
pub const RIGHT_EYE: Range<usize> = 36..42;
/// The left eye, 6 points.
pub const LEFT_EYE: Range<usize> = 42..48;
/// Outer lip margin, 12 points clockwise from the left mouth corner (48) in the image.
pub const OUTER_LIP: Range<usize> = 48..60;
/// Inner lip margin, 8 points: corner 60, upper 61–63, corner 64, lower 65–67.
pub const INNER_LIP: Range<usize> = 60..68;
/// The 20 mouth landmarks (outer and inner lip margins).
pub(crate) const MOUTH: Range<usize> = 48..68;
/// Outer eye corners used to normalise fitting errors (iBUG points 37 and 46, 1-based).
pub(crate) const OUTER_EYE_CORNERS: (usize, usize) = (36, 45);

/// Pairs of inner-lip points facing each other across the mouth (upper, lower).
pub(crate) const INNER_LIP_PAIRS: [(usize, usize); 3] = [(61, 67), (62, 66), (63, 65)];

/// Inner-lip aperture in pixels: the mean gap between facing upper and lower inner-lip points,
/// measured along the mouth's own vertical axis (perpendicular to the corner-to-corner line),
/// clamped at zero. One implementation shared by the talker's tests, the synthesis evaluation
/// and the metrics.
pub fn inner_lip_aperture_px(shape: &Shape) -> f64 {
    inner_lip_gap_px(shape).max(0.0)
}

/// [`inner_lip_aperture_px`] of each shape, in pixels.
pub fn apertures_px(shapes: &[Shape]) -> Vec<f64> {
    shapes.iter().map(inner_lip_aperture_px).collect()
}

/// [`inner_lip_aperture_px`] before clamping: negative when the lower inner lip is drawn above
/// the upper one (lips pressed together, or a model's shape overshooting closure). Nearly
/// linear in the landmarks, which lets speech animation aim a frame at "closed" exactly.
/// 0 for a shape with fewer than 68 points.
pub(crate) fn inner_lip_gap_px(shape: &Shape) -> f64 {
    let p = &shape.points;
    if p.len() < 68 {
        return 0.0;
    }
    let axis = p[64] - p[60];
    let len = axis.norm();
    let (ux, uy) = if len > 1e-9 {
        (axis.x / len, axis.y / len)
    } else {
        (1.0, 0.0)
    };
    // Normal pointing "down" in the mouth frame.
    let (nx, ny) = (-uy, ux);
    let gaps: f64 = INNER_LIP_PAIRS
        .iter()
        .map(|&(u, l)| {
            let d = p[l] - p[u];
            d.x * nx + d.y * ny
        })
        .sum();
    gaps / INNER_LIP_PAIRS.len() as f64
}

/// Distance between the outer eye corners, the usual normaliser of landmark error.
pub(crate) fn interocular_px(shape: &Shape) -> f64 {
    let p = &shape.points;
    if p.len() < 68 {
        return 0.0;
    }
    (p[OUTER_EYE_CORNERS.1] - p[OUTER_EYE_CORNERS.0]).norm()
}
