//! Generalised Procrustes analysis: removes translation, rotation and scale from a set of
//! shapes, iterating the mean to convergence, and keeps the pose each shape had.

use super::{Pose, Shape};
use nalgebra::Point2;

/// The result of aligning a set of shapes.
#[derive(Clone, Debug)]
pub struct Procrustes {
    /// The aligned mean: centred on the origin, unit Frobenius norm.
    pub mean: Shape,
    /// Each input shape mapped into the mean's frame (`poses[i].inverse()` applied).
    pub aligned: Vec<Shape>,
    /// Per shape, the similarity mapping the reference frame to the image: `poses[i]` applied to
    /// `aligned[i]` gives the input shape back.
    pub poses: Vec<Pose>,
    /// Iterations used.
    pub iterations: usize,
}

/// The similarity `T` minimising `Σ |T(from_i) − to_i|²`.
pub(crate) fn similarity_fit(from: &Shape, to: &Shape) -> Pose {
    let cf = from.centroid();
    let ct = to.centroid();
    let (mut sa, mut sb, mut ss) = (0.0, 0.0, 0.0);
    for (f, t) in from.points.iter().zip(&to.points) {
        let (fx, fy) = (f.x - cf.x, f.y - cf.y);
        let (tx, ty) = (t.x - ct.x, t.y - ct.y);
        sa += fx * tx + fy * ty;
        sb += fx * ty - fy * tx;
        ss += fx * fx + fy * fy;
    }
    let (a, b) = if ss > 0.0 {
        (sa / ss, sb / ss)
    } else {
        (1.0, 0.0)
    };
    // t = ct − R·cf
    let tx = ct.x - (a * cf.x - b * cf.y);
    let ty = ct.y - (b * cf.x + a * cf.y);
    Pose::from_ab(a, b, tx, ty)
}

fn normalised(s: &Shape) -> Shape {
    let c = s.centroid();
    let pts: Vec<Point2<f64>> = s
        .points
        .iter()
        .map(|p| Point2::new(p.x - c.x, p.y - c.y))
        .collect();
    let norm = pts
        .iter()
        .map(|p| p.x * p.x + p.y * p.y)
        .sum::<f64>()
        .sqrt();
    let k = if norm > 0.0 { 1.0 / norm } else { 1.0 };
    Shape {
        points: pts.iter().map(|p| Point2::new(p.x * k, p.y * k)).collect(),
    }
}

/// Aligns `shapes` (all the same length, at least one) by generalised Procrustes. The mean's
/// orientation is that of the first shape. Stops when the mean moves less than `1e-12`
/// (Frobenius) or after 100 iterations.
pub fn align(shapes: &[Shape]) -> Procrustes {
    assert!(!shapes.is_empty(), "Procrustes needs at least one shape");
    let n = shapes[0].len();
    let reference = normalised(&shapes[0]);
    let mut mean = reference.clone();
    let mut poses = vec![Pose::IDENTITY; shapes.len()];
    let mut iterations = 0;
    for it in 1..=100 {
        iterations = it;
        for (pose, s) in poses.iter_mut().zip(shapes) {
            *pose = pose_for(&mean, s);
        }
        let mut acc = vec![Point2::new(0.0, 0.0); n];
        for (pose, s) in poses.iter().zip(shapes) {
            let inv = aligned_inverse(pose, s);
            for (a, p) in acc.iter_mut().zip(&inv.points) {
                a.x += p.x;
                a.y += p.y;
            }
        }
        let k = 1.0 / shapes.len() as f64;
        let raw = Shape {
            points: acc.iter().map(|p| Point2::new(p.x * k, p.y * k)).collect(),
        };
        // Keep the mean's orientation and size fixed against the reference.
        let fix = similarity_fit(&normalised(&raw), &reference);
        let (a, b) = fix.ab();
        let rot = Pose::from_ab(a / fix.scale, b / fix.scale, 0.0, 0.0);
        let new_mean = normalised(&normalised(&raw).transformed(&rot));
        let change = new_mean.mean_distance(&mean);
        mean = new_mean;
        if change < 1e-12 {
            break;
        }
    }
    for (pose, s) in poses.iter_mut().zip(shapes) {
        *pose = pose_for(&mean, s);
    }
    let aligned = poses
        .iter()
        .zip(shapes)
        .map(|(p, s)| aligned_inverse(p, s))
        .collect();
    Procrustes {
        mean,
        aligned,
        poses,
        iterations,
    }
}

/// The pose of `shape` against `mean`: the inverse of the similarity that best maps the shape
/// onto the mean (the alignment Procrustes uses for each example).
pub fn pose_for(mean: &Shape, shape: &Shape) -> Pose {
    similarity_fit(shape, mean).inverse()
}

fn aligned_inverse(pose: &Pose, s: &Shape) -> Shape {
    s.transformed(&pose.inverse())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face_like() -> Shape {
        Shape::from_xy(
            &(0..20)
                .map(|i| {
                    let t = i as f64 * 0.3;
                    (
                        40.0 * t.cos() + 3.0 * (2.0 * t).sin(),
                        55.0 * t.sin() + i as f64 * 0.2,
                    )
                })
                .collect::<Vec<_>>(),
        )
    }

    #[test]
    fn shapes_differing_by_a_similarity_align_with_zero_residual() {
        let base = face_like();
        let poses = [
            Pose {
                scale: 1.0,
                rotation_rad: 0.0,
                tx_px: 0.0,
                ty_px: 0.0,
            },
            Pose {
                scale: 2.5,
                rotation_rad: 0.4,
                tx_px: 100.0,
                ty_px: -20.0,
            },
            Pose {
                scale: 0.3,
                rotation_rad: -1.2,
                tx_px: 5.0,
                ty_px: 7.0,
            },
        ];
        let shapes: Vec<Shape> = poses.iter().map(|p| base.transformed(p)).collect();
        let r = align(&shapes);
        for (a, s) in r.aligned.iter().zip(&shapes) {
            assert!(
                a.mean_distance(&r.mean) < 1e-12,
                "residual {}",
                a.mean_distance(&r.mean)
            );
            let back = r.mean.transformed(&pose_for(&r.mean, s));
            assert!(back.mean_distance(s) < 1e-9);
        }
        // Relative scales and rotations are recovered.
        let k = r.poses[1].scale / r.poses[0].scale;
        assert!((k - 2.5).abs() < 1e-12);
        assert!((r.poses[2].rotation_rad - r.poses[0].rotation_rad + 1.2).abs() < 1e-12);
    }

    #[test]
    fn pose_applied_to_aligned_shape_returns_the_input() {
        let base = face_like();
        let mut shapes = Vec::new();
        for k in 0..5 {
            let mut s = base.clone();
            s.points[k].x += 3.0;
            shapes.push(s.transformed(&Pose {
                scale: 1.0 + k as f64 * 0.1,
                rotation_rad: 0.05 * k as f64,
                tx_px: k as f64,
                ty_px: 0.0,
            }));
        }
        let r = align(&shapes);
        for ((a, p), s) in r.aligned.iter().zip(&r.poses).zip(&shapes) {
            assert!(a.transformed(p).mean_distance(s) < 1e-9);
        }
        let norm: f64 = r
            .mean
            .points
            .iter()
            .map(|p| p.x * p.x + p.y * p.y)
            .sum::<f64>();
        assert!((norm - 1.0).abs() < 1e-12);
    }
}
