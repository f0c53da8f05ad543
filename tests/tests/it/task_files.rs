//! The bundled task files load and check; bad task files are refused with
//! the file and the field named.

use deformgen::task::spec::{Success, Task};
use std::path::{Path, PathBuf};

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/tasks")
        .join(format!("{name}.toml"))
}

#[test]
fn the_bundled_tasks_load() {
    let rope = Task::from_file(&bundled("rope")).unwrap();
    assert!(matches!(rope.success, Success::RopeRouting(_)));
    assert_eq!(rope.spec.fixtures[0].name, "clip");
    let toy = Task::from_file(&bundled("toy")).unwrap();
    let Success::ToyPacking(packing) = &toy.success else {
        panic!("toy criterion")
    };
    assert_eq!(packing.container.half_extents, [0.135, 0.10, 0.065]);
    let cloth = Task::from_file(&bundled("cloth")).unwrap();
    assert!(matches!(cloth.success, Success::ClothFolding(_)));
    assert_eq!(cloth.spec.warping.grasp_k, 10);
    assert_eq!(cloth.spec.augmentation.seed_stride, 1000);
}

/// The rope task file's last lines, after which a table can be added.
const LAST: &str = "size = [0.035, 0.035, 0.03]\nyaw_deg = -2.0";

/// Writes the rope task with `from` replaced by `to`, beside the bundled objects, and loads it.
fn edited(from: &str, to: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled("rope")).unwrap();
    assert!(text.contains(from), "the rope task has no `{from}`");
    let objects = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/objects");
    let text = text
        .replace("../objects/", &format!("{}/", objects.display()))
        .replace(from, to);
    let path = dir.path().join("task.toml");
    std::fs::write(&path, text).unwrap();
    match Task::from_file(&path) {
        Ok(_) => String::new(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_task_files_name_the_file_and_the_field() {
    let cases = [
        (
            "description = \"Route the rope through the clip on the table.\"\n",
            "",
            "missing field `description`",
        ),
        (
            "p_rot = 0.45",
            "p_rot = 0.45\nspeed = 2",
            "unknown field `speed`",
        ),
        ("grasp_k = 5", "grasp_k = \"five\"", "grasp_k"),
        (
            "p_rot = 0.45",
            "p_rot = nan",
            "field `augmentation.p_rot`: NaN is not a probability",
        ),
        (
            "sizes = [0.012, 0.006, 0.003]",
            "sizes = []",
            "field `augmentation.sizes`",
        ),
        ("fx = 427.29", "fx = -1.0", "field `cameras.front`"),
        (
            "rope.toml",
            "nowhere.toml",
            "field `object`: cannot read object file",
        ),
        // The clip moved onto the rope.
        (
            "position = [0.62, 0.05, 0.0]",
            "position = [0.47, 0.05, 0.0]",
            "field `fixtures[0]`: fixture `clip` overlaps the object at rest",
        ),
        (
            "stop_force = 3.0e4",
            "stop_force = 3.0e4\nmin_gap = 0.1",
            "field `gripper`: min_gap 0.1 and max_gap 0.085 must satisfy",
        ),
        (
            "stop_force = 3.0e4",
            "stop_force = 3.0e4\nrelease_force = 5.0e4",
            "release_force 50000 and stop_force 30000",
        ),
        (
            "descent_height = 0.08",
            "descent_height = -0.01",
            "field `warping.descent_height`: -0.01: give a height of 0 or more",
        ),
        (
            "descent_frames = 40",
            "descent_frames = 120",
            "field `warping.descent_frames`: 120: give at least 1 and fewer than approach_frames (120)",
        ),
        // Unknown rule names are refused with the valid ones.
        (
            "rule = \"ours\"",
            "rule = \"lenient\"",
            "unknown variant `lenient`, expected one of `ours`, `paper`, `released-eval`, `released-filter`",
        ),
        (
            "rule = \"released\"\nstop_force",
            "rule = \"firm\"\nstop_force",
            "unknown variant `firm`, expected `ours` or `released`",
        ),
        (
            "contact = \"ours\"",
            "contact = \"sticky\"",
            "unknown variant `sticky`, expected `ours` or `released`",
        ),
        (
            "kind = \"rope_routing\"",
            "kind = \"rope_routeing\"",
            "unknown variant `rope_routeing`",
        ),
        (
            LAST,
            "size = [0.035, 0.035, 0.03]\nyaw_deg = -2.0\n[observation]\nkeypoints = 0",
            "field `observation.keypoints`: 0: give between 1 and the object's 1963 particles",
        ),
        (
            LAST,
            "size = [0.035, 0.035, 0.03]\nyaw_deg = -2.0\n[observation]\nkeypoints = 5000",
            "field `observation.keypoints`: 5000",
        ),
    ];
    for (from, to, expected) in cases {
        let message = edited(from, to);
        assert!(
            message.contains("task.toml"),
            "message `{message}` does not name the file"
        );
        assert!(
            message.contains(expected),
            "message `{message}` does not say `{expected}`"
        );
    }
    assert_eq!(
        edited("name = \"rope\"", "name = \"rope\""),
        "",
        "the unedited file loads"
    );
    assert_eq!(
        edited(
            "descent_height = 0.08\ndescent_frames = 40",
            "descent_height = 0.0\ndescent_frames = 0"
        ),
        "",
        "no descent needs no descent frames"
    );
    assert_eq!(
        edited(
            LAST,
            "size = [0.035, 0.035, 0.03]\nyaw_deg = -2.0\n[observation]\nkeypoints = 8"
        ),
        "",
        "a keypoint count within the particles loads"
    );
}

/// Keypoints are the same on every load, distinct, as many as asked, and
/// spread over the object: every particle of the rope lies within a
/// sixth of its length of one.
#[test]
fn keypoints_are_fixed_per_task_and_cover_the_object() {
    let rope = Task::from_file(&bundled("rope")).unwrap();
    let again = Task::from_file(&bundled("rope")).unwrap();
    assert_eq!(rope.keypoints, again.keypoints);
    let mut indices = rope.keypoints.indices.clone();
    assert_eq!(indices.len(), 32);
    indices.sort();
    indices.dedup();
    assert_eq!(indices.len(), 32, "distinct particles");
    let state = rope.body.rest_state();
    let points: Vec<[f32; 3]> = rope
        .keypoints
        .positions(&state)
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let original = rope.body.positions_in_original_order(&state);
    for (k, &i) in rope.keypoints.indices.iter().enumerate() {
        assert_eq!(original[i as usize].to_array(), points[k], "keypoint {k}");
    }
    let farthest = original
        .iter()
        .map(|p| {
            points
                .iter()
                .map(|q| p.distance(glam::Vec3::from(*q)))
                .fold(f32::MAX, f32::min)
        })
        .fold(0.0, f32::max);
    assert!(
        farthest < 0.75 / 6.0,
        "a particle {farthest} m from every keypoint"
    );
}
