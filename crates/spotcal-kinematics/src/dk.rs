//! Direct kinematics in closed form, both assembly modes (Daniali, Zsombor-Murray &
//! Angeles 1993; `shared/spec/methods.md` section 3).
//!
//! With `n_i` the unit normal of rail i and `d_i = n_i . B_i`, the nut point must lie on
//! the rail, `n_i . R^T (P_i - t) = d_i`, that is
//! `cos(phi) (n_i . P_i) + sin(phi) (n_i x P_i) - n_i . X = d_i` with `X = R^T t`:
//! linear in `(cos phi, sin phi, X)`. A left null vector `w` of the 3 x 2 matrix of
//! normals eliminates X and leaves `alpha cos phi + beta sin phi = gamma`, so
//! `phi = atan2(beta, alpha) +/- acos(gamma / rho)` with `rho = |(alpha, beta)|`: two
//! assembly modes, one at a direct-kinematic singularity (`|gamma| = rho`), none when
//! the readings are unreachable.

use nalgebra::Vector2;
use spotcal_geometry::PlanarPose;

use crate::geometry::{Geometry, cross};
use crate::{KinematicsError, Result};

/// `|gamma / rho|` within this of 1 is a double root: one solution is returned.
pub const DOUBLE_ROOT_TOLERANCE: f64 = 1e-12;

/// A solution's nut points must lie on their rails to this, relative to the magnitude of
/// the terms (mm per mm): rounding leaves ~1e-15, a breakdown (overflow, cancellation)
/// far more. Solutions beyond it are refused ([`KinematicsError::InaccurateSolution`]).
pub const RESIDUAL_TOLERANCE: f64 = 1e-9;

/// Which root of `alpha cos phi + beta sin phi = gamma`: `phi = atan2(beta, alpha) +
/// sign * acos(gamma / rho)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AssemblyMode {
    /// `sign = +1`.
    Plus,
    /// `sign = -1`.
    Minus,
    /// The double root at a direct-kinematic singularity.
    Singular,
}

/// One direct-kinematic solution.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct DkSolution {
    /// The pose.
    pub pose: PlanarPose,
    /// Its assembly mode.
    pub mode: AssemblyMode,
}

/// Zero, one or two direct-kinematic solutions, without a heap allocation. Derefs to a
/// slice; iterate with `iter()` or by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DkSolutions {
    len: usize,
    items: [Option<DkSolution>; 2],
}

impl DkSolutions {
    fn none() -> Self {
        Self {
            len: 0,
            items: [None, None],
        }
    }
    fn one(a: DkSolution) -> Self {
        Self {
            len: 1,
            items: [Some(a), None],
        }
    }
    fn two(a: DkSolution, b: DkSolution) -> Self {
        Self {
            len: 2,
            items: [Some(a), Some(b)],
        }
    }
    /// The solutions as a vector.
    pub fn to_vec(&self) -> Vec<DkSolution> {
        self.iter().copied().collect()
    }
    /// Iterate over the solutions.
    pub fn iter(&self) -> impl Iterator<Item = &DkSolution> {
        self.items[..self.len].iter().flatten()
    }
    /// Number of solutions (0, 1 or 2).
    pub fn len(&self) -> usize {
        self.len
    }
    /// No solution (unreachable readings).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The i-th solution.
    pub fn get(&self, i: usize) -> Option<&DkSolution> {
        self.items
            .get(i)
            .and_then(|x| x.as_ref())
            .filter(|_| i < self.len)
    }
}

impl std::ops::Index<usize> for DkSolutions {
    type Output = DkSolution;
    /// Panics if `i >= len()`, like a slice.
    fn index(&self, i: usize) -> &DkSolution {
        match self.get(i) {
            Some(s) => s,
            None => panic!("DkSolutions index {i} out of range (len {})", self.len),
        }
    }
}

impl IntoIterator for DkSolutions {
    type Item = DkSolution;
    type IntoIter = std::iter::Flatten<std::array::IntoIter<Option<DkSolution>, 2>>;
    fn into_iter(self) -> Self::IntoIter {
        self.items.into_iter().flatten()
    }
}

