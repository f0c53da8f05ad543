//! PhysTwin's spring and dashpot forces at every SIMD level, in two passes.
//!
//! 1. Spring by spring, `L` springs to a register ([`spring_forces`]): the
//!    force each spring puts on its first end (elastic: strain times Y;
//!    dashpot: along the spring), into a structure of arrays. The lanes are
//!    independent and no lane's value depends on another's, so the forces
//!    are the same bits at every level and on any number of threads; the
//!    body is generic over `L` and compiled once per level with its target
//!    features enabled.
//! 2. Particle by particle ([`SpringForces::on_particle`]): its first-end
//!    springs' forces added and its second-end springs' subtracted, each
//!    run in spring order, so the totals do not depend on the level either.

use glam::Vec3;
use std::ops::Range;

use super::body::Body;
use super::parallel::{Disjoint, for_each_range};
use super::simd::SimdLevel;
use super::springs::Incidence;

/// Smallest spring length the force divides by (m).
const MIN_LENGTH: f32 = 1e-6;

/// The force of every spring on its first end, component by component
/// (the second end gets its opposite).
#[derive(Clone, Debug, Default)]
pub struct SpringForces {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl SpringForces {
    /// The force of spring `s` on its first end.
    #[inline]
    fn of(&self, s: usize) -> Vec3 {
        Vec3::new(self.x[s], self.y[s], self.z[s])
    }

    /// The total spring force on particle `i`: its first-end springs'
    /// forces, then minus its second-end springs', each in spring order.
    #[inline]
    pub fn on_particle(&self, incidence: &Incidence, i: usize) -> Vec3 {
        let pulled = incidence
            .first_end(i)
            .fold(Vec3::ZERO, |f, s| f + self.of(s));
        incidence.second_end(i).fold(pulled, |f, slot| {
            f - self.of(incidence.by_second[slot] as usize)
        })
    }

    fn resize(&mut self, springs: usize) {
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.resize(springs, 0.0);
        }
    }
}

/// What the kernel reads.
struct Inputs<'a> {
    x: &'a [Vec3],
    v: &'a [Vec3],
    a: &'a [u32],
    b: &'a [u32],
    stiffness: &'a [f32],
    inv_rest: &'a [f32],
    dashpot: f32,
}

/// Where the kernel writes.
struct Outputs<'a> {
    x: Disjoint<'a, f32>,
    y: Disjoint<'a, f32>,
    z: Disjoint<'a, f32>,
}

/// The force of every spring of `body` at positions `x` and velocities
/// `v` into `forces`, computed at `level` (which the CPU must have: the
/// simulator checks it when it starts).
pub fn spring_forces(
    level: SimdLevel,
    body: &Body,
    x: &[Vec3],
    v: &[Vec3],
    forces: &mut SpringForces,
) {
    assert!(
        level.is_available(),
        "SIMD level {level} is not available on this CPU"
    );
    assert_eq!(x.len(), body.len());
    assert_eq!(v.len(), body.len());
    let springs = body.springs();
    forces.resize(springs.len());
    let inputs = Inputs {
        x,
        v,
        a: &springs.a,
        b: &springs.b,
        stiffness: body.stiffness(),
        inv_rest: body.inv_rest_length(),
        dashpot: body.material().dashpot,
    };
    let out = Outputs {
        x: Disjoint::new(&mut forces.x),
        y: Disjoint::new(&mut forces.y),
        z: Disjoint::new(&mut forces.z),
    };
    for_each_range(springs.len(), |range| {
        // SAFETY: the level was checked above; each spring of `range` is
        // written by this call alone.
        unsafe { dispatch(level, &inputs, range, &out) }
    });
}

/// Runs the kernel of `level` on the springs of `range`.
///
/// # Safety
/// The CPU has `level`; no other call writes the springs of `range`.
unsafe fn dispatch(level: SimdLevel, inputs: &Inputs, range: Range<usize>, out: &Outputs) {
    match level {
        // SAFETY: as this function's contract.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 => unsafe { springs_avx512(inputs, range, out) },
        // SAFETY: as this function's contract.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => unsafe { springs_avx2(inputs, range, out) },
        // SAFETY: as this function's contract.
        _ => unsafe { springs::<4>(inputs, range, out) },
    }
}

