//! The renderer on the bundled rope scene, flat-shaded and as splats: the
//! same bytes on any thread count, and the object moved in the world moves
//! the same way in the front image.

use deformgen::episode::scene::Scene;
use deformgen::render::raster::Image;
use deformgen::render::{RenderOptions, Renderer, RendererKind};
use deformgen::task::spec::Task;
use glam::Vec3;

const ROPE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/tasks/rope.toml");

fn render(task: &Task, shift: Vec3, threads: usize, options: RenderOptions) -> (Image, Image) {
    let mut state = task.body.rest_state();
    for p in &mut state.x {
        *p += shift;
    }
    let scene = Scene::new(task, state).expect("the rope scene");
    let renderer = Renderer::new(task, options).expect("the bundled splats");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let images = pool.install(|| {
        let mut carried = renderer.start(&scene).unwrap();
        renderer.render(&mut carried, &scene)
    });
    (images.front, images.wrist)
}

/// The centroid (column, row) of the pixels of the rope's colour.
fn object_centroid(image: &Image) -> (f64, f64) {
    let (mut sum_u, mut sum_v, mut n) = (0.0, 0.0, 0.0);
    for (i, px) in image.rgb.chunks_exact(3).enumerate() {
        let (r, g, b) = (px[0] as i32, px[1] as i32, px[2] as i32);
        // Orange: red well above green, green well above blue.
        if r > g + 40 && g > b + 20 {
            sum_u += (i % image.width) as f64;
            sum_v += (i / image.width) as f64;
            n += 1.0;
        }
    }
    assert!(n > 50.0, "the rope is hardly visible ({n} pixels)");
    (sum_u / n, sum_v / n)
}

const KINDS: [RendererKind; 2] = [RendererKind::Flat, RendererKind::Splat];

#[test]
fn a_scene_renders_the_same_on_any_thread_count_with_depth_when_asked() {
    let task = Task::from_file(ROPE.as_ref()).unwrap();
    for kind in KINDS {
        same_on_any_thread_count(&task, kind);
    }
}

fn same_on_any_thread_count(task: &Task, kind: RendererKind) {
    let options = RenderOptions {
        size: Some((424, 240)),
        depth: true,
        kind,
    };
    let one = render(task, Vec3::ZERO, 1, options);
    let two = render(task, Vec3::ZERO, 2, options);
    let four = render(task, Vec3::ZERO, 4, options);
    assert!(
        one == two && two == four,
        "the images depend on the thread count"
    );
    let (front, _) = &one;
    assert_eq!(
        (front.width, front.height, front.rgb.len()),
        (424, 240, 424 * 240 * 3)
    );
    let depth = front.depth.as_ref().expect("depth was asked for");
    // The table fills the lower image: finite depths, a few tenths of a metre to a metre and a half away.
    let bottom = depth[239 * 424 + 212];
    assert!(
        bottom.is_finite() && (0.2..1.5).contains(&bottom),
        "{kind:?}: {bottom}"
    );
    let own = RenderOptions {
        kind,
        ..RenderOptions::default()
    };
    let full = render(task, Vec3::ZERO, 2, own).0;
    assert_eq!(
        (full.width, full.height),
        (848, 480),
        "the cameras' own size by default"
    );
}

#[test]
fn the_object_moved_one_way_moves_the_same_way_in_the_front_image() {
    let task = Task::from_file(ROPE.as_ref()).unwrap();
    for kind in KINDS {
        moves_the_same_way(&task, kind);
    }
}

fn moves_the_same_way(task: &Task, kind: RendererKind) {
    let options = RenderOptions {
        size: Some((424, 240)),
        depth: false,
        kind,
    };
    let at = |shift: Vec3| object_centroid(&render(task, shift, 2, options).0);
    let (u0, v0) = at(Vec3::ZERO);
    // The front camera faces the robot from +x: world +y is image right,
    // and moving towards the camera (+x) moves the object down the image.
    let (u_y, v_y) = at(Vec3::new(0.0, 0.05, 0.0));
    assert!(
        u_y > u0 + 5.0 && (v_y - v0).abs() < 3.0,
        "{kind:?} +y: ({u0}, {v0}) -> ({u_y}, {v_y})"
    );
    let (u_x, v_x) = at(Vec3::new(0.05, 0.0, 0.0));
    assert!(
        v_x > v0 + 5.0 && (u_x - u0).abs() < 3.0,
        "{kind:?} +x: ({u0}, {v0}) -> ({u_x}, {v_x})"
    );
}

