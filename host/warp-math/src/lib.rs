//! The mathematics the warp plugins share, each piece as pipeline.md gives
//! it: 8-D poses, the decay of the warp over a trajectory, the restriction
//! of rotation changes, nearest particles (direct distances for K = N, a k-d
//! tree for small K), inverse-distance-weighted displacement, the two local
//! Jacobians, projection onto SO(3), shortest-path SLERP and Kabsch; and
//! the parameters every warp call carries, which the host writes.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::num::NonZeroUsize;
use wide::f32x8;

/// A tool pose: position and orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position (metres).
    pub position: Vector3<f64>,
    /// Orientation.
    pub rotation: UnitQuaternion<f64>,
}

impl Pose {
    /// The pose of an 8-D command, or why it is not one.
    pub fn from_command(c: &[f32; 8]) -> Result<Self, String> {
        if c.iter().any(|v| !v.is_finite()) {
            return Err(format!("trajectory pose {c:?} is not finite"));
        }
        let q = Quaternion::new(c[3] as f64, c[4] as f64, c[5] as f64, c[6] as f64);
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(format!("trajectory quaternion {:?} is not unit", &c[3..7]));
        }
        Ok(Self {
            position: Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64),
            rotation: UnitQuaternion::from_quaternion(q),
        })
    }

    /// The 8-D command with `gripper`, its quaternion on the side of `like` (wxyz).
    pub fn to_command(&self, gripper: f32, like: &UnitQuaternion<f64>) -> [f32; 8] {
        let mut q = *self.rotation.quaternion();
        if q.dot(like.quaternion()) < 0.0 {
            q = -q;
        }
        let p = self.position;
        [
            p.x as f32, p.y as f32, p.z as f32, q.w as f32, q.i as f32, q.j as f32, q.k as f32,
            gripper,
        ]
    }
}

/// Where a tool pose is queried: at the tool centre point the pose names,
/// or at the flange `tool_offset` metres back along the tool's z (the
/// released code's end-effector convention).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Query {
    /// The tool centre point the pose names.
    #[default]
    Tcp,
    /// The flange, 0.172 m behind it along the tool's z.
    Flange,
}

/// The gripper's length from the flange to the tool centre point (metres).
pub const TOOL_OFFSET: f64 = 0.172;

impl Query {
    /// Both, in the order they are listed.
    pub const ALL: [Query; 2] = [Query::Tcp, Query::Flange];

    /// The name on the command line and in run files.
    pub fn name(self) -> &'static str {
        match self {
            Query::Tcp => "tcp",
            Query::Flange => "flange",
        }
    }

    /// What it is, for `--help`.
    pub fn help(self) -> &'static str {
        match self {
            Query::Tcp => "The tool centre point the pose names",
            Query::Flange => "The flange, 0.172 m behind it along the tool's z",
        }
    }

    /// The point of `pose` the warp queries.
    pub fn point(self, pose: &Pose, tool_offset: f64) -> Vector3<f64> {
        match self {
            Query::Tcp => pose.position,
            Query::Flange => pose.position - pose.rotation * Vector3::z() * tool_offset,
        }
    }

    /// The tool pose whose queried point is `point` with orientation `rotation`.
    pub fn pose(
        self,
        point: Vector3<f64>,
        rotation: UnitQuaternion<f64>,
        tool_offset: f64,
    ) -> Pose {
        let position = match self {
            Query::Tcp => point,
            Query::Flange => point + rotation * Vector3::z() * tool_offset,
        };
        Pose { position, rotation }
    }
}

/// How the warp fades over the trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Decay {
    /// alpha = 1.
    #[default]
    None,
    /// alpha = 1 - t / (T - 1).
    Linear,
    /// alpha = exp(-rate t).
    Exponential {
        /// Per frame.
        rate: f64,
    },
}

impl Decay {
    /// alpha at frame `t` of `frames`.
    pub fn alpha(&self, t: usize, frames: usize) -> f64 {
        match *self {
            Decay::None => 1.0,
            Decay::Linear if frames < 2 => 1.0,
            Decay::Linear => 1.0 - t as f64 / (frames - 1) as f64,
            Decay::Exponential { rate } => (-rate * t as f64).exp(),
        }
    }
}

/// Which part of a rotation change is kept.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RotationMode {
    /// All of it.
    #[default]
    Full,
    /// Its turn about the table normal (world z).
    Yaw,
    /// None: rotations as in the trajectory.
    None,
}