/// The 16-lane kernel.
///
/// # Safety
/// As [`dispatch`], with AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn springs_avx512(inputs: &Inputs, range: Range<usize>, out: &Outputs) {
    // SAFETY: as this function's contract.
    unsafe { springs::<16>(inputs, range, out) }
}

/// The 8-lane kernel.
///
/// # Safety
/// As [`dispatch`], with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn springs_avx2(inputs: &Inputs, range: Range<usize>, out: &Outputs) {
    // SAFETY: as this function's contract.
    unsafe { springs::<8>(inputs, range, out) }
}

/// `L` values of `s` from `start`, the last one repeated past its end.
#[inline(always)]
fn block<T: Copy + Default, const L: usize>(s: &[T], start: usize) -> [T; L] {
    match s.get(start..start + L) {
        Some(full) => {
            let mut out = [T::default(); L];
            out.copy_from_slice(full);
            out
        }
        None => {
            let last = s.len() - 1;
            std::array::from_fn(|k| s[(start + k).min(last)])
        }
    }
}

/// The particles `ends` name, gathered from `of` component by component.
///
/// # Safety
/// Every index of `ends` is in bounds of `of`.
#[inline(always)]
unsafe fn gather<const L: usize>(of: &[Vec3], ends: &[u32; L]) -> [[f32; L]; 3] {
    let mut out = [[0.0f32; L]; 3];
    for lane in 0..L {
        // SAFETY: as this function's contract.
        let p = unsafe { *of.get_unchecked(ends[lane] as usize) };
        out[0][lane] = p.x;
        out[1][lane] = p.y;
        out[2][lane] = p.z;
    }
    out
}

/// The forces of the springs of `range`, `L` at a time.
///
/// # Safety
/// No other call writes the springs of `range`.
#[inline(always)]
unsafe fn springs<const L: usize>(k: &Inputs, range: Range<usize>, out: &Outputs) {
    let (a, b) = (&k.a[range.clone()], &k.b[range.clone()]);
    let (stiffness, inv_rest) = (&k.stiffness[range.clone()], &k.inv_rest[range.clone()]);
    // SAFETY: the caller gives this call the springs of `range` alone.
    let (fx, fy, fz) = unsafe {
        (
            out.x.slice(range.clone()),
            out.y.slice(range.clone()),
            out.z.slice(range.clone()),
        )
    };
    for start in (0..a.len()).step_by(L) {
        let (ia, ib): ([u32; L], [u32; L]) = (block(a, start), block(b, start));
        let (y, r): ([f32; L], [f32; L]) = (block(stiffness, start), block(inv_rest, start));
        // SAFETY: a body's springs name its particles only (checked when it
        // is built), and x and v hold one entry per particle. (Scalar loads:
        // AVX2's and AVX-512's gather instructions measured slower on this
        // machine's AMD EPYC, benches/README.md.)
        let (xa, xb, va, vb) = unsafe {
            (
                gather(k.x, &ia),
                gather(k.x, &ib),
                gather(k.v, &ia),
                gather(k.v, &ib),
            )
        };
        let mut f = [[0.0f32; L]; 3];
        for lane in 0..L {
            let (dx, dy, dz) = (
                xb[0][lane] - xa[0][lane],
                xb[1][lane] - xa[1][lane],
                xb[2][lane] - xa[2][lane],
            );
            let (dvx, dvy, dvz) = (
                vb[0][lane] - va[0][lane],
                vb[1][lane] - va[1][lane],
                vb[2][lane] - va[2][lane],
            );
            let len = (dx * dx + dy * dy + dz * dz).sqrt();
            let inv_len = 1.0 / if len > MIN_LENGTH { len } else { MIN_LENGTH };
            let strain = len * r[lane] - 1.0;
            let closing = dvx * dx + dvy * dy + dvz * dz;
            let magnitude = y[lane] * strain + k.dashpot * closing * inv_len;
            let scale = magnitude * inv_len;
            f[0][lane] = scale * dx;
            f[1][lane] = scale * dy;
            f[2][lane] = scale * dz;
        }
        if start + L <= a.len() {
            fx[start..start + L].copy_from_slice(&f[0]);
            fy[start..start + L].copy_from_slice(&f[1]);
            fz[start..start + L].copy_from_slice(&f[2]);
        } else {
            let valid = a.len() - start;
            fx[start..].copy_from_slice(&f[0][..valid]);
            fy[start..].copy_from_slice(&f[1][..valid]);
            fz[start..].copy_from_slice(&f[2][..valid]);
        }
    }
}
