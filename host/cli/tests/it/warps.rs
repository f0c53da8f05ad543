//! The warp plugins, built as users build them, on constructed states: no
//! displacement, a pure translation, a rigid turn and shift, and degenerate
//! input; and the bare `deformgen warp` command.

use crate::common::{METHODS, output_text, warp_plugins};
use deformgen::plugin::resolve;
use deformgen::plugin::{CallError, Plugin};
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::plugin::author::WarpInput;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn plugin(method: &str) -> Plugin {
    Plugin::load(
        &resolve(method, warp_plugins()),
        PluginKind::Warp,
        &std::env::temp_dir(),
    )
    .unwrap()
}

/// A 20 x 20 cm sheet of 400 particles with a 4 cm bump, on the table at (0.45, 0).
fn state() -> Vec<[f32; 3]> {
    (0..400)
        .map(|k| {
            let (i, j) = ((k % 20) as f32, (k / 20) as f32);
            let (x, y) = (0.35 + 0.01 * i, -0.1 + 0.01 * j);
            let bump = 0.04 * (-((x - 0.45).powi(2) + y.powi(2)) / 0.003).exp();
            [x, y, 0.005 + bump]
        })
        .collect()
}

/// A 60-frame trajectory over the sheet: down, across, up, the tool pointing down and turning.
fn trajectory() -> Vec<[f32; 8]> {
    (0..60)
        .map(|t| {
            let s = t as f64 / 59.0;
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5 * s)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
            let q = q.quaternion();
            [
                (0.38 + 0.15 * s) as f32,
                (0.05 - 0.1 * s) as f32,
                (0.12 - 0.08 * (std::f64::consts::PI * s).sin()) as f32,
                q.w as f32,
                q.i as f32,
                q.j as f32,
                q.k as f32,
                if s > 0.3 { 1.0 } else { 0.0 },
            ]
        })
        .collect()
}

fn warp(method: &str, target: &[[f32; 3]], params: &str) -> Result<Vec<[f32; 8]>, CallError> {
    let (source, trajectory) = (state(), trajectory());
    let mut out = trajectory.clone();
    let input = WarpInput {
        source: &source,
        target,
        trajectory: &trajectory,
        params,
    };
    plugin(method).warp(&input, &mut out)?;
    Ok(out)
}

fn rotation(c: &[f32; 8]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(
        c[3] as f64,
        c[4] as f64,
        c[5] as f64,
        c[6] as f64,
    ))
}