/// A named set of synthesis choices, the host's `--preset`: each warp
/// plugin reads its own part (the field its Jacobian, query point and
/// yaw-only fit, the local rigid transfer its pivot and query point), the
/// host the rest (`pipeline::preset` there).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// Ours: the affine Jacobian at the tool centre point, the task's decay.
    #[default]
    Default,
    /// The paper's equations and per-task decays.
    Paper,
    /// The released warp at the tool centre point.
    Yawonly,
    /// The released code: its warp at the flange, no decay.
    Released,
}

impl Preset {
    /// Every preset, in the order they are listed.
    pub const ALL: [Preset; 4] = [
        Preset::Default,
        Preset::Paper,
        Preset::Yawonly,
        Preset::Released,
    ];

    /// The preset named `name`, if one is.
    pub fn of_name(name: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The name on the command line and in run files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Default => "default",
            Preset::Paper => "paper",
            Preset::Yawonly => "yawonly",
            Preset::Released => "released",
        }
    }

    /// What it is, for `--help`.
    pub fn help(self) -> &'static str {
        match self {
            Preset::Default => {
                "Ours: the affine Jacobian at the tool centre point, the task's decay"
            }
            Preset::Paper => "The paper's equations and per-task decays",
            Preset::Yawonly => "The released warp at the tool centre point",
            Preset::Released => "The released code: its warp at the flange, no decay",
        }
    }
}

/// The parameters of one warp call, the JSON every warp plugin is given:
/// what the host's synthesis asks of this call (the same fields for every
/// method), and `method`, the task's own table for the plugin
/// (`[warping.methods.<name>]`), which the plugin reads into its options
/// `M`. A method ignores the call's fields it has no use for.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WarpParams<M> {
    /// Nearest particles the warp uses; `None`: the method's own choice.
    pub k: Option<usize>,
    /// How the warp fades over the trajectory's frames.
    pub decay: Decay,
    /// Which part of a rotation change is kept.
    pub rotation: RotationMode,
    /// The preset the run follows.
    pub preset: Preset,
    /// The method's own options.
    pub method: M,
}

/// `warped` restricted by `mode` relative to `original`.
pub fn restrict(
    mode: RotationMode,
    original: &UnitQuaternion<f64>,
    warped: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    match mode {
        RotationMode::Full => *warped,
        RotationMode::None => *original,
        RotationMode::Yaw => {
            let change = (warped * original.inverse()).to_rotation_matrix();
            let m = change.matrix();
            let yaw = m[(1, 0)].atan2(m[(0, 0)]);
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * original
        }
    }
}

/// The turn about the tool's own z that best matches `warped` from
/// `original` (the released `yawonly` rule: dR = R^T R', yaw = atan2(dR10, dR00)).
pub fn own_yaw(
    original: &UnitQuaternion<f64>,
    warped: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    let change = (original.inverse() * warped).to_rotation_matrix();
    let m = change.matrix();
    original * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), m[(1, 0)].atan2(m[(0, 0)]))
}

/// SLERP from `a` to `b` by `t`, along the shorter arc.
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, t: f64) -> UnitQuaternion<f64> {
    let b = if a.quaternion().dot(b.quaternion()) < 0.0 {
        UnitQuaternion::new_unchecked(-b.into_inner())
    } else {
        *b
    };
    a.try_slerp(&b, t, 1e-12).unwrap_or(b)
}

/// The rotation nearest `m` (its polar factor U V^T, U's last column
/// flipped when the determinant is negative); `None` for a matrix of rank below 2.
pub fn project_rotation(m: &Matrix3<f64>) -> Option<Rotation3<f64>> {
    let svd = m.svd(true, true);
    let (mut u, v_t) = (svd.u?, svd.v_t?);
    let scale = svd.singular_values.max();
    if scale.is_nan() || scale <= 0.0 || svd.singular_values[1] < 1e-9 * scale {
        return None;
    }
    if (u * v_t).determinant() < 0.0 {
        let flipped = -u.column(2);
        u.set_column(2, &flipped);
    }
    Some(Rotation3::from_matrix_unchecked(u * v_t))
}

/// Nearest particles of a state, by index.
pub struct Neighbours {
    points: Vec<[f64; 3]>,
    tree: Option<ImmutableKdTree<f64, 3>>,
}

impl Neighbours {
    /// Indexes `points` (a tree only when `k` is smaller than their number).
    pub fn new(points: &[[f32; 3]], k: usize) -> Self {
        let points: Vec<[f64; 3]> = points.iter().map(|p| p.map(f64::from)).collect();
        let tree = (k < points.len())
            .then(|| ImmutableKdTree::new_from_slice(&points).ok())
            .flatten();
        Self { points, tree }
    }

