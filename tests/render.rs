//! The pictures through the public API: render into a temporary directory, decode the files
//! and check sizes and the colours of pixels whose place the exported views predict.

use image::{AnimationDecoder, RgbImage};
use preselect::arm::forward;
use preselect::render::*;
use preselect::scenario::{Grid, Scenario, builtin};
use std::path::Path;

fn scenario() -> (Scenario, Grid) {
    let s = builtin("obstacle-refined").unwrap();
    let g = Grid::new(&s);
    (s, g)
}

fn open(path: &Path) -> RgbImage {
    image::open(path).unwrap().to_rgb8()
}

fn at(img: &RgbImage, view: &View, p: [f64; 2]) -> [u8; 3] {
    let (x, y) = view.pixel(p).expect("point inside the image");
    img.get_pixel(x, y).0
}

/// Largest channel difference: anti-aliasing may leave a covered pixel a step off.
fn diff(a: [u8; 3], b: [u8; 3]) -> u8 {
    (0..3).map(|i| a[i].abs_diff(b[i])).max().unwrap()
}

fn assert_colour(img: &RgbImage, view: &View, p: [f64; 2], want: Rgb, what: &str) {
    let got = at(img, view, p);
    assert!(
        diff(got, want) <= 3,
        "{what} at {p:?}: got {got:?}, want {want:?}"
    );
}

const OBSTACLE_CENTRE: [f64; 2] = [30.0, 45.0];

fn only_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn tiles_png_shades_exactly_the_active_tiles() {
    let (s, g) = scenario();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiles.png");
    tiles_png(&path, &s, &g, None).unwrap();
    let img = open(&path);
    assert_eq!(img.dimensions(), (AREA_LAYOUT.width, AREA_LAYOUT.height));
    let view = area_view(&s);
    assert_colour(&img, &view, OBSTACLE_CENTRE, OBSTACLE, "obstacle");
    assert_eq!(
        g.active_count(),
        240,
        "SPEC 10: obstacle-fine has 240 active tiles"
    );
    // Tile centres lie 2.5 units off the path points (multiples of 10), clear of the crosses.
    for i in 0..g.len() {
        let [x0, y0, x1, y1] = g.rect(i);
        let c = at(&img, &view, [(x0 + x1) / 2.0, (y0 + y1) / 2.0]);
        if g.active[i] {
            assert!(diff(c, ACTIVE) <= 3, "active tile {i} shows {c:?}");
        } else {
            assert!(
                diff(c, ACTIVE) > 20,
                "inactive tile {i} shows the active shade"
            );
        }
    }
    // An inactive tile outside the end-point region is plain background.
    assert_colour(&img, &view, [-67.5, 102.5], BACKGROUND, "inactive tile");
    assert_eq!(
        only_files(dir.path()),
        ["tiles.png"],
        "no temporary file left"
    );
}

