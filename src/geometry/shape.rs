//! Landmark shapes and the similarity transform ("pose") between frames.

use nalgebra::{DVector, Point2};

/// Number of landmarks in the iBUG / 300-W convention used throughout.
pub const N_LANDMARKS: usize = 68;

/// A set of landmarks in pixel coordinates (origin top-left, y down).
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// The points, in order.
    pub points: Vec<Point2<f64>>,
}

impl Shape {
    /// A shape from `(x, y)` pairs.
    pub fn from_xy(xy: &[(f64, f64)]) -> Self {
        Shape {
            points: xy.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
        }
    }

    /// A shape from an interleaved vector `x1, y1, x2, y2, …` (the layout the PCA uses).
    pub(crate) fn from_vector(v: &DVector<f64>) -> Self {
        assert!(
            v.len().is_multiple_of(2),
            "shape vector length must be even"
        );
        Shape {
            points: v
                .as_slice()
                .chunks_exact(2)
                .map(|p| Point2::new(p[0], p[1]))
                .collect(),
        }
    }

    /// The interleaved vector `x1, y1, x2, y2, …`.
    pub(crate) fn to_vector(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.points.len() * 2,
            self.points.iter().flat_map(|p| [p.x, p.y]),
        )
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Mean of the points.
    pub fn centroid(&self) -> Point2<f64> {
        let n = self.points.len().max(1) as f64;
        let (sx, sy) = self
            .points
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.x, b + p.y));
        Point2::new(sx / n, sy / n)
    }

    /// Axis-aligned bounding box `(min_x, min_y, max_x, max_y)`.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        self.points.iter().fold(
            (
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ),
            |(a, b, c, d), p| (a.min(p.x), b.min(p.y), c.max(p.x), d.max(p.y)),
        )
    }

    /// This shape with `pose` applied to every point.
    pub fn transformed(&self, pose: &Pose) -> Shape {
        Shape {
            points: self.points.iter().map(|p| pose.apply(p)).collect(),
        }
    }

    /// Mean Euclidean distance between corresponding points, in pixels.
    pub fn mean_distance(&self, other: &Shape) -> f64 {
        let n = self.points.len().min(other.points.len());
        if n == 0 {
            return 0.0;
        }
        self.points
            .iter()
            .zip(&other.points)
            .map(|(a, b)| (a - b).norm())
            .sum::<f64>()
            / n as f64
    }
}

/// A similarity transform `p ↦ s·R(θ)·p + t`: the head pose that Procrustes removes.
///
/// It maps the model's reference frame (the aligned mean shape) to image pixels, so a frame is
/// fully described by `(pose, c)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Scale factor (reference units to pixels).
    pub scale: f64,
    /// Rotation in radians, counter-clockwise in the image's (y-down) axes.
    pub rotation_rad: f64,
    /// Translation in pixels.
    pub tx_px: f64,
    /// Vertical translation, pixels.
    pub ty_px: f64,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    /// The pose that changes nothing.
    pub const IDENTITY: Pose = Pose {
        scale: 1.0,
        rotation_rad: 0.0,
        tx_px: 0.0,
        ty_px: 0.0,
    };

    /// Names of the four pose columns, in CSV order.
    pub(crate) const COLUMNS: [&'static str; 4] = ["scale", "rotation_rad", "tx_px", "ty_px"];

    /// The transform from its parameters `(a, b) = s·(cos θ, sin θ)` and translation.
    pub(crate) fn from_ab(a: f64, b: f64, tx_px: f64, ty_px: f64) -> Self {
        Pose {
            scale: (a * a + b * b).sqrt(),
            rotation_rad: b.atan2(a),
            tx_px,
            ty_px,
        }
    }

    /// `(a, b) = s·(cos θ, sin θ)`.
    pub(crate) fn ab(&self) -> (f64, f64) {
        (
            self.scale * self.rotation_rad.cos(),
            self.scale * self.rotation_rad.sin(),
        )
    }

    /// The point `p` moved by the pose.
    pub fn apply(&self, p: &Point2<f64>) -> Point2<f64> {
        let (a, b) = self.ab();
        Point2::new(
            a * p.x - b * p.y + self.tx_px,
            b * p.x + a * p.y + self.ty_px,
        )
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose {
        let s = 1.0 / self.scale;
        let th = -self.rotation_rad;
        let (c, sn) = (th.cos() * s, th.sin() * s);
        let tx = -(c * self.tx_px - sn * self.ty_px);
        let ty = -(sn * self.tx_px + c * self.ty_px);
        Pose {
            scale: s,
            rotation_rad: th,
            tx_px: tx,
            ty_px: ty,
        }
    }

    /// `self ∘ other`: apply `other` first, then `self`.
    #[cfg(test)]
    pub(crate) fn compose(&self, other: &Pose) -> Pose {
        let t = self.apply(&Point2::new(other.tx_px, other.ty_px));
        Pose {
            scale: self.scale * other.scale,
            rotation_rad: self.rotation_rad + other.rotation_rad,
            tx_px: t.x,
            ty_px: t.y,
        }
    }

    /// `[scale, rotation_rad, tx_px, ty_px]`.
    pub fn to_array(&self) -> [f64; 4] {
        [self.scale, self.rotation_rad, self.tx_px, self.ty_px]
    }

    pub(crate) fn from_array(a: [f64; 4]) -> Self {
        Pose {
            scale: a[0],
            rotation_rad: a[1],
            tx_px: a[2],
            ty_px: a[3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_inverse_undoes_pose() {
        let pose = Pose {
            scale: 1.7,
            rotation_rad: 0.3,
            tx_px: 12.0,
            ty_px: -4.0,
        };
        let p = Point2::new(3.0, 5.0);
        let q = pose.inverse().apply(&pose.apply(&p));
        assert!((p - q).norm() < 1e-12);
    }

    #[test]
    fn compose_applies_right_operand_first() {
        let a = Pose {
            scale: 2.0,
            rotation_rad: 0.5,
            tx_px: 1.0,
            ty_px: 2.0,
        };
        let b = Pose {
            scale: 0.5,
            rotation_rad: -0.2,
            tx_px: -3.0,
            ty_px: 4.0,
        };
        let p = Point2::new(1.5, -2.5);
        let direct = a.apply(&b.apply(&p));
        let composed = a.compose(&b).apply(&p);
        assert!((direct - composed).norm() < 1e-12);
    }

    #[test]
    fn vector_round_trip_keeps_points() {
        let s = Shape::from_xy(&[(1.0, 2.0), (3.0, 4.0)]);
        assert_eq!(Shape::from_vector(&s.to_vector()), s);
    }
}
