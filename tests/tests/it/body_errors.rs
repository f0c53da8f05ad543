//! Bad bodies are refused with an error that names the problem; nothing panics.

use deformgen::sim::body::{Body, BodyArrays, BodyError};
use deformgen::sim::material::{Material, SpringParams};
use glam::Vec3;

fn square() -> Vec<Vec3> {
    vec![
        Vec3::ZERO,
        Vec3::X * 0.01,
        Vec3::Y * 0.01,
        Vec3::new(0.01, 0.01, 0.0),
    ]
}

fn build(arrays: BodyArrays) -> BodyError {
    Body::from_arrays(arrays, &SpringParams::default(), Material::default())
        .expect_err("bad body accepted")
}

fn with_springs(springs: Vec<[u32; 2]>, stiffness: Option<Vec<f32>>) -> BodyArrays {
    BodyArrays {
        positions: square(),
        springs: Some(springs),
        stiffness,
        ..BodyArrays::default()
    }
}

#[test]
fn each_bad_input_names_its_problem() {
    let mut nan = square();
    nan[2].y = f32::NAN;
    let mut inf = square();
    inf[3].z = f32::INFINITY;
    let cases: Vec<(BodyArrays, &str)> = vec![
        (BodyArrays::default(), "no particles"),
        (
            BodyArrays {
                positions: nan,
                ..BodyArrays::default()
            },
            "particle 2 has a non-finite position",
        ),
        (
            BodyArrays {
                positions: inf,
                ..BodyArrays::default()
            },
            "particle 3 has a non-finite position",
        ),
        (
            with_springs(vec![[0, 1], [2, 2]], None),
            "spring 1 joins particles 2 and 2",
        ),
        (
            with_springs(vec![[0, 1], [1, 0]], None),
            "spring 1 joins particles 1 and 0, as spring 0 already does",
        ),
        (
            with_springs(vec![[0, 1], [1, 2]], Some(vec![3e4, -5.0])),
            "spring 1 has stiffness -5",
        ),
        (
            with_springs(vec![[0, 1], [1, 9]], None),
            "spring 1 joins particle 9, but the body has only 4 particles",
        ),
        (
            with_springs(vec![[0, 1]], Some(vec![1.0, 2.0])),
            "stiffness has 2 entries but 1 were expected",
        ),
        (
            BodyArrays {
                positions: square(),
                masses: Some(vec![1.0, 0.0, 1.0, 1.0]),
                ..BodyArrays::default()
            },
            "particle 1 has mass 0",
        ),
    ];
    for (arrays, expected) in cases {
        let message = build(arrays).to_string();
        assert!(
            message.contains(expected),
            "message `{message}` does not say `{expected}`"
        );
    }
    // Zero-length: two particles at one place.
    let mut twins = square();
    twins[1] = twins[0];
    let err = build(BodyArrays {
        positions: twins,
        springs: Some(vec![[0, 1]]),
        ..BodyArrays::default()
    });
    assert!(
        matches!(err, BodyError::ZeroLengthSpring { spring: 0, .. }),
        "{err}"
    );
    // Particles too far apart for any spring.
    let far = vec![Vec3::ZERO, Vec3::X];
    let err = build(BodyArrays {
        positions: far,
        ..BodyArrays::default()
    });
    assert!(
        err.to_string().contains("within the spring radius"),
        "{err}"
    );
    // A bad parameter.
    let params = SpringParams {
        radius: f32::NAN,
        ..SpringParams::default()
    };
    let err = Body::from_rest_positions(&square(), &params, Material::default()).unwrap_err();
    assert!(err.to_string().contains("spring radius is NaN"), "{err}");
}

#[test]
fn loading_a_state_checks_it_and_keeps_the_rest_springs() {
    let body = Body::from_rest_positions(&square(), &SpringParams::default(), Material::default())
        .unwrap();
    let moved: Vec<Vec3> = square().iter().map(|p| *p * 1.5).collect();
    let state = body.state_from_original_order(&moved).unwrap();
    let rest_lengths = body.springs().rest_length.clone();
    assert_eq!(body.positions_in_original_order(&state), moved);
    assert_eq!(body.springs().rest_length, rest_lengths);
    assert!(
        body.state_from_original_order(&moved[..3])
            .unwrap_err()
            .to_string()
            .contains("positions has 3 entries")
    );
    let mut bad = moved.clone();
    bad[0].x = f32::NAN;
    assert!(matches!(
        body.state_from_original_order(&bad),
        Err(BodyError::NonFinitePosition { index: 0, .. })
    ));
}