impl<'a> IntoIterator for &'a DkSolutions {
    type Item = &'a DkSolution;
    type IntoIter = std::iter::Flatten<std::slice::Iter<'a, Option<DkSolution>>>;
    fn into_iter(self) -> Self::IntoIter {
        self.items.iter().flatten()
    }
}

/// The scalar equation `alpha cos phi + beta sin phi = gamma` and what recovers X.
///
/// Plain arrays and explicit 2 x 2 algebra: this is the inner loop of the 100 ns direct
/// kinematics, where nalgebra's generic 3 x 2 products and `try_inverse` cost a third of
/// the non-trigonometric time.
pub(crate) struct Reduced {
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    /// Rows of `(N^T N)^-1 N^T`, the least-squares solver of `N X = rhs` (None: the
    /// normals are parallel).
    solver: Option<[[f64; 3]; 2]>,
    /// `|w|`, the norm of the normals' left null vector: the rails' residual of a pose
    /// is `|alpha c + beta s - gamma| / |w|`.
    w_norm: f64,
    /// `max_k(|a_k| + |b_k|, |d_k|, 1)`, mm: the size of the terms a solution's check is
    /// relative to.
    scale: f64,
    a: [f64; 3],
    b: [f64; 3],
    d: [f64; 3],
}

pub(crate) fn reduce(geometry: &Geometry, q: &[f64; 3]) -> Result<Reduced> {
    let (mut nx, mut ny) = ([0.0; 3], [0.0; 3]);
    let (mut a, mut b, mut d) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    for (i, l) in geometry.legs.iter().enumerate() {
        let n = Vector2::new(-l.rail.direction.y, l.rail.direction.x);
        let p = l.fixed.point.coords + l.fixed.direction * q[i];
        nx[i] = n.x;
        ny[i] = n.y;
        a[i] = n.dot(&p);
        b[i] = cross(&n, &p);
        d[i] = n.dot(&l.rail.point.coords);
    }
    // Left null vector of the normals N = [nx ny]: the cross product of its columns.
    let w = [
        nx[1] * ny[2] - nx[2] * ny[1],
        nx[2] * ny[0] - nx[0] * ny[2],
        nx[0] * ny[1] - nx[1] * ny[0],
    ];
    let w_norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if !(w_norm > 1e-12) {
        return Err(KinematicsError::Degenerate {
            reason: "the rails are parallel: the pose is not determined".into(),
        });
    }
    let dot = |u: &[f64; 3], v: &[f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let (sxx, sxy, syy) = (dot(&nx, &nx), dot(&nx, &ny), dot(&ny, &ny));
    let det = sxx * syy - sxy * sxy;
    let solver = (det != 0.0 && det.is_finite()).then(|| {
        let (i00, i01, i11) = (syy / det, -sxy / det, sxx / det);
        [
            [0, 1, 2].map(|k| i00 * nx[k] + i01 * ny[k]),
            [0, 1, 2].map(|k| i01 * nx[k] + i11 * ny[k]),
        ]
    });
    Ok(Reduced {
        solver,
        alpha: dot(&w, &a),
        beta: dot(&w, &b),
        gamma: dot(&w, &d),
        w_norm,
        scale: (0..3).fold(1.0f64, |m, k| {
            m.max(a[k].abs() + b[k].abs()).max(d[k].abs())
        }),
        a,
        b,
        d,
    })
}

impl Reduced {
    /// `|gamma| / rho` (1 at a direct-kinematic singularity, > 1 unreachable).
    pub(crate) fn ratio(&self) -> f64 {
        self.gamma.abs() / self.alpha.hypot(self.beta)
    }

    fn pose(&self, c: f64, s: f64, mode: AssemblyMode) -> Result<DkSolution> {
        // N X = c a + s b - d, least squares over the three legs.
        let m = self.solver.ok_or_else(|| KinematicsError::Degenerate {
            reason: "the rails are parallel: the translation is not determined".into(),
        })?;
        let rhs = [0, 1, 2].map(|k| self.a[k] * c + self.b[k] * s - self.d[k]);
        let x0 = m[0][0] * rhs[0] + m[0][1] * rhs[1] + m[0][2] * rhs[2];
        let x1 = m[1][0] * rhs[0] + m[1][1] * rhs[1] + m[1][2] * rhs[2];
        let (ta, tb) = (c * x0 - s * x1, s * x0 + c * x1);
        // atan2 lies in [-pi, pi]; the pose convention is (-pi, pi].
        let phi = s.atan2(c);
        let phi = if phi == -std::f64::consts::PI {
            std::f64::consts::PI
        } else {
            phi
        };
        if !(ta.is_finite() && tb.is_finite() && phi.is_finite()) {
            return Err(KinematicsError::Degenerate {
                reason: format!("non-finite pose ({ta}, {tb}, {phi})"),
            });
        }
        // Verify before returning: (c, s) on the unit circle and every nut point on its
        // rail (the inverse kinematics of the pose then gives these joint values back).
        // A guard behind `crate::limits`: readings of 1e300 once squared to infinity and
        // gave a "pose" at the origin that satisfied nothing.
        // The rails' least-squares residual of X is the part of the right-hand side
        // along the normals' left null vector w: |w . rhs| / |w|, with w . rhs the
        // orientation equation's residual (no per-leg products needed).
        let rails = (self.alpha * c + self.beta * s - self.gamma).abs() / self.w_norm;
        let residual = rails.max((c * c + s * s - 1.0).abs() * self.scale);
        let tolerance = RESIDUAL_TOLERANCE * self.scale.max(x0.abs()).max(x1.abs());
        if !(residual <= tolerance) {
            return Err(KinematicsError::InaccurateSolution {
                residual,
                tolerance,
            });
        }
        Ok(DkSolution {
            pose: PlanarPose { a: ta, b: tb, phi },
            mode,
        })
    }
}

/// The orientation equation `alpha cos phi + beta sin phi = gamma` of joint values `q`
/// (mm), as `[alpha, beta, gamma]`: `alpha` and `beta` are affine in q, `gamma` is a
/// constant of the geometry; the readings are reachable where `|gamma| <= |(alpha,
/// beta)|`, and that boundary is the direct-kinematic singularity.
///
/// # Errors
/// [`KinematicsError::Degenerate`] for parallel rails.
pub fn orientation_equation(geometry: &Geometry, q: &[f64; 3]) -> Result<[f64; 3]> {
    let r = reduce(geometry, q)?;
    Ok([r.alpha, r.beta, r.gamma])
}

/// Every real direct-kinematic solution for joint values `q` (mm along the fixed edges):
/// two, one at a singularity, none when unreachable.
///
/// Every solution returned is verified: its nut points lie on their rails (so the
/// inverse kinematics of the pose gives `q` back).
///
/// # Errors
/// [`KinematicsError::NonFinite`] for non-finite input; [`KinematicsError::OutOfRange`]
/// for `|q| > `[`crate::limits::MAX_JOINT`]; [`KinematicsError::Degenerate`] if the
/// geometry's rails are parallel; [`KinematicsError::InaccurateSolution`] if a root
/// fails the check.
pub fn direct_q(geometry: &Geometry, q: &[f64; 3]) -> Result<DkSolutions> {
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "joint value",
            index: i,
        });
    }
    // Beyond the limits the roots drift to infinity, where the rails turn parallel to
    // their edges: a "solution" there satisfies the loop equations to rounding but has
    // no inverse kinematics.
    if let Some(i) = q
        .iter()
        .position(|v| !(v.abs() <= crate::limits::MAX_JOINT))
    {
        return Err(KinematicsError::OutOfRange {
            field: format!("q[{i}]"),
            value: q[i],
            range: "|q| <= 1e6 mm (crate::limits::MAX_JOINT)".into(),
        });
    }
    let red = reduce(geometry, q)?;
    // sqrt instead of hypot: hypot costs ~10 ns. Within `crate::limits` the squares are
    // far from overflow; beyond (or for tiny values) fall back to the scaled hypot, so
    // that no finite input squares to infinity.
    let mut rho = (red.alpha * red.alpha + red.beta * red.beta).sqrt();
    if !(rho.is_finite() && rho > 1e-100) {
        rho = red.alpha.hypot(red.beta);
    }
    if !(rho > 0.0) {
        if red.gamma != 0.0 {
            return Ok(DkSolutions::none());
        }
        return Err(KinematicsError::Degenerate {
            reason: "the orientation is not determined by these joint values".into(),
        });
    }
    let ratio = red.gamma / rho;
    // (cos phi, sin phi) = r e +- sqrt(1 - r^2) J e with e = (alpha, beta) / rho and
    // r = gamma / rho: the same roots as atan2(beta, alpha) +- acos(r), without the
    // inverse trigonometric functions.
    let (ex, ey) = (red.alpha / rho, red.beta / rho);
    if (ratio.abs() - 1.0).abs() <= DOUBLE_ROOT_TOLERANCE {
        let r = ratio.signum();
        return Ok(DkSolutions::one(red.pose(
            r * ex,
            r * ey,
            AssemblyMode::Singular,
        )?));
    }
    if ratio.abs() > 1.0 {
        return Ok(DkSolutions::none());
    }
    let h = (1.0 - ratio * ratio).sqrt();
    let (cx, cy) = (ratio * ex, ratio * ey);
    // +acos: rotate e by +delta: r e + h J e.
    Ok(DkSolutions::two(
        red.pose(cx - h * ey, cy + h * ex, AssemblyMode::Plus)?,
        red.pose(cx + h * ey, cy - h * ex, AssemblyMode::Minus)?,
    ))
}