    /// The `k` nearest particles of `q` with their distances (all of them, unsorted, when `k` covers them).
    pub fn nearest(&self, q: &Vector3<f64>, k: usize) -> Vec<(usize, f64)> {
        let distance = |p: &[f64; 3]| (Vector3::from(*p) - q).norm();
        match (&self.tree, NonZeroUsize::new(k)) {
            (Some(tree), Some(k)) if k.get() < self.points.len() => tree
                .query(&[q.x, q.y, q.z])
                .nearest_n::<SquaredEuclidean<f64>>(k)
                .execute()
                .into_iter()
                .map(|n| (n.item as usize, n.distance.sqrt()))
                .collect(),
            _ => self
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| (i, distance(p)))
                .collect(),
        }
    }
}

/// The inverse-distance-weighted mean of `displacement` over `nearest`
/// (weights 1 / (d + 1e-6)).
pub fn idw(nearest: &[(usize, f64)], displacement: &[Vector3<f64>]) -> Vector3<f64> {
    let (mut sum, mut total) = (Vector3::zeros(), 0.0);
    for &(i, d) in nearest {
        let w = 1.0 / (d + 1e-6);
        sum += displacement[i] * w;
        total += w;
    }
    if total > 0.0 { sum / total } else { sum }
}

/// Inverse-distance weighting over every particle (K = N), laid out for
/// the vector units: coordinates and displacements as separate f32 arrays,
/// eight lanes of partial sums per pass, lanes summed in f64.
pub struct AllParticles {
    x: [Vec<f32>; 3],
    d: [Vec<f32>; 3],
}

/// Lanes per pass.
const LANES: usize = 8;

impl AllParticles {
    /// The particles `source` with displacements `target - source`.
    pub fn new(source: &[[f32; 3]], target: &[[f32; 3]]) -> Self {
        let column = |points: &[[f32; 3]], k: usize| points.iter().map(|p| p[k]).collect();
        let moved: Vec<[f32; 3]> = source
            .iter()
            .zip(target)
            .map(|(s, t)| [t[0] - s[0], t[1] - s[1], t[2] - s[2]])
            .collect();
        Self {
            x: std::array::from_fn(|k| column(source, k)),
            d: std::array::from_fn(|k| column(&moved, k)),
        }
    }

    /// The IDW displacement at `q` (weights 1 / (d + 1e-6)), as [`idw`] over all particles.
    pub fn idw(&self, q: &Vector3<f64>) -> Vector3<f64> {
        let q = [q.x as f32, q.y as f32, q.z as f32];
        let (qx, qy, qz) = (f32x8::splat(q[0]), f32x8::splat(q[1]), f32x8::splat(q[2]));
        let (mut sx, mut sy, mut sz, mut sw) = (f32x8::ZERO, f32x8::ZERO, f32x8::ZERO, f32x8::ZERO);
        let n = self.x[0].len();
        let whole = n - n % LANES;
        let eps = f32x8::splat(1e-6);
        for start in (0..whole).step_by(LANES) {
            let chunk = |v: &[f32]| -> f32x8 {
                let lanes: [f32; LANES] =
                    v[start..start + LANES].try_into().expect("a whole chunk");
                f32x8::from(lanes)
            };
            let (a, b, c) = (
                chunk(&self.x[0]) - qx,
                chunk(&self.x[1]) - qy,
                chunk(&self.x[2]) - qz,
            );
            let w = f32x8::ONE / ((a * a + b * b + c * c).sqrt() + eps);
            sx += w * chunk(&self.d[0]);
            sy += w * chunk(&self.d[1]);
            sz += w * chunk(&self.d[2]);
            sw += w;
        }
        let mut lanes = [sx, sy, sz, sw].map(|v| v.to_array());
        for i in whole..n {
            let (a, b, c) = (
                self.x[0][i] - q[0],
                self.x[1][i] - q[1],
                self.x[2][i] - q[2],
            );
            let w = 1.0 / ((a * a + b * b + c * c).sqrt() + 1e-6);
            lanes[0][0] += w * self.d[0][i];
            lanes[1][0] += w * self.d[1][i];
            lanes[2][0] += w * self.d[2][i];
            lanes[3][0] += w;
        }
        let sum = lanes.map(|lane| lane.iter().map(|v| *v as f64).sum::<f64>());
        if sum[3] > 0.0 {
            Vector3::new(sum[0], sum[1], sum[2]) / sum[3]
        } else {
            Vector3::zeros()
        }
    }
}

