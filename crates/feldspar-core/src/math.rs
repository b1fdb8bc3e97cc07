//! Small 2D vector helpers on `[f64; 2]`.

/// Dot product.
#[inline(always)]
pub fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// a - b.
#[inline(always)]
pub fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// a + s b.
#[inline(always)]
pub fn axpy(a: [f64; 2], s: f64, b: [f64; 2]) -> [f64; 2] {
    [a[0] + s * b[0], a[1] + s * b[1]]
}

/// 2D cross product a x b (z component).
#[inline(always)]
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Tangent of a unit normal: t = (-n_y, n_x) (docs/reference/contact-models.md, kinematics and
/// signs).
#[inline(always)]
pub fn tangent(n: [f64; 2]) -> [f64; 2] {
    [-n[1], n[0]]
}

/// Velocity of a material point at `p` of a body at `c` with velocity `v` and spin `w`:
/// v + w x (p - c), with w x r = w (-r_y, r_x) in 2D.
#[inline(always)]
pub fn point_velocity(v: [f64; 2], w: f64, c: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    [v[0] - w * (p[1] - c[1]), v[1] + w * (p[0] - c[0])]
}

/// Euclidean norm.
#[inline(always)]
pub fn norm(a: [f64; 2]) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}