#[test]
fn a_splat_file_renders_alone_from_a_camera_file_and_bad_input_writes_nothing() {
    use super::common::{deformgen, output_text};
    use deformgen::render::splat::synthetic::scene;
    use deformgen::render::splat::{Backdrop, Camera, RenderSettings, read_ply, write_ply};
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("scene.ply");
    write_ply(&ply, &scene(2000, 3, Vec3::new(0.3, 0.2, 0.2), 4)).unwrap();
    let camera = Camera::looking_at(Vec3::new(0.1, -1.0, 0.5), Vec3::ZERO, Vec3::Z, 60.0, 64, 48);
    let camera_file = dir.path().join("camera.json");
    std::fs::write(&camera_file, serde_json::to_string(&camera.file()).unwrap()).unwrap();
    let out = dir.path().join("out");
    let path = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let (ply_arg, camera_arg, out_arg) = (path(&ply), path(&camera_file), path(&out));
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "--out", &out_arg];
        args.extend_from_slice(extra);
        deformgen(&args)
    };
    // The splats, the camera and the size, then `extra`.
    let splats = |extra: &[&str]| {
        let mut args = vec![
            "--splats",
            &ply_arg,
            "--camera",
            &camera_arg,
            "--size",
            "64x48",
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let done = splats(&["--background", "1,1,1"]);
    assert!(done.status.success(), "{}", output_text(&done));

    // The PNGs are the library's image of the file, byte for byte.
    let (gaussians, _) = read_ply(&ply).unwrap();
    let camera = Camera::read(&camera_file, 64, 48).unwrap();
    let want = deformgen::render::splat::render(
        &[&gaussians],
        &camera,
        Backdrop::Colour([1.0; 3]),
        RenderSettings::default(),
    )
    .unwrap();
    let rgb = image::open(out.join("rgb.png")).unwrap().to_rgb8();
    assert_eq!(rgb.dimensions(), (64, 48));
    assert_eq!(rgb.as_raw(), &want.rgb8());
    let depth = image::open(out.join("depth.png")).unwrap().to_luma16();
    let millimetres: Vec<u16> = want
        .depth
        .iter()
        .map(|d| {
            if d.is_finite() {
                (d * 1000.0).round().clamp(1.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    assert_eq!(depth.as_raw(), &millimetres);
    assert!(millimetres.iter().any(|&d| d > 0) && millimetres.contains(&0));

    // Refused, and nothing written.
    std::fs::remove_dir_all(&out).unwrap();
    let broken = dir.path().join("broken.ply");
    std::fs::write(&broken, b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n").unwrap();
    let refused = run(&[
        "--splats",
        &path(&broken),
        "--camera",
        &camera_arg,
        "--size",
        "64x48",
    ]);
    assert!(!refused.status.success());
    assert!(
        output_text(&refused).contains("no float property `f_dc_0`"),
        "{}",
        output_text(&refused)
    );
    let missing = path(&dir.path().join("nowhere.json"));
    let refused = run(&[
        "--splats", &ply_arg, "--camera", &missing, "--size", "64x48",
    ]);
    assert!(
        output_text(&refused).contains("nowhere.json"),
        "{}",
        output_text(&refused)
    );
    let refused = splats(&["--background", "2,0,0"]);
    assert!(
        output_text(&refused).contains("three numbers in 0..1"),
        "{}",
        output_text(&refused)
    );
    let refused = run(&["--camera", &camera_arg, "--size", "64x48"]);
    assert!(
        output_text(&refused).contains("--splats"),
        "{}",
        output_text(&refused)
    );
    let refused = run(&["--splats", &ply_arg, "--camera", &camera_arg]);
    assert!(
        output_text(&refused).contains("--size"),
        "{}",
        output_text(&refused)
    );
    assert!(!out.exists(), "a refused run wrote {}", out.display());
}

#[test]
fn the_task_chooses_splats_or_flat_shading_and_a_missing_splat_file_is_named() {
    use super::common::{deformgen, output_text};
    let dir = tempfile::tempdir().unwrap();
    let render = |task: &str, out: &str, extra: &[&str]| {
        let out = dir.path().join(out);
        let mut args = vec!["render", "--task", task, "--size", "64x36", "--out"];
        let out_arg = out.to_str().unwrap().to_string();
        args.push(&out_arg);
        args.extend_from_slice(extra);
        (deformgen(&args), out)
    };
    let front = |out: &std::path::Path| std::fs::read(out.join("front.png")).unwrap();
    // The bundled rope names its splats: they are the default.
    let (done, splats) = render("rope", "splats", &[]);
    assert!(done.status.success(), "{}", output_text(&done));
    let (done, named) = render("rope", "named", &["--renderer", "splat"]);
    assert!(done.status.success(), "{}", output_text(&done));
    let (done, flat) = render("rope", "flat", &["--renderer", "flat"]);
    assert!(done.status.success(), "{}", output_text(&done));
    assert_eq!(front(&splats), front(&named));
    assert_ne!(front(&splats), front(&flat));

    // The same task without its [splats]: flat by default, splats refused.
    let text = std::fs::read_to_string(ROPE).unwrap();
    let assets = std::path::Path::new(ROPE)
        .parent()
        .unwrap()
        .parent()
        .unwrap();
    let text = text.replace("\"../", &format!("\"{}/", assets.display()));
    let cut = text.find("[splats]").unwrap();
    let plain = dir.path().join("plain.toml");
    std::fs::write(&plain, &text[..cut]).unwrap();
    let (done, out) = render(plain.to_str().unwrap(), "plain", &[]);
    assert!(done.status.success(), "{}", output_text(&done));
    assert_eq!(front(&out), front(&flat));
    let (refused, out) = render(plain.to_str().unwrap(), "refused", &["--renderer", "splat"]);
    let message = output_text(&refused);
    assert!(!refused.status.success() && !out.exists(), "{message}");
    assert!(
        message.contains("has no splat assets") && message.contains("--renderer flat"),
        "{message}"
    );

    // A splat file that is not there is named, and nothing is written.
    let broken = dir.path().join("broken.toml");
    let background = format!("{}/splats/rope/background.ply", assets.display());
    std::fs::write(&broken, text.replace(&background, "nowhere.ply")).unwrap();
    let (refused, out) = render(broken.to_str().unwrap(), "broken", &[]);
    let message = output_text(&refused);
    assert!(!refused.status.success() && !out.exists(), "{message}");
    let missing = dir.path().join("nowhere.ply");
    assert!(message.contains(missing.to_str().unwrap()), "{message}");

    // A fixture named in [splats.fixtures] that the task does not have.
    let stray = dir.path().join("stray.toml");
    std::fs::write(&stray, text.replace("clip = \"", "clamp = \"")).unwrap();
    let (refused, _) = render(stray.to_str().unwrap(), "stray", &[]);
    let message = output_text(&refused);
    assert!(
        message.contains("splats.fixtures") && message.contains("`clip` has no splat file"),
        "{message}"
    );
}
