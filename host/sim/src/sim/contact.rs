//! The contact response shared by both integrators: restitution along the
//! normal and Coulomb friction on the tangent, PhysTwin's rule.

use glam::Vec3;

/// Relative normal speeds below this do not count as approaching (m/s), as in PhysTwin.
pub const APPROACH_EPS: f32 = 1e-4;

/// Fraction of the tangential motion that survives a contact whose normal
/// change is `normal_change`: `max(0, 1 - mu * normal_change / |tangential|)`.
/// Velocities or displacements alike: the rule is the same at either level.
#[inline]
pub fn friction_scale(mu: f32, normal_change: f32, tangential: f32) -> f32 {
    (1.0 - mu * normal_change / tangential.max(1e-6)).max(0.0)
}

/// The relative velocity after an impact: `v_rel` (particle minus obstacle)
/// against a surface whose unit normal `n` points towards the particle.
/// An approaching normal part is reflected with restitution `e`, and friction
/// `mu` removes tangential speed in proportion to the normal impulse
/// `(1 + e) |v_n|`. A separating velocity is returned unchanged.
#[inline]
pub fn impact_response(v_rel: Vec3, n: Vec3, e: f32, mu: f32) -> Vec3 {
    if v_rel.dot(n) >= 0.0 {
        return v_rel;
    }
    margin_response(v_rel, n, e, mu)
}

/// The relative velocity after Real2Sim-Eval's mesh contact, for a
/// particle anywhere within the margin, approaching or not: the normal part
/// reversed and scaled by `e`, the tangential part reduced by friction `mu`
/// in proportion to `(1 + e) |v_n|`.
#[inline]
pub fn margin_response(v_rel: Vec3, n: Vec3, e: f32, mu: f32) -> Vec3 {
    let v_normal = v_rel.dot(n) * n;
    let v_tangent = v_rel - v_normal;
    let a = friction_scale(mu, (1.0 + e) * v_normal.length(), v_tangent.length());
    -e * v_normal + a * v_tangent
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impact_reflects_with_restitution_and_friction_stops_slow_slides() {
        let n = Vec3::Z;
        let out = impact_response(Vec3::new(0.0, 0.0, -1.0), n, 0.5, 0.3);
        assert!((out - Vec3::new(0.0, 0.0, 0.5)).length() < 1e-6);
        // Tangential 0.1 against a normal impulse of 1.5 with mu 0.3: stopped.
        let out = impact_response(Vec3::new(0.1, 0.0, -1.0), n, 0.5, 0.3);
        assert!(out.x.abs() < 1e-6);
        // Fast slide: reduced by mu * 1.5 = 0.45.
        let out = impact_response(Vec3::new(2.0, 0.0, -1.0), n, 0.5, 0.3);
        assert!((out.x - 1.55).abs() < 1e-5, "{out}");
        // Separating: untouched.
        assert_eq!(
            impact_response(Vec3::new(1.0, 0.0, 0.2), n, 0.5, 0.3),
            Vec3::new(1.0, 0.0, 0.2)
        );
        // The released rule answers a separating particle too: its normal part reversed.
        let out = margin_response(Vec3::new(1.0, 0.0, 0.2), n, 0.5, 0.3);
        assert!(
            (out - Vec3::new(1.0 - 0.3 * 1.5 * 0.2, 0.0, -0.1)).length() < 1e-6,
            "{out}"
        );
        // With no restitution (the fingers), the particle keeps to the surface.
        assert_eq!(
            margin_response(Vec3::new(0.0, 0.0, 0.4), n, 0.0, 1.0).z,
            0.0
        );
    }
}
