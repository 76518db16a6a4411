//! How far a set of particles is from a rigid motion of where they were: the shape error of a
//! piece. Horn's closed form (1987): the best rotation's residual is Σ|p|² + Σ|q|² − 2·λ_max of a
//! symmetric 4×4 matrix built from the cross-covariance, so only its largest eigenvalue is
//! needed (found here by cyclic Jacobi rotations).

use glam::{DVec3, Vec3};

/// RMS distance of `now` from the best rigid transform (rotation + translation) of `before`;
/// 0 for a rigid motion. Both slices list the same particles in the same order.
pub fn shape_error(before: &[Vec3], now: &[Vec3]) -> f32 {
    assert_eq!(before.len(), now.len(), "shape_error needs the same particles twice");
    let n = before.len();
    if n == 0 {
        return 0.0;
    }
    let centroid = |v: &[Vec3]| v.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n as f64;
    let (cb, cn) = (centroid(before), centroid(now));
    let mut s = [[0.0f64; 3]; 3];
    let mut norms = 0.0;
    for (b, q) in before.iter().zip(now) {
        let (p, q) = (b.as_dvec3() - cb, q.as_dvec3() - cn);
        norms += p.length_squared() + q.length_squared();
        let (p, q) = (p.to_array(), q.to_array());
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += p[i] * q[j];
            }
        }
    }
    let [[xx, xy, xz], [yx, yy, yz], [zx, zy, zz]] = s;
    let m = [
        [xx + yy + zz, yz - zy, zx - xz, xy - yx],
        [yz - zy, xx - yy - zz, xy + yx, zx + xz],
        [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
        [xy - yx, zx + xz, yz + zy, -xx - yy + zz],
    ];
    let lambda = largest_eigenvalue(m);
    ((norms - 2.0 * lambda).max(0.0) / n as f64).sqrt() as f32
}

/// Largest eigenvalue of a symmetric 4×4 matrix, by cyclic Jacobi rotations.
fn largest_eigenvalue(mut a: [[f64; 4]; 4]) -> f64 {
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let scale: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum::<f64>().max(1e-300);
        if off <= 1e-24 * scale {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..4).map(|i| a[i][i]).fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn cloud() -> Vec<Vec3> {
        (0..27).map(|i| Vec3::new((i % 3) as f32, ((i / 3) % 3) as f32 * 0.7, (i / 9) as f32 * 1.3)).collect()
    }

    #[test]
    fn a_rigid_motion_has_no_shape_error() {
        let before = cloud();
        let r = Quat::from_euler(glam::EulerRot::XYZ, 0.7, -1.9, 2.4);
        let now: Vec<Vec3> = before.iter().map(|p| r * *p + Vec3::new(5.0, -3.0, 1.0)).collect();
        assert!(shape_error(&before, &now) < 1e-5);
    }

    #[test]
    fn a_uniform_scaling_has_the_error_of_its_stretch() {
        // Scaling about the centroid by s leaves each point (s − 1)·|p − c| from where the best
        // rigid fit (the identity, for a symmetric cloud) puts it.
        let before = cloud();
        let c = before.iter().copied().sum::<Vec3>() / 27.0;
        let now: Vec<Vec3> = before.iter().map(|p| c + (*p - c) * 1.1).collect();
        let expected = (before.iter().map(|p| ((*p - c) * 0.1).length_squared()).sum::<f32>() / 27.0).sqrt();
        assert!((shape_error(&before, &now) - expected).abs() < 1e-5, "{} vs {expected}", shape_error(&before, &now));
    }
}
