//! The renderer on the bundled rope scene: the same bytes on any thread
//! count, and the object moved in the world moves the same way in the
//! front image.

use deformgen::episode::scene::Scene;
use deformgen::render::raster::Image;
use deformgen::render::{RenderOptions, Renderer};
use deformgen::task::spec::Task;
use glam::Vec3;

const ROPE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/tasks/rope.toml");

fn render(task: &Task, shift: Vec3, threads: usize, options: RenderOptions) -> (Image, Image) {
    let mut state = task.body.rest_state();
    for p in &mut state.x {
        *p += shift;
    }
    let scene = Scene::new(task, state).expect("the rope scene");
    let renderer = Renderer::new(task, options);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let images = pool.install(|| renderer.render(&scene));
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

#[test]
fn a_scene_renders_the_same_on_any_thread_count_with_depth_when_asked() {
    let task = Task::from_file(ROPE.as_ref()).unwrap();
    let options = RenderOptions {
        size: Some((424, 240)),
        depth: true,
    };
    let one = render(&task, Vec3::ZERO, 1, options);
    let two = render(&task, Vec3::ZERO, 2, options);
    let four = render(&task, Vec3::ZERO, 4, options);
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
        "{bottom}"
    );
    let full = render(&task, Vec3::ZERO, 2, RenderOptions::default()).0;
    assert_eq!(
        (full.width, full.height),
        (848, 480),
        "the cameras' own size by default"
    );
}

#[test]
fn the_object_moved_one_way_moves_the_same_way_in_the_front_image() {
    let task = Task::from_file(ROPE.as_ref()).unwrap();
    let options = RenderOptions {
        size: Some((424, 240)),
        depth: false,
    };
    let at = |shift: Vec3| object_centroid(&render(&task, shift, 2, options).0);
    let (u0, v0) = at(Vec3::ZERO);
    // The front camera faces the robot from +x: world +y is image right,
    // and moving towards the camera (+x) moves the object down the image.
    let (u_y, v_y) = at(Vec3::new(0.0, 0.05, 0.0));
    assert!(
        u_y > u0 + 5.0 && (v_y - v0).abs() < 3.0,
        "+y: ({u0}, {v0}) -> ({u_y}, {v_y})"
    );
    let (u_x, v_x) = at(Vec3::new(0.05, 0.0, 0.0));
    assert!(
        v_x > v0 + 5.0 && (u_x - u0).abs() < 3.0,
        "+x: ({u0}, {v0}) -> ({u_x}, {v_x})"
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
        &gaussians,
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