/// Largest position error (m) and rotation error (rad) of `out` against `expected`.
fn errors(out: &[[f32; 8]], expected: &[[f32; 8]]) -> (f64, f64) {
    out.iter()
        .zip(expected)
        .fold((0.0f64, 0.0f64), |(p, r), (a, b)| {
            let dp = (0..3)
                .map(|k| ((a[k] - b[k]) as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            (p.max(dp), r.max(rotation(a).angle_to(&rotation(b))))
        })
}

/// `trajectory()` moved by the turn `yaw` about world z at the origin and the shift `d`.
fn moved(yaw: f64, d: [f32; 3]) -> (Vec<[f32; 3]>, Vec<[f32; 8]>) {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let apply = |p: Vector3<f64>| turn * p + Vector3::new(d[0] as f64, d[1] as f64, d[2] as f64);
    let target = state()
        .iter()
        .map(|p| {
            let m = apply(Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            [m.x as f32, m.y as f32, m.z as f32]
        })
        .collect();
    let expected = trajectory()
        .iter()
        .map(|c| {
            let p = apply(Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64));
            let mut q = *(turn * rotation(c)).quaternion();
            if q.dot(rotation(c).quaternion()) < 0.0 {
                q = -q;
            }
            [
                p.x as f32, p.y as f32, p.z as f32, q.w as f32, q.i as f32, q.j as f32, q.k as f32,
                c[7],
            ]
        })
        .collect();
    (target, expected)
}

#[test]
fn no_displacement_gives_the_trajectory_back() {
    for method in METHODS {
        let out = warp(method, &state(), "{}").unwrap();
        let (p, r) = errors(&out, &trajectory());
        println!("{method}: zero displacement, position error {p:.2e} m, rotation {r:.2e} rad");
        assert!(p < 1e-5 && r < 1e-4, "{method}: {p} m, {r} rad");
    }
}

#[test]
fn a_translation_translates_and_leaves_rotations_alone() {
    let (target, expected) = moved(0.0, [0.05, -0.02, 0.0]);
    for (method, params) in [
        ("field", r#"{"method": {"jacobian": "affine"}}"#),
        ("local-rigid", "{}"),
        ("tps", "{}"),
    ] {
        let (p, r) = errors(&warp(method, &target, params).unwrap(), &expected);
        println!("{method}: translation, position error {p:.2e} m, rotation {r:.2e} rad");
        assert!(p < 1e-4 && r < 1e-3, "{method}: {p} m, {r} rad");
    }
    let paper = warp("field", &target, r#"{"method": {"jacobian": "paper"}}"#).unwrap();
    let (p, r) = errors(&paper, &expected);
    println!(
        "field, paper Jacobian: translation, position error {p:.2e} m, induced rotation {:.1} degrees",
        r.to_degrees()
    );
    // The paper's intercept-free fit places the tool exactly but reads a
    // pure translation as a turn (42 degrees here): why `affine` is ours.
    assert!(p < 1e-4, "paper Jacobian position error {p} m");
    assert!(
        r.to_degrees() > 10.0,
        "paper Jacobian induced {} degrees",
        r.to_degrees()
    );
    let identity = warp("identity", &target, "{}").unwrap();
    assert_eq!(identity, trajectory());
    // The issue's scene: a flat sheet moved 5 cm, the gripper 10 cm above it.
    let flat: Vec<[f32; 3]> = state().iter().map(|p| [p[0], p[1], 0.005]).collect();
    let shifted: Vec<[f32; 3]> = flat.iter().map(|p| [p[0] + 0.05, p[1], p[2]]).collect();
    let above = [[0.45f32, 0.0, 0.105, 0.0, 1.0, 0.0, 0.0, 0.0]];
    for jacobian in ["paper", "affine"] {
        let mut out = above.to_vec();
        let params = format!(r#"{{"method": {{"jacobian": "{jacobian}"}}}}"#);
        let input = WarpInput {
            source: &flat,
            target: &shifted,
            trajectory: &above,
            params: &params,
        };
        plugin("field").warp(&input, &mut out).unwrap();
        let turned = rotation(&out[0])
            .angle_to(&rotation(&above[0]))
            .to_degrees();
        println!(
            "field, {jacobian} Jacobian: flat sheet moved 5 cm, gripper 10 cm above turns {turned:.1} degrees"
        );
        if jacobian == "affine" {
            assert!(turned < 1e-3, "{turned}");
        } else {
            // 14 degrees measured: the paper's fit turns the gripper above a moved sheet.
            assert!(turned > 5.0, "paper Jacobian turned {turned} degrees");
        }
    }
}

#[test]
fn a_rigid_turn_and_shift_moves_the_trajectory_rigidly() {
    let (target, expected) = moved(0.3, [0.04, 0.03, 0.0]);
    for method in ["local-rigid", "tps"] {
        let (p, r) = errors(&warp(method, &target, "{}").unwrap(), &expected);
        println!("{method}: rigid move, position error {p:.2e} m, rotation {r:.2e} rad");
        assert!(p < 1e-4 && r < 1e-3, "{method}: {p} m, {r} rad");
    }
    let field = warp("field", &target, r#"{"method": {"jacobian": "affine"}}"#).unwrap();
    let (p, r) = errors(&field, &expected);
    println!("field (affine): rigid move, IDW position error {p:.3} m, rotation {r:.2e} rad");
    // Inverse-distance weights blend the turning field's displacements, so
    // the position is off by a measured 2.5 cm here; the bound keeps it there.
    assert!(p < 0.03, "field position error under a rigid move: {p} m");
    assert!(
        r < 1e-4,
        "the affine Jacobian of a rigid field is its rotation: {r}"
    );
    for out in [&field] {
        for c in out.iter() {
            let norm = c[3..7].iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-5, "unit quaternions, wxyz");
        }
    }
}

/// A target state, a trajectory and what the error must say.
type Case<'a> = (&'a [[f32; 3]], &'a [[f32; 8]], &'static str);

#[test]
fn degenerate_input_is_refused_or_handled_and_never_gives_nan() {
    // Fewer particles than K, coincident and collinear neighbours.
    let line: Vec<[f32; 3]> = (0..3).map(|k| [0.4 + 0.01 * k as f32, 0.0, 0.0]).collect();
    let same = vec![[0.4f32, 0.0, 0.0]; 3];
    let trajectory = trajectory();
    for (name, source) in [("collinear", &line), ("coincident", &same)] {
        let target: Vec<[f32; 3]> = source.iter().map(|p| [p[0] + 0.01, p[1], p[2]]).collect();
        for method in ["field", "local-rigid"] {
            let mut out = trajectory.clone();
            let input = WarpInput {
                source,
                target: &target,
                trajectory: &trajectory,
                params: r#"{"k": 50}"#,
            };
            match plugin(method).warp(&input, &mut out) {
                Ok(()) => {
                    assert!(
                        out.iter().flatten().all(|v| v.is_finite()),
                        "{method} {name}"
                    );
                    let (p, _) = errors(&out[..1], &trajectory[..1]);
                    assert!((p - 0.01).abs() < 1e-5, "{method} {name}: shifted by {p}");
                }
                Err(e) => panic!("{method} on {name} neighbours: {e}"),
            }
        }
    }
    // One frame.
    let one = &trajectory[..1];
    for method in METHODS {
        let mut out = one.to_vec();
        let (source, target) = (state(), moved(0.1, [0.01, 0.0, 0.0]).0);
        let input = WarpInput {
            source: &source,
            target: &target,
            trajectory: one,
            params: r#"{"decay": {"kind": "linear"}}"#,
        };
        plugin(method).warp(&input, &mut out).unwrap();
        assert!(out[0].iter().all(|v| v.is_finite()), "{method}");
    }
    // NaN anywhere, and mismatched states.
    let mut nan_state = state();
    nan_state[7][1] = f32::NAN;
    let mut nan_pose = trajectory.clone();
    nan_pose[3][4] = f32::NAN;
    for method in METHODS {
        let source = state();
        let cases: [Case; 3] = [
            (
                &nan_state,
                &trajectory,
                "target state's particle 7 is not finite",
            ),
            (&source[..399], &trajectory, "particles"),
            (&source, &nan_pose, "not finite"),
        ];
        for (target, poses, expected) in cases {
            let mut out = poses.to_vec();
            let input = WarpInput {
                source: &source,
                target,
                trajectory: poses,
                params: "{}",
            };
            let err = plugin(method)
                .warp(&input, &mut out)
                .map(|_| "no error".to_string())
                .unwrap_or_else(|e| e.to_string());
            assert!(err.contains(expected), "{method}: {err}");
        }
        let mut out = trajectory.clone();
        let input = WarpInput {
            source: &nan_state,
            target: &source,
            trajectory: &trajectory,
            params: "{}",
        };
        let err = plugin(method)
            .warp(&input, &mut out)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("source state's particle 7 is not finite"),
            "{method}: {err}"
        );
    }
}

#[test]
fn bare_warp_writes_the_warped_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, shape: &[u64], data: Vec<f32>| {
        let path = dir.path().join(name);
        deformgen::io::npy::write_f32(&path, shape, &data).unwrap();
        path
    };
    let (target, expected) = moved(0.0, [0.05, -0.02, 0.0]);
    let a = write("a.npy", &[400, 3], state().into_iter().flatten().collect());
    let b = write("b.npy", &[400, 3], target.into_iter().flatten().collect());
    let c = write(
        "c.npy",
        &[60, 8],
        trajectory().into_iter().flatten().collect(),
    );
    let out = dir.path().join("d.npy");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_deformgen"))
            .arg("warp")
            .args(["--source-state", a.to_str().unwrap()])
            .args(["--target-state", b.to_str().unwrap()])
            .args(["--trajectory", c.to_str().unwrap()])
            .args(["--plugins", warp_plugins().to_str().unwrap()])
            .args(["--phases", "none", "--out", out.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    let ok = run(&[
        "--method",
        "field",
        "--jacobian",
        "affine",
        "--decay",
        "exp:0.0",
        "--rotation",
        "full",
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let bytes = std::fs::read(&out).unwrap();
    let array = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(array.shape(), &[60, 8]);
    let values = array.into_vec::<f32>().unwrap();
    let warped: Vec<[f32; 8]> = values
        .chunks_exact(8)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect();
    let (p, r) = errors(&warped, &expected);
    assert!(p < 1e-4 && r < 1e-3, "{p} {r}");
    let bad = run(&["--method", "field", "--decay", "exp:fast"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--decay exp:fast"));
    // An option the method does not have is refused by the plugin, a
    // rotation mode that does not exist by the host.
    let wrong = run(&["--method", "tps", "--jacobian", "paper"]);
    assert!(!wrong.status.success());
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("unknown field `jacobian`"));
    let sideways = run(&["--method", "field", "--rotation", "sideways"]);
    assert!(!sideways.status.success());
    assert!(
        String::from_utf8_lossy(&sideways.stderr)
            .contains("--rotation sideways: write full, yaw or none")
    );
    let perturb = run(&["--method", "nonexistent"]);
    assert!(String::from_utf8_lossy(&perturb.stderr).contains("no plugin library at"));
}

#[test]
fn synthesis_builds_the_four_phases_around_the_warped_grasp() {
    use deformgen::episode::demo::{Demo, grasp_frame};
    use deformgen::pipeline::preset::Preset;
    use deformgen::pipeline::synthesis::{Method, synthesise};
    use deformgen::task::spec::Task;
    let assets = std::path::Path::new(crate::common::WORKSPACE).join("assets");
    let task = Task::from_file(&assets.join("tasks/rope.toml")).unwrap();
    let demo = Demo::from_file(&assets.join("demos/rope.json")).unwrap();
    let source: Vec<[f32; 3]> = demo.initial_state.clone();
    let shift = [0.03f32, -0.02, 0.0];
    let target: Vec<[f32; 3]> = source
        .iter()
        .map(|p| [p[0] + shift[0], p[1] + shift[1], p[2]])
        .collect();
    let w = &task.spec.warping;
    let grasp = grasp_frame(&demo.commands).unwrap();
    for name in METHODS {
        let method = Method::new(name, Preset::Default, w);
        let made = synthesise(&plugin(name), &method, w, &source, &target, &demo.commands).unwrap();
        let p = made.phases;
        assert_eq!(
            (p.grasp, p.rotate, p.manipulation, p.end),
            (120, 150, 180, 480),
            "{name}"
        );
        assert_eq!(made.commands.len(), 480);
        let c = &made.commands;
        assert!(
            c[..120].iter().all(|f| f[7] == 0.0),
            "{name}: open while approaching"
        );
        assert!(
            c[121][7] > c[120][7] && c[149][7] == demo.commands[grasp][7],
            "{name}: ramp"
        );
        assert_eq!(&c[120][..3], &c[149][..3], "{name}: still while grasping");
        // Under `default` the approach ends straight down onto the grasp.
        let descent_start = 120 - w.descent_frames;
        assert!(
            c[descent_start..120]
                .iter()
                .all(|f| (f[0] - c[120][0]).abs() < 1e-6 && (f[1] - c[120][1]).abs() < 1e-6),
            "{name}: the descent is vertical"
        );
        let lift = c[descent_start - 1][2] - c[120][2];
        assert!(
            (lift as f64 - w.descent_height).abs() < 1e-5,
            "{name}: the descent starts {lift} m above the grasp"
        );
        let expected = if name == "identity" {
            [0.0, 0.0]
        } else {
            [shift[0], shift[1]]
        };
        for k in 0..2 {
            let moved = c[120][k] - demo.commands[grasp][k];
            assert!(
                (moved - expected[k]).abs() < 2e-3,
                "{name}: grasp moved {moved} along {k}"
            );
        }
        // The last manipulation frame is the demo's last, warped.
        let last = demo.commands.last().unwrap();
        let end_shift = c[479][0] - last[0];
        println!(
            "{name}: grasp at {:?}, end moved {end_shift:.4} m in x",
            &c[120][..3]
        );
        // The default profile's decay brings the offset back by the end: the
        // rope is routed into the fixed clip where the demonstration put it.
        for k in 0..3 {
            let end = c[479][k] - last[k];
            assert!(end.abs() < 1e-3, "{name}: the end moved {end} along {k}");
        }
        assert!(c.iter().flatten().all(|v| v.is_finite()));
    }
    // The released code's approach is the straight line from the first pose.
    let method = Method::new("field", Preset::Released, w);
    let c = synthesise(
        &plugin("field"),
        &method,
        w,
        &source,
        &target,
        &demo.commands,
    )
    .unwrap()
    .commands;
    for (k, (first, grasped)) in demo.commands[0].iter().zip(&c[119]).take(3).enumerate() {
        let midway = (first + grasped) / 2.0;
        assert!(
            (c[59][k] - midway).abs() < 1e-5,
            "released: frame 60 is off the straight line along {k}"
        );
    }
}

#[test]
fn warp_over_a_perturb_folder_writes_trajectories_an_index_figures_and_gaps() {
    use deformgen::episode::demo::Demo;
    use deformgen::io::npy::write_f32;
    let assets = std::path::Path::new(crate::common::WORKSPACE).join("assets");
    let demo = Demo::from_file(&assets.join("demos/rope.json")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let states = dir.path().join("states");
    std::fs::create_dir_all(&states).unwrap();
    let flat = |points: &[[f32; 3]]| points.iter().flatten().copied().collect::<Vec<f32>>();
    let n = demo.initial_state.len() as u64;
    write_f32(
        &states.join("source.npy"),
        &[n, 3],
        &flat(&demo.initial_state),
    )
    .unwrap();
    let mut index = String::new();
    for i in 0..2u64 {
        let moved: Vec<[f32; 3]> = demo
            .initial_state
            .iter()
            .map(|p| [p[0] + 0.01 * i as f32, p[1] - 0.02, p[2]])
            .collect();
        let file = format!("state_{i:06}.npy");
        write_f32(&states.join(&file), &[n, 3], &flat(&moved)).unwrap();
        let line = serde_json::json!({
            "index": i, "seed": i, "strategy": "rigid-grid",
            "plugin": {"name": "rigid-grid", "version": "0.1.0"},
            "parameters": {}, "file": file, "wall_time_s": 0.1
        });
        index.push_str(&format!("{line}\n"));
    }
    std::fs::write(states.join("index.jsonl"), index).unwrap();
    let out = dir.path().join("warped");
    let deformgen = env!("CARGO_BIN_EXE_deformgen");
    let run = std::process::Command::new(deformgen)
        .args([
            "warp", "--task", "rope", "--method", "field", "--preset", "paper",
        ])
        .args(["--plugins", warp_plugins().to_str().unwrap()])
        .arg("--states")
        .arg(&states)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(out.join("index.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[1]["state"], 1);
    assert_eq!(lines[1]["preset"], "paper");
    assert_eq!(lines[1]["phases"]["manipulation"], 180);
    assert_eq!(lines[1]["plugin"]["name"], "field");
    let bytes = std::fs::read(out.join("traj_000001.npy")).unwrap();
    assert_eq!(npyz::NpyFile::new(&bytes[..]).unwrap().shape(), &[480, 8]);
    let figures = dir.path().join("figures");
    let drawn = std::process::Command::new(deformgen)
        .args(["analyze", "--count", "1", "--trajectories"])
        .arg(&out)
        .arg("--out")
        .arg(&figures)
        .output()
        .unwrap();
    assert!(
        drawn.status.success(),
        "{}",
        String::from_utf8_lossy(&drawn.stderr)
    );
    let png = std::fs::read(figures.join("warp_000000.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(
        !figures.join("warp_000001.png").exists(),
        "--count 1 draws one"
    );
    // A run against itself: no gap; the grasp moved by the state's shift.
    let analyze_gap = |against: &std::path::Path| {
        std::process::Command::new(deformgen)
            .args(["analyze", "--count", "0", "--trajectories"])
            .arg(&out)
            .arg("--against")
            .arg(against)
            .arg("--out")
            .arg(&figures)
            .output()
            .unwrap()
    };
    let same = analyze_gap(&out);
    assert!(same.status.success(), "{}", output_text(&same));
    let gaps: serde_json::Value =
        serde_json::from_slice(&std::fs::read(figures.join("trajectory_gap.json")).unwrap())
            .unwrap();
    assert_eq!(gaps["summary"]["states"], 2, "{gaps}");
    for phase in gaps["per_state"]["1"].as_array().unwrap() {
        assert_eq!(phase["max_gap_m"], 0.0, "{phase}");
        assert_eq!(phase["max_angle_deg"], 0.0, "{phase}");
        if phase["phase"] == "grasp" {
            let shift = phase["mean_shift_m"].as_f64().unwrap();
            assert!((shift - 0.0005f64.sqrt()).abs() < 1e-3, "{phase}");
        }
    }
    // Against a run whose state 1 is another state: refused, naming it.
    let other = dir.path().join("warped-other");
    std::fs::create_dir_all(&other).unwrap();
    for entry in std::fs::read_dir(&out).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, other.join(path.file_name().unwrap())).unwrap();
    }
    let index = std::fs::read_to_string(out.join("index.jsonl"))
        .unwrap()
        .replace("state_000001.npy", "state_000000.npy");
    std::fs::write(other.join("index.jsonl"), index).unwrap();
    let refused = analyze_gap(&other);
    assert!(!refused.status.success());
    assert!(
        output_text(&refused).contains("state 1: the two runs warped to different target states"),
        "{}",
        output_text(&refused)
    );
    let neither = std::process::Command::new(deformgen)
        .args(["warp", "--method", "field", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&neither.stderr).contains("give --task and --states"));
}

/// A 6 x 6 cm sheet on the table at the origin whose half at x < 0 is
/// shifted 5 cm along y; the rest stays.
fn half_shifted_sheet() -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let source: Vec<[f32; 3]> = (0..31 * 31)
        .map(|k| {
            let (i, j) = ((k % 31) as f32, (k / 31) as f32);
            [-0.03 + 0.002 * i, -0.03 + 0.002 * j, 0.005]
        })
        .collect();
    let target = source
        .iter()
        .map(|p| {
            if p[0] < 0.0 {
                [p[0], p[1] + 0.05, p[2]]
            } else {
                *p
            }
        })
        .collect();
    (source, target)
}

#[test]
fn the_flange_query_moves_the_tool_by_the_mean_displacement_and_the_tcp_query_by_the_local_one() {
    let (source, target) = half_shifted_sheet();
    let mean: f64 = source
        .iter()
        .zip(&target)
        .map(|(s, t)| (t[1] - s[1]) as f64)
        .sum::<f64>()
        / source.len() as f64;
    // The tool centre point on the shifted half, pointing down.
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let q = down.quaternion();
    let tool = [
        -0.015f32, 0.0, 0.006, q.w as f32, q.i as f32, q.j as f32, q.k as f32, 0.0,
    ];
    let trajectory = vec![tool; 3];
    let run_on = |trajectory: &[[f32; 8]], method: &str, query: &str, k: Option<usize>| {
        let k = k.map_or(String::new(), |k| format!(r#", "k": {k}"#));
        // The rotation mode is the field's; the local rigid transfer turns about z only.
        let params = format!(r#"{{"method": {{"query": "{query}"}}, "rotation": "none"{k}}}"#);
        let mut out = trajectory.to_vec();
        let input = WarpInput {
            source: &source,
            target: &target,
            trajectory,
            params: &params,
        };
        plugin(method).warp(&input, &mut out).unwrap();
        let t = trajectory[0];
        [out[0][0] - t[0], out[0][1] - t[1], out[0][2] - t[2]]
    };
    let run = |method: &str, query: &str, k: Option<usize>| run_on(&trajectory, method, query, k);
    let flange = run("field", "flange", None);
    let tcp = run("field", "tcp", None);
    let tcp_near = run("field", "tcp", Some(5));
    println!(
        "mean {mean:.4}; K = N at the flange moved {flange:?}, at the tcp {tcp:?}; K = 5 at the tcp {tcp_near:?}"
    );
    assert!(
        (flange[1] as f64 - mean).abs() < 1e-3 && flange[0].abs() < 1e-3,
        "flange: {flange:?} against the mean {mean}"
    );
    // The flange lies 0.172 m above the tool centre point: the same offset after the warp.
    assert!(flange[2].abs() < 1e-6, "{flange:?}");
    // At the tool centre point the weights favour the particles under it:
    // K = 5 gives the local 5 cm, and K = N is pulled well past the mean towards it.
    assert!(
        (tcp_near[1] - 0.05).abs() < 1e-3,
        "tcp, K = 5: {tcp_near:?}"
    );
    assert!(
        tcp[1] as f64 > mean + 5e-3,
        "tcp, K = N: {tcp:?} against the mean {mean}"
    );
    // DG* picks its particles at the flange too: with the tool tilted 60
    // degrees the flange hangs over the unshifted half, and DG* follows it.
    let tilted = (UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 60f64.to_radians()) * down)
        .into_inner();
    let mut leaning = tool;
    leaning[3..7].copy_from_slice(&[tilted.w, tilted.i, tilted.j, tilted.k].map(|v| v as f32));
    let leaning = vec![leaning; 3];
    let near_flange = run_on(&leaning, "local-rigid", "flange", None);
    let near_tcp = run_on(&leaning, "local-rigid", "tcp", None);
    println!("DG*, tool tilted 60 degrees: flange query {near_flange:?}, tcp query {near_tcp:?}");
    assert!((near_tcp[1] - 0.05).abs() < 1e-3, "{near_tcp:?}");
    assert!(near_flange[1].abs() < 1e-3, "{near_flange:?}");
}

#[test]
fn the_bare_warp_refuses_unknown_presets_and_queries_with_the_valid_ones() {
    let deformgen = env!("CARGO_BIN_EXE_deformgen");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.npy");
    for (flag, value, valid) in [
        ("--preset", "fancy", "default, paper, yawonly, released"),
        ("--query", "elbow", "tcp, flange"),
    ] {
        let run = std::process::Command::new(deformgen)
            .args(["warp", "--method", "field", "--phases", "none", flag, value])
            .args([
                "--source-state",
                "a.npy",
                "--target-state",
                "b.npy",
                "--trajectory",
                "c.npy",
            ])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success());
        assert!(stderr.contains(value) && stderr.contains(valid), "{stderr}");
        assert!(!out.exists(), "nothing written");
    }
}