/// How the local Jacobian of the deformation is fitted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Jacobian {
    /// The paper's J = Y X^T (X X^T)^+, X the neighbours relative to the
    /// query point, Y = X plus their displacements (no intercept).
    Paper,
    /// A least-squares affine fit of the neighbours' deformed positions
    /// (J and an offset): exact for any affine displacement field.
    #[default]
    Affine,
}

/// The Jacobian of the deformation at `q` from the neighbours `nearest` of
/// the `source` state with their `displacement`s; `None` when the
/// neighbours span less than a plane.
pub fn jacobian(
    kind: Jacobian,
    q: &Vector3<f64>,
    nearest: &[(usize, f64)],
    source: &[Vector3<f64>],
    displacement: &[Vector3<f64>],
) -> Option<Matrix3<f64>> {
    let n = nearest.len() as f64;
    let (origin, shift) = match kind {
        Jacobian::Paper => (*q, Vector3::zeros()),
        Jacobian::Affine => {
            let mean = nearest
                .iter()
                .map(|&(i, _)| source[i])
                .sum::<Vector3<f64>>()
                / n;
            let moved = nearest
                .iter()
                .map(|&(i, _)| displacement[i])
                .sum::<Vector3<f64>>()
                / n;
            (mean, moved)
        }
    };
    let (mut xx, mut yx) = (Matrix3::zeros(), Matrix3::zeros());
    for &(i, _) in nearest {
        let x = source[i] - origin;
        let y = x + displacement[i] - shift;
        xx += x * x.transpose();
        yx += y * x.transpose();
    }
    let svd = xx.svd(true, true);
    let scale = svd.singular_values.max();
    if scale.is_nan() || scale <= 0.0 || svd.singular_values[1] < 1e-9 * scale {
        return None;
    }
    let inverse = svd.pseudo_inverse(1e-12 * scale).ok()?;
    Some(yx * inverse)
}

/// The rotation and translation (Kabsch) carrying `from` onto `to`.
pub fn kabsch(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> (Rotation3<f64>, Vector3<f64>) {
    let n = from.len().max(1) as f64;
    let (cf, ct) = (
        from.iter().sum::<Vector3<f64>>() / n,
        to.iter().sum::<Vector3<f64>>() / n,
    );
    let mut h = Matrix3::zeros();
    for (f, t) in from.iter().zip(to) {
        h += (t - ct) * (f - cf).transpose();
    }
    let rotation = project_rotation(&h).unwrap_or_else(Rotation3::identity);
    (rotation, ct - rotation * cf)
}

/// Checks two states for a warp: same non-zero length, finite.
pub fn check_states(source: &[[f32; 3]], target: &[[f32; 3]]) -> Result<(), String> {
    if source.len() != target.len() {
        return Err(format!(
            "the source state has {} particles and the target {}",
            source.len(),
            target.len()
        ));
    }
    if source.is_empty() {
        return Err("the states have no particles".into());
    }
    for (name, state) in [("source", source), ("target", target)] {
        if let Some(i) = state.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(format!("the {name} state's particle {i} is not finite"));
        }
    }
    Ok(())
}

