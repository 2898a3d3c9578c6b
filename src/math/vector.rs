//! Small-vector and quaternion helpers on plain arrays: 3-vectors `[T; 3]` of any [`Real`]
//! scalar (`f64`, or [`super::ad::Dual`] for derivatives), quaternions `[w, x, y, z]` of `f64`.
//!
//! Quaternions map the body frame to the lab frame, as in LAMMPS (`R(q) v` takes a body vector
//! into the lab).

use super::ad::Real;

/// A 3-vector (plain `f64` unless a scalar type is given).
pub type Vec3<T = f64> = [T; 3];
/// A quaternion `[w, x, y, z]`.
pub type Quat = [f64; 4];

#[inline]
pub fn add<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub fn sub<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub fn scale<T: Real>(a: Vec3<T>, s: T) -> Vec3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub fn dot<T: Real>(a: Vec3<T>, b: Vec3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn cross<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// a · v for a constant vector v.
#[inline]
pub fn dot_const<T: Real>(a: Vec3<T>, v: Vec3) -> T {
    a[0] * v[0] + a[1] * v[1] + a[2] * v[2]
}
/// a × v for a constant vector v.
#[inline]
pub fn cross_const<T: Real>(a: Vec3<T>, v: Vec3) -> Vec3<T> {
    [
        a[1] * v[2] - a[2] * v[1],
        a[2] * v[0] - a[0] * v[2],
        a[0] * v[1] - a[1] * v[0],
    ]
}
#[inline]
pub fn norm<T: Real>(a: Vec3<T>) -> T {
    dot(a, a).sqrt()
}
#[inline]
pub fn neg<T: Real>(a: Vec3<T>) -> Vec3<T> {
    [-a[0], -a[1], -a[2]]
}
/// `(1 − s) x0 + s x1`: the point at parameter `s` of the segment `x0 → x1`.
#[inline]
pub fn lerp<T: Real>(x0: Vec3<T>, x1: Vec3<T>, s: T) -> Vec3<T> {
    add(x0, scale(sub(x1, x0), s))
}
/// A constant vector in the scalar type `T`.
#[inline]
pub fn constant<T: Real>(a: Vec3) -> Vec3<T> {
    a.map(T::cst)
}
/// Plain-value copy of a vector.
#[inline]
pub fn values<T: Real>(a: Vec3<T>) -> Vec3 {
    [a[0].val(), a[1].val(), a[2].val()]
}
/// a / |a|.
#[inline]
pub fn unit(a: Vec3) -> Vec3 {
    let n = norm(a);
    a.map(|c| c / n)
}
/// a / |a|, or zero for a zero vector.
#[inline]
pub fn unit_or_zero(a: Vec3) -> Vec3 {
    let n = norm(a);
    if n > 0.0 {
        scale(a, 1.0 / n)
    } else {
        [0.0; 3]
    }
}
#[inline]
pub fn add_to(a: &mut Vec3, b: Vec3) {
    a[0] += b[0];
    a[1] += b[1];
    a[2] += b[2];
}
/// A unit vector perpendicular to the unit vector `t`: the first of x̂, ŷ not nearly parallel
/// to t, made orthogonal to t (Gram–Schmidt) and normalised.
pub fn perpendicular(t: Vec3) -> Vec3 {
    let k = if t[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    unit(sub(k, scale(t, dot(t, k))))
}

pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// Hamilton product p ⊗ q.
#[inline]
pub fn qmul(p: Quat, q: Quat) -> Quat {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}
#[inline]
pub fn qconj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}
/// q / |q|.
#[inline]
pub fn qnormalize(q: Quat) -> Quat {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}
/// Rotation of a vector by a unit quaternion: R(q) v.
#[inline]
pub fn rotate(q: Quat, v: Vec3) -> Vec3 {
    // v + 2 w (u × v) + 2 u × (u × v), u = (x, y, z)
    let u = [q[1], q[2], q[3]];
    let t = scale(cross(u, v), 2.0);
    add(add(v, scale(t, q[0])), cross(u, t))
}
/// Inverse rotation R(q)ᵀ v.
#[inline]
pub fn rotate_inv(q: Quat, v: Vec3) -> Vec3 {
    rotate(qconj(q), v)
}
/// 3×3 rotation matrix R(q) of a unit quaternion (rows).
#[inline]
pub fn rotation_matrix(q: Quat) -> [Vec3; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}
/// R v.
#[inline]
pub fn mat_vec(r: &[Vec3; 3], v: Vec3) -> Vec3 {
    [dot(r[0], v), dot(r[1], v), dot(r[2], v)]
}
/// Rᵀ v.
#[inline]
pub fn mat_t_vec(r: &[Vec3; 3], v: Vec3) -> Vec3 {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}
/// The unit quaternion of a rotation by |φ| about φ/|φ| (rotation vector φ, rad).
pub fn from_rotation_vector(phi: Vec3) -> Quat {
    let angle = norm(phi);
    if angle < 1e-300 {
        return IDENTITY;
    }
    let half = 0.5 * angle;
    let s = half.sin() / angle;
    [half.cos(), phi[0] * s, phi[1] * s, phi[2] * s]
}
/// The rotation vector (axis × angle, angle in [0, π]) of a unit quaternion.
pub fn to_rotation_vector(q: Quat) -> Vec3 {
    let q = if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    };
    let s = (q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if s < 1e-300 {
        return [0.0; 3];
    }
    let angle = 2.0 * s.atan2(q[0]);
    [q[1] / s * angle, q[2] / s * angle, q[3] / s * angle]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_vector_round_trip_and_rotate() {
        let phi = [0.3, -0.2, 1.1];
        let q = from_rotation_vector(phi);
        let back = to_rotation_vector(q);
        for k in 0..3 {
            assert!((back[k] - phi[k]).abs() < 1e-14);
        }
        // 90° about z takes x to y
        let q = from_rotation_vector([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let v = rotate(q, [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15);
        let w = rotate_inv(q, v);
        assert!((w[0] - 1.0).abs() < 1e-15);
        // composition: R(p q) = R(p) R(q)
        let p = from_rotation_vector([0.1, 0.5, -0.3]);
        let a = rotate(qmul(p, q), [0.2, 0.7, -1.0]);
        let b = rotate(p, rotate(q, [0.2, 0.7, -1.0]));
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-14);
        }
    }
}
