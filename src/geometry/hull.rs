//! The convex hull of a set of landmarks, and the image pixels inside it (the face region
//! the metrics and the encoder's refinement compare over).

use nalgebra::Point2;

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise, without
/// repeated or collinear corners.
pub fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p: Vec<Point2<f64>> = points
        .iter()
        .copied()
        .filter(|q| q.x.is_finite() && q.y.is_finite())
        .collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: Point2<f64>, a: Point2<f64>, b: Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in [p.clone(), p.iter().rev().copied().collect()] {
        let start = hull.len();
        for q in pass {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The pixels of a `width × height` image whose centres lie inside the convex hull of some
/// points: the hull's bounding box, clipped to the image, and row by row over it whether each
/// pixel is inside. Fewer than 3 distinct points cover the whole image.
#[derive(Clone, Debug, PartialEq)]
pub struct HullMask {
    /// First column of the box.
    pub x0: u32,
    /// First row of the box.
    pub y0: u32,
    /// One past its last column.
    pub x1: u32,
    /// One past its last row.
    pub y1: u32,
    /// Row by row over the box: inside the hull.
    pub inside: Vec<bool>,
}

/// The [`HullMask`] of `points` in a `width × height` image.
pub fn hull_mask(points: &[Point2<f64>], width: u32, height: u32) -> HullMask {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return HullMask {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
            inside: vec![true; width as usize * height as usize],
        };
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for q in &hull {
        x0 = x0.min(q.x);
        y0 = y0.min(q.y);
        x1 = x1.max(q.x);
        y1 = y1.max(q.y);
    }
    let c = |v: f64, hi: u32| v.clamp(0.0, hi as f64) as u32;
    let (x0, y0, x1, y1) = (
        c(x0.floor(), width),
        c(y0.floor(), height),
        c(x1.ceil() + 1.0, width),
        c(y1.ceil() + 1.0, height),
    );
    let mut inside = Vec::with_capacity((x1 - x0) as usize * (y1 - y0) as usize);
    for y in y0..y1 {
        for x in x0..x1 {
            let q = Point2::new(x as f64, y as f64);
            inside.push(super::triangulation::inside_polygon(&hull, &q));
        }
    }
    HullMask {
        x0,
        y0,
        x1,
        y1,
        inside,
    }
}

impl HullMask {
    /// `(x, y)` of every pixel inside, row by row.
    pub fn pixels(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        let w = (self.x1 - self.x0) as usize;
        self.inside
            .iter()
            .enumerate()
            .filter(|(_, &inside)| inside)
            .map(move |(i, _)| (self.x0 + (i % w) as u32, self.y0 + (i / w) as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pixels_inside_a_square_hull_are_listed_where_they_are() {
        let square = [(2.0, 3.0), (6.0, 3.0), (6.0, 7.0), (2.0, 7.0), (4.0, 5.0)]
            .map(|(x, y)| Point2::new(x, y));
        let m = hull_mask(&square, 20, 20);
        let inside: Vec<(u32, u32)> = m.pixels().collect();
        assert_eq!(inside.len(), m.inside.iter().filter(|&&i| i).count());
        assert!(inside.contains(&(4, 5)));
        assert!(inside
            .iter()
            .all(|&(x, y)| (2..=6).contains(&x) && (3..=7).contains(&y)));
        // Fewer than three distinct points: the whole image.
        let m = hull_mask(&square[..2], 8, 4);
        assert_eq!(m.pixels().count(), 32);
    }
}