/// The states as vectors and the per-particle displacement target - source.
pub fn displacements(
    source: &[[f32; 3]],
    target: &[[f32; 3]],
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let v = |p: &[f32; 3]| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let s: Vec<Vector3<f64>> = source.iter().map(v).collect();
    let d = source
        .iter()
        .zip(target)
        .map(|(a, b)| v(b) - v(a))
        .collect();
    (s, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Vec<Vector3<f64>> {
        (0..40)
            .map(|k| {
                let t = k as f64 * 0.7;
                Vector3::new(t.sin() * 0.1, (t * 1.7).cos() * 0.08, (k % 5) as f64 * 0.02)
            })
            .collect()
    }

    #[test]
    fn decays_match_their_formulas() {
        let exp = Decay::Exponential { rate: 0.1 };
        for (t, frames) in [(0, 11), (5, 11), (10, 11)] {
            assert_eq!(Decay::None.alpha(t, frames), 1.0);
            assert!((Decay::Linear.alpha(t, frames) - (1.0 - t as f64 / 10.0)).abs() < 1e-12);
            assert!((exp.alpha(t, frames) - (-0.1 * t as f64).exp()).abs() < 1e-12);
        }
        assert_eq!(
            Decay::Linear.alpha(0, 1),
            1.0,
            "a one-frame trajectory is not divided by zero"
        );
    }

    #[test]
    fn the_affine_jacobian_recovers_any_affine_field_and_the_paper_one_only_at_the_centroid() {
        let source = cloud();
        let a = Matrix3::new(1.1, 0.2, 0.0, -0.1, 0.9, 0.05, 0.0, 0.1, 1.2);
        let b = Vector3::new(0.05, -0.02, 0.01);
        let displacement: Vec<Vector3<f64>> = source.iter().map(|p| a * p + b - p).collect();
        let all: Vec<(usize, f64)> = (0..source.len()).map(|i| (i, 0.0)).collect();
        let far = Vector3::new(0.3, 0.2, 0.1);
        let affine = jacobian(Jacobian::Affine, &far, &all, &source, &displacement).unwrap();
        assert!((affine - a).norm() < 1e-9, "{affine}");
        let paper = jacobian(Jacobian::Paper, &far, &all, &source, &displacement).unwrap();
        assert!((paper - a).norm() > 1e-3, "biased away from the centroid");
        let centroid = source.iter().sum::<Vector3<f64>>() / source.len() as f64;
        // With X relative to the query point, the fit's bias is delta(q) (sum X)^T (X X^T)^-1,
        // which vanishes where the neighbours' offsets sum to zero: at their centroid.
        let at_centroid =
            jacobian(Jacobian::Paper, &centroid, &all, &source, &displacement).unwrap();
        assert!((at_centroid - a).norm() < 1e-9, "{at_centroid}");
    }

    #[test]
    fn projected_rotations_are_proper_and_degenerate_input_has_no_projection() {
        let m = Matrix3::new(1.0, 0.3, 0.0, -0.2, 0.8, 0.1, 0.05, 0.0, -1.1);
        let r = project_rotation(&m).unwrap();
        let rm = r.matrix();
        assert!((rm * rm.transpose() - Matrix3::identity()).norm() < 1e-12);
        assert!((rm.determinant() - 1.0).abs() < 1e-12);
        assert!(project_rotation(&Matrix3::zeros()).is_none());
        let line: Vec<Vector3<f64>> = (0..10).map(|k| Vector3::new(k as f64, 0.0, 0.0)).collect();
        let all: Vec<(usize, f64)> = (0..10).map(|i| (i, 0.0)).collect();
        let zero = vec![Vector3::zeros(); 10];
        assert!(jacobian(Jacobian::Affine, &Vector3::zeros(), &all, &line, &zero).is_none());
    }

    #[test]
    fn slerp_takes_the_short_way_and_yaw_keeps_only_the_turn_about_z() {
        let a = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1);
        let b = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
        let minus_b = UnitQuaternion::new_unchecked(-b.into_inner());
        let half = slerp(&a, &minus_b, 0.5);
        assert!(half.angle_to(&UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2)) < 1e-12);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.4);
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
        let yawed = restrict(RotationMode::Yaw, &a, &(turn * tilt * a));
        let kept = yawed * a.inverse();
        assert!((kept.scaled_axis().z - 0.5).abs() < 0.1 && kept.scaled_axis().xy().norm() < 1e-9);
        assert_eq!(restrict(RotationMode::None, &a, &b), a);
    }

    #[test]
    fn the_fast_all_particle_weighting_matches_the_plain_one() {
        let source: Vec<[f32; 3]> = cloud().iter().map(|p| p.map(|v| v as f32).into()).collect();
        let target: Vec<[f32; 3]> = source
            .iter()
            .map(|p| [p[0] + 0.01 * p[1], p[1] - 0.02, p[2] + 0.03 * p[0]])
            .collect();
        let (_, displacement) = displacements(&source, &target);
        let q = Vector3::new(0.02, -0.01, 0.05);
        let all = Neighbours::new(&source, source.len()).nearest(&q, source.len());
        let plain = idw(&all, &displacement);
        let fast = AllParticles::new(&source, &target).idw(&q);
        assert!(
            (plain - fast).norm() < 1e-6 * (1.0 + plain.norm()),
            "{plain} {fast}"
        );
    }

    #[test]
    fn nearest_is_the_same_from_the_tree_and_from_all_distances() {
        let points: Vec<[f32; 3]> = cloud().iter().map(|p| p.map(|v| v as f32).into()).collect();
        let q = Vector3::new(0.01, 0.02, 0.03);
        let by_tree = Neighbours::new(&points, 5).nearest(&q, 5);
        let mut all = Neighbours::new(&points, points.len()).nearest(&q, points.len());
        all.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut tree_ids: Vec<usize> = by_tree.iter().map(|n| n.0).collect();
        let mut direct: Vec<usize> = all[..5].iter().map(|n| n.0).collect();
        tree_ids.sort_unstable();
        direct.sort_unstable();
        assert_eq!(tree_ids, direct);
    }
}
