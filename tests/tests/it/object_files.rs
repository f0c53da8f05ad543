//! Objects a user brings as files: particles (.npy or .ply), springs and
//! stiffness; bad files are refused with the file and the problem named.

use deformgen::sim::object::ObjectSpec;
use npyz::WriterBuilder;
use std::path::Path;

fn write_npy<T: npyz::AutoSerialize + Copy>(path: &Path, shape: &[u64], data: &[T]) {
    let file = std::fs::File::create(path).unwrap();
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(file)
        .begin_nd()
        .unwrap();
    writer.extend(data.iter().copied()).unwrap();
    writer.finish().unwrap();
}

/// A 5 x 5 grid 1 cm apart, flattened.
fn grid() -> Vec<f32> {
    (0..25)
        .flat_map(|k| [(k % 5) as f32 * 0.01, (k / 5) as f32 * 0.01, 0.0])
        .collect()
}

fn object(dir: &Path, files: &str) -> Result<deformgen::sim::body::Body, String> {
    let path = dir.join("object.toml");
    std::fs::write(
        &path,
        format!("name = \"mine\"\n[files]\n{files}\n[placement]\nposition = [0.4, 0.0, 0.0]\n"),
    )
    .unwrap();
    ObjectSpec::from_file(&path)
        .and_then(|spec| spec.build())
        .map_err(|e| e.to_string())
}

#[test]
fn particles_springs_and_stiffness_load_from_npy() {
    let dir = tempfile::tempdir().unwrap();
    write_npy(&dir.path().join("p.npy"), &[25, 3], &grid());
    // Built springs.
    let body = object(dir.path(), "particles = \"p.npy\"").unwrap();
    assert_eq!(body.len(), 25);
    assert!(
        body.rest().iter().all(|p| p.x >= 0.4 - 1e-6),
        "placement applied"
    );
    // Given springs and stiffness: a chain along the first row.
    write_npy(
        &dir.path().join("s.npy"),
        &[4, 2],
        &[0i64, 1, 1, 2, 2, 3, 3, 4],
    );
    write_npy(
        &dir.path().join("y.npy"),
        &[4],
        &[1.0e4f32, 2.0e4, 3.0e4, 4.0e4],
    );
    let body = object(
        dir.path(),
        "particles = \"p.npy\"\nsprings = \"s.npy\"\nstiffness = \"y.npy\"",
    )
    .unwrap();
    assert_eq!(body.springs().len(), 4);
    let mut y = body.stiffness().to_vec();
    y.sort_by(f32::total_cmp);
    assert!(
        y.iter()
            .zip([1.0e4, 2.0e4, 3.0e4, 4.0e4])
            .all(|(a, b)| (a - b).abs() < 1.0),
        "{y:?}"
    );
}

#[test]
fn particles_load_from_ply() {
    let dir = tempfile::tempdir().unwrap();
    let points = grid();
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement vertex 25\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    );
    for c in points.chunks(3) {
        text += &format!("{} {} {}\n", c[0], c[1], c[2]);
    }
    std::fs::write(dir.path().join("p.ply"), text).unwrap();
    let body = object(dir.path(), "particles = \"p.ply\"").unwrap();
    assert_eq!(body.len(), 25);
}

#[test]
fn bad_files_are_named_with_their_problem() {
    let dir = tempfile::tempdir().unwrap();
    write_npy(&dir.path().join("p.npy"), &[25, 3], &grid());
    write_npy(&dir.path().join("flat.npy"), &[75], &grid());
    write_npy(
        &dir.path().join("f64.npy"),
        &[25, 3],
        &grid().iter().map(|v| *v as f64).collect::<Vec<_>>(),
    );
    write_npy(&dir.path().join("s3.npy"), &[2, 3], &[0i64, 1, 2, 3, 4, 5]);
    write_npy(&dir.path().join("far.npy"), &[1, 2], &[0i64, 99]);
    std::fs::write(dir.path().join("junk.npy"), b"not an array").unwrap();
    std::fs::write(dir.path().join("p.txt"), b"0 0 0").unwrap();
    let cases = [
        ("particles = \"missing.npy\"", "cannot read"),
        (
            "particles = \"flat.npy\"",
            "flat.npy holds a [75] array, but an N x 3 float32 array was expected",
        ),
        (
            "particles = \"f64.npy\"",
            "f64.npy holds a '<f8' [25, 3] array",
        ),
        (
            "particles = \"junk.npy\"",
            "junk.npy is not a valid npy file",
        ),
        (
            "particles = \"p.txt\"",
            "must be a .npy (N x 3 float32) or .ply file",
        ),
        (
            "particles = \"p.npy\"\nsprings = \"s3.npy\"",
            "s3.npy holds a [2, 3] array",
        ),
        (
            "particles = \"p.npy\"\nsprings = \"far.npy\"",
            "spring 0 joins particle 99, but the body has only 25 particles",
        ),
        (
            "particles = \"p.npy\"\ncolour = \"red\"",
            "unknown field `colour`",
        ),
    ];
    for (files, expected) in cases {
        let message = object(dir.path(), files).unwrap_err();
        assert!(
            message.contains(expected),
            "`{files}`: message `{message}` does not say `{expected}`"
        );
    }
    // Both a shape and files.
    let path = dir.path().join("both.toml");
    std::fs::write(&path, "name = \"both\"\n[shape]\nkind = \"cloth\"\nwidth = 0.1\ndepth = 0.1\nspacing = 0.01\n[files]\nparticles = \"p.npy\"\n").unwrap();
    let message = ObjectSpec::from_file(&path)
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(message.contains("exactly one of [shape]"), "{message}");
}
