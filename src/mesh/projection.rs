//! Face geometry for ties and contact: the projection of a point onto a bilinear quadrilateral or linear
//! triangular face given its current corner positions.

use crate::mesh::Point;

/// The projection of a point on a face.
#[derive(Debug, Clone)]
pub struct Projection {
    /// Shape-function weights of the face's nodes at the projected point (sum 1).
    pub weights: Vec<f64>,
    /// Distance from the point to its projection, m.
    pub distance: f64,
    /// Signed gap along the face's outward normal (negative: penetration), m.
    pub gap: f64,
    /// Unit outward normal at the projected point.
    pub normal: Point,
    /// Whether the point projects inside the face (within 1e-3 in parent coordinates).
    pub inside: bool,
}

/// Projects `p` onto the face whose corners are `x` (3 or 4, counter-clockwise seen from
/// outside).
pub fn project(x: &[Point], p: Point) -> Projection {
    if x.len() == 3 {
        let (e1, e2) = (x[1] - x[0], x[2] - x[0]);
        let n = e1.cross(&e2);
        let area2 = n.norm_squared();
        let w = p - x[0];
        let b1 = w.cross(&e2).dot(&n) / area2;
        let b2 = e1.cross(&w).dot(&n) / area2;
        let b0 = 1.0 - b1 - b2;
        let q = x[0] * b0 + x[1] * b1 + x[2] * b2;
        let nu = n / area2.sqrt();
        let inside = b0 > -1e-3 && b1 > -1e-3 && b2 > -1e-3;
        return Projection {
            weights: vec![b0, b1, b2],
            distance: (p - q).norm(),
            gap: (p - q).dot(&nu),
            normal: nu,
            inside,
        };
    }
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let shape = |xi: f64, eta: f64| -> [f64; 4] {
        let mut n = [0.0; 4];
        for (k, (a, b)) in corners.iter().enumerate() {
            n[k] = 0.25 * (1.0 + a * xi) * (1.0 + b * eta);
        }
        n
    };
    let tangents = |xi: f64, eta: f64| -> (Point, Point) {
        let mut dxi = Point::zeros();
        let mut deta = Point::zeros();
        for (k, (a, b)) in corners.iter().enumerate() {
            dxi += x[k] * (0.25 * a * (1.0 + b * eta));
            deta += x[k] * (0.25 * b * (1.0 + a * xi));
        }
        (dxi, deta)
    };
    let (mut xi, mut eta) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let n = shape(xi, eta);
        let q: Point = (0..4).map(|k| x[k] * n[k]).sum();
        let (dxi, deta) = tangents(xi, eta);
        let r = p - q;
        let (a11, a12, a22) = (dxi.dot(&dxi), dxi.dot(&deta), deta.dot(&deta));
        let (r1, r2) = (dxi.dot(&r), deta.dot(&r));
        let det = a11 * a22 - a12 * a12;
        if det.abs() < 1e-300 {
            break;
        }
        let d1 = (a22 * r1 - a12 * r2) / det;
        let d2 = (a11 * r2 - a12 * r1) / det;
        xi = (xi + d1).clamp(-1.5, 1.5);
        eta = (eta + d2).clamp(-1.5, 1.5);
        if d1.abs() + d2.abs() < 1e-12 {
            break;
        }
    }
    let inside = xi.abs() <= 1.0 + 1e-3 && eta.abs() <= 1.0 + 1e-3;
    let (xi, eta) = (xi.clamp(-1.0, 1.0), eta.clamp(-1.0, 1.0));
    let n = shape(xi, eta);
    let q: Point = (0..4).map(|k| x[k] * n[k]).sum();
    let (dxi, deta) = tangents(xi, eta);
    let nu = dxi.cross(&deta).try_normalize(1e-300).unwrap_or_else(Point::z);
    Projection { weights: n.to_vec(), distance: (p - q).norm(), gap: (p - q).dot(&nu), normal: nu, inside }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_on_a_square_gives_bilinear_weights_and_the_signed_gap() {
        let x = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(1.0, 0.0, 0.0),
            Point::new(1.0, 1.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
        ];
        let p = project(&x, Point::new(0.25, 0.5, -0.1));
        assert!(p.inside);
        assert!((p.gap + 0.1).abs() < 1e-12, "below the face: penetration");
        let q: Point = x.iter().zip(&p.weights).map(|(a, w)| a * *w).sum();
        assert!((q - Point::new(0.25, 0.5, 0.0)).norm() < 1e-12);
    }
}
