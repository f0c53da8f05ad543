//! `deformgen tasks` lists the bundled tasks, each loaded and checked.

use std::process::Command;

#[test]
fn tasks_lists_the_three_bundled_tasks() {
    let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .arg("tasks")
        .output()
        .expect("run deformgen");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for (task, success) in [
        ("rope", "rope_routing"),
        ("toy", "toy_packing"),
        ("cloth", "cloth_folding"),
    ] {
        assert!(
            text.lines()
                .any(|l| l.starts_with(task) && l.contains(success)),
            "{task} missing from:\n{text}"
        );
    }
}

#[test]
fn a_missing_task_folder_is_named() {
    let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(["--assets", "/nonexistent", "tasks"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cannot list tasks in /nonexistent/tasks")
    );
}