/// Direct kinematics from motor readings (`q = scale * reading + offset`).
///
/// # Errors
/// As [`direct_q`].
///
/// # Example
///
/// ```
/// use spotcal_kinematics::{PlanarPose, direct, inverse, nominal};
///
/// let g = nominal();
/// let pose = PlanarPose::new(-20.0, 690.0, -0.2)?;
/// let solutions = direct(&g, &inverse(&g, &pose)?.readings)?;
/// // Both assembly modes; one of them is the pose.
/// assert_eq!(solutions.len(), 2);
/// assert!(solutions.iter().any(|s| (s.pose.b - pose.b).abs() < 1e-9));
/// # Ok::<(), spotcal_kinematics::KinematicsError>(())
/// ```
pub fn direct(geometry: &Geometry, readings: &[f64; 3]) -> Result<DkSolutions> {
    if let Some(i) = readings.iter().position(|v| !v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "reading",
            index: i,
        });
    }
    let mut q = [0.0; 3];
    for (i, l) in geometry.legs.iter().enumerate() {
        q[i] = l.scale * readings[i] + l.offset;
    }
    direct_q(geometry, &q)
}

/// The direct-kinematic solution nearest to `near` (by position plus 100 mm per rad), or
/// `None` when the readings are unreachable.
///
/// # Errors
/// As [`direct`].
pub fn direct_nearest(
    geometry: &Geometry,
    readings: &[f64; 3],
    near: &PlanarPose,
) -> Result<Option<PlanarPose>> {
    let sols = direct(geometry, readings)?;
    let dist = |p: &PlanarPose| {
        let dphi = spotcal_geometry::planar_pose::wrap(p.phi - near.phi);
        (p.a - near.a).hypot(p.b - near.b) + 100.0 * dphi.abs()
    };
    Ok(sols
        .into_iter()
        .map(|s| s.pose)
        .min_by(|x, y| dist(x).total_cmp(&dist(y))))
}

/// `d (a, b, phi) / d readings` (3 x 3) at a pose: the inverse of
/// [`crate::ik::jacobian`].
///
/// # Errors
/// [`KinematicsError::Singular`] at a leg singularity; [`KinematicsError::Degenerate`] at
/// a direct-kinematic singularity (the IK Jacobian is not invertible there).
pub fn jacobian(geometry: &Geometry, pose: &PlanarPose) -> Result<nalgebra::Matrix3<f64>> {
    let j = crate::ik::jacobian(geometry, pose)?;
    // Relative determinant: the product of the columns' norms bounds |det|.
    let scale = j.column(0).norm() * j.column(1).norm() * j.column(2).norm();
    if !(j.determinant().abs() > 1e-12 * scale) {
        return Err(KinematicsError::Degenerate {
            reason: "the pose is at a direct-kinematic singularity".into(),
        });
    }
    j.try_inverse().ok_or_else(|| KinematicsError::Degenerate {
        reason: "the pose is at a direct-kinematic singularity".into(),
    })
}
