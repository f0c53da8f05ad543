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
