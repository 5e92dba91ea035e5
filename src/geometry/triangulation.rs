//! Delaunay triangulation of the mean shape (spade), trimmed to the face: triangles outside the
//! face outline (jaw + brows) and thin slivers along that outline are dropped; the triangles
//! inside the inner lip margin are kept, since the texture inside the mouth carries as much
//! as the shape.

use super::landmarks::{JAW, LEFT_BROW, RIGHT_BROW};
use super::Shape;
use nalgebra::Point2;
use spade::{DelaunayTriangulation, Triangulation as _};

/// Triangles as landmark index triples.
pub(crate) type Triangles = Vec<[u32; 3]>;

/// Smallest interior angle (degrees) a triangle with all three corners on the outline may have.
const MIN_OUTLINE_ANGLE_DEG: f64 = 4.0;

/// The face outline for the iBUG-68 convention: jaw 0→16, then the brows back from 26 to 17.
pub fn face_outline(shape: &Shape) -> Vec<Point2<f64>> {
    let mut idx: Vec<usize> = JAW.collect();
    idx.extend(LEFT_BROW.rev());
    idx.extend(RIGHT_BROW.rev());
    idx.iter().map(|&i| shape.points[i]).collect()
}

fn outline_indices(n: usize) -> Vec<bool> {
    let mut on = vec![false; n];
    if n >= 27 {
        for i in JAW.chain(RIGHT_BROW).chain(LEFT_BROW) {
            on[i] = true;
        }
    }
    on
}

/// Even-odd point-in-polygon test.
pub fn inside_polygon(poly: &[Point2<f64>], p: &Point2<f64>) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn min_angle_deg(a: Point2<f64>, b: Point2<f64>, c: Point2<f64>) -> f64 {
    let ang = |p: Point2<f64>, q: Point2<f64>, r: Point2<f64>| {
        let (u, v) = (q - p, r - p);
        let d = (u.norm() * v.norm()).max(1e-300);
        (u.dot(&v) / d).clamp(-1.0, 1.0).acos().to_degrees()
    };
    ang(a, b, c).min(ang(b, c, a)).min(ang(c, a, b))
}

/// Triangulates `shape` (68 iBUG landmarks, or any point set: then no trimming by outline).
/// Triangles are returned counter-clockwise in (x, y) order, sorted, so the result is
/// deterministic.
pub fn triangulate(shape: &Shape) -> Triangles {
    let mut dt: DelaunayTriangulation<spade::Point2<f64>> = DelaunayTriangulation::new();
    let mut handle_to_landmark = std::collections::HashMap::new();
    for (i, p) in shape.points.iter().enumerate() {
        if let Ok(h) = dt.insert(spade::Point2::new(p.x, p.y)) {
            handle_to_landmark.entry(h.index()).or_insert(i as u32);
        }
    }
    let outline = (shape.len() >= 27).then(|| face_outline(shape));
    let on_outline = outline_indices(shape.len());
    let mut tris: Triangles = Vec::new();
    for face in dt.inner_faces() {
        let v = face.vertices();
        let mut t = [0u32; 3];
        for k in 0..3 {
            t[k] = handle_to_landmark[&v[k].fix().index()];
        }
        let [a, b, c] = t.map(|i| shape.points[i as usize]);
        if let Some(poly) = &outline {
            let centroid = Point2::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0);
            if !inside_polygon(poly, &centroid) {
                continue;
            }
            if t.iter().all(|&i| on_outline[i as usize])
                && min_angle_deg(a, b, c) < MIN_OUTLINE_ANGLE_DEG
            {
                continue;
            }
        }
        // Counter-clockwise in (x, y): positive signed area.
        let area2 = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area2 < 0.0 {
            t.swap(1, 2);
        }
        // Rotate so the smallest index comes first.
        let m = (0..3).min_by_key(|&k| t[k]).unwrap();
        t.rotate_left(m);
        tris.push(t);
    }
    tris.sort();
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_with_centre_gives_four_triangles() {
        let s = Shape::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)]);
        let t = triangulate(&s);
        assert_eq!(t.len(), 4);
        assert!(t.iter().all(|t| t.contains(&4)));
    }
}