#[test]
fn results_png_marks_required_reached_and_dense_points() {
    let (s, g) = scenario();
    let shift = |d: [f64; 2]| -> Vec<[f64; 2]> {
        s.path.iter().map(|p| [p[0] + d[0], p[1] + d[1]]).collect()
    };
    let nets = vec![
        NetPoints {
            label: "BR 1".into(),
            reached: shift([3.0, -2.0]),
        },
        NetPoints {
            label: "LM 2".into(),
            reached: shift([-2.5, 3.0]),
        },
    ];
    let dense = shift([0.0, -4.0]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.png");
    results_png(&path, &s, &g, &nets, &dense).unwrap();
    let img = open(&path);
    assert_eq!(img.dimensions(), (AREA_LAYOUT.width, AREA_LAYOUT.height));
    let view = area_view(&s);
    assert_colour(&img, &view, OBSTACLE_CENTRE, OBSTACLE, "obstacle");
    for &p in &s.path {
        assert_colour(&img, &view, p, REQUIRED, "path point cross");
    }
    // Midway between two dense points at y = 76, clear of every marker.
    assert_colour(&img, &view, [25.0, 76.0], DENSE, "dense path");
    // Each network's outline markers in its own colour, and not in the other's.
    for (k, net) in nets.iter().enumerate() {
        for &p in &net.reached {
            let (cx, cy) = view.pixel(p).unwrap();
            let count = |c: Rgb| {
                (cx - 9..=cx + 9)
                    .flat_map(|x| (cy - 9..=cy + 9).map(move |y| (x, y)))
                    .filter(|&(x, y)| diff(img.get_pixel(x, y).0, c) <= 20)
                    .count()
            };
            assert!(count(NET_COLOURS[k]) >= 3, "net {k} marker at {p:?}");
            assert_eq!(
                count(NET_COLOURS[1 - k]),
                0,
                "net {} colour near net {k} at {p:?}",
                1 - k
            );
        }
    }
}

#[test]
fn generator_png_colours_samples_by_stage() {
    let (s, g) = scenario();
    let centre = |i: usize| {
        let [x0, y0, x1, y1] = g.rect(i);
        [((x0 + x1) / 2.0) as f32, ((y0 + y1) / 2.0) as f32]
    };
    let active: Vec<usize> = (0..g.len()).filter(|&i| g.active[i]).collect();
    let survived: Vec<[f32; 2]> = active.iter().map(|&i| centre(i)).collect();
    // Refined and selected points a quarter tile off the centres, where nothing else lies.
    let refined: Vec<[f32; 2]> = survived.iter().map(|p| [p[0] + 1.25, p[1]]).collect();
    let selected: Vec<[f32; 2]> = survived.iter().map(|p| [p[0] - 1.25, p[1]]).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("generator.png");
    generator_png(&path, &s, &g, &survived, &refined, &selected).unwrap();
    let img = open(&path);
    assert_eq!(img.dimensions(), (AREA_LAYOUT.width, AREA_LAYOUT.height));
    let view = area_view(&s);
    assert_colour(&img, &view, OBSTACLE_CENTRE, OBSTACLE, "obstacle");
    let wide = |p: [f32; 2]| [p[0] as f64, p[1] as f64];
    for k in [0, active.len() / 2, active.len() - 1] {
        assert_colour(&img, &view, wide(survived[k]), SURVIVED, "survived");
        assert_colour(&img, &view, wide(refined[k]), REFINED, "refined");
        assert_colour(&img, &view, wide(selected[k]), SELECTED, "selected");
    }
}

#[test]
fn arm_png_draws_translucent_links_and_joints() {
    let s = builtin("obstacle-refined").unwrap();
    let mut beta = vec![0.0; 7];
    beta[0] = 150f64.to_radians();
    let pose = forward(&s.arm.links, &beta);
    let poses = vec![pose.clone()];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("arm.png");
    arm_png(&path, &s, &poses).unwrap();
    let img = open(&path);
    assert_eq!(img.dimensions(), (ARM_LAYOUT.width, ARM_LAYOUT.height));
    let view = arm_view(&s, &poses);
    assert!(view.y[0] < 0.0, "the base at the origin is in view");
    assert!(view.x[0] < pose[7][0], "the whole pose is in view");
    assert_colour(&img, &view, OBSTACLE_CENTRE, OBSTACLE, "obstacle");
    let blend = ARM.map(|c| (c as f32 * ARM_ALPHA + 255.0 * (1.0 - ARM_ALPHA)).round() as u8);
    let mid = [
        (pose[0][0] + pose[1][0]) / 2.0,
        (pose[0][1] + pose[1][1]) / 2.0,
    ];
    assert_colour(&img, &view, mid, blend, "link 1, translucent");
    // 15 px off the link, away from the working area: background.
    let off = 15.0 / view.scale;
    let side = [mid[0] - 0.5 * off, mid[1] - 0.866 * off];
    assert_colour(&img, &view, side, BACKGROUND, "beside the link");
    assert_colour(&img, &view, pose[3], JOINT, "joint 3");
    assert_colour(&img, &view, s.path[0], REQUIRED, "path point");
}

fn sweep(s: &Scenario, n: usize) -> Vec<Vec<[f64; 2]>> {
    (0..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let beta = [1.2 + 0.6 * t, -0.4, -0.3, -0.2, -0.2, -0.1, -0.1];
            forward(&s.arm.links, &beta)
        })
        .collect()
}

fn gif_frames(path: &Path) -> Vec<image::Frame> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap()
}

#[test]
fn arm_gif_has_one_frame_per_pose_up_to_the_cap() {
    let s = builtin("obstacle-refined").unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (n, want) in [(12, 12), (400, MAX_GIF_FRAMES)] {
        let path = dir.path().join(format!("arm{n}.gif"));
        arm_gif(&path, &s, &sweep(&s, n), 40).unwrap();
        let frames = gif_frames(&path);
        assert_eq!(frames.len(), want, "{n} poses");
        for f in &frames {
            assert_eq!(
                f.buffer().dimensions(),
                (GIF_LAYOUT.width, GIF_LAYOUT.height)
            );
            assert_eq!(f.delay().numer_denom_ms(), (40, 1));
        }
        let bytes = std::fs::metadata(&path).unwrap().len();
        assert!(bytes < 6_000_000, "{n} poses: {bytes} bytes");
    }
    // Obstacle stays black through quantisation; frames differ as the arm moves.
    let frames = gif_frames(&dir.path().join("arm12.gif"));
    let view = gif_view(&s, &sweep(&s, 12));
    let (x, y) = view.pixel(OBSTACLE_CENTRE).unwrap();
    let px = frames[0].buffer().get_pixel(x, y).0;
    assert!(
        px[..3].iter().all(|&c| c < 10),
        "obstacle in frame 0: {px:?}"
    );
    assert_ne!(frames[0].buffer(), frames[11].buffer());
    let none = arm_gif(&dir.path().join("none.gif"), &s, &[], 40);
    assert!(matches!(none, Err(RenderError::Empty { .. })));
}
