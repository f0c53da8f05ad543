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
            "position = [0.59, 0.05, 0.0]",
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
}
