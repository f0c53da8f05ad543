//! The bundled source demonstrations: each is its scripted expert's
//! keyframes expanded, starts from the task's object at rest, and succeeds
//! when replayed with the task's default integrator (and, the rope's in the
//! default run, all three on demand, with the reference integrator). A
//! demonstration that never closes the gripper fails, so the verdicts can
//! go either way.

use deformgen::episode::demo::{Demo, Source};
use deformgen::episode::replay::replay;
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::simulator::SimulatorConfig;
use deformgen::task::spec::Task;
use std::path::{Path, PathBuf};

fn asset(kind: &str, file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets")
        .join(kind)
        .join(file)
}

/// The task and its bundled demonstration.
fn bundled(name: &str) -> (Task, Demo) {
    let task = Task::from_file(&asset("tasks", &format!("{name}.toml"))).unwrap();
    let demo = Demo::from_file(&asset("demos", &format!("{name}.json"))).unwrap();
    (task, demo)
}

#[test]
fn each_demo_is_its_scripts_expansion_from_the_object_at_rest() {
    for name in ["rope", "toy", "cloth"] {
        let (task, demo) = bundled(name);
        let Source::Scripted(script) = &demo.source else {
            panic!("{name}: the bundled demonstrations are scripted")
        };
        assert_eq!(
            &script.commands().unwrap(),
            &demo.commands,
            "{name}: the commands are not the keyframes' expansion; regenerate with `deformgen demo`"
        );
        let path = asset("demos", &format!("{name}.json"));
        let state = demo.initial_state_for(&path, name, &task.body).unwrap();
        assert_eq!(state.x, task.body.rest(), "{name}: not the object at rest");
        let keyframes = asset("demos", &format!("{name}.keyframes.toml"));
        let source = deformgen::episode::keyframes::Script::from_file(&keyframes).unwrap();
        assert_eq!(
            &source, script,
            "{name}: the demo is not made from {keyframes:?}"
        );
    }
}

#[test]
fn every_demo_succeeds_on_replay_with_the_default_integrator() {
    for name in ["rope", "toy", "cloth"] {
        let (task, demo) = bundled(name);
        let state = task.body.rest_state();
        let config = SimulatorConfig::new(task.spec.integrator, 2);
        let episode = replay(&task, state, &demo.commands, config).unwrap();
        println!("{name}: {}", episode.outcome);
        assert!(episode.outcome.success(), "{name}: {}", episode.outcome);
        assert_eq!(episode.history.len(), demo.commands.len());
    }
}

#[test]
fn the_rope_demo_without_a_grasp_fails() {
    let (task, mut demo) = bundled("rope");
    for command in &mut demo.commands {
        command[7] = 0.0;
    }
    let config = SimulatorConfig::new(task.spec.integrator, 2);
    let episode = replay(&task, task.body.rest_state(), &demo.commands, config).unwrap();
    println!("rope, never grasped: {}", episode.outcome);
    assert!(!episode.outcome.success());
}

/// The rope's default is `xpbd`: its demonstration succeeds under the
/// reference too (the toy's and the cloth's default is the reference).
#[test]
fn the_rope_demo_succeeds_on_replay_with_phystwin_too() {
    let (task, demo) = bundled("rope");
    let config = SimulatorConfig::new(IntegratorKind::Phystwin, 2);
    let episode = replay(&task, task.body.rest_state(), &demo.commands, config).unwrap();
    println!("rope, phystwin: {}", episode.outcome);
    assert!(episode.outcome.success(), "rope: {}", episode.outcome);
}
